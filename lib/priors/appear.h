/* appear.h - appearance propagation with the GNN (paper §4.2, Alg. 6, Eq. 7-12), as
 * `gnn-refine` and train's schedule (--gnn-every) run it: one library call.
 *
 * The Gaussians are split into 1/ratio uniform random batches (downsamples of ratio r, so
 * every Gaussian is in one); per batch:
 *   graph    Mahalanobis k-neighbourhood (graph.h), symmetrized, self loops added
 *   nodes    h0 = [x, log s (clamped to [-12, 4]), q / |q|, opacity logit (clamped to
 *            [-12, 12]), the 48 SH coefficients k], each column standardized over the batch
 *   edges    e_ij = [x_i - x_j, |x_i - x_j|, |<n_i, n_j>|], n = the shortest axis; standardized
 *   visibility v_i = 1 when the Gaussian coloured a pixel of some training view;
 *            beta_i = min(1, w_res (1 - vbar_i) x (2 if invisible))                (Eq. 9),
 *            vbar_i = the visible fraction of i's graph neighbourhood (i included): a
 *            Gaussian among seen ones keeps its appearance, one in an unseen region is
 *            replaced (w_res 0.5: beta = 1 for an invisible node with invisible neighbours)
 *   network  gnn.h; its 50 outputs u_i = [49 appearance values in the batch's standard units
 *            (opacity logit, k), score logit s_i]
 *   mode 0 (the paper's losses as the issue states them; Eq. 10-12):
 *            a_i' = a_i + beta_i sigma (.) u_i for every node
 *            L = lambda_vis mean_vis |beta_i u_i|^2 + lambda_inv mean_inv |(a_i' - sg(abar_i)) / sigma|^2,
 *            abar_i = the mean appearance of i's visible neighbours (invisible nodes without
 *            one take no part). The network sees every node's own appearance.
 *   mode 1 (masked): each step a random fraction `mask` of the visible nodes, and every
 *            invisible node, have their appearance inputs replaced by the batch mean; the
 *            network predicts the masked visible nodes' appearance p_i = mu + sigma (.) u_i,
 *            L = lambda_inv mean_masked |(p_i - a_i) / sigma|^2. Applied to the invisible
 *            nodes only: a_i' = a_i + beta_i (p_i - a_i).
 *   score    L_s = lambda_score mean BCE(sigmoid(s_i / tau_s), v_i) (the issue names no target
 *            for the survival score; visibility is ours), cached as gs->score for pruning.
 * The GNN weights and Adam moments persist between calls (in the checkpoint). */
#ifndef TG_APPEAR_H
#define TG_APPEAR_H
#include "gnn.h"
#include "gauss.h"
#include "scene.h"

#define APPEAR_DIM 49           /* opacity logit + 48 SH coefficients */
#define GNN_D_IN 59
#define GNN_D_EDGE 5
#define GNN_D_OUT 50

/* the refinement's options (train's --gnn-* flags, lib/train/opts.c) */
typedef struct {
    int every, from;            /* in-loop schedule: every N iterations (T_build) in the window from
                                 * `from` (-1: the last 1% of the run); every 0: off */
    int K, k;                   /* graph: Euclidean candidates, Mahalanobis neighbours kept */
    int steps;                  /* Adam steps per batch and refinement */
    int mode;                   /* 0: the paper's losses; 1: masked visible inputs (see above) */
    double ratio;               /* batches: uniform downsamples of this ratio */
    double lr;                  /* Adam learning rate */
    double w_res;               /* residual blend weight */
    double mask;                /* mode 1: fraction of visible nodes masked per step */
    double tau_s;               /* survival score temperature */
    double lambda_vis, lambda_inv, lambda_score;
} GnnOpts;

typedef struct {
    int nodes, batches, visible, edges;
    double loss_first, loss_last;       /* mean over batches of the first / last step's loss */
    double seconds, t_visibility, t_graph, t_train, t_apply;
    double mean_change_visible, mean_change_invisible;   /* mean |a' - a| per appearance value */
    double p95_change_visible, p95_change_invisible;     /* 95th percentile over nodes of their mean */
    double mean_score;
} GnnReport;

/* orders idx[0..n) along the z-order curve of the points xyz[idx[i]] (21 bits per axis in their
 * bounding box; ties by index): graph neighbours land near each other in memory, which is what
 * the GNN's neighbour gathers are bound by. Batches are put in this order. */
void morton_sort(const float *xyz, int *idx, int n);
/* v[i] = 1 when Gaussian i colours at least one pixel of a training view of sc */
int gaussian_visibility(const Gaussians *gs, const Scene *sc, int threads, uint8_t *vis);
/* one refinement of every Gaussian; *gnn is created on the first call */
int gnn_refine(Gaussians *gs, const Scene *sc, Gnn **gnn, const GnnOpts *o, uint64_t seed, int threads, GnnReport *rep);
/* the same with a given visibility (tests) */
int gnn_refine_vis(Gaussians *gs, const uint8_t *vis, Gnn **gnn, const GnnOpts *o, uint64_t seed, int threads, GnnReport *rep);
int gnn_report_json(const GnnReport *r, char *buf, size_t cap);
#endif
