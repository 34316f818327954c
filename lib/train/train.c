/* train.c - reference 3DGS training (Kerbl et al. 2023, train.py) on the CPU.
 *
 * Per iteration: pick a camera from the shuffled stack, render, loss 0.8 L1 + 0.2 (1 - SSIM),
 * backward, densification statistics, densify/prune and opacity reset on their schedule,
 * Adam. As in the reference, the Adam step of a densification iteration is skipped (the
 * optimizer's tensors were replaced and hold no gradient), and so is the opacity step of
 * a reset iteration. With --coarse-until, the iterations before it fit the training views at
 * 1/coarse_factor of their size (box-filtered targets, cam_scaled). */
#include "train.h"
#include "image.h"
#include "seg.h"
#include <math.h>
#include <omp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

float *load_planar(const char *path, int w, int h) {
    int iw, ih;
    float *px = image_read_rgb(path, &iw, &ih);
    if (!px) return NULL;
    if (iw != w || ih != h) {
        free(px);
        tg_err("'%s' is %dx%d but the scene says %dx%d", path, iw, ih, w, h);
        return NULL;
    }
    float *out = tg_alloc((size_t)3 * w * h * sizeof(float));
    if (!out) { free(px); return NULL; }
    size_t n = (size_t)w * h;
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) out[c * n + i] = px[3 * i + c];
    free(px);
    return out;
}

float *box_downsample(const float *src, int w, int h, int f) {
    int cw = w / f, ch = h / f;
    float *out = tg_alloc((size_t)3 * (cw > 0 ? cw : 1) * (ch > 0 ? ch : 1) * sizeof(float));
    if (!out) return NULL;
    const double inv = 1.0 / ((double)f * f);
    for (int c = 0; c < 3; c++)
        for (int y = 0; y < ch; y++)
            for (int x = 0; x < cw; x++) {
                double a = 0;
                for (int dy = 0; dy < f; dy++)
                    for (int dx = 0; dx < f; dx++) a += src[((size_t)c * h + (size_t)y * f + dy) * w + (size_t)x * f + dx];
                out[((size_t)c * ch + y) * cw + x] = (float)(a * inv);
            }
    return out;
}

static void refill_stack(Trainer *t) {
    t->n_stack = t->n_train;
    for (int i = 0; i < t->n_train; i++) t->stack[i] = i;
}

/* SRB: the training views' label maps and the rare set of their pixel counts (srb.h) */
static int srb_setup(Trainer *t) {
    const TrainOpts *o = &t->o;
    if (!o->srb.labels[0]) return tg_err("--lambda-sem needs --labels DIR (label maps from seg-labels)");
    LabelInfo li;
    if (labels_info_read(o->srb.labels, &li) < 0) return -1;
    uint64_t *counts = calloc(li.n_classes, sizeof(uint64_t));
    if (!counts || !(t->srb = calloc(1, sizeof *t->srb))) { free(counts); return tg_err("out of memory"); }
    for (int k = 0; k < t->n_train; k++) {
        TrainImage *ti = &t->img[k];
        if (!(ti->lab = labels_load(o->srb.labels, &t->scene.img[t->train_idx[k]], &li))) { free(counts); return -1; }
        labels_count(ti->lab, (size_t)ti->w * ti->h, li.n_classes, counts, NULL);
    }
    for (int c = 0; c < li.n_classes; c++) t->sem_classes_present += c != li.background && counts[c] > 0;
    t->srb->w_base = o->srb.w_base; t->srb->w_rare = o->srb.w_rare; t->srb->w_edge = o->srb.w_edge;
    int nr = srb_rare_set(t->srb, li.n_classes, counts, o->srb.percentile, li.background);
    free(counts);
    if (nr < 0) return -1;
    /* the shares of the training pixels the loss weighs up: rare class, label boundary */
    double np = 0, nrare = 0, nedge = 0;
    for (int k = 0; k < t->n_train; k++) {
        const TrainImage *ti = &t->img[k];
        for (int y = 0; y < ti->h; y++)
            for (int x = 0; x < ti->w; x++) {
                uint16_t l = ti->lab[(size_t)y * ti->w + x];
                nrare += l < t->srb->n_classes && t->srb->rare[l];
                nedge += srb_boundary(ti->lab, ti->w, ti->h, x, y);
            }
        np += (double)ti->w * ti->h;
    }
    t->srb_rare_share = np > 0 ? nrare / np : 0;
    t->srb_boundary_share = np > 0 ? nedge / np : 0;
    return 0;
}

/* the splitmix64 finalizer: the per-(seed, iteration) draws of --dropout, --lambda-warp and --random-bg */
static inline uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}
/* the key of the per-(seed, iteration) draws: each draw multiplies it by a constant of its
 * own, so the draws of one iteration are apart from each other */
static inline uint64_t seed_it_key(const TrainOpts *o, int it) { return (uint64_t)o->opt.seed << 32 ^ (uint64_t)it; }

static int cmp_float(const void *a, const void *b) { float x = *(const float *)a, y = *(const float *)b; return (x > y) - (x < y); }

/* whether a loss reads the render's depth and alpha (the depth, multi-view and warp losses,
 * the spread regularizer) */
static int zterm_on(const OptimOpts *o) { return o->lambda_depth > 0 || o->lambda_warp > 0 || o->lambda_mv > 0 || o->lambda_spread > 0; }

/* the buffers of the losses on the rendered depth: depth and alpha with their gradients,
 * the depths' second moment (the spread regularizer), and the warp loss's virtual view */
static int zterm_setup(Trainer *t, int maxw, int maxh) {
    size_t mp = (size_t)maxw * maxh;
    if (!(t->zD = tg_alloc(mp * sizeof(float))) || !(t->zA = tg_alloc(mp * sizeof(float))) ||
        !(t->zgD = tg_alloc(mp * sizeof(float))) || !(t->zgA = tg_alloc(mp * sizeof(float)))) return -1;
    if (t->o.opt.lambda_spread > 0 && (!(t->zS = tg_alloc(mp * sizeof(float))) || !(t->zgS = tg_alloc(mp * sizeof(float))))) return -1;
    if (t->o.opt.lambda_warp > 0) {
        if (!(t->vrender = tg_alloc(3 * mp * sizeof(float))) || !(t->d_vrender = tg_alloc(3 * mp * sizeof(float)))) return -1;
        render_ctx_init(&t->rcv, t->threads);
    }
    return 0;
}

/* the depth loss's targets (and the warp loss's baseline): per training view, the depth of
 * the nearest of the scene's points at each pixel (z-buffered, in front of the near plane
 * z > 0.2; 0 where none lands). The points are the init's (colmap-import), so this is the
 * init's depth where it has one; a resumed run builds the same targets from the same scene.
 * Their median over the views sets the warp loss's baseline. */
static int depth_targets(Trainer *t) {
    size_t hit = 0, all = 0;
    for (int k = 0; k < t->n_train; k++) {
        TrainImage *ti = &t->img[k];
        Cam c = scene_cam(&t->scene.img[t->train_idx[k]]);
        size_t np = (size_t)ti->w * ti->h;
        if (!(ti->ztgt = tg_alloc(np * sizeof(float)))) return -1;
        memset(ti->ztgt, 0, np * sizeof(float));
        for (int i = 0; i < t->scene.n_points; i++) {
            const float *p = t->scene.xyz + 3 * (size_t)i;
            double v[3];
            for (int r = 0; r < 3; r++) v[r] = c.R[3 * r] * p[0] + c.R[3 * r + 1] * p[1] + c.R[3 * r + 2] * p[2] + c.t[r];
            if (!(v[2] > 0.2)) continue;
            double u = c.fx * v[0] / v[2] + c.cx - 0.5, w = c.fy * v[1] / v[2] + c.cy - 0.5;
            if (!(u > -0.5 && u < ti->w - 0.5 && w > -0.5 && w < ti->h - 0.5)) continue;
            size_t q = (size_t)rint(w) * ti->w + (size_t)rint(u);
            if (ti->ztgt[q] == 0 || v[2] < ti->ztgt[q]) ti->ztgt[q] = (float)v[2];
        }
        for (size_t q = 0; q < np; q++) hit += ti->ztgt[q] > 0;
        all += np;
    }
    t->depth_coverage = all ? (double)hit / all : 0;
    float *zs = malloc((hit + 1) * sizeof(float));
    if (!zs) return tg_err("out of memory");
    size_t nz = 0;
    for (int k = 0; k < t->n_train; k++)
        for (size_t q = 0; q < (size_t)t->img[k].w * t->img[k].h; q++) if (t->img[k].ztgt[q] > 0) zs[nz++] = t->img[k].ztgt[q];
    qsort(zs, nz, sizeof(float), cmp_float);
    t->zmed = nz ? zs[nz / 2] : 0;
    free(zs);
    if (t->o.opt.lambda_warp > 0 && !(t->zmed > 0)) return tg_err("--lambda-warp: no scene point lands in a training view (the baseline follows their depth)");
    return 0;
}

/* the multi-view loss's other views of each training view b: t->mv[b (n - 1) + j] is view
 * o = j + (j >= b) seen from b, M = R_o R_b^T, c = t_o - M t_b (a point of b's camera frame
 * at x lands in o's at M x + c) */
static int mv_setup(Trainer *t) {
    const int n = t->n_train;
    if (!(t->mv = calloc((size_t)n * (n - 1), sizeof(MvView)))) return tg_err("out of memory");
    for (int b = 0; b < n; b++) {
        Cam cb = scene_cam(&t->scene.img[t->train_idx[b]]);
        for (int k = 0, j = 0; k < n; k++) {
            if (k == b) continue;
            Cam co = scene_cam(&t->scene.img[t->train_idx[k]]);
            MvView *mv = &t->mv[(size_t)b * (n - 1) + j++];
            *mv = (MvView){t->img[k].rgb, t->img[k].w, t->img[k].h, {0}, {0}, co.fx, co.fy, co.cx, co.cy};
            for (int i = 0; i < 3; i++) {
                for (int r = 0; r < 3; r++)
                    for (int q = 0; q < 3; q++) mv->M[3 * i + r] += (double)co.R[3 * i + q] * cb.R[3 * r + q];
                mv->c[i] = co.t[i];
            }
            for (int i = 0; i < 3; i++)
                for (int r = 0; r < 3; r++) mv->c[i] -= mv->M[3 * i + r] * cb.t[r];
        }
    }
    return 0;
}

/* is the depth loss, the multi-view loss, the warp loss on at iteration it */
static int depth_due(const TrainOpts *o, int it) {
    return o->opt.lambda_depth > 0 && (o->opt.depth_until == 0 || it <= o->opt.depth_until);
}
static int mv_due(const TrainOpts *o) { return o->opt.lambda_mv > 0; }
static int warp_due(const TrainOpts *o, int it) {
    return o->opt.lambda_warp > 0 && (o->opt.warp_until == 0 || it <= o->opt.warp_until);
}
/* the warp loss's virtual camera at iteration it: cam moved along its x axis by b, a
 * disparity fx b / zmed uniform in [-warp_disp, warp_disp] from a hash of (seed, it) (so a
 * resume draws the same); returns fx b */
static double warp_cam(const Trainer *t, int it, const Cam *cam, Cam *vc) {
    uint64_t z = mix64(seed_it_key(&t->o, it) * 0xD1B54A32D192ED03ULL + 0x8CB92BA72F3D8DD7ULL);
    double u = 2 * ((double)(z >> 11) / 9007199254740992.0) - 1;
    double b = u * t->o.opt.warp_disp * t->zmed / cam->fx;
    *vc = *cam;
    vc->t[0] -= (real)b;   /* p_v = R p + t - (b, 0, 0) */
    cam_finish(vc);
    return cam->fx * b;
}

/* a training target's SSIM statistics (ti->rgb at ti->w x ti->h) */
static int target_stats(Trainer *t, TrainImage *ti) {
    size_t n = (size_t)3 * ti->w * ti->h * sizeof(float);
    if (!(ti->mu = tg_alloc(n)) || !(ti->e2 = tg_alloc(n))) return -1;
    t->lc.w = ti->w; t->lc.h = ti->h;
    ssim_target_stats(&t->lc, ti->rgb, ti->mu, ti->e2);
    return 0;
}

/* --coarse-until: each training view box-filtered to 1/coarse_factor of its size, with its
 * SSIM statistics. The losses that read per-pixel maps of the full size (the depth and warp
 * losses, SRB's labels) are not defined on the coarse views, so they may not overlap them. */
static int coarse_setup(Trainer *t) {
    const OptimOpts *o = &t->o.opt;
    const int f = o->coarse_factor;
    if (zterm_on(o)) return tg_err("--coarse-until: not with --lambda-depth, --lambda-mv, --lambda-spread or --lambda-warp");
    if (t->o.srb.lambda > 0 && sem_start(&t->o) + 1 < o->coarse_until)
        return tg_err("--coarse-until %d: the SRB loss starts after iteration %d, inside the coarse iterations", o->coarse_until, sem_start(&t->o));
    if (!(t->coarse = calloc(t->n_train, sizeof(TrainImage)))) return tg_err("out of memory");
    for (int k = 0; k < t->n_train; k++) {
        const TrainImage *ti = &t->img[k];
        TrainImage *ci = &t->coarse[k];
        ci->w = ti->w / f; ci->h = ti->h / f;
        if (ci->w < 1 || ci->h < 1) return tg_err("--coarse-factor %d: a %dx%d training view has no coarse pixel", f, ti->w, ti->h);
        if (!(ci->rgb = box_downsample(ti->rgb, ti->w, ti->h, f)) || target_stats(t, ci) < 0) return -1;
    }
    return 0;
}

static int trainer_common(Trainer *t, const char *scene_path, int threads) {
    t->inject = INJECT_NONE;
    t->fuse_adam = 1;
    t->report = 1;
    if (scene_read(scene_path, &t->scene) < 0) return -1;
    if (scene_id(scene_path, t->scene_id) < 0) return -1;
    t->threads = threads > 0 ? threads : omp_get_max_threads();
    t->extent = scene_extent(&t->scene);
    if (!(t->extent > 1e-9)) t->extent = 1;
    t->n_train = scene_count(&t->scene, SPLIT_TRAIN);
    if (t->n_train == 0) return tg_err("'%s': the scene has no training views", scene_path);
    if (t->n_train == 1) return tg_err("'%s': the scene has 1 training view; training needs at least 2 (the scene extent is their spread)", scene_path);
    if (t->n_train > 4096) return tg_err("'%s': too many training views (%d)", scene_path, t->n_train);
    t->train_idx = calloc(t->n_train, sizeof(int));
    t->img = calloc(t->n_train, sizeof(TrainImage));
    if (!t->train_idx || !t->img) return tg_err("out of memory");
    int maxw = 0, maxh = 0;
    for (int i = 0, k = 0; i < t->scene.n_images; i++) {
        if (t->scene.img[i].split != SPLIT_TRAIN) continue;
        t->train_idx[k++] = i;
        if (t->scene.img[i].w > maxw) maxw = t->scene.img[i].w;
        if (t->scene.img[i].h > maxh) maxh = t->scene.img[i].h;
    }
    if (loss_init(&t->lc, maxw, maxh, t->threads) < 0) return -1;
    for (int k = 0; k < t->n_train; k++) {
        const SceneImage *m = &t->scene.img[t->train_idx[k]];
        TrainImage *ti = &t->img[k];
        ti->w = m->w; ti->h = m->h;
        if (!(ti->rgb = load_planar(m->path, m->w, m->h)) || target_stats(t, ti) < 0) return -1;
    }
    if (t->o.srb.lambda > 0 && srb_setup(t) < 0) return -1;
    if (t->o.opt.coarse_until > 0 && coarse_setup(t) < 0) return -1;
    size_t n = (size_t)3 * maxw * maxh * sizeof(float);
    if (!(t->render = tg_alloc(n)) || !(t->d_render = tg_alloc(n))) return -1;
    if (zterm_on(&t->o.opt) && zterm_setup(t, maxw, maxh) < 0) return -1;
    if ((t->o.opt.lambda_depth > 0 || t->o.opt.lambda_warp > 0) && depth_targets(t) < 0) return -1;
    if (t->o.opt.lambda_mv > 0 && mv_setup(t) < 0) return -1;
    render_ctx_init(&t->rc, t->threads);
    if (t->o.opt.lambda_co > 0) {
        if (t->o.opt.coarse_until > 0) return tg_err("--lambda-co: not with --coarse-until");
        if (!(t->co_render = tg_alloc(n)) || !(t->co_d = tg_alloc(n)) || !(t->co_mu = tg_alloc(n)) || !(t->co_e2 = tg_alloc(n))) return -1;
        render_ctx_init(&t->rcp, t->threads);
    }
    return 0;
}

int trainer_init(Trainer *t, const char *scene_path, const TrainOpts *o, int threads) {
    memset(t, 0, sizeof *t);
    t->o = *o;
    if (o->opt.sh_degree < 0 || o->opt.sh_degree > 3) return tg_err("--sh-degree must be 0..3");
    if (trainer_common(t, scene_path, threads) < 0) return -1;
    if (t->scene.n_points == 0) return tg_err("'%s': the scene has no initial points (import it with --init)", scene_path);
    if (gs_init_points(&t->gs, t->scene.n_points, t->scene.xyz, t->scene.rgb, o->opt.sh_degree) < 0) return -1;
    tg_rng_seed(&t->rng, (uint64_t)o->opt.seed);
    refill_stack(t);
    return 0;
}

static int reset_due(const TrainOpts *o, int it) {
    return opacity_reset_due(&o->opt, it) && (it < o->opt.densify_until || o->opt.opacity_reset_first > 0);
}

int trainer_resume(Trainer *t, const char *scene_path, const char *ckpt, const char *override, int threads) {
    memset(t, 0, sizeof *t);
    CkptMeta *meta = malloc(sizeof *meta);
    if (!meta) return tg_err("out of memory");
    if (ckpt_read(ckpt, &t->gs, meta) < 0) { free(meta); return -1; }
    t->gnn = meta->gnn;   /* ownership moves to the trainer (freed by trainer_free) */
    meta->gnn = NULL;
    /* the options the checkpoint was written with (stored), then this run's overrides */
    TrainOpts stored;
    train_opts_default(&stored);
    int prc = train_opts_parse_text(&stored, meta->opts);
    t->o = stored;
    if (prc < 0 || (override && train_opts_parse_text(&t->o, override) < 0)) {
        free(meta);
        return tg_err("'%s': %s", ckpt, tg_errmsg());
    }
    if (trainer_common(t, scene_path, threads) < 0) { free(meta); return -1; }
    if (meta->scene_id[0] && strcmp(meta->scene_id, t->scene_id)) {
        int rc = tg_err("'%s' was trained on another scene (id %s, '%s' is %s)", ckpt, meta->scene_id, scene_path, t->scene_id);
        free(meta);
        return rc;
    }
    t->iter = (int)meta->iter;
    /* the opacity reset deferred from the last iteration of the run that wrote the checkpoint */
    if (t->iter == stored.opt.iters && reset_due(&stored, t->iter) && t->o.opt.iters > t->iter)
        reset_opacity(&t->gs, stored.opt.opacity_reset_value);
    t->rng = meta->rng;
    t->n_stack = meta->n_stack;
    memcpy(t->stack, meta->stack, sizeof(int32_t) * meta->n_stack);
    for (int i = 0; i < t->n_stack; i++)
        if (t->stack[i] < 0 || t->stack[i] >= t->n_train) { free(meta); return tg_err("'%s': camera stack does not fit the scene", ckpt); }
    free(meta);
    return 0;
}

int stage_open(const char *scene_path, const char *ckpt, const char *override, Scene *s, Gaussians *gs,
               CkptMeta *meta, TrainOpts *o) {
    char id[9];
    if (scene_read(scene_path, s) < 0) return -1;
    if (scene_id(scene_path, id) < 0 || ckpt_read(ckpt, gs, meta) < 0) { scene_free(s); return -1; }
    int rc = 0;
    train_opts_default(o);
    if (meta->scene_id[0] && strcmp(meta->scene_id, id))
        rc = tg_err("'%s' was trained on another scene (id %s, '%s' is %s)", ckpt, meta->scene_id, scene_path, id);
    else if (train_opts_parse_text(o, meta->opts) < 0 || train_opts_parse_text(o, override) < 0)
        rc = tg_err("'%s': %s", ckpt, tg_errmsg());
    else if (override[0])
        rc = train_opts_format(o, meta->opts, sizeof meta->opts);
    if (rc < 0) stage_close(s, gs, meta);
    return rc;
}
void stage_close(Scene *s, Gaussians *gs, CkptMeta *meta) {
    ckpt_meta_free_gnn(meta);
    gs_free(gs);
    scene_free(s);
}

/* Gaussians with a non-finite parameter (a corrupt input, or a fault injected by a test)
 * are removed with a warning: one would poison every pixel it touches. Run on every
 * anomaly (before the step after a non-finite loss or gradient), every 100 iterations and
 * before a save. */
static int drop_nonfinite(Trainer *t, int it) {
    Gaussians *gs = &t->gs;
    uint8_t *keep = NULL;
    int nbad = 0, first = -1;
    for (int i = 0; i < gs->n; i++) {
        float z = 0;
        for (int g = 0; g < P_GROUPS; g++)
            for (int k = 0; k < gs_dim[g]; k++) z += gs->p[g][(size_t)i * gs_dim[g] + k] * 0.0f;   /* NaN iff one is not finite */
        if (z == 0) continue;
        if (!keep) {
            if (!(keep = malloc((size_t)gs->n))) return tg_err("out of memory");
            memset(keep, 1, (size_t)gs->n);
        }
        keep[i] = 0;
        if (first < 0) first = i;
        nbad++;
    }
    if (!nbad) return 0;
    gs_compact(gs, keep);
    free(keep);
    t->nonfinite_params += nbad;
    tg_log(TG_LOG_WARN, "train: warning: iteration %d: %d Gaussian(s) with non-finite parameters (first %d) removed\n", it, nbad, first);
    return nbad;
}

void trainer_set_hooks(Trainer *t, const TrainHooks *h) {
    t->inject = h->inject;
    t->inject_iter = h->inject_iter;
    t->fuse_adam = !h->no_fuse;
}
static void inject_fault(Trainer *t, int it, int kind) {
    if (t->inject != kind || t->inject_iter != it || t->gs.n < 4) return;
    float **a = kind == INJECT_GRAD ? t->gs.g : t->gs.p;
    int n = t->gs.n;
    a[P_MEAN][3 * (size_t)(n / 3)] = NAN;
    a[P_SCALE][3 * (size_t)(n / 2) + 1] = INFINITY;
    a[P_SH][48 * (size_t)(n - 1) + 2] = -INFINITY;
    a[P_OPAC][0] = NAN;
    tg_log(TG_LOG_WARN, "train: test: injected NaN/Inf into the %s of 4 Gaussians at iteration %d\n",
            kind == INJECT_GRAD ? "gradients" : "parameters", it);
}

/* the gradient fault of inject_fault for a fused step: the same four values, put into the
 * gradient rows on their way to Adam (tests/run.sh checks both paths agree) */
typedef struct { GradSink sink; AdamSink *adam; int n; } InjectSink;
static void inject_sink_fn(GradSink *s, int i0, int n, float *mean, float *scale, float *rot, float *opac, float *sh) {
    InjectSink *q = (InjectSink *)s;
    int at[4] = {q->n / 3, q->n / 2, q->n - 1, 0};
    for (int j = 0; j < 4; j++) {
        if (at[j] < i0 || at[j] >= i0 + n) continue;
        size_t r = (size_t)(at[j] - i0);
        if (j == 0) mean[3 * r] = NAN;
        if (j == 1) scale[3 * r + 1] = INFINITY;
        if (j == 2) sh[48 * r + 2] = -INFINITY;
        if (j == 3) opac[r] = NAN;
    }
    q->adam->sink.fn(&q->adam->sink, i0, n, mean, scale, rot, opac, sh);
}

int trainer_save(Trainer *t, const char *path) {
    if (drop_nonfinite(t, t->iter) < 0) return -1;   /* a checkpoint never holds a non-finite Gaussian */
    CkptMeta *meta = calloc(1, sizeof *meta);
    if (!meta) return tg_err("out of memory");
    meta->iter = (uint32_t)t->iter;
    meta->rng = t->rng;
    meta->n_stack = t->n_stack;
    memcpy(meta->stack, t->stack, sizeof(int32_t) * t->n_stack);
    snprintf(meta->scene_id, sizeof meta->scene_id, "%s", t->scene_id);
    meta->gnn = t->gnn;
    int rc = train_opts_format(&t->o, meta->opts, sizeof meta->opts);
    if (rc == 0) rc = ckpt_write(path, &t->gs, meta);
    free(meta);
    return rc;
}

/* the step's learning rates (the position schedule at iteration it) */
static void step_lr(const Trainer *t, int it, AdamLr *lr) {
    const TrainOpts *o = &t->o;
    lr->lr[P_MEAN] = lr_expon(o->opt.lr_pos_init * t->extent, o->opt.lr_pos_final * t->extent, o->opt.lr_pos_delay_mult, o->opt.lr_pos_steps, it);
    lr->lr[P_SCALE] = o->opt.lr_scaling;
    lr->lr[P_ROT] = o->opt.lr_rotation;
    lr->lr[P_OPAC] = o->opt.lr_opacity;
    lr->lr[P_SH] = o->opt.lr_feature;
    lr->lr_sh_rest = o->opt.lr_feature / 20;
}

/* --dropout: the step's multiplier per Gaussian, 0 (dropped, with probability r) or 1/(1 - r),
 * from a hash of (seed, iteration, index): the same at any thread count and after a resume */
static int dropout_mask(Trainer *t, int it, GaussIn *gin) {
    const TrainOpts *o = &t->o;
    double r = o->opt.dropout * fmin(1.0, (double)it / o->opt.dropout_steps);
    if (!(r > 0)) return 0;
    int n = t->gs.n;
    if (n > t->opac_mul_cap) {
        tg_free(t->opac_mul);
        t->opac_mul_cap = n + n / 4 + 1024;
        if (!(t->opac_mul = tg_alloc(sizeof(float) * (size_t)t->opac_mul_cap))) { t->opac_mul_cap = 0; return -1; }
    }
    const uint64_t thr = (uint64_t)(r * 18446744073709551616.0);
    const float keep = (float)(1 / (1 - r));
    const uint64_t base = seed_it_key(o, it) * 0x9E3779B97F4A7C15ULL;
#pragma omp parallel for schedule(static) num_threads(t->threads)
    for (int i = 0; i < n; i++) {
        uint64_t z = mix64(base + (uint64_t)i * 0xBF58476D1CE4E5B9ULL);
        t->opac_mul[i] = z < thr ? 0.0f : keep;
    }
    gin->opac_mul = t->opac_mul;
    return 0;
}

/* --opacity-decay: o <- decay o through its logit, on every Gaussian, or (vis, --decay-visible)
 * on those whose radius in this step's render is not 0 */
static void opacity_decay(Trainer *t, const int *vis) {
    const double d = t->o.opt.opacity_decay;
    float *x = t->gs.p[P_OPAC];
#pragma omp parallel for schedule(static) num_threads(t->threads)
    for (int i = 0; i < t->gs.n; i++) {
        if (vis && !vis[i]) continue;
        double o = d / (1 + exp(-(double)x[i]));
        x[i] = (float)log(o / (1 - o));
    }
}

/* the budget's significance step (budget.h): the training views' weights of every Gaussian,
 * and the least significant pruned down to budget x (1 - budget_free) */
static int budget_step(Trainer *t, const real bg[3]) {
    const TrainOpts *o = &t->o;
    int target = (int)(o->opt.budget * (1 - o->opt.budget_free));
    double t0 = tg_now();
    t->budget_steps++;
    if (t->gs.n > target) {
        Cam *cams = malloc(sizeof *cams * (size_t)t->n_train);
        float *sig = malloc(sizeof *sig * (size_t)(t->gs.n ? t->gs.n : 1));
        if (!cams || !sig) { free(cams); free(sig); return tg_err("out of memory"); }
        for (int v = 0; v < t->n_train; v++) cams[v] = scene_cam(&t->scene.img[t->train_idx[v]]);
        int r = gs_significance(&t->gs, cams, t->n_train, &t->rc, bg, sig);
        if (r == 0) r = budget_prune(&t->gs, sig, target);
        free(cams); free(sig);
        if (r < 0) return -1;
        t->budget_pruned += r;
    }
    t->t_budget += tg_now() - t0;
    return 0;
}

/* One iteration's state, passed through the sub-steps of trainer_step in order. */
typedef struct {
    int it;                     /* this iteration (1-based) */
    const SceneImage *m;        /* its training view */
    TrainImage *ti;
    Cam cam;
    float bg[3];
    GaussIn gin;
    double loss;
    int zterm, warp;            /* a depth term this step (the depth or warp loss), the warp loss */
    Cam vcam;                   /* the warp loss's virtual camera */
    double fxb;                 /* its fx b */
    int densify_now, fused;     /* fused: Adam runs inside the backward (optim.h) */
    int rscale;                 /* full-size pixels per pixel of this step's render (coarse: coarse_factor) */
    AdamLr lr;
    AdamSink as;
    InjectSink is;
} Step;

/* the active SH degree, and the next view from the camera stack (the reference's order) */
static void step_view(Trainer *t, Step *s) {
    const TrainOpts *o = &t->o;
    if (o->opt.sh_interval > 0 && s->it % o->opt.sh_interval == 0 && t->gs.sh_degree < t->gs.sh_max) t->gs.sh_degree++;
    if (t->n_stack == 0) refill_stack(t);
    int k = (int)(tg_rng_u32(&t->rng) % (uint32_t)t->n_stack);
    int view = t->stack[k];
    memmove(t->stack + k, t->stack + k + 1, sizeof(int32_t) * (t->n_stack - k - 1));
    t->n_stack--;
    s->m = &t->scene.img[t->train_idx[view]];
    s->ti = &t->img[view];
    s->cam = scene_cam(s->m);
    s->rscale = 1;
    if (s->it < o->opt.coarse_until) {
        s->ti = &t->coarse[view];
        s->cam = cam_scaled(s->cam, o->opt.coarse_factor);
        s->rscale = o->opt.coarse_factor;
    }
    s->bg[0] = s->bg[1] = s->bg[2] = o->opt.white_bg ? 1 : 0;
    if (o->opt.random_bg) {   /* a draw of its own per (seed, iteration): resume gives the same colours */
        const uint64_t base = seed_it_key(o, s->it) * 0xD6E8FEB86659FD93ULL;
        for (int c = 0; c < 3; c++) s->bg[c] = (float)(mix64(base + (uint64_t)c * 0xBF58476D1CE4E5B9ULL) >> 40) * 0x1p-24f;
    }
}

/* before the render: non-finite Gaussians out, the budget's significance step, the
 * dropout mask; then the forward */
static int step_forward(Trainer *t, Step *s) {
    const TrainOpts *o = &t->o;
    inject_fault(t, s->it, INJECT_PARAM);
    if ((t->check_params || s->it % 100 == 0) && drop_nonfinite(t, s->it) < 0) return -1;
    t->check_params = 0;
    if (budget_due(&o->opt, s->it) && budget_step(t, s->bg) < 0) return -1;
    s->gin = gs_view(&t->gs);
    if (o->opt.dropout > 0 && dropout_mask(t, s->it, &s->gin) < 0) return -1;
    RenderOut out = {t->render, NULL, NULL, NULL, NULL};
    s->warp = warp_due(o, s->it);
    s->zterm = s->warp || depth_due(o, s->it) || mv_due(o) || o->opt.lambda_spread > 0;
    if (s->zterm) { out.depth = t->zD; out.alpha = t->zA; }
    if (o->opt.lambda_spread > 0) out.depth2 = t->zS;
    if (render_forward(&t->rc, &s->gin, &s->cam, s->bg, &out) < 0) return -1;
    if (s->warp) {
        double tw = tg_now();
        s->fxb = warp_cam(t, s->it, &s->cam, &s->vcam);
        RenderOut vo = {t->vrender, NULL, NULL, NULL, NULL};
        if (render_forward(&t->rcv, &s->gin, &s->vcam, s->bg, &vo) < 0) return -1;
        t->t_warp += tg_now() - tw;
    }
    return 0;
}

/* 0.8 L1 + 0.2 (1 - SSIM), + lambda_sem L_SRB after its warm-up; dL/drender into d_render;
 * + the depth and warp losses, their dL/dD and dL/dA into zgD, zgA (dL/d(virtual render)
 * into d_vrender) */
static void step_loss(Trainer *t, Step *s) {
    const TrainOpts *o = &t->o;
    const TrainImage *m = s->ti;
    t->lc.w = m->w; t->lc.h = m->h;
    double l1, ssim;
    s->loss = photometric_loss(&t->lc, t->render, s->ti->rgb, s->ti->mu, s->ti->e2, (real)o->opt.lambda_dssim, t->d_render, &l1, &ssim);
    if (s->it > o->opt.iters - 100) {   /* how much background the renders show (--random-bg's effect) */
        const real *T = t->rc.saved.T_final;
        size_t np = (size_t)m->w * m->h;
        double a = 0;
        for (size_t i = 0; i < np; i++) a += T[i];
        t->trans_tail += a / (double)np;
        t->trans_tail_n++;
    }
    if (t->srb && s->it > sem_start(o)) {
        double ts = tg_now();
        s->loss += o->srb.lambda * srb_l1_forward_backward(t->srb, s->ti->lab, m->w, m->h, t->render, s->ti->rgb, t->d_render,
                                                           (real)o->srb.lambda, t->threads);
        t->t_srb += tg_now() - ts;
        t->srb_steps++;
    }
    if (s->zterm) {
        memset(t->zgD, 0, (size_t)m->w * m->h * sizeof(float));
        memset(t->zgA, 0, (size_t)m->w * m->h * sizeof(float));
        if (t->zgS) memset(t->zgS, 0, (size_t)m->w * m->h * sizeof(float));
    }
    if (o->opt.lambda_spread > 0) {
        double ts = tg_now();
        double l = spread_forward_backward((size_t)m->w * m->h, t->zD, t->zA, t->zS, (real)o->opt.lambda_spread, t->zgD, t->zgA, t->zgS);
        s->loss += l;
        if (s->it > o->opt.iters - 100) { t->spread_tail += l / (real)o->opt.lambda_spread; t->spread_tail_n++; }
        t->t_spread += tg_now() - ts;
        t->spread_steps++;
    }
    if (depth_due(o, s->it)) {
        double ts = tg_now();
        s->loss += depth_l1_forward_backward((size_t)m->w * m->h, t->zD, t->zA, s->ti->ztgt, (real)o->opt.lambda_depth, t->zgD, t->zgA);
        t->t_depth += tg_now() - ts;
        t->depth_steps++;
    }
    if (mv_due(o) && t->n_train > 1) {
        double ts = tg_now();
        const int b = (int)(s->ti - t->img);
        s->loss += mv_l1_forward_backward(m->w, m->h, t->zD, t->zA, s->ti->rgb, s->cam.fx, s->cam.fy, s->cam.cx, s->cam.cy,
                                          t->mv + (size_t)b * (t->n_train - 1), t->n_train - 1, (real)o->opt.mv_tau,
                                          (real)o->opt.lambda_mv, t->zgD, t->zgA, t->threads);
        t->t_mv += tg_now() - ts;
        t->mv_steps++;
    }
    if (s->warp) {
        double ts = tg_now();
        s->loss += warp_l1_forward_backward(m->w, m->h, t->vrender, t->zD, t->zA, s->ti->rgb, s->fxb, (real)o->opt.lambda_warp,
                                            t->d_vrender, t->zgD, t->zgA);
        t->t_warp += tg_now() - ts;
        t->warp_steps++;
    }
    if (t->inject == INJECT_LOSS && t->inject_iter == s->it) s->loss = NAN;
}

/* whether x[0..n) are all finite (one pass that vectorizes) */
static int all_finite(size_t n, const float *x, int threads) {
    int bad = 0;
#pragma omp parallel for schedule(static) num_threads(threads) reduction(| : bad)
    for (size_t i = 0; i < n; i++) bad |= !isfinite(x[i]);
    return !bad;
}

/* the pseudo views' background: the evaluation's (--white-bg), for both models */
static real co_bg(const TrainOpts *o) { return o->opt.white_bg ? 1 : 0; }

/* the render backward (+ the opacity entropy's gradient). Adam is fused into it (optim.h:
 * bit-identical, and the gradients never go through memory) in the plain steps: a finite
 * loss, no other gradient to add but the entropy's (the fused sink adds it per row), and
 * no densification or opacity reset, which come between the backward and Adam. The
 * entropy's value is taken before the backward, from the logits Adam then steps. */
static int step_backward(Trainer *t, Step *s) {
    const TrainOpts *o = &t->o;
    int it = s->it;
    s->densify_now = it < o->opt.densify_until && it > o->opt.densify_from && o->opt.densify_interval > 0 && it % o->opt.densify_interval == 0;
    const int ent = o->opt.lambda_opacity > 0;
    const double ent_w = ent && t->gs.n > 0 ? (double)(real)o->opt.lambda_opacity / t->gs.n : 0;
    if (ent) s->loss += t->report ? opacity_entropy(t->gs.n, t->gs.p[P_OPAC], (real)o->opt.lambda_opacity, NULL, t->threads)
                                  : all_finite((size_t)t->gs.n, t->gs.p[P_OPAC], t->threads) ? 0 : NAN;
    s->fused = t->fuse_adam && isfinite(s->loss) && !s->densify_now && !reset_due(o, it) && !s->warp && !(o->opt.lambda_needle > 0) && !(o->opt.lambda_ray > 0)
            && !t->co_on;
    s->lr = (AdamLr){{0}, 0, {0}};
    step_lr(t, it, &s->lr);
    s->is = (InjectSink){{inject_sink_fn}, &s->as, t->gs.n};
    gs_zero_grad(&t->gs);
    GaussGrad gg = gs_grad(&t->gs);
    if (s->fused) {
        t->fused_steps++;
        adam_fuse_begin(&s->as, &t->gs, &s->lr, ent_w);
        gg.sink = t->inject == INJECT_GRAD && t->inject_iter == it && t->gs.n >= 4 ? &s->is.sink : &s->as.sink;
        if (gg.sink == &s->is.sink)
            tg_log(TG_LOG_WARN, "train: test: injected NaN/Inf into the gradients of 4 Gaussians at iteration %d\n", it);
    }
    if (s->warp) {   /* the virtual view's gradients first (no fused step: two backwards add up) */
        double tw = tg_now();
        GaussGrad gv = gg;
        gv.mean2d = NULL;   /* densification counts the training views' screen gradients only */
        if (render_backward(&t->rcv, &s->gin, &s->vcam, s->bg, t->d_vrender, NULL, &gv) < 0) return -1;
        t->t_warp += tg_now() - tw;
    }
    if (t->co_on) {   /* the pseudo view's gradients, from the render co_pseudo made of this model */
        double tc = tg_now();
        t->co_on = 0;
        if (t->gs.n == t->co_n && t->gs.sh_degree == t->co_deg) {
            GaussGrad gv = gg;
            gv.mean2d = NULL;
            GaussIn gin = gs_view(&t->gs);
            const real bg[3] = {co_bg(o), co_bg(o), co_bg(o)};
            if (render_backward(&t->rcp, &gin, &t->co_cam, bg, t->co_d, NULL, &gv) < 0) return -1;
            s->loss += t->co_loss;
            t->co_steps++;
        } else
            t->co_skipped++;   /* the step removed Gaussians or raised the SH degree since the render */
        t->t_co += tg_now() - tc;
    }
    DepthTerm dt = {t->zgD, t->zgA, t->zgS};   /* zgS: NULL without the spread regularizer */
    if (render_backward(&t->rc, &s->gin, &s->cam, s->bg, t->d_render, s->zterm ? &dt : NULL, &gg) < 0) return -1;
    if (s->fused) t->gs.grad_zero = 1;   /* the sink left gs->g as it was: zero */
    if (ent && !s->fused) opacity_entropy_grad(t->gs.n, t->gs.p[P_OPAC], ent_w, gg.opac);
    if (o->opt.lambda_needle > 0)   /* not fused (above): its gradient goes to the scales' buffer */
        s->loss += needle_reg(t->gs.n, t->gs.p[P_SCALE], (real)o->opt.lambda_needle, log(o->opt.needle_ratio), gg.scale,
                              &t->needle_paying, t->threads);
    if (o->opt.lambda_ray > 0)   /* not fused either; the step's camera, the Gaussians its projection kept */
        s->loss += ray_reg(t->gs.n, t->gs.p[P_MEAN], t->gs.p[P_SCALE], t->gs.p[P_ROT], t->rc.proj.radius, s->cam.campos,
                           (real)o->opt.lambda_ray, log(o->opt.ray_ratio), gg.scale, &t->ray_paying, t->threads);
    if (!s->fused) inject_fault(t, it, INJECT_GRAD);
    return 0;
}

/* the non-finite rules: a non-finite loss skips the step (returns 1: no update, no
 * statistics, no densification; a Gaussian with non-finite parameters, the usual cause, is
 * removed before the next one); a non-finite gradient would make its parameters
 * non-finite through Adam, so such a Gaussian's gradients are zeroed for this step (it
 * keeps its parameters) and the rest of the step goes on */
static int step_guard(Trainer *t, Step *s) {
    const TrainOpts *o = &t->o;
    int it = s->it;
    if (s->fused) {
        if (s->as.nbad) {
            t->check_params = 1;
            t->nonfinite_grads += s->as.nbad;
            tg_log(TG_LOG_WARN, "train: warning: iteration %d: %ld Gaussian(s) with non-finite gradients (first %d) zeroed for this step\n",
                    it, s->as.nbad, s->as.first_bad);
        }
        if (it < o->opt.densify_until) densify_stats(&t->gs, t->rc.proj.radius, s->ti->w, s->ti->h, s->rscale);
        return 0;
    }
    if (!isfinite(s->loss)) {
        tg_log(TG_LOG_WARN, "train: warning: non-finite loss at iteration %d, step skipped\n", it);
        t->skipped_steps++;
        t->iter = it;
        t->last_loss = s->loss;
        return drop_nonfinite(t, it) < 0 ? -1 : 1;
    }
    int nbad = 0, first = -1, any = 0;
    for (int g = 0; g < P_GROUPS && !any; g++)   /* the common case first: one parallel pass finds none */
        any = !all_finite((size_t)t->gs.n * gs_dim[g], t->gs.g[g], t->threads);
    for (int i = 0; any && i < t->gs.n; i++) {
        int bad = 0;
        for (int g = 0; g < P_GROUPS && !bad; g++)
            for (int k = 0; k < gs_dim[g]; k++) if (!isfinite(t->gs.g[g][(size_t)i * gs_dim[g] + k])) { bad = 1; break; }
        if (!bad) continue;
        for (int g = 0; g < P_GROUPS; g++) memset(t->gs.g[g] + (size_t)i * gs_dim[g], 0, sizeof(float) * gs_dim[g]);
        t->gs.grad2d[2 * i] = t->gs.grad2d[2 * i + 1] = 0;
        if (first < 0) first = i;
        nbad++;
    }
    if (nbad) {
        t->check_params = 1;   /* the usual cause: such Gaussians are removed before the next step */
        t->nonfinite_grads += nbad;
        tg_log(TG_LOG_WARN, "train: warning: iteration %d: %d Gaussian(s) with non-finite gradients (first %d) zeroed for this step\n",
                it, nbad, first);
    }
    return 0;
}

/* densification statistics, densify and prune on their schedule, the opacity reset (steps
 * that are not fused only: the fused ones gathered their statistics in step_guard) */
static int step_densify(Trainer *t, Step *s) {
    const TrainOpts *o = &t->o;
    int it = s->it;
    if (s->fused) return 0;
    if (it < o->opt.densify_until) {
        densify_stats(&t->gs, t->rc.proj.radius, s->ti->w, s->ti->h, s->rscale);
        if (s->densify_now) {
            int first_reset = o->opt.opacity_reset_first > 0 ? o->opt.opacity_reset_first : o->opt.opacity_reset;
            double size_thr = (o->opt.opacity_reset > 0 && it > first_reset) ? o->opt.prune_screen : 0;
            DensifyReport rep;
            if (densify_and_prune(&t->gs, &o->opt, t->extent, size_thr, it, &t->rng, &rep) < 0) return -1;
            t->score_kept += rep.kept_by_score;
            if (rep.kept_by_score && trainer_event(t, it, "prune", "{\"kept_by_score\": %d}", rep.kept_by_score) < 0) return -1;
            for (int g = 0; g < P_GROUPS; g++) s->lr.skip[g] = 1;
        }
    }
    /* the reference resets inside the densification window only; NexusGS's schedule is its own.
     * A reset due at the run's last iteration is deferred to a --resume (trainer_resume): the
     * reference saves its model before that iteration's reset, and a run that ends on one
     * (3000 iterations of 3DGS) would otherwise save a transparent model. The opacity step is
     * skipped either way, so the resumed run equals the straight one. */
    if (reset_due(o, it)) {
        if (it < o->opt.iters) reset_opacity(&t->gs, o->opt.opacity_reset_value);
        s->lr.skip[P_OPAC] = 1;
    }
    return 0;
}

/* the train PSNR in 64 fixed chunks summed in order: the same bits at any thread count */
static double step_psnr(const Trainer *t, const Step *s) {
    double part[64], mse = 0;
    size_t n = (size_t)3 * s->ti->w * s->ti->h;
    const float *gt = s->ti->rgb;
#pragma omp parallel for schedule(static) num_threads(t->threads)
    for (int c = 0; c < 64; c++) {
        double a = 0;
        for (size_t i = n * c / 64; i < n * (c + 1) / 64; i++) { double d = t->render[i] - gt[i]; a += d * d; }
        part[c] = a;
    }
    for (int c = 0; c < 64; c++) mse += part[c];
    return -10 * log10(mse / n + 1e-20);
}

/* a topology cycle at the end of iteration it (one due at a run's last iteration is left
 * to topo-repair: inserted Gaussians would never be optimized) */
static int topo_due(const TrainOpts *o, int it) {
    return o->topo.every > 0 && it >= o->topo.from && it % o->topo.every == 0 && it < o->opt.iters;
}

/* the Gaussians carrying the protection tag of the topology cycle at iteration c: the ones it
 * inserted that are alive, and their densified copies (which inherit the tag) */
static int topo_tagged(const Trainer *t, int c) {
    int k = 0, tag = c + t->o.topo.grace;
    for (int i = 0; i < t->gs.n; i++) k += t->gs.protect_until[i] == tag;
    return k;
}

/* the priors at the end of the iteration: the topology cycle and the appearance GNN on its
 * window's schedule (gnn-refine does the same), with their events (trainer_events_open) */
static int step_priors(Trainer *t, int it) {
    const TrainOpts *o = &t->o;
    char js[1024];
    /* a cycle's grace ends now: how many of its Gaussians outlived this iteration's pruning */
    if (o->topo.grace > 0 && topo_due(o, it - o->topo.grace) &&
        trainer_event(t, it, "topo_grace", "{\"cycle\": %d, \"tagged\": %d}", it - o->topo.grace,
                      topo_tagged(t, it - o->topo.grace)) < 0)
        return -1;
    if (topo_due(o, it)) {
        double t6 = tg_now();
        TopoReport rep;
        if (topo_cycle(&t->gs, &t->scene, &o->topo, it, t->threads, &rep) < 0) return -1;
        topo_report_add(&t->topo, &rep);
        t->topo_cycles++;
        t->t_topo += tg_now() - t6;
        if (topo_report_json(&rep, js, sizeof js) == 0) {
            if (t->verbose) tg_log(TG_LOG_INFO, "topo %d: %s\n", it, js);
            if (trainer_event(t, it, "topo", "%s", js) < 0) return -1;
        }
    }
    if (gnn_due(o, it)) {
        double t7 = tg_now();
        if (gnn_refine(&t->gs, &t->scene, &t->gnn, &o->gnn, gnn_seed(o, it), t->threads, &t->gnn_last) < 0) return -1;
        t->gnn_refines++;
        t->t_gnn += tg_now() - t7;
        if (gnn_report_json(&t->gnn_last, js, sizeof js) == 0) {
            if (t->verbose) tg_log(TG_LOG_INFO, "gnn %d: %s\n", it, js);
            if (trainer_event(t, it, "gnn", "%s", js) < 0) return -1;
        }
    }
    /* at the end: every cycle's tagged Gaussians, and the opacities */
    if (it == o->opt.iters && t->events) {
        int e = o->topo.every, f = o->topo.from > 1 ? o->topo.from : 1, c0 = e > 0 ? (f + e - 1) / e * e : o->opt.iters;
        for (int c = c0; c < o->opt.iters; c += e)
            if (topo_due(o, c) && trainer_event(t, it, "topo_end", "{\"cycle\": %d, \"tagged\": %d}", c, topo_tagged(t, c)) < 0)
                return -1;
        OpacityStats os = trainer_opacity_stats(t);
        if (trainer_event(t, it, "opacity", "{\"n\": %d, \"near0\": %.5f, \"near1\": %.5f}", os.n, os.near0, os.near1) < 0)
            return -1;
    }
    return 0;
}

int trainer_step(Trainer *t) {
    Step s = {.it = t->iter + 1};
    double t0 = tg_now();
    step_view(t, &s);
    if (step_forward(t, &s) < 0) return -1;
    double t1 = tg_now();
    step_loss(t, &s);
    double t2 = tg_now();
    if (step_backward(t, &s) < 0) return -1;
    double t3 = tg_now();
    int g = step_guard(t, &s);
    if (g != 0) return g < 0 ? -1 : 0;   /* 1: the step was skipped */
    const int decay = t->o.opt.opacity_decay < 1
        && s.it < (t->o.opt.decay_until > 0 ? t->o.opt.decay_until : t->o.opt.densify_until);
    /* the visible-only decay reads this render's radii, so it comes before densification
     * renumbers the Gaussians (and so before an unfused Adam step) */
    if (decay && t->o.opt.decay_visible) opacity_decay(t, t->rc.proj.radius);
    if (step_densify(t, &s) < 0) return -1;
    double t4 = tg_now();
    if (!s.fused) adam_step(&t->gs, &s.lr, t->threads);
    if (decay && !t->o.opt.decay_visible) opacity_decay(t, NULL);
    double t5 = tg_now();
    t->t_forward += t1 - t0; t->t_loss += t2 - t1; t->t_backward += t3 - t2;
    t->t_densify += t4 - t3; t->t_adam += t5 - t4;
    if (s.rscale > 1) { t->t_coarse += t5 - t0; t->coarse_steps++; }
    if (t->report) { t->last_loss = s.loss; t->last_psnr = step_psnr(t, &s); }
    t->iter = s.it;
    return step_priors(t, s.it);
}

/* --snapshots DIR: a checkpoint per save (DIR/iter_NNNNNN.ckpt) and a line "iter,seconds" in
 * DIR/times.csv, seconds = training time of this run so far, saving excluded */
static int snapshot(Trainer *t, double secs) {
    char p[4096];
    snprintf(p, sizeof p, "%s/iter_%06d.ckpt", t->snap_dir, t->iter);
    if (trainer_save(t, p) < 0) return -1;
    snprintf(p, sizeof p, "%s/times.csv", t->snap_dir);
    FILE *f = fopen(p, "a");
    if (!f) return tg_err("cannot append to '%s'", p);
    fprintf(f, "%d,%.3f\n", t->iter, secs);
    return fclose(f) == 0 ? 0 : tg_err("cannot write '%s'", p);
}

/* the events file (train --events): a line per prior event, {"it": I, "event": "...", "data": {...}} */
int trainer_events_open(Trainer *t, const char *path) {
    /* keep what the checkpoint's iterations wrote (a killed process may have gone further),
     * less the end-of-run summaries */
    FILE *f = fopen(path, "rb");
    char *kept = NULL;
    size_t nk = 0, cap = 0;
    if (f) {
        char line[8192];
        while (fgets(line, sizeof line, f)) {
            int it;
            if (sscanf(line, "{\"it\": %d,", &it) != 1 || it > t->iter || !strchr(line, '\n')) continue;
            /* the end-of-run summaries are written again at the new end */
            if (strstr(line, "\"event\": \"topo_end\"") || strstr(line, "\"event\": \"opacity\"")) continue;
            size_t l = strlen(line);
            if (nk + l > cap) {
                char *p = realloc(kept, cap = 2 * (nk + l));
                if (!p) { free(kept); fclose(f); return tg_err("out of memory"); }
                kept = p;
            }
            memcpy(kept + nk, line, l);
            nk += l;
        }
        fclose(f);
    }
    int rc = tg_write_atomic(path, kept ? kept : "", nk);
    free(kept);
    if (rc < 0) return -1;
    if (!(t->events = fopen(path, "ab"))) return tg_err("cannot append to '%s'", path);
    return 0;
}

int trainer_event(Trainer *t, int it, const char *kind, const char *fmt, ...) {
    if (!t->events) return 0;
    va_list ap;
    va_start(ap, fmt);
    fprintf(t->events, "{\"it\": %d, \"event\": \"%s\", \"data\": ", it, kind);
    vfprintf(t->events, fmt, ap);
    va_end(ap);
    fputs("}\n", t->events);
    return fflush(t->events) == 0 && !ferror(t->events) ? 0 : tg_err("cannot write the events file");
}

OpacityStats trainer_opacity_stats(const Trainer *t) {
    OpacityStats s = {t->gs.n, 0, 0};
    long n0 = 0, n1 = 0;
    for (int i = 0; i < t->gs.n; i++) {
        double o = 1 / (1 + exp(-(double)t->gs.p[P_OPAC][i]));
        n0 += o < 0.05;
        n1 += o > 0.95;
    }
    if (t->gs.n) { s.near0 = (double)n0 / t->gs.n; s.near1 = (double)n1 / t->gs.n; }
    return s;
}

/* --lambda-co: the pseudo view of iteration it, the same for both models: a camera at u in
 * [0, 1) between consecutive training views k and k + 1 (scene_cam_between), or with
 * co_spread S > 0 training view k moved in its image plane by up to S extents; k and the
 * rest drawn from (seed, it); at 1/co_factor of the size */
static Cam co_camera(const Trainer *t, int it) {
    const uint64_t z = mix64(seed_it_key(&t->o, it) * 0x94D049BB133111EBULL + 0xC0C0C0C0ULL);
    const double u = (double)(z & 0xFFFFFFFFULL) / 4294967296.0;
    const double spread = t->o.opt.co_spread;
    SceneImage m;
    if (spread > 0) {   /* training view k's rotation, its centre moved by r (cos a x + sin a y) */
        const uint64_t z2 = mix64(z + 0x9E3779B97F4A7C15ULL);
        const int k = (int)((z >> 32) % (uint64_t)t->n_train);
        const double r = sqrt(u) * spread * t->extent, a = 2 * M_PI * (double)(z2 >> 11) / 9007199254740992.0;
        m = t->scene.img[t->train_idx[k]];
        /* p_cam = R p + t: moving the centre by d in world moves t by -R d, and d = r (cos a R[0,:] + sin a R[1,:])
         * gives R d = (r cos a, r sin a, 0) */
        m.t[0] -= r * cos(a);
        m.t[1] -= r * sin(a);
    } else {
        const int k = (int)((z >> 32) % (uint64_t)(t->n_train - 1));
        m = scene_cam_between(&t->scene.img[t->train_idx[k]], &t->scene.img[t->train_idx[k + 1]], u);
    }
    return cam_scaled(scene_cam(&m), t->o.opt.co_factor);
}

/* before the step of iteration iter + 1 of both models: each renders the pseudo view (its
 * render state kept in rcp for its backward), and each one's term is lambda_co x the
 * photometric loss of its render against the other's (a constant target) */
static int co_pseudo(Trainer *a) {
    Trainer *m[2] = {a, a->partner};
    const int it = a->iter + 1;
    if (m[1]->iter != a->iter) return tg_err("--lambda-co: the partner is at iteration %d, this model at %d", m[1]->iter, a->iter);
    if (it <= a->o.opt.co_from) return 0;
    const double tc = tg_now();
    const Cam cam = co_camera(a, it);
    const real bg[3] = {co_bg(&a->o), co_bg(&a->o), co_bg(&a->o)};
    for (int k = 0; k < 2; k++) {
        GaussIn gin = gs_view(&m[k]->gs);
        RenderOut out = {m[k]->co_render, NULL, NULL, NULL, NULL};
        if (render_forward(&m[k]->rcp, &gin, &cam, bg, &out) < 0) return -1;
    }
    const size_t n = (size_t)3 * cam.w * cam.h;
    for (int k = 0; k < 2; k++) {
        Trainer *x = m[k];
        const real w = (real)x->o.opt.lambda_co;
        double l1, ssim;
        x->lc.w = cam.w; x->lc.h = cam.h;
        ssim_target_stats(&x->lc, m[1 - k]->co_render, x->co_mu, x->co_e2);
        double l = photometric_loss(&x->lc, x->co_render, m[1 - k]->co_render, x->co_mu, x->co_e2, (real)x->o.opt.lambda_dssim,
                                    x->co_d, &l1, &ssim);
        for (size_t i = 0; i < n; i++) x->co_d[i] *= w;
        x->co_loss = w * l;
        if (it > x->o.opt.iters - 100) { x->co_tail += l; x->co_tail_n++; }
        x->co_cam = cam;
        x->co_n = x->gs.n;
        x->co_deg = x->gs.sh_degree;
        x->co_on = 1;
    }
    a->t_co += tg_now() - tc;
    return 0;
}

int co_partner_seed(int seed) { return seed ^ 0x40000000; }

void co_partner_path(const char *ckpt, char *out) { snprintf(out, 4096, "%s.co", ckpt); }

int trainer_co_open(Trainer *t, Trainer *p, const char *scene_path, const char *resume, const char *override, int threads) {
    if (!(t->o.opt.lambda_co > 0)) return tg_err("--lambda-co is 0: no partner");
    int rc;
    if (resume) {
        char pp[4096], pn[4104];
        co_partner_path(resume, pp);
        snprintf(pn, sizeof pn, "%s.new", pp);
        /* a partner written (.new) just before t's checkpoint, whose move the kill prevented */
        rc = trainer_resume(p, scene_path, pn, override, threads);
        if (rc == 0 && p->iter != t->iter) rc = -1;
        if (rc < 0) trainer_free(p);
        if (rc < 0) rc = trainer_resume(p, scene_path, pp, override, threads);
        if (rc == 0 && p->iter != t->iter) {
            const int pit = p->iter;
            trainer_free(p);
            return tg_err("'%s' is at iteration %d, '%s' at %d: not a pair", pp, pit, resume, t->iter);
        }
        if (rc < 0) return tg_err("--lambda-co: the partner checkpoint '%s': %s", pp, tg_errmsg());
    } else {
        TrainOpts o = t->o;
        o.opt.seed = co_partner_seed(t->o.opt.seed);
        rc = trainer_init(p, scene_path, &o, threads);
        if (rc < 0) return -1;
    }
    p->o.opt.seed = co_partner_seed(t->o.opt.seed);   /* whatever an override said */
    p->fuse_adam = t->fuse_adam;
    t->partner = p;
    return 0;
}

/* the pair's checkpoints at one iteration (co_partner_path) */
static int save_pair(Trainer *t, const char *out) {
    if (!t->partner) return trainer_save(t, out);
    char pp[4096], pn[4104];
    co_partner_path(out, pp);
    snprintf(pn, sizeof pn, "%s.new", pp);
    if (trainer_save(t->partner, pn) < 0 || trainer_save(t, out) < 0) return -1;
    return rename(pn, pp) == 0 ? 0 : tg_err("cannot move '%s' to '%s'", pn, pp);
}

int trainer_run(Trainer *t, const char *out, int save_every, volatile int *stop) {
    double start = tg_now(), last = start, saving = 0;
    int first = t->iter;
    while (t->iter < t->o.opt.iters) {
        if (stop && *stop) {
            if (out && save_pair(t, out) < 0) return -1;
            return 1;
        }
        const int next = t->iter + 1, print = t->verbose && (tg_now() - last > 2 || next == t->o.opt.iters || next % 1000 == 0);
        t->report = print || next == t->o.opt.iters || next % 100 == 0;
        if (t->partner && co_pseudo(t) < 0) return -1;
        int rc = trainer_step(t);
        t->report = 1;
        if (rc < 0) return -1;
        if (t->partner) {
            t->partner->report = next == t->o.opt.iters || next % 100 == 0;
            rc = trainer_step(t->partner);
            t->partner->report = 1;
            if (rc < 0) return -1;
        }
        double now = tg_now();
        if (print) {
            double ips = (t->iter - first) / (now - start);
            double eta = (t->o.opt.iters - t->iter) / (ips > 0 ? ips : 1);
            tg_log(TG_LOG_INFO, "iter %6d/%d  loss %.4f  psnr %5.2f  n %7d  %.1f it/s  eta %dm%02ds\n", t->iter, t->o.opt.iters,
                    t->last_loss, t->last_psnr, t->gs.n, ips, (int)eta / 60, (int)eta % 60);
            last = now;
        }
        if (out && save_every > 0 && t->iter % save_every == 0 && t->iter < t->o.opt.iters)
            if (save_pair(t, out) < 0) return -1;
        if (t->snap_dir && save_every > 0 && t->iter % save_every == 0 && snapshot(t, tg_now() - start - saving) < 0) return -1;
        saving = t->snap_dir ? saving + (tg_now() - now) : saving;
    }
    return out ? save_pair(t, out) : 0;
}

void trainer_free(Trainer *t) {
    if (t->partner) { trainer_free(t->partner); free(t->partner); }
    tg_free(t->co_render); tg_free(t->co_d); tg_free(t->co_mu); tg_free(t->co_e2);
    render_ctx_free(&t->rcp);
    for (int k = 0; t->img && k < t->n_train; k++) {
        tg_free(t->img[k].rgb); tg_free(t->img[k].mu); tg_free(t->img[k].e2); free(t->img[k].lab); tg_free(t->img[k].ztgt);
    }
    for (int k = 0; t->coarse && k < t->n_train; k++) { tg_free(t->coarse[k].rgb); tg_free(t->coarse[k].mu); tg_free(t->coarse[k].e2); }
    free(t->coarse);
    free(t->img); free(t->train_idx); free(t->mv);
    free(t->srb);
    tg_free(t->render); tg_free(t->d_render); tg_free(t->opac_mul); tg_free(t->zD); tg_free(t->zA); tg_free(t->zgD); tg_free(t->zgA);
    tg_free(t->vrender); tg_free(t->d_vrender); tg_free(t->zS); tg_free(t->zgS);
    render_ctx_free(&t->rcv);
    loss_free(&t->lc);
    render_ctx_free(&t->rc);
    gs_free(&t->gs);
    if (t->gnn) { gnn_free(t->gnn); free(t->gnn); t->gnn = NULL; }
    if (t->events) fclose(t->events);
    scene_free(&t->scene);
    memset(t, 0, sizeof *t);
}
