/* metrics.h - image scores as the evaluation reports them: renders and ground truth are
 * quantized to 8 bits first (as a saved PNG is), then scored; PSNR per image. */
#ifndef TG_METRICS_H
#define TG_METRICS_H
#include <stddef.h>
#include <stdint.h>

/* planar [3, np] floats -> 8 bits as torchvision's save_image: clamp(255 x + 0.5), truncated.
 * q (interleaved [np, 3]) and qf (planar, the 8-bit value / 255) may each be NULL. */
void quantize8(const float *img, size_t np, uint8_t *q, float *qf);

/* PSNR of two planar [3, np] images in [0, 1] over the pixels whose mask byte is nonzero
 * (mask NULL: every pixel): -10 log10(mean squared error over their 3 channels), 100 when
 * they agree exactly there. *n_px (may be NULL) gets the pixel count; with none, 0 dB. */
double psnr_masked(const float *a, const float *b, size_t np, const uint8_t *mask, size_t *n_px);
#endif
