/* flow.h - NexusGS-style dense initialization from optical flow and epipolar geometry.
 *
 * For each training view, DIS optical flow (OpenCV, cv_flow_dense in flow_cv.cpp) to its
 * nearest training views by camera-centre distance; every flow endpoint is snapped onto
 * the pair's epipolar line (fundamental matrix from the known poses and intrinsics) and
 * kept only when it was within epi_px of it; the depth along the source ray follows from
 * the snapped point. Of the estimates from the neighbours, the one whose depth is least
 * sensitive to a flow error along the line is kept. Valid pixels are back-projected with
 * their colours. Pixel (x, y) of an image is at (x + 0.5, y + 0.5) in the COLMAP camera.
 *
 * Not in NexusGS, each off by default: a forward-backward flow check, multi-view geometric
 * consistency with fusion (flow_consistency), and thinning to a target count by confidence
 * or by voxel instead of at random. */
#ifndef TG_FLOW_H
#define TG_FLOW_H
#include <stdint.h>
#include "scene.h"
#ifdef __cplusplus
extern "C" {
#endif
enum { FLOW_DIS = 0, FLOW_DEEPFLOW = 1, FLOW_TVL1 = 2, FLOW_RLOF = 3, FLOW_SGBM = 4, FLOW_SWEEP = 5 };
#define FLOW_SWEEP_NCC 0.5   /* FLOW_SWEEP's default lowest NCC */
/* dense flow from grey a to grey b (w x h): flow[(y*w+x)*2 + {0,1}] = displacement of pixel
 * (x, y) of a in b. method: FLOW_DIS (preset: 0 ultrafast, 1 fast, 2 medium, 3 medium at
 * full resolution), FLOW_DEEPFLOW, FLOW_TVL1 (dual TV-L1), FLOW_RLOF (dense robust local
 * flow), each at OpenCV's defaults. 0, or -1 when OpenCV fails. */
int cv_flow_dense(int method, const uint8_t *a, const uint8_t *b, int w, int h, int preset, float *flow);
/* OpenCV's own worker threads (its pool, apart from OpenMP's): n > 0 sets their number for
 * the process, 0 leaves OpenCV's default */
void cv_threads(int n);
/* FLOW_SGBM: semi-global stereo on the pair rectified with its known geometry (x_b = R x_a + t,
 * intrinsics k = fx fy cx cy in COLMAP's convention), with OpenCV's left-right check, as a
 * flow at a's pixels (wa x ha x 2) to the pixels of b they match; NaN where no disparity
 * survives. Disparities 0..max_disp (rounded up to 16), block x block windows, speckles of
 * at most `speckle` pixels removed (0: no filter). 0, or -1. */
int cv_stereo_flow(const uint8_t *a, int wa, int ha, const double ka[4], const uint8_t *b, int wb, int hb,
                   const double kb[4], const double R[9], const double t[3], int max_disp, int block, int speckle,
                   float *flow);
/* FLOW_SWEEP: plane-sweep stereo over the known poses (no rectification, so a forward baseline
 * works too): fronto-parallel planes of a's camera, uniform in inverse depth from infinity to
 * where the pixel that moves most has moved max_disp pixels (max_disp + 1 planes), b warped
 * onto each by its homography, the zero-mean NCC of win x win windows, the best plane per
 * pixel refined by a parabola; NaN where the best score is under min_ncc, the peak is at
 * the range's ends, the window leaves b or has no texture; NaN everywhere when no pixel ever
 * moves max_disp pixels in front of b (no baseline, or cameras facing each other). As a flow
 * like cv_stereo_flow's. 0, or -1 when OpenCV fails. */
int cv_sweep_flow(const uint8_t *a, int wa, int ha, const double ka[4], const uint8_t *b, int wb, int hb,
                  const double kb[4], const double R[9], const double t[3], int max_disp, int win, double min_ncc,
                  float *flow);
#ifdef __cplusplus
}
#endif

typedef struct {
    int near_n;                 /* neighbour views per view (NexusGS: 2) */
    int pick_near;              /* a pixel with estimates from several neighbours keeps the nearest
                                 * neighbour's (1), or the one least sensitive to a flow error (0,
                                 * NexusGS: most often the widest baseline's) */
    double epi_px;              /* epipolar distance threshold, pixels (NexusGS: 1) */
    int method;                 /* FLOW_*: the dense flow (NexusGS: a learned one; DIS by default) */
    int preset;                 /* DIS preset, see cv_flow_dense */
    int max_disp;               /* FLOW_SGBM, FLOW_SWEEP: the largest disparity, pixels (0: a quarter of the width) */
    double sweep_ncc;           /* FLOW_SWEEP: the lowest NCC kept (0: FLOW_SWEEP_NCC) */
    int speckle_off;            /* FLOW_SGBM: 1 keeps speckles (else regions of <= 100 pixels whose
                                 * disparities differ from their surroundings by > 2 are removed) */
    double fb_px;               /* > 0: forward-backward check, reject |f_ab(p) + f_ba(p + f_ab(p))| > fb_px
                                 * (not in NexusGS; 0 = off) */
    double texture;             /* > 0: no depth where the 5x5 grey standard deviation (0-255) is
                                 * below this (not in NexusGS; 0 = off) */
    double sens_max;            /* > 0: no pair estimate whose depth moves by more than this
                                 * fraction of itself for one pixel along the line (0 = off) */
    int consist_min;            /* > 0: keep a depth only when this many other training views agree
                                 * (flow_consistency), and fuse the agreeing estimates; 0 = off */
    double consist_rel;         /* consistency: relative depth tolerance (0: 0.01) */
    double consist_px;          /* consistency: reprojection tolerance, pixels (0: 1) */
    int fill;                   /* 1: pixels without a depth get one by push-pull filling of their
                                 * view's inverse depths (flow_fill_depth), 2: its far-biased
                                 * form (not in NexusGS; 0 = off) */
    int target;                 /* > 0: keep this many points, chosen by thin (with fill: this many
                                 * of the matched ones, in expectation, and the fills at that rate) */
    int thin;                   /* FLOW_THIN_*: which target points are kept */
    uint64_t seed;
    int threads;                /* OpenMP threads of its loops (0: OpenMP's default) */
    const float *ref_xyz;       /* optional reference points (e.g. COLMAP's triangulation of every
                                 * non-test view): the kept depths are scored against them */
    long ref_n;
} FlowInitOpts;

enum {
    FLOW_THIN_RANDOM = 0,       /* a seeded uniform subset of the valid pixels (NexusGS) */
    FLOW_THIN_CONFIDENCE = 1,   /* the most agreeing views first, then the least flow-sensitive depth */
    FLOW_THIN_VOXEL = 2         /* one point per cell of the coarsest grid holding >= target cells:
                                 * the cell's most confident; then a seeded subset down to target */
};

typedef struct FlowInitStats {
    long pixels;                /* training-view pixels considered */
    long kept;                  /* pixels with a depth (some neighbour passed the filter) */
    long pair_pixels, pair_kept;/* per (view, neighbour) pair, summed: the epipolar filter's rate */
    long pair_fb_rejected;      /* of the pair estimates the epipolar filter kept, those the fb check removed */
    long pair_sens_rejected;    /* pair estimates removed by sens_max */
    long texture_rejected;      /* depths removed by the texture check */
    long consist_checked, consist_kept; /* depths the consistency check saw and kept */
    long consist_points;        /* of the kept, those that carry their fused group's point */
    double consist_agree;       /* mean agreeing views of the kept depths */
    long filled;                /* pixels that fill gave a depth */
    long points;                /* points in the cloud after thinning */
    double voxel;               /* FLOW_THIN_VOXEL: the grid's cell size (world units) */
    /* against ref_xyz, over the reference points seen by a training view (in front, inside):
     * samples, those whose pixel has a depth (coverage), the median and 90th percentile of
     * |z - z_ref| / z_ref there, and the share within 1% and 5% */
    long ref_samples, ref_covered;
    double ref_med, ref_p90, ref_in1, ref_in5;
    double flow_s, total_s;
} FlowInitStats;

/* The geometric core for one (source, target) pair, given the flow from src to dst:
 * depth[p] = z of pixel p in the source camera (0: rejected), sens[p] = |dz| for a
 * one-pixel move of the endpoint along the epipolar line (INFINITY when rejected),
 * epi[p] = distance of the raw flow endpoint to the epipolar line (pixels). threads: as
 * FlowInitOpts.threads. */
void flow_pair_depth(const SceneImage *src, const SceneImage *dst, const float *flow,
                     double epi_px, float *depth, float *sens, float *epi, int threads);

/* depth maps of every training view (depth[v] is NULL for non-training views; 0 = no depth);
 * sens (NULL or like depth): each kept depth's sensitivity, as flow_pair_depth's */
int flow_depth_maps(const Scene *s, const float *const *rgb, const FlowInitOpts *o,
                    float **depth, float **sens, FlowInitStats *st);

/* Multi-view geometric consistency, COLMAP's fusion rule: pixel p of training view v with
 * depth z back-projects to X; in every other training view u, X projects to pixel q at depth
 * z_u, and u agrees when depth[u][q] > 0 is within o->consist_rel of z_u and q back-projected
 * at depth[u][q] reprojects into v within o->consist_px pixels of p. A depth with fewer than
 * o->consist_min agreeing views is set to 0; a kept one's point, xyz[v][3p..3p+2] (world),
 * is the mean of X and the agreeing back-projections; agree[v][p] & FLOW_AGREE_MAX counts
 * the agreeing views. As in COLMAP's fusion each fused group gives one point: the pixel of
 * its lowest-index view; the others get FLOW_AGREE_DUP (they keep their depth).
 * With o->consist_min 0 nothing is removed or fused (xyz is X): agree alone is computed.
 * Every pixel is judged against the unfiltered maps, so the result is independent of order
 * and thread count. */
enum { FLOW_AGREE_MAX = 0x7f, FLOW_AGREE_DUP = 0x80 };
int flow_consistency(const Scene *s, float *const *depth, const FlowInitOpts *o, float **xyz,
                     uint8_t **agree, FlowInitStats *st);

/* Push-pull hole filling of one view's depth map (Gortler et al. 1996) in inverse depth:
 * valid depths (> 0) keep their values; a hole gets a smooth blend of the valid depths
 * around it, reaching as far as it must (a map without a valid depth stays empty); far: of
 * the farthest depths around it at each scale, so a hole beside an occluding edge takes the
 * surface behind, not a depth between the two. filled[p] = 1 where a hole got a depth. The
 * pixels filled, or -1 (out of memory). */
long flow_fill_depth(float *depth, int w, int h, int far, uint8_t *filled);

/* the whole init: reads the training images, replaces s->xyz / s->rgb */
int flow_init(Scene *s, const FlowInitOpts *o, FlowInitStats *st);
#endif
