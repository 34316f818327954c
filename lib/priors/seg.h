/* seg.h - label maps for `seg-labels` and the SRB loss.
 *
 * Two sources:
 *   a frozen segmentation network run through OpenCV's DNN module (seg_cv.cpp: any file
 *   cv::dnn::readNet loads), class = argmax of the scores bilinearly resized to the image;
 *   the model-free graph method: OpenCV ximgproc graph segmentation of each image, then
 *   k-means over the segments of ALL images on position-free colour descriptors (CIE Lab
 *   mean and standard deviation), so that a class means the same colour cluster in every view.
 * On disk: DIR/<image stem>.png, one 16-bit channel, and DIR/labels.json with the
 * class count, the background class and per-image and total pixel counts. */
#ifndef TG_SEG_H
#define TG_SEG_H
#include "scene.h"
#ifdef __cplusplus
extern "C" {
#endif

typedef struct SegNet SegNet;
typedef struct {
    int in_w, in_h;             /* network input size */
    double scale;               /* pixel (0..255) x scale ... */
    double mean[3];             /* ... after subtracting mean (R, G, B order) */
    int bgr;                    /* 1: the network takes B, G, R planes */
} SegNetOpts;
/* NULL + tg_err when the file cannot be loaded; config may be NULL */
SegNet *seg_net_open(const char *model, const char *config);
/* rgb: 8-bit interleaved [h,w,3]; labels [h,w]; *n_classes = the network's output channels */
int seg_net_run(SegNet *net, const SegNetOpts *o, const uint8_t *rgb, int w, int h, uint16_t *labels, int *n_classes);
void seg_net_close(SegNet *net);

/* ximgproc graph segmentation (Felzenszwalb-Huttenlocher); seg[h,w] = segment id; returns the count */
int seg_graph_segments(const uint8_t *rgb, int w, int h, double sigma, double k, int min_size, int32_t *seg);

typedef struct {
    int n_classes;              /* C: colour clusters shared by all images (default 8) */
    double sigma, k;            /* graph segmentation smoothing and scale (0.5, 300) */
    int min_size;               /* smallest segment in pixels (100) */
    uint64_t seed;              /* k-means++ seeding */
    int threads;
} SegGraphOpts;
/* labels[i] ([h_i,w_i], allocated by the caller) for every image; classes are numbered by
 * total pixel count, largest first. Returns the number of segments over all images. */
int seg_graph_classes(int n, uint8_t *const *rgb, const int *w, const int *h, const SegGraphOpts *o, uint16_t *const *labels);

/* ---- label files */
typedef struct {
    int n_classes;
    int background;             /* SRB_NO_BACKGROUND (-1) when there is none */
} LabelInfo;
/* DIR/<stem of image name>.png */
void labels_path(const char *dir, const char *image_name, char *out, size_t cap);
/* the header fields of DIR/labels.json */
int labels_info_read(const char *dir, LabelInfo *li);
/* the label map of one scene image, checked against its size and the class count */
uint16_t *labels_load(const char *dir, const SceneImage *im, const LabelInfo *li);
/* per-class pixel counts of a map, added to counts[n_classes]; labels >= n_classes are counted in *other */
void labels_count(const uint16_t *lab, size_t n, int n_classes, uint64_t *counts, uint64_t *other);
#ifdef __cplusplus
}
#endif
#endif
