/* flow.h - NexusGS-style dense initialization from optical flow and epipolar geometry.
 *
 * For each training view, DIS optical flow (OpenCV, cv_flow_dis in flow_cv.cpp) to its
 * nearest training views by camera-centre distance; every flow endpoint is snapped onto
 * the pair's epipolar line (fundamental matrix from the known poses and intrinsics) and
 * kept only when it was within epi_px of it; the depth along the source ray follows from
 * the snapped point. Of the estimates from the neighbours, the one whose depth is least
 * sensitive to a flow error along the line is kept. Valid pixels are back-projected with
 * their colours. Pixel (x, y) of an image is at (x + 0.5, y + 0.5) in the COLMAP camera. */
#ifndef TG_FLOW_H
#define TG_FLOW_H
#include <stdint.h>
#include "scene.h"
#ifdef __cplusplus
extern "C" {
#endif
/* DIS flow from grey a to grey b (w x h): flow[(y*w+x)*2 + {0,1}] = displacement of pixel
 * (x, y) of a in b. preset: 0 ultrafast, 1 fast, 2 medium, 3 medium at full resolution. */
int cv_flow_dis(const uint8_t *a, const uint8_t *b, int w, int h, int preset, float *flow);
#ifdef __cplusplus
}
#endif

typedef struct {
    int near_n;                 /* neighbour views per view (NexusGS: 2) */
    double epi_px;              /* epipolar distance threshold, pixels (NexusGS: 1) */
    int preset;                 /* DIS preset, see cv_flow_dis */
    double fb_px;               /* > 0: forward-backward check, reject |f_ab(p) + f_ba(p + f_ab(p))| > fb_px
                                 * (not in NexusGS; 0 = off) */
    int target;                 /* > 0: keep a random subset of this many points */
    uint64_t seed;
} FlowInitOpts;

typedef struct {
    long pixels;                /* training-view pixels considered */
    long kept;                  /* pixels with a depth (some neighbour passed the filter) */
    long pair_pixels, pair_kept;/* per (view, neighbour) pair, summed: the epipolar filter's rate */
    long pair_fb_rejected;      /* of the pair estimates the epipolar filter kept, those the fb check removed */
    long points;                /* points in the cloud after thinning */
    double flow_s, total_s;
} FlowInitStats;

/* The geometric core for one (source, target) pair, given the flow from src to dst:
 * depth[p] = z of pixel p in the source camera (0: rejected), sens[p] = |dz| for a
 * one-pixel move of the endpoint along the epipolar line (INFINITY when rejected),
 * epi[p] = distance of the raw flow endpoint to the epipolar line (pixels). */
void flow_pair_depth(const SceneImage *src, const SceneImage *dst, const float *flow,
                     double epi_px, float *depth, float *sens, float *epi);

/* depth maps of every training view (depth[v] is NULL for non-training views; 0 = no depth) */
int flow_depth_maps(const Scene *s, const float *const *rgb, const FlowInitOpts *o,
                    float **depth, FlowInitStats *st);

/* the whole init: reads the training images, replaces s->xyz / s->rgb */
int flow_init(Scene *s, const FlowInitOpts *o, FlowInitStats *st);
#endif
