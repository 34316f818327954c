/* train.h - the training loop of reference 3DGS over a scene, with checkpoints. */
#ifndef TG_TRAIN_H
#define TG_TRAIN_H
#include "ckpt.h"
#include "opts.h"
#include "scene.h"
#include "loss.h"
#include "srb.h"
#include "appear.h"
#include "budget.h"

enum { INJECT_NONE, INJECT_GRAD, INJECT_PARAM, INJECT_LOSS };
typedef struct {
    int w, h;
    float *rgb;                 /* [3,h,w] */
    float *mu, *e2;             /* SSIM target statistics, [3,h,w] */
    uint16_t *lab;              /* label map [h,w] when the SRB loss is on */
    float *ztgt;                /* [h,w] the depth loss's target (0: none) when it or the warp loss is on */
} TrainImage;

typedef struct Trainer {
    TrainOpts o;
    Scene scene;
    char scene_id[9];
    double extent;
    int threads;
    Gaussians gs;
    RenderCtx rc;
    LossCtx lc;
    int n_train;
    int *train_idx;             /* scene image index of each training view */
    TrainImage *img;            /* [n_train] */
    TrainImage *coarse;         /* [n_train] the coarse iterations' targets (--coarse-until), else NULL */
    float *render, *d_render;   /* [3,h,w] at the largest training size */
    float *zD, *zA;             /* [h,w] the rendered depth and alpha (the depth, multi-view or warp loss on) */
    float *zgD, *zgA;           /* [h,w] their gradients */
    float *zS, *zgS;            /* [h,w] the rendered depths' second moment and its gradient (the spread regularizer on) */
    RenderCtx rcv;              /* the warp loss's virtual view */
    float *vrender, *d_vrender; /* [3,h,w] its render and dL/d(render) */
    double t_warp;              /* the warp loss's share of forward, loss and backward */
    long warp_steps;
    long needle_paying;         /* the needle regularizer's paying Gaussians at the last step */
    long ray_paying;            /* the ray-extent regularizer's paying Gaussians at the last step */
    MvView *mv;                 /* [n_train (n_train - 1)] the multi-view loss's other views of each view (mv_setup) */
    double t_mv;                /* the multi-view loss's share of t_loss */
    long mv_steps;
    double t_spread;            /* the spread regularizer's share of t_loss */
    long spread_steps;
    double spread_tail;         /* the sum of its value over lambda (the mean of A cv^2) in the last 100 iterations */
    long spread_tail_n;
    double trans_tail;          /* the sum of the training renders' mean final transmittance T in the last 100 iterations */
    long trans_tail_n;
    double t_depth;             /* the depth loss's share of t_loss */
    long depth_steps;
    double depth_coverage;      /* the fraction of training pixels with a depth target */
    double zmed;                /* the targets' median (the warp loss's baseline) */
    float *opac_mul;            /* --dropout: this step's opacity multiplier per Gaussian */
    int opac_mul_cap;
    tg_rng rng;
    int n_stack;
    int32_t stack[4096];
    int iter;                   /* completed iterations */
    /* timing, seconds, accumulated over the run */
    double t_forward, t_loss, t_backward, t_adam, t_densify, t_topo;
    double t_srb;               /* the SRB loss's share of t_loss */
    long srb_steps;
    double t_coarse;            /* the coarse iterations' share of the steps (--coarse-until) */
    long coarse_steps;
    long fused_steps;           /* steps whose Adam ran inside the backward (its time in t_backward) */
    TopoReport topo;            /* topology cycles of this process, summed */
    int topo_cycles;
    Gnn *gnn;                   /* appearance GNN (created by the first refinement, or from the checkpoint) */
    int gnn_refines;
    double t_gnn;
    GnnReport gnn_last;
    SrbWeights *srb;            /* rare set of the training views' labels (SRB loss on) */
    int sem_classes_present;
    int budget_steps;           /* significance steps of this process (--budget) */
    long budget_pruned;         /* Gaussians they removed */
    double t_budget;
    long nonfinite_grads;       /* Gaussian-steps whose non-finite gradients were zeroed */
    long nonfinite_params;      /* Gaussians removed for non-finite parameters */
    long skipped_steps;         /* steps skipped for a non-finite loss */
    int check_params;           /* look for non-finite parameters before the next step */
    const char *snap_dir;       /* train --snapshots: a checkpoint per --save-every, and times.csv */
    int inject, inject_iter;    /* test hook (TrainHooks): a fault of this kind at this iteration */
    int fuse_adam;              /* Adam fused into the backward in plain steps (TrainHooks.no_fuse: 0) */
    /* the loss and training-view PSNR of the last reported step: a step at a multiple of
     * 100 iterations, the run's last, or one that prints a progress line. Only those steps
     * take the opacity entropy's value and the PSNR (the others need neither: the entropy's
     * value is NaN exactly when a logit is not finite, which they test instead). */
    double last_loss, last_psnr;
    int report;                 /* the step about to run reports (trainer_run sets it; 1 by default) */
    int verbose;
    double srb_rare_share, srb_boundary_share;   /* of the training pixels (SRB loss on) */
    long score_kept;            /* transparent Gaussians kept by the survival score, this process */
    FILE *events;               /* trainer_events_open, or NULL */
    /* --lambda-co (trainer_co_open): the partner model, stepped by trainer_run after this one,
     * and this step's pseudo view: both models render it before their steps (render
     * state in rcp), and each one's backward adds the pseudo view's gradient */
    struct Trainer *partner;
    RenderCtx rcp;
    float *co_render, *co_d;    /* [3,h,w] at the pseudo views' size: the render, dL/d(render) */
    float *co_mu, *co_e2;       /* the partner's render as the target: its SSIM statistics */
    Cam co_cam;
    int co_on, co_n, co_deg;    /* a pseudo term this step; the Gaussian count and SH degree it rendered */
    double co_loss;             /* its weighted loss */
    long co_steps, co_skipped;  /* steps with the term; pseudo renders whose step changed the model first */
    double t_co;                /* its forwards, losses and backwards */
    double co_tail;             /* the sum of its unweighted loss in the last 100 iterations */
    long co_tail_n;
} Trainer;

typedef struct { int n; double near0, near1; } OpacityStats;   /* fractions with opacity < 0.05, > 0.95 */
OpacityStats trainer_opacity_stats(const Trainer *t);

/* test hooks, set by the caller after init or resume (cmd/train.c reads them from
 * TASGS_INJECT and TASGS_NOFUSE): inject INJECT_GRAD puts NaN/Inf into the gradients after
 * the backward of iteration inject_iter, INJECT_PARAM into parameters before its forward,
 * INJECT_LOSS makes its loss NaN; no_fuse keeps Adam out of the backward, which must not
 * change a bit (tests/run.sh) */
typedef struct { int inject, inject_iter, no_fuse; } TrainHooks;
void trainer_set_hooks(Trainer *t, const TrainHooks *h);

/* from a scene: initial Gaussians from its points */
int trainer_init(Trainer *t, const char *scene_path, const TrainOpts *o, int threads);
/* from a checkpoint (the options stored in it, then `override` lines applied) */
int trainer_resume(Trainer *t, const char *scene_path, const char *ckpt, const char *override, int threads);
/* --lambda-co: the partner p of t, trained from the same scene with t's options and the seed
 * co_partner_seed(seed); with `resume`, from the checkpoint co_partner_path(resume) written
 * beside t's (it must be at t's iteration). t then owns p (trainer_free frees it). */
int trainer_co_open(Trainer *t, Trainer *p, const char *scene_path, const char *resume, const char *override, int threads);
int co_partner_seed(int seed);
/* OUT.co: the partner's checkpoint beside t's (written first as OUT.co.new, then moved once
 * t's is written, so a kill between the two leaves a pair at one iteration); out has room
 * for 4096 bytes */
void co_partner_path(const char *ckpt, char *out);
/* run until o.iters (with a partner, both); saves to `out` every save_every iterations and
 * at the end */
int trainer_run(Trainer *t, const char *out, int save_every, volatile int *stop);
int trainer_save(Trainer *t, const char *path);
/* train --events FILE: one JSON line per prior event (a topology cycle, the end of a cycle's
 * grace with the Gaussians still tagged, a GNN refinement, the survival score keeping Gaussians
 * from pruning, and at the last iteration the tags of every cycle and the opacities). Lines of
 * iterations past the trainer's, and the end-of-run lines, are dropped first, so a resumed
 * run's file matches a straight run's. Events are written only while it is open. */
int trainer_events_open(Trainer *t, const char *path);
int trainer_event(Trainer *t, int it, const char *kind, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
/* one iteration (exposed for benchmarks) */
int trainer_step(Trainer *t);
void trainer_free(Trainer *t);

/* a stage on a checkpoint (topo-repair, gnn-refine): reads the scene and the checkpoint (which
 * must have been trained on this scene), and the checkpoint's options with the `override`
 * lines applied; a non-empty override is written back to meta->opts, so the stage's output
 * checkpoint stores it */
int stage_open(const char *scene_path, const char *ckpt, const char *override, Scene *s, Gaussians *gs,
               CkptMeta *meta, TrainOpts *o);
/* frees what stage_open loaded (the GNN in meta, the Gaussians, the scene; not meta itself) */
void stage_close(Scene *s, Gaussians *gs, CkptMeta *meta);

/* the f x f box filter of a planar [3,h,w] image: [3,h/f,w/f] (rows and columns past the
 * last whole box dropped), or NULL when out of memory */
float *box_downsample(const float *src, int w, int h, int f);
/* load an image file as planar [3,h,w] floats; checks its size */
float *load_planar(const char *path, int w, int h);
#endif
