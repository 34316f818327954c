/* srb.h - the semantic-rarity and boundary-aware (SRB) loss (paper §4.3, Alg. 7, Eq. 13-14).
 *
 * A label map gives each pixel a class (uint16). Over the training views' label maps:
 *   rare set R = the classes, background excluded, whose total pixel count is strictly below
 *                the p-th percentile (p = 25) of the counts of the classes present (count > 0,
 *                background excluded); the percentile interpolates linearly between order
 *                statistics (numpy's default). Classes tied at the percentile are not rare; a
 *                single class is never rare; an all-background set has no rare class.
 *   boundary   = a pixel whose 4-neighbourhood (inside the image) holds another label.
 *   weight     w(p) = w_base + w_rare [label(p) in R] + w_edge [p on a boundary]   (Eq. 14)
 *   L_SRB      = 1/(3 h w) sum_p w(p) sum_c |img_c(p) - gt_c(p)|                     (Eq. 13)
 * Weights are computed on the fly from the label map; nothing per pixel is stored. */
#ifndef TG_SRB_H
#define TG_SRB_H
#include "core.h"

#define SRB_MAX_CLASSES 4096
#define SRB_NO_BACKGROUND (-1)

/* the loss's options (train's --lambda-sem, --sem-* and --labels flags, lib/train/opts.c) */
typedef struct {
    double lambda;              /* weight of L_SRB in the loss (0: off) */
    int from;                   /* on after this iteration (-1: 2/3 of the run) */
    double percentile, w_base, w_rare, w_edge;
    char labels[512];           /* the label maps' folder (seg-labels) */
} SrbOpts;

typedef struct {
    double w_base, w_rare, w_edge;  /* paper: 0.2, 1.0, 1.0 */
    int n_classes;
    uint8_t rare[SRB_MAX_CLASSES];  /* labels >= n_classes are never rare */
} SrbWeights;

/* the p-th percentile (0..100) of v[0..n-1], linear between order statistics; sorts v */
double srb_percentile(double *v, int n, double p);
/* rare set from per-class pixel counts (summed over the frames used); returns |R| or <0 */
int srb_rare_set(SrbWeights *sw, int n_classes, const uint64_t *counts, double percentile, int background);
/* 1 when pixel (x, y) has a 4-neighbour with another label */
static inline int srb_boundary(const uint16_t *lab, int w, int h, int x, int y) {
    uint16_t l = lab[(size_t)y * w + x];
    return (x > 0 && lab[(size_t)y * w + x - 1] != l) || (x + 1 < w && lab[(size_t)y * w + x + 1] != l) ||
           (y > 0 && lab[(size_t)(y - 1) * w + x] != l) || (y + 1 < h && lab[(size_t)(y + 1) * w + x] != l);
}
static inline double srb_weight(const SrbWeights *sw, const uint16_t *lab, int w, int h, int x, int y) {
    uint16_t l = lab[(size_t)y * w + x];
    int rare = l < sw->n_classes && sw->rare[l];
    return sw->w_base + (rare ? sw->w_rare : 0) + (srb_boundary(lab, w, h, x, y) ? sw->w_edge : 0);
}
/* L_SRB of a planar [3,h,w] image; if d_img != NULL, ADDS scale * dL_SRB/dimg */
double srb_l1_forward_backward(const SrbWeights *sw, const uint16_t *lab, int w, int h, const real *img,
                               const real *gt, real *d_img, real scale, int threads);
#endif
