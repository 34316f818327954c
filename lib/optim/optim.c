/* optim.c - Adam, learning-rate schedule, densification, opacity reset (see optim.h). */
#include "optim.h"
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#define O(f) offsetof(TrainOpts, f)
const OptDef train_optdefs[] = {
    {"iters", 'i', O(iters), 30000, 0, 1e8, "training iterations", 0},
    {"seed", 'i', O(seed), 0, 0, 2147483647, "random seed (camera order, splits)", 0},
    {"sh_degree", 'i', O(sh_degree), 3, 0, 3, "maximum SH degree", 0},
    {"sh_interval", 'i', O(sh_interval), 1000, 1, 1e8, "raise the active SH degree every N iterations", 0},
    {"lr_pos_init", 'd', O(lr_pos_init), 0.00016, 0, 1, "position learning rate at the start (x scene extent)", 0},
    {"lr_pos_final", 'd', O(lr_pos_final), 0.0000016, 0, 1, "position learning rate at the end (x scene extent)", 0},
    {"lr_pos_delay_mult", 'd', O(lr_pos_delay_mult), 0.01, 0, 1, "position lr delay multiplier (no delay steps)", 0},
    {"lr_pos_steps", 'i', O(lr_pos_steps), 30000, 1, 1e8, "length of the position schedule", 0},
    {"lr_feature", 'd', O(lr_feature), 0.0025, 0, 1, "SH DC learning rate (rest: /20)", 0},
    {"lr_opacity", 'd', O(lr_opacity), 0.05, 0, 1, "opacity learning rate", 0},
    {"lr_scaling", 'd', O(lr_scaling), 0.005, 0, 1, "scale learning rate", 0},
    {"lr_rotation", 'd', O(lr_rotation), 0.001, 0, 1, "rotation learning rate", 0},
    {"lambda_dssim", 'd', O(lambda_dssim), 0.2, 0, 1, "weight of (1 - SSIM) in the loss", 0},
    {"densify_from", 'i', O(densify_from), 500, 0, 1e8, "densify after this iteration", 0},
    {"densify_until", 'i', O(densify_until), 15000, 0, 1e8, "densify before this iteration", 0},
    {"densify_interval", 'i', O(densify_interval), 100, 1, 1e8, "densify every N iterations", 0},
    {"densify_grad", 'd', O(densify_grad), 0.0002, 0, 1000000, "view-space gradient threshold (NDC units)", 0},
    {"percent_dense", 'd', O(percent_dense), 0.01, 0, 1000, "clone/split size boundary (x extent)", 0},
    {"opacity_reset", 'i', O(opacity_reset), 3000, 1, 1e8, "reset opacities every N iterations", 0},
    {"prune_opacity", 'd', O(prune_opacity), 0.005, 0, 1, "prune below this opacity", 0},
    {"prune_screen", 'd', O(prune_screen), 20, 0, 1000000, "prune screen radius above this (px), after the first reset", 0},
    {"prune_world", 'd', O(prune_world), 0.1, 0, 1000000, "prune world scale above this (x extent), after the first reset", 0},
    {"prune_screen_live", 'i', O(prune_screen_live), 0, 0, 1, "1: screen-size pruning sees the radii since the last densification (the reference zeroes them first, which makes the rule inert)", 0},
    {"split_n", 'i', O(split_n), 2, 1, 64, "Gaussians a split makes", 0},
    {"max_gaussians", 'i', O(max_gaussians), 0, 0, 1e9, "densification grows the set to at most this many, largest gradients first (0: no cap)", 0},
    {"split_keep_centre", 'i', O(split_keep_centre), 0, 0, 1, "1: NexusGS split: N-1 samples (std = scale x (N-1)) plus one at the centre", 0},
    {"opacity_reset_first", 'i', O(opacity_reset_first), 0, 0, 1e8, "first opacity reset at this iteration, then every opacity_reset (0: = opacity_reset)", 0},
    {"opacity_reset_value", 'd', O(opacity_reset_value), 0.01, 0, 1, "opacity reset caps opacities at this value", 0},
    {"lambda_opacity", 'd', O(lambda_opacity), 0, 0, 1000000, "weight of the opacity entropy loss (mean over Gaussians)", 0},
    {"topo_every", 'i', O(topo_every), 0, 0, 1e8, "topology cycle every N iterations (0: off; the paper: 1000)", 0},
    {"topo_from", 'i', O(topo_from), 2000, 0, 1e8, "first topology cycle at this iteration (warm-up)", 0},
    {"topo_K", 'i', O(topo_K), 100, 1, 4096, "graph: Euclidean candidates per Gaussian", 0},
    {"topo_k", 'i', O(topo_k), 8, 1, 1024, "graph: Mahalanobis neighbours kept", 0},
    {"topo_smin", 'i', O(topo_smin), 100, 0, 1e9, "prune components smaller than this", 0},
    {"topo_cams", 'i', O(topo_cams), 2, 0, 1024, "hole cameras interpolated per consecutive training pair", 0},
    {"topo_tau_alpha", 'd', O(topo_tau_alpha), 0.5, 0, 1, "hole: rendered alpha below this", 0},
    {"topo_bridge_n", 'i', O(topo_bridge_n), 8, 0, 1000000, "Gaussians per bridge (B)", 0},
    {"topo_fill_k", 'i', O(topo_fill_k), 8, 1, 1024, "fill: boundary neighbours per tangent plane", 0},
    {"topo_fill_max", 'i', O(topo_fill_max), 256, 0, 1e7, "fill: at most this many fills per cycle", 0},
    {"topo_eta", 'd', O(topo_eta), 0.5, 0, 1, "inserted opacity = eta x the source's", 0},
    {"topo_grace", 'i', O(topo_grace), 1000, 0, 1e8, "inserted Gaussians are protected from pruning this long", 0},
    {"lambda_sem", 'd', O(lambda_sem), 0, 0, 1000000, "weight of the SRB loss (semantic rarity + boundary weighted L1; needs --labels)", 0},
    {"labels", 's', O(labels), 0, 0, 0, "label maps from seg-labels (a folder with labels.json)", 0},
    {"sem_from", 'i', O(sem_from), -1, -1, 1e8, "SRB loss after this iteration (-1: 2/3 of --iters, the paper's 20k of 30k)", 0},
    {"sem_percentile", 'd', O(sem_percentile), 25, 0, 100, "rare classes: pixel count below this percentile", 0},
    {"sem_w_base", 'd', O(sem_w_base), 0.2, 0, 1000000, "SRB weight of every pixel", 0},
    {"sem_w_rare", 'd', O(sem_w_rare), 1.0, 0, 1000000, "SRB weight added on rare-class pixels", 0},
    {"sem_w_edge", 'd', O(sem_w_edge), 1.0, 0, 1000000, "SRB weight added on label boundaries", 0},
    {"gnn_every", 'i', O(gnn_every), 0, 0, 1e8, "appearance GNN every N iterations (T_build) in its window (0: off)", 0},
    {"gnn_from", 'i', O(gnn_from), -1, -1, 1e8, "GNN window starts here (-1: the last 1% of --iters)", 0},
    {"gnn_ratio", 'd', O(gnn_ratio), 0.25, 1e-06, 1, "GNN batches: uniform downsamples of this ratio (1/ratio batches cover every Gaussian)", 0},
    {"gnn_K", 'i', O(gnn_K), 32, 1, 4096, "GNN graph: Euclidean candidates per node", 0},
    {"gnn_k", 'i', O(gnn_k), 8, 1, 1024, "GNN graph: Mahalanobis neighbours kept", 0},
    {"gnn_steps", 'i', O(gnn_steps), 100, 0, 1e7, "GNN Adam steps per batch and refinement", 0},
    {"gnn_lr", 'd', O(gnn_lr), 0.001, 0, 1, "GNN Adam learning rate", 0},
    {"gnn_w_res", 'd', O(gnn_w_res), 0.5, 0, 1000, "residual blend weight w_res (beta = w_res (1 - mean visibility), x2 for invisible)", 0},
    {"gnn_mode", 'i', O(gnn_mode), 1, 0, 1, "0: the paper's losses (residual on own appearance); 1: masked visible inputs, predictions applied to invisible nodes", 0},
    {"gnn_mask", 'd', O(gnn_mask), 0.3, 0, 1, "mode 1: fraction of visible nodes masked per step", 0},
    {"gnn_tau_s", 'd', O(gnn_tau_s), 1.0, 1e-09, 1e9, "survival score temperature: sigmoid(score / tau_s)", 0},
    {"gnn_tau_prune", 'd', O(gnn_tau_prune), 0.5, 0, 1, "opacity pruning also needs survival score below this (scored Gaussians)", 0},
    {"gnn_lambda_vis", 'd', O(gnn_lambda_vis), 0.1, 0, 1000000, "mode 0: weight of L_vis", 0},
    {"gnn_lambda_inv", 'd', O(gnn_lambda_inv), 1.0, 0, 1000000, "mode 0: weight of L_inv (mode 1: of the masked-node loss)", 0},
    {"gnn_lambda_score", 'd', O(gnn_lambda_score), 0.1, 0, 1000000, "weight of the survival-score loss (BCE against visibility)", 0},
    {"white_bg", 'i', O(white_bg), 0, 0, 1, "1: white background", 0},
    {"dropout", 'd', O(dropout), 0, 0, 0.9, "DropGaussian: each training render drops every Gaussian with rate dropout x min(1, it / dropout_steps), the others' opacity x 1/(1 - rate) (0: off)", 0},
    {"dropout_steps", 'i', O(dropout_steps), 10000, 1, 1e8, "iterations over which the dropout rate ramps up to --dropout", 0},
    {"opacity_decay", 'd', O(opacity_decay), 1, 0.5, 1, "Binocular3DGS: opacities x this after every step before densify_until (1: off)", 0},
    {"budget", 'i', O(budget), 0, 0, 1e9, "Gaussian budget: densification grows the set to at most this many, and each significance step prunes the least significant down to budget x (1 - budget_free) (0: off)", 1},
    {"budget_every", 'i', O(budget_every), 500, 1, 1e8, "with --budget: a significance step every N iterations from budget_from, up to densify_until", 1},
    {"budget_from", 'i', O(budget_from), 0, 0, 1e8, "with --budget: the first significance step after this many iterations (0: before the first)", 1},
    {"budget_free", 'd', O(budget_free), 0, 0, 0.9, "with --budget: the fraction of the budget a significance step frees for densification (0: it prunes only what exceeds the budget)", 1},
};
#undef O
const int train_noptdefs = sizeof train_optdefs / sizeof *train_optdefs;

void train_opts_default(TrainOpts *o) {
    memset(o, 0, sizeof *o);
    for (int i = 0; i < train_noptdefs; i++) {
        const OptDef *d = &train_optdefs[i];
        if (d->type == 'i') *(int *)((char *)o + d->off) = (int)d->def;
        else if (d->type == 'd') *(double *)((char *)o + d->off) = d->def;
    }
}

int train_opts_preset(TrainOpts *o, const char *name, int *follow_iters) {
    *follow_iters = 0;
    if (!strcmp(name, "3dgs")) { train_opts_default(o); return 0; }
    if (!strcmp(name, "nexusgs")) {
        /* NexusGS (arguments/__init__.py, scripts/run_llff.sh, train.py of its public code) */
        train_opts_default(o);
        o->iters = 30000;               /* run_llff.sh: iterations=30000 */
        o->densify_until = 30000;       /* --densify_until_iter $iterations */
        o->lr_pos_steps = 30000;        /* --position_lr_max_steps $iterations */
        o->sh_interval = 500;           /* train.py: oneupSHdegree every 500 */
        o->lr_scaling = 0.03;           /* scaling_lr = 0.03 */
        o->densify_grad = 0.0005;       /* densify_grad_threshold = 0.0005 */
        o->split_n = 4;                 /* split_num=4 */
        o->split_keep_centre = 1;       /* densify_and_split keeps the centre copy */
        o->prune_screen = 0;            /* size_threshold = -1: opacity pruning only */
        o->opacity_reset_first = 2001;  /* (it - start_sample_pseudo - 1) % 3000 == 0, it > 2000 */
        o->opacity_reset_value = 0.05;  /* reset_opacity: min(o, 0.05) */
        *follow_iters = 1;
        return 0;
    }
    return -1;
}

int sem_start(const TrainOpts *o) {
    return o->sem_from >= 0 ? o->sem_from : (int)((2.0 * o->iters) / 3.0);
}

int budget_due(const TrainOpts *o, int it) {
    int j = it - 1;
    return o->budget > 0 && j >= o->budget_from && j <= o->densify_until &&
           ((j - o->budget_from) % o->budget_every == 0 || j == o->densify_until);
}
int growth_cap(const TrainOpts *o) {
    int a = o->max_gaussians, b = o->budget;
    return a > 0 && b > 0 ? (a < b ? a : b) : a > 0 ? a : b;
}

int gnn_start(const TrainOpts *o) { return o->gnn_from >= 0 ? o->gnn_from : o->iters - o->iters / 100; }
int gnn_due(const TrainOpts *o, int it) {
    int s = gnn_start(o);
    return o->gnn_every > 0 && it >= s && (it - s) % o->gnn_every == 0 && it < o->iters;
}
uint64_t gnn_seed(const TrainOpts *o, int it) { return (uint64_t)(uint32_t)o->seed * 1000003u + (uint64_t)it; }

int opacity_reset_due(const TrainOpts *o, int it) {
    if (o->opacity_reset <= 0) return 0;
    int first = o->opacity_reset_first > 0 ? o->opacity_reset_first : o->opacity_reset;
    return it >= first && (it - first) % o->opacity_reset == 0;
}

const OptDef *train_optdef(const char *name) {
    for (int i = 0; i < train_noptdefs; i++)
        if (!strcmp(train_optdefs[i].name, name)) return &train_optdefs[i];
    return NULL;
}

int train_opts_set(TrainOpts *o, const char *name, const char *value) {
    for (int i = 0; i < train_noptdefs; i++) {
        const OptDef *d = &train_optdefs[i];
        if (strcmp(d->name, name)) continue;
        char *e;
        if (d->type == 's') {
            if (strlen(value) >= sizeof o->labels || strchr(value, '\n')) return -2;
            snprintf((char *)o + d->off, sizeof o->labels, "%s", value);
        } else if (d->type == 'i') {
            long v = strtol(value, &e, 10);
            if (e == value || *e || v < -2147483647L || v > 2147483647L) return -2;
            if (v < d->min || v > d->max) return -3;
            *(int *)((char *)o + d->off) = (int)v;
        } else {
            double v = strtod(value, &e);
            if (e == value || *e || !isfinite(v)) return -2;
            if (v < d->min || v > d->max) return -3;
            *(double *)((char *)o + d->off) = v;
        }
        return 0;
    }
    return -1;
}

int train_opts_format(const TrainOpts *o, char *buf, size_t cap) {
    size_t k = 0;
    for (int i = 0; i < train_noptdefs; i++) {
        const OptDef *d = &train_optdefs[i];
        if (d->late && d->type != 's' && (d->type == 'i' ? *(const int *)((const char *)o + d->off) == (int)d->def
                                                        : *(const double *)((const char *)o + d->off) == d->def))
            continue;
        int w = d->type == 's' ? snprintf(buf + k, cap - k, "%s=%s\n", d->name, (const char *)o + d->off)
              : d->type == 'i' ? snprintf(buf + k, cap - k, "%s=%d\n", d->name, *(const int *)((const char *)o + d->off))
                               : snprintf(buf + k, cap - k, "%s=%.17g\n", d->name, *(const double *)((const char *)o + d->off));
        if (w < 0 || (size_t)w >= cap - k) return tg_err("options text too long");
        k += (size_t)w;
    }
    return 0;
}

const char *train_opts_diff(const TrainOpts *a, const TrainOpts *b) {
    for (int i = 0; i < train_noptdefs; i++) {
        const OptDef *d = &train_optdefs[i];
        const char *x = (const char *)a + d->off, *y = (const char *)b + d->off;
        int same = d->type == 's' ? !strcmp(x, y)
                 : d->type == 'i' ? *(const int *)x == *(const int *)y
                                  : *(const double *)x == *(const double *)y;
        if (!same) return d->name;
    }
    return NULL;
}

int train_opts_parse_text(TrainOpts *o, const char *text) {
    char line[512];
    while (*text) {
        size_t n = strcspn(text, "\n");
        if (n >= sizeof line) return tg_err("option line too long");
        memcpy(line, text, n); line[n] = 0;
        text += n + (text[n] == '\n');
        if (!line[0]) continue;
        char *eq = strchr(line, '=');
        if (!eq) return tg_err("malformed option line '%s'", line);
        *eq = 0;
        int rc = train_opts_set(o, line, eq + 1);
        if (rc == -2) return tg_err("bad value for option '%s': '%s'", line, eq + 1);
        if (rc == -3) {
            const OptDef *d = train_optdef(line);
            return tg_err("option '%s' must lie in [%.10g, %.10g]: '%s'", line, d->min, d->max, eq + 1);
        }
        /* unknown names are ignored: newer checkpoints may carry more options */
    }
    return 0;
}

double lr_expon(double init, double final, double delay_mult, int max_steps, int step) {
    (void)delay_mult;   /* only acts with delay steps > 0, which the reference leaves at 0 */
    if (step < 0 || (init == 0 && final == 0)) return 0;
    double t = max_steps > 0 ? (double)step / max_steps : 1;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    return exp(log(init) * (1 - t) + log(final) * t);
}

/* The update of one element at step size s, as torch.optim.Adam (denominator sqrt(v) /
 * sqrt(bc2) + eps); it zeroes the gradient it reads. adam_step and the fused step both take
 * every element through here, in contiguous loops that vectorize. */
static inline void adam_elem(float *p, float *m, float *v, float *gr, float s, float sq2) {
    const float b1 = 0.9f, b2 = 0.999f, eps = 1e-15f;
    float gi = *gr, mi = b1 * *m + (1 - b1) * gi, vi = b2 * *v + (1 - b2) * gi * gi;
    *m = mi; *v = vi; *p -= s * mi / (sqrtf(vi) / sq2 + eps); *gr = 0;
}
/* a run of len elements at step size s */
static inline void adam_run(float *restrict p, float *restrict m, float *restrict v, float *restrict gr,
                            size_t len, float s, float sq2) {
    for (size_t k = 0; k < len; k++) adam_elem(p + k, m + k, v + k, gr + k, s, sq2);
}
/* one SH row: element k at step size sc[k] */
static inline void adam_cols(float *restrict p, float *restrict m, float *restrict v, float *restrict gr,
                             const float *restrict sc, float sq2) {
    for (int k = 0; k < SH_STRIDE; k++) adam_elem(p + k, m + k, v + k, gr + k, sc[k], sq2);
}

void adam_plan(AdamPlan *pl, Gaussians *gs, const AdamLr *lr) {
    for (int g = 0; g < P_GROUPS; g++) {
        pl->skip[g] = lr->skip[g];
        pl->s0[g] = pl->s1[g] = pl->sq2[g] = 0;
        if (lr->skip[g]) continue;
        uint64_t t = ++gs->adam_step[g];
        double bc1 = 1 - pow(0.9, (double)t), bc2 = 1 - pow(0.999, (double)t);
        pl->sq2[g] = (float)sqrt(bc2);
        pl->s0[g] = (float)(lr->lr[g] / bc1);
        pl->s1[g] = (float)((g == P_SH ? lr->lr_sh_rest : lr->lr[g]) / bc1);
    }
}

/* group g of Gaussians [i0, i0 + n) */
static void adam_group_rows(const AdamPlan *pl, Gaussians *gs, int g, int i0, int n, float *gg) {
    size_t dim = (size_t)gs_dim[g], o = (size_t)i0 * dim;
    if (pl->skip[g]) { memset(gg, 0, (size_t)n * dim * sizeof(float)); return; }
    float *p = gs->p[g] + o, *m = gs->m[g] + o, *v = gs->v[g] + o;
    if (g == P_SH) {   /* the DC columns [0,3) of each row take s0, the rest s1: whole rows
                        * with a step size per column (48 = 6 vectors, no scalar tails) */
        float sc[SH_STRIDE];
        for (int k = 0; k < SH_STRIDE; k++) sc[k] = k < 3 ? pl->s0[g] : pl->s1[g];
        for (size_t r = 0; r < (size_t)n * SH_STRIDE; r += SH_STRIDE)
            adam_cols(p + r, m + r, v + r, gg + r, sc, pl->sq2[g]);
    } else adam_run(p, m, v, gg, (size_t)n * dim, pl->s0[g], pl->sq2[g]);
}

void adam_rows(const AdamPlan *pl, Gaussians *gs, int i0, int n, float *const gr[P_GROUPS]) {
    for (int g = 0; g < P_GROUPS; g++) adam_group_rows(pl, gs, g, i0, n, gr[g]);
}

void adam_step(Gaussians *gs, const AdamLr *lr, int threads) {
    AdamPlan pl;
    adam_plan(&pl, gs, lr);
    /* a group at a time, each thread one contiguous share of the rows: four streams */
    for (int g = 0; g < P_GROUPS; g++) {
#pragma omp parallel num_threads(threads)
        {
            int nt = omp_get_num_threads(), id = omp_get_thread_num();
            int i0 = (int)((int64_t)gs->n * id / nt), i1 = (int)((int64_t)gs->n * (id + 1) / nt);
            adam_group_rows(&pl, gs, g, i0, i1 - i0, gs->g[g] + (size_t)i0 * gs_dim[g]);
        }
    }
    gs->grad_zero = 1;
}

/* the fused step's sink: the train rule for non-finite gradients, then the Adam rows */
static void adam_sink_fn(GradSink *s, int i0, int n, float *mean, float *scale, float *rot, float *opac, float *sh) {
    AdamSink *a = (AdamSink *)s;
    float *gr[P_GROUPS] = {mean, scale, rot, opac, sh};
    int any = 0;   /* the common case first: one pass (it vectorizes) finds none */
    for (int g = 0; g < P_GROUPS; g++)
        for (size_t k = 0; k < (size_t)n * gs_dim[g]; k++) any |= !isfinite(gr[g][k]);
    for (int r = 0; any && r < n; r++) {
        float z = 0;   /* NaN iff one is not finite */
        for (int g = 0; g < P_GROUPS; g++)
            for (int k = 0; k < gs_dim[g]; k++) z += gr[g][(size_t)r * gs_dim[g] + k] * 0.0f;
        if (z == 0) continue;
        for (int g = 0; g < P_GROUPS; g++) memset(gr[g] + (size_t)r * gs_dim[g], 0, sizeof(float) * gs_dim[g]);
        int i = i0 + r;
        a->gs->grad2d[2 * (size_t)i] = a->gs->grad2d[2 * (size_t)i + 1] = 0;
#pragma omp critical(adam_sink_bad)
        {
            a->nbad++;
            if (a->first_bad < 0 || i < a->first_bad) a->first_bad = i;
        }
    }
    adam_rows(&a->plan, a->gs, i0, n, gr);
}

void adam_fuse_begin(AdamSink *a, Gaussians *gs, const AdamLr *lr) {
    a->sink.fn = adam_sink_fn;
    a->gs = gs;
    a->nbad = 0;
    a->first_bad = -1;
    adam_plan(&a->plan, gs, lr);
}

void densify_stats(Gaussians *gs, const int *radius, int w, int h) {
    for (int i = 0; i < gs->n; i++) {
        if (radius[i] <= 0) continue;
        if ((float)radius[i] > gs->max_radii[i]) gs->max_radii[i] = (float)radius[i];
        float gx = gs->grad2d[2 * i] * 0.5f * w, gy = gs->grad2d[2 * i + 1] * 0.5f * h;
        gs->accum[i] += sqrtf(gx * gx + gy * gy);
        gs->denom[i] += 1;
    }
}

static float max_scale(const Gaussians *gs, int i) {
    const float *s = gs->p[P_SCALE] + 3 * i;
    float m = s[0] > s[1] ? s[0] : s[1];
    return expf(m > s[2] ? m : s[2]);
}

static int cmp_desc(const void *a, const void *b) {
    float x = *(const float *)a, y = *(const float *)b;
    return (x < y) - (x > y);
}

/* the Gaussian budget: raises *thr so that the candidates left (a clone adds 1, a split
 * N - 1) grow the set to at most cap; *capped counts the candidates it turns away */
static int capped_threshold(const Gaussians *gs, const float *grad, int n, float bound, int N, int cap, float *thr, int *capped) {
    int nc = 0;
    float *c = malloc(sizeof(float) * 2 * (n ? n : 1));
    if (!c) return tg_err("out of memory");
    for (int i = 0; i < n; i++)
        if (grad[i] >= *thr) { c[2 * nc] = grad[i]; c[2 * nc + 1] = max_scale(gs, i) <= bound ? 1.0f : (float)(N - 1); nc++; }
    qsort(c, (size_t)nc, 2 * sizeof(float), cmp_desc);
    long room = (long)cap - n, used = 0;
    int k = 0;
    while (k < nc && used + (long)c[2 * k + 1] <= room) used += (long)c[2 * k + 1], k++;
    if (k < nc) {
        /* the first that does not fit, and every candidate tied with it, stays out */
        *thr = nextafterf(c[2 * k], INFINITY);
        int left = 0;
        for (int j = 0; j < nc; j++) left += c[2 * j] >= *thr;
        *capped = nc - left;
    }
    free(c);
    return 0;
}

int densify_and_prune(Gaussians *gs, const TrainOpts *o, double extent, double size_threshold,
                      int iter, tg_rng *rng, DensifyReport *rep) {
    int n0 = gs->n;
    float *grad = malloc(sizeof(float) * (n0 ? n0 : 1));
    if (!grad) return tg_err("out of memory");
    for (int i = 0; i < n0; i++) {
        float v = gs->accum[i] / gs->denom[i];
        grad[i] = isfinite(v) ? v : 0;
    }
    float thr = (float)o->densify_grad, bound = (float)(o->percent_dense * extent);
    memset(rep, 0, sizeof *rep);
    int N = o->split_n > 0 ? o->split_n : 2;
    const int cap = growth_cap(o);
    if (cap > 0 && capped_threshold(gs, grad, n0, bound, N, cap, &thr, &rep->capped) < 0) { free(grad); return -1; }
    /* clone: large gradient, small Gaussian -> a copy in place */
    for (int i = 0; i < n0; i++)
        if (grad[i] >= thr && max_scale(gs, i) <= bound) {
            if (gs_append_copy(gs, i) < 0) { free(grad); return -1; }
            rep->cloned++;
        }
    /* split: large gradient, large Gaussian -> N samples from it, scale / (0.8 N)
     * (split_keep_centre: N - 1 samples at std (N - 1) x scale and one copy at the centre) */
    int n1 = gs->n;
    uint8_t *keep = malloc((size_t)n1 * (N + 2) + 1);
    int *sel = malloc(sizeof(int) * (n1 ? n1 : 1));
    if (!keep || !sel) { free(grad); free(keep); free(sel); return tg_err("out of memory"); }
    int ns = 0;
    for (int i = 0; i < n1; i++) {
        float gi = i < n0 ? grad[i] : 0;
        keep[i] = 1;
        if (gi >= thr && max_scale(gs, i) > bound) sel[ns++] = i;
    }
    float shrink = logf(0.8f * N);
    for (int r = 0; r < N; r++)
        for (int k = 0; k < ns; k++) {
            int i = sel[k];
            int d = gs_append_copy(gs, i);
            if (d < 0) { free(grad); free(keep); free(sel); return -1; }
            float R[9], s[3], smp[3];
            quat_to_rotmat(gs->p[P_ROT] + 4 * i, R);
            /* NexusGS: the last copy stays at the centre, the others spread by (N-1) x scale */
            int centre = o->split_keep_centre && r == N - 1;
            float spread = o->split_keep_centre ? (float)(N - 1) : 1.0f;
            for (int a = 0; a < 3; a++) {
                s[a] = expf(gs->p[P_SCALE][3 * i + a]);
                smp[a] = centre ? 0.0f : tg_rng_normal(rng) * s[a] * spread;
            }
            for (int a = 0; a < 3; a++) {
                gs->p[P_MEAN][3 * d + a] = R[3 * a] * smp[0] + R[3 * a + 1] * smp[1] + R[3 * a + 2] * smp[2] + gs->p[P_MEAN][3 * i + a];
                gs->p[P_SCALE][3 * d + a] = logf(s[a]) - shrink;
            }
        }
    rep->split = ns;
    for (int k = 0; k < ns; k++) keep[sel[k]] = 0;
    for (int i = n1; i < gs->n; i++) keep[i] = 1;
    int before = gs->n;
    gs_compact(gs, keep);
    rep->pruned = 0;
    /* prune: transparent, and (after the first reset) too big on screen or in the world */
    if (!o->prune_screen_live) memset(gs->max_radii, 0, sizeof(float) * gs->n);   /* reference: zeroed by the postfix */
    uint8_t *keep2 = keep;
    float minlogit = logf((float)o->prune_opacity / (1 - (float)o->prune_opacity));
    for (int i = 0; i < gs->n; i++) {
        /* transparent, and not kept by the GNN's survival score (when it has scored it) */
        int pr = gs->p[P_OPAC][i] < minlogit && !(gs->score[i] >= 0 && gs->score[i] >= o->gnn_tau_prune);
        if (size_threshold > 0)
            pr |= gs->max_radii[i] > size_threshold || max_scale(gs, i) > o->prune_world * extent;
        if (gs->protect_until[i] > iter) pr = 0;
        keep2[i] = !pr;
    }
    gs_compact(gs, keep2);
    rep->pruned = before - gs->n + ns;   /* includes the split originals */
    rep->pruned -= ns;
    memset(gs->accum, 0, sizeof(float) * gs->n);
    memset(gs->denom, 0, sizeof(float) * gs->n);
    memset(gs->max_radii, 0, sizeof(float) * gs->n);
    free(grad); free(keep); free(sel);
    return 0;
}

void reset_opacity(Gaussians *gs, double value) {
    const float cap = (float)log(value / (1 - value));
    for (int i = 0; i < gs->n; i++) gs->score[i] = -1;   /* survival scores hold until the next reset */
    for (int i = 0; i < gs->n; i++) if (gs->p[P_OPAC][i] > cap) gs->p[P_OPAC][i] = cap;
    memset(gs->m[P_OPAC], 0, sizeof(float) * gs->n);
    memset(gs->v[P_OPAC], 0, sizeof(float) * gs->n);
}
