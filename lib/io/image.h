/* image.h - image files: reading, writing and resizing through OpenImageIO (a thin
 * extern "C" shim, image_oiio.cpp), float EXR through the OpenEXR C API (image_exr.c). */
#ifndef TG_IMAGE_H
#define TG_IMAGE_H
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif
/* Every read decodes the whole image and fails (NULL or -1, tg_err naming the file and the
 * library's reason) on any error or decoder warning: a truncated JPEG or PNG, a bad CRC.
 * Pixels are taken as stored: an EXIF orientation tag is not applied (as COLMAP and the
 * reference 3DGS read images); a CMYK JPEG is converted to RGB by the JPEG reader. */
/* RGB float [h,w,3] in [0,1]: 8- and 16-bit scaled, grey replicated to three channels, an
 * alpha channel dropped; caller frees with free() */
float *image_read_rgb(const char *path, int *w, int *h);
/* a label map: one raw 8- or 16-bit channel (values kept, not rescaled); caller frees */
uint16_t *image_read_labels(const char *path, int *w, int *h);
/* decodes the whole image as image_read_rgb does and returns its size: the validity check */
int image_check(const char *path, int *w, int *h);
/* size from the header alone (no decode: a damaged file may pass) */
int image_size(const char *path, int *w, int *h);
/* 8-bit (bits = 8) or 16-bit (bits = 16) PNG/JPEG/..., format from the extension, atomic */
int image_write(const char *path, int w, int h, int channels, int bits, const void *pixels);
/* resize src (read as image_read_rgb reads, every channel kept) to w x h with OIIO's default
 * filter for the ratio and write dst, atomic; nothing is written when src is damaged */
int image_resize_file(const char *src, const char *dst, int w, int h);
/* float EXR with named channels (stored in the order the library sorts them), atomic */
int image_write_exr(const char *path, int w, int h, int nch, const char *const *names,
                    const float *const *planes);
#ifdef __cplusplus
}
#endif
#endif
