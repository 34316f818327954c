/* gauss.h - the Gaussian set as the optimizer holds it, and its checkpoint file.
 *
 * Struct of arrays. Everything that grows with N (parameters, gradients, Adam moments,
 * densification statistics) is reserved by gs_reserve and compacted by gs_compact, so
 * densify/prune touch every per-Gaussian array in one place. */
#ifndef TG_GAUSS_H
#define TG_GAUSS_H
#include "core.h"
#include "render.h"

enum { P_MEAN, P_SCALE, P_ROT, P_OPAC, P_SH, P_GROUPS };
extern const int gs_dim[P_GROUPS];          /* 3, 3, 4, 1, 48 */
extern const char *const gs_group_name[P_GROUPS];

typedef struct {
    int n, cap;
    int sh_degree, sh_max;      /* active and maximum SH degree */
    float *p[P_GROUPS];         /* parameters [n, gs_dim[k]] */
    float *g[P_GROUPS];         /* gradients */
    float *m[P_GROUPS], *v[P_GROUPS];   /* Adam moments */
    float *grad2d;              /* [n,2] screen-space gradient of this iteration, pixels */
    float *accum;               /* [n] sum of NDC screen-gradient norms (densification) */
    float *denom;               /* [n] number of views that saw it */
    float *max_radii;           /* [n] largest screen radius seen */
    int32_t *protect_until;     /* [n] iteration until which pruning skips it (0 = none) */
    float *score;               /* [n] GNN survival score in (0,1); < 0: never scored (gnn.h) */
    uint64_t adam_step[P_GROUPS];
    int grad_zero;              /* g[] is known to be all zero (adam_step leaves it so) */
} Gaussians;

int gs_reserve(Gaussians *gs, int cap);     /* keeps contents */
void gs_free(Gaussians *gs);
/* keep[i] != 0 keeps Gaussian i; order is preserved */
void gs_compact(Gaussians *gs, const uint8_t *keep);
/* appends a copy of Gaussian src (parameters and survival score; moments and statistics zero) */
int gs_append_copy(Gaussians *gs, int src);
/* zeroes the gradients (g[] only when not known to be zero already) and grad2d */
void gs_zero_grad(Gaussians *gs);
GaussIn gs_view(const Gaussians *gs);
GaussGrad gs_grad(Gaussians *gs);   /* the gradient buffers, for accumulation (clears grad_zero) */

/* initial Gaussians from points: scale = sqrt(mean squared distance to the 3 nearest
 * neighbours) (clamped at 1e-7 squared), identity rotation, opacity 0.1, DC colour. */
int gs_init_points(Gaussians *gs, int n, const float *xyz, const uint8_t *rgb, int sh_max);

/* k nearest points of pts (n x 3) to each query (nq x 3), ascending distance (ties by index);
 * ids [nq, k], d2 squared distances [nq, k] (may be NULL). A query that is itself one of
 * the points is not excluded. k > n: missing slots get id -1. */
int knn_query(const float *pts, int n, const float *q, int nq, int k, int *ids, float *d2, int threads);

/* squared distances of each point to its k nearest other points (FLANN kd-tree, exact) */
int knn_sqdist(const float *xyz, int n, int k, float *out /* [n,k] */);

#endif
