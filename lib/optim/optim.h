/* optim.h - the 3DGS optimizer: Adam, the position learning-rate schedule, adaptive
 * density control (clone / split / prune) and opacity reset, as in the reference
 * (gaussian_model.py of graphdeco-inria/gaussian-splatting). */
#ifndef TG_OPTIM_H
#define TG_OPTIM_H
#include "gauss.h"

/* The options of the 3DGS optimizer and its density control (the prior-free part of
 * train's options; the table of names, defaults and ranges is train's, lib/train/opts.c). */
typedef struct {
    int iters, seed, sh_degree, sh_interval;
    double lr_pos_init, lr_pos_final, lr_pos_delay_mult; int lr_pos_steps;
    double lr_feature, lr_opacity, lr_scaling, lr_rotation;
    double lambda_dssim;
    int densify_from, densify_until, densify_interval;
    double densify_grad, percent_dense;
    int opacity_reset;
    double prune_opacity, prune_screen, prune_world;
    int prune_screen_live;
    double prune_score;         /* opacity pruning of a scored Gaussian also needs its survival
                                 * score below this (the GNN's tau_prune) */
    int split_n;
    int max_gaussians;          /* densification grows the set to at most this many (0: no cap) */
    int split_keep_centre;      /* 1: NexusGS split (N-1 samples at std scale (N-1), plus one at the centre) */
    int opacity_reset_first;    /* first reset iteration, later ones every opacity_reset (0: = opacity_reset) */
    double opacity_reset_value; /* reset opacities to min(o, this) */
    double lambda_opacity;      /* opacity entropy loss weight (paper Eq. 16) */
    int white_bg;
    int random_bg;              /* 1: each training render on a background colour drawn per (seed, iteration) */
    /* prior-free regularizers of the sparse-view literature; off in the paper-recipe rows */
    double dropout;             /* DropGaussian: training renders drop each Gaussian with rate
                                 * r = dropout x min(1, it / dropout_steps) */
    int dropout_steps;
    double opacity_decay;       /* Binocular3DGS: opacities x this after every step while densifying, or before decay_until (1: off) */
    int decay_visible;          /* 1: the decay takes only the Gaussians the step's training view projects
                                 * (radius > 0), so each decays at the rate the views that see it train it */
    int decay_until;            /* the decay before this iteration (0: before densify_until) */
    double lambda_depth;        /* depth loss against the init's points (loss.h, depth_l1_forward_backward; 0: off) */
    int depth_until;            /* the depth loss in iterations <= this (0: every iteration) */
    double lambda_warp;         /* the binocular warp loss (loss.h, warp_l1_forward_backward; 0: off) */
    double warp_disp;           /* its virtual camera's shift: a disparity of up to this many pixels at the median target depth */
    int warp_until;             /* the warp loss in iterations <= this (0: every iteration) */
    double lambda_needle;       /* the needle regularizer (loss.h, needle_reg; 0: off) */
    double needle_ratio;        /* its free ratio of the longest to the middle axis */
    double lambda_ray;          /* the ray-extent regularizer (loss.h, ray_reg; 0: off) */
    double ray_ratio;           /* its free ratio of the std along the ray to the mean across */
    double lambda_mv;           /* the multi-view photometric loss (loss.h, mv_l1_forward_backward; 0: off) */
    double mv_tau;              /* its per-pixel truncation */
    double lambda_spread;       /* the depth spread regularizer (loss.h, spread_forward_backward; 0: off) */
    /* coarse-to-fine: iterations < coarse_until render and fit the training views at
     * 1/coarse_factor of their size (box-filtered targets; 0: off) */
    int coarse_until, coarse_factor;
    /* pseudo-view co-regularization (CoR-GS): a second model trained beside this one, and
     * from iteration co_from on, each step's loss + lambda_co x the photometric loss of each
     * model's render of a camera between two training views against the other's, at
     * 1/co_factor of the size (0: off; train.h, trainer_run) */
    double lambda_co;
    int co_from, co_factor;
    double co_spread;           /* > 0: pseudo views off the training views, in their image planes (train.c, co_camera) */
    /* the Gaussian budget (budget.h); budget 0 = off */
    int budget, budget_every, budget_from;
    double budget_free;
} OptimOpts;

/* is a significance step due before iteration it (after it - 1 completed iterations): with
 * a budget, at budget_from and every budget_every after it up to densify_until, and at it */
int budget_due(const OptimOpts *o, int it);
/* densification's cap on the set: the smaller of max_gaussians and budget that is set (0: none) */
int growth_cap(const OptimOpts *o);
/* is iteration it an opacity-reset iteration */
int opacity_reset_due(const OptimOpts *o, int it);

/* log-linear schedule of the reference (get_expon_lr_func, no delay steps) */
double lr_expon(double init, double final, double delay_mult, int max_steps, int step);

typedef struct { double lr[P_GROUPS]; double lr_sh_rest; int skip[P_GROUPS]; } AdamLr;
/* torch.optim.Adam (betas 0.9/0.999, eps 1e-15) over all Gaussians, one step counter per group.
 * It consumes the gradients: g[] is zero afterwards (skipped groups too), so the next
 * gs_zero_grad has nothing to clear there (the zeros are written while the lines are hot). */
void adam_step(Gaussians *gs, const AdamLr *lr, int threads);
/* One step's constants: per group its columns' step sizes lr / bc1 and sqrt(bc2). adam_plan
 * advances the step counters of the groups not skipped. adam_rows steps Gaussians
 * [i0, i0 + n) with the gradients gr[g] (their rows from i0 on) and zeroes those. */
typedef struct { float s0[P_GROUPS], s1[P_GROUPS], sq2[P_GROUPS]; int skip[P_GROUPS]; } AdamPlan;
void adam_plan(AdamPlan *pl, Gaussians *gs, const AdamLr *lr);
void adam_rows(const AdamPlan *pl, Gaussians *gs, int i0, int n, float *const gr[P_GROUPS]);
/* Adam fused into the render backward: with &a->sink in GaussGrad.sink (render.h),
 * project_backward hands over each Gaussian's gradients as they are finished and Adam steps
 * its rows at once, so the gradients never reach gs->g and the parameters and moments are
 * read and written once. The arithmetic of adam_step on the same gradients (bit-identical).
 * A Gaussian with a non-finite gradient is stepped with a zero one and its grad2d zeroed
 * (train's rule for adam_step), counted in nbad (first_bad: the smallest such index).
 * With ent_w > 0, the opacity entropy's gradient (loss.h, weight ent_w = lambda / n) is added
 * to each row's opacity gradient first, as train adds it before adam_step. */
typedef struct { GradSink sink; Gaussians *gs; AdamPlan plan; long nbad; int first_bad; double ent_w; } AdamSink;
void adam_fuse_begin(AdamSink *a, Gaussians *gs, const AdamLr *lr, double ent_w);

/* accumulate densification statistics of one view (reference add_densification_stats) of
 * w x h pixels; rscale: full-size pixels per pixel of that render (the screen radii are
 * kept in full-size pixels; the gradient, in NDC units, is the same at any size) */
void densify_stats(Gaussians *gs, const int *radius, int w, int h, int rscale);

typedef struct {
    int cloned, split, pruned, capped;
    int kept_by_score;          /* transparent Gaussians the GNN's survival score kept from pruning */
} DensifyReport;
/* densify_and_prune: clone small, split large (N = split_n, scale / (0.8 N)), prune by opacity
 * (and by size when size_threshold > 0); statistics reset afterwards. With max_gaussians,
 * only the candidates of largest gradient that fit the budget grow (capped: the others). */
int densify_and_prune(Gaussians *gs, const OptimOpts *o, double extent, double size_threshold,
                      int iter, tg_rng *rng, DensifyReport *rep);
/* opacity <- min(opacity, value), its Adam moments zeroed, survival scores cleared (-1) */
void reset_opacity(Gaussians *gs, double value);
#endif
