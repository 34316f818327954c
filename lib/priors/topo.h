/* topo.h - the topology-aware repair cycle (paper §4.1, Alg. 2-5), shared by the
 * topo-repair tool and train's in-loop schedule.
 *
 * One cycle on the current Gaussians:
 *  1. the Mahalanobis graph (graph.h) and its connected components;
 *  2. components with fewer than smin Gaussians are marked for pruning (Eq. 2);
 *  3. hole detection (Eq. 3-4, Alg. 3): cameras interpolated between consecutive training
 *     cameras (slerp of rotation, lerp of centre; with extrap > 0 also extrapolated beyond
 *     the first and the last) render alpha and depth at native resolution; the one with the
 *     most pixels of alpha < tau_alpha is c*; its hole mask's
 *     5x5 dilation minus the mask is the boundary; boundary pixels are unprojected with the
 *     alpha-normalized depth and snapped to their nearest Gaussian (kd-tree): the boundary
 *     set, with component labels;
 *  4. repairs (Eq. 5-6, Alg. 4): if the boundary set spans >= 2 components, B Gaussians
 *     bridge the two most frequent ones on their closest cross-component pair of boundary
 *     Gaussians (t_b = b / (B + 1)); otherwise local tangent-plane fills: for a strided
 *     subset of the boundary set, the centroid of its fill_k nearest boundary Gaussians
 *     (which lies inside the hole's rim) gets a new Gaussian with scales
 *     [0.5 d, 0.5 d, 0.1 d] (d the mean distance of those neighbours to the centroid),
 *     its short axis along the normal: the smallest-eigenvalue eigenvector of the
 *     covariance of those neighbours and their graph neighbours;
 *  5. atomically (Alg. 5): prunes and inserts are applied together at the end; inserted
 *     Gaussians copy SH, scale-free attributes and rotation from their nearest Gaussian
 *     (bridges) or take the fill geometry, opacity eta x o_j, zero Adam moments, and are
 *     protected from every pruning rule until iter + grace. Protected Gaussians are
 *     never pruned by the component rule either. No randomness: deterministic. */
#ifndef TG_TOPO_H
#define TG_TOPO_H
#include "gauss.h"
#include "scene.h"

/* the cycle's options (train's --topo-* flags, lib/train/opts.c) */
typedef struct {
    int every, from;            /* in-loop schedule: every N iterations from `from` (every 0: off) */
    int K, k;                   /* graph: Euclidean candidates, Mahalanobis neighbours kept */
    int smin;                   /* prune components smaller than this */
    int cams;                   /* hole cameras interpolated per consecutive training pair */
    double extrap;              /* > 0: also `cams` cameras extrapolated beyond each end of the
                                 * sequence, at t = -extrap k / cams of the first pair and
                                 * 1 + extrap k / cams of the last, each a candidate only with
                                 * at least half of its pixels covered (0: the paper's) */
    int bridge_n;               /* Gaussians per bridge (B) */
    int fill_k, fill_max;       /* fill: boundary neighbours per plane, fills per cycle */
    int grace;                  /* inserted Gaussians are protected from pruning this long */
    double tau_alpha;           /* hole: rendered alpha below this */
    double eta;                 /* inserted opacity = eta x the source's */
} TopoOpts;

typedef struct {
    int n_before, n_after;
    int components, pruned_components, pruned_gaussians;
    int hole_pixels, boundary_pixels, boundary_gaussians, boundary_components;
    int bridges, fills;
    int cam_pair;               /* c*: training pair index and interpolation step */
    double cam_t;
    double t_graph, t_components, t_holes, t_repair;
} TopoReport;

/* one cycle at iteration iter */
int topo_cycle(Gaussians *gs, const Scene *s, const TopoOpts *o, int iter, int threads, TopoReport *rep);
/* adds b into a (counts and times; last camera kept) */
void topo_report_add(TopoReport *a, const TopoReport *b);
/* one JSON object, no newline */
int topo_report_json(const TopoReport *r, char *buf, size_t cap);
#endif
