/* budget.h - a Gaussian budget the scene decides: each Gaussian's significance over a set of
 * views (the sum over their pixels of its blending weight alpha_i T_i, LightGaussian's
 * global significance) and the pruning of the least significant down to a budget.
 * The trainer runs it on its schedule (train --budget, optim.h budget_due). */
#ifndef TG_BUDGET_H
#define TG_BUDGET_H
#include "gauss.h"

/* sig[i] = Gaussian i's summed weights over the ncams views rendered on background bg
 * (rc: a render context, reused). Deterministic: the same bits at any thread count. */
int gs_significance(const Gaussians *gs, const Cam *cams, int ncams, RenderCtx *rc, const real bg[3], float *sig);
/* keeps the `budget` most significant Gaussians (ties: the lower index), in their order;
 * returns how many it removed (0 when gs->n <= budget), -1 on error */
int budget_prune(Gaussians *gs, const float *sig, int budget);
#endif
