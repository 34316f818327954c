/* opts.c - the option table of train and the stages, presets, the options text (see opts.h). */
#include "opts.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define O(f) offsetof(TrainOpts, f)
const OptDef train_optdefs[] = {
    {"iters", 'i', O(opt.iters), 30000, 0, 1e8, "training iterations", 0},
    {"seed", 'i', O(opt.seed), 0, 0, 2147483647, "random seed (camera order, splits)", 0},
    {"sh_degree", 'i', O(opt.sh_degree), 3, 0, 3, "maximum SH degree", 0},
    {"sh_interval", 'i', O(opt.sh_interval), 1000, 1, 1e8, "raise the active SH degree every N iterations", 0},
    {"lr_pos_init", 'd', O(opt.lr_pos_init), 0.00016, 0, 1, "position learning rate at the start (x scene extent)", 0},
    {"lr_pos_final", 'd', O(opt.lr_pos_final), 0.0000016, 0, 1, "position learning rate at the end (x scene extent)", 0},
    {"lr_pos_delay_mult", 'd', O(opt.lr_pos_delay_mult), 0.01, 0, 1, "position lr delay multiplier (no delay steps)", 0},
    {"lr_pos_steps", 'i', O(opt.lr_pos_steps), 30000, 1, 1e8, "length of the position schedule", 0},
    {"lr_feature", 'd', O(opt.lr_feature), 0.0025, 0, 1, "SH DC learning rate (rest: /20)", 0},
    {"lr_opacity", 'd', O(opt.lr_opacity), 0.05, 0, 1, "opacity learning rate", 0},
    {"lr_scaling", 'd', O(opt.lr_scaling), 0.005, 0, 1, "scale learning rate", 0},
    {"lr_rotation", 'd', O(opt.lr_rotation), 0.001, 0, 1, "rotation learning rate", 0},
    {"lambda_dssim", 'd', O(opt.lambda_dssim), 0.2, 0, 1, "weight of (1 - SSIM) in the loss", 0},
    {"densify_from", 'i', O(opt.densify_from), 500, 0, 1e8, "densify after this iteration", 0},
    {"densify_until", 'i', O(opt.densify_until), 15000, 0, 1e8, "densify before this iteration", 0},
    {"densify_interval", 'i', O(opt.densify_interval), 100, 1, 1e8, "densify every N iterations", 0},
    {"densify_grad", 'd', O(opt.densify_grad), 0.0002, 0, 1000000, "view-space gradient threshold (NDC units)", 0},
    {"percent_dense", 'd', O(opt.percent_dense), 0.01, 0, 1000, "clone/split size boundary (x extent)", 0},
    {"opacity_reset", 'i', O(opt.opacity_reset), 3000, 1, 1e8, "reset opacities every N iterations", 0},
    {"prune_opacity", 'd', O(opt.prune_opacity), 0.005, 0, 1, "prune below this opacity", 0},
    {"prune_screen", 'd', O(opt.prune_screen), 20, 0, 1000000, "prune screen radius above this (px), after the first reset", 0},
    {"prune_world", 'd', O(opt.prune_world), 0.1, 0, 1000000, "prune world scale above this (x extent), after the first reset", 0},
    {"prune_screen_live", 'i', O(opt.prune_screen_live), 0, 0, 1, "1: screen-size pruning sees the radii since the last densification (the reference zeroes them first, which makes the rule inert)", 0},
    {"split_n", 'i', O(opt.split_n), 2, 1, 64, "Gaussians a split makes", 0},
    {"max_gaussians", 'i', O(opt.max_gaussians), 0, 0, 1e9, "densification grows the set to at most this many, largest gradients first (0: no cap)", 0},
    {"split_keep_centre", 'i', O(opt.split_keep_centre), 0, 0, 1, "1: NexusGS split: N-1 samples (std = scale x (N-1)) plus one at the centre", 0},
    {"opacity_reset_first", 'i', O(opt.opacity_reset_first), 0, 0, 1e8, "first opacity reset at this iteration, then every opacity_reset (0: = opacity_reset)", 0},
    {"opacity_reset_value", 'd', O(opt.opacity_reset_value), 0.01, 0, 1, "opacity reset caps opacities at this value", 0},
    {"lambda_opacity", 'd', O(opt.lambda_opacity), 0, 0, 1000000, "weight of the opacity entropy loss (mean over Gaussians)", 0},
    {"topo_every", 'i', O(topo.every), 0, 0, 1e8, "topology cycle every N iterations (0: off; the paper: 1000)", 0},
    {"topo_from", 'i', O(topo.from), 2000, 0, 1e8, "first topology cycle at this iteration (warm-up)", 0},
    {"topo_K", 'i', O(topo.K), 100, 1, 4096, "graph: Euclidean candidates per Gaussian", 0},
    {"topo_k", 'i', O(topo.k), 8, 1, 1024, "graph: Mahalanobis neighbours kept", 0},
    {"topo_smin", 'i', O(topo.smin), 100, 0, 1e9, "prune components smaller than this", 0},
    {"topo_cams", 'i', O(topo.cams), 2, 0, 1024, "hole cameras interpolated per consecutive training pair", 0},
    {"topo_tau_alpha", 'd', O(topo.tau_alpha), 0.5, 0, 1, "hole: rendered alpha below this", 0},
    {"topo_bridge_n", 'i', O(topo.bridge_n), 8, 0, 1000000, "Gaussians per bridge (B)", 0},
    {"topo_fill_k", 'i', O(topo.fill_k), 8, 1, 1024, "fill: boundary neighbours per tangent plane", 0},
    {"topo_fill_max", 'i', O(topo.fill_max), 256, 0, 1e7, "fill: at most this many fills per cycle", 0},
    {"topo_eta", 'd', O(topo.eta), 0.5, 0, 1, "inserted opacity = eta x the source's", 0},
    {"topo_grace", 'i', O(topo.grace), 1000, 0, 1e8, "inserted Gaussians are protected from pruning this long", 0},
    {"lambda_sem", 'd', O(srb.lambda), 0, 0, 1000000, "weight of the SRB loss (semantic rarity + boundary weighted L1; needs --labels)", 0},
    {"labels", 's', O(srb.labels), 0, 0, 0, "label maps from seg-labels (a folder with labels.json)", 0},
    {"sem_from", 'i', O(srb.from), -1, -1, 1e8, "SRB loss after this iteration (-1: 2/3 of --iters, the paper's 20k of 30k)", 0},
    {"sem_percentile", 'd', O(srb.percentile), 25, 0, 100, "rare classes: pixel count below this percentile", 0},
    {"sem_w_base", 'd', O(srb.w_base), 0.2, 0, 1000000, "SRB weight of every pixel", 0},
    {"sem_w_rare", 'd', O(srb.w_rare), 1.0, 0, 1000000, "SRB weight added on rare-class pixels", 0},
    {"sem_w_edge", 'd', O(srb.w_edge), 1.0, 0, 1000000, "SRB weight added on label boundaries", 0},
    {"gnn_every", 'i', O(gnn.every), 0, 0, 1e8, "appearance GNN every N iterations (T_build) in its window (0: off)", 0},
    {"gnn_from", 'i', O(gnn.from), -1, -1, 1e8, "GNN window starts here (-1: the last 1% of --iters)", 0},
    {"gnn_ratio", 'd', O(gnn.ratio), 0.25, 1e-06, 1, "GNN batches: uniform downsamples of this ratio (1/ratio batches cover every Gaussian)", 0},
    {"gnn_K", 'i', O(gnn.K), 32, 1, 4096, "GNN graph: Euclidean candidates per node", 0},
    {"gnn_k", 'i', O(gnn.k), 8, 1, 1024, "GNN graph: Mahalanobis neighbours kept", 0},
    {"gnn_steps", 'i', O(gnn.steps), 100, 0, 1e7, "GNN Adam steps per batch and refinement", 0},
    {"gnn_lr", 'd', O(gnn.lr), 0.001, 0, 1, "GNN Adam learning rate", 0},
    {"gnn_w_res", 'd', O(gnn.w_res), 0.5, 0, 1000, "residual blend weight w_res (beta = w_res (1 - mean visibility), x2 for invisible)", 0},
    {"gnn_mode", 'i', O(gnn.mode), 1, 0, 1, "0: the paper's losses (residual on own appearance); 1: masked visible inputs, predictions applied to invisible nodes", 0},
    {"gnn_mask", 'd', O(gnn.mask), 0.3, 0, 1, "mode 1: fraction of visible nodes masked per step", 0},
    {"gnn_tau_s", 'd', O(gnn.tau_s), 1.0, 1e-09, 1e9, "survival score temperature: sigmoid(score / tau_s)", 0},
    {"gnn_tau_prune", 'd', O(opt.prune_score), 0.5, 0, 1, "opacity pruning also needs survival score below this (scored Gaussians)", 0},
    {"gnn_lambda_vis", 'd', O(gnn.lambda_vis), 0.1, 0, 1000000, "mode 0: weight of L_vis", 0},
    {"gnn_lambda_inv", 'd', O(gnn.lambda_inv), 1.0, 0, 1000000, "mode 0: weight of L_inv (mode 1: of the masked-node loss)", 0},
    {"gnn_lambda_score", 'd', O(gnn.lambda_score), 0.1, 0, 1000000, "weight of the survival-score loss (BCE against visibility)", 0},
    {"white_bg", 'i', O(opt.white_bg), 0, 0, 1, "1: white background", 0},
    {"random_bg", 'i', O(opt.random_bg), 0, 0, 1, "1: each training render composites over a background colour drawn uniformly per channel for each (seed, iteration), so no pixel can be fitted by leaving it transparent (evaluation keeps --white-bg's); 0: off", 1},
    {"dropout", 'd', O(opt.dropout), 0, 0, 0.9, "DropGaussian: each training render drops every Gaussian with rate dropout x min(1, it / dropout_steps), the others' opacity x 1/(1 - rate) (0: off)", 0},
    {"dropout_steps", 'i', O(opt.dropout_steps), 10000, 1, 1e8, "iterations over which the dropout rate ramps up to --dropout", 0},
    {"opacity_decay", 'd', O(opt.opacity_decay), 1, 0.5, 1, "Binocular3DGS: opacities x this after every step before densify_until (or --decay-until; 1: off)", 0},
    {"decay_visible", 'i', O(opt.decay_visible), 0, 0, 1, "with --opacity-decay: 1 decays only the Gaussians the step's training view projects (a Gaussian seen by one of N views decays 1/N as often as one seen by all; 0: every Gaussian, Binocular3DGS)", 1},
    {"decay_until", 'i', O(opt.decay_until), 0, 0, 1e8, "with --opacity-decay: the decay in iterations before this (0: before densify_until)", 1},
    {"budget", 'i', O(opt.budget), 0, 0, 1e9, "Gaussian budget: densification grows the set to at most this many, and each significance step prunes the least significant down to budget x (1 - budget_free) (0: off)", 1},
    {"budget_every", 'i', O(opt.budget_every), 500, 1, 1e8, "with --budget: a significance step every N iterations from budget_from, up to densify_until", 1},
    {"budget_from", 'i', O(opt.budget_from), 0, 0, 1e8, "with --budget: the first significance step after this many iterations (0: before the first)", 1},
    {"budget_free", 'd', O(opt.budget_free), 0, 0, 0.9, "with --budget: the fraction of the budget a significance step frees for densification (0: it prunes only what exceeds the budget)", 1},
    {"lambda_depth", 'd', O(opt.lambda_depth), 0, 0, 1000, "depth loss weight: lambda x the mean over the pixels that the scene's points reach (the nearest point's depth t) of |D - A t| / t, the alpha-weighted relative error of the rendered expected depth (0: off)", 1},
    {"depth_until", 'i', O(opt.depth_until), 0, 0, 1e8, "with --lambda-depth: the depth loss in iterations up to this (0: all)", 1},
    {"lambda_warp", 'd', O(opt.lambda_warp), 0, 0, 1000, "binocular warp loss weight (Binocular3DGS): a camera shifted along the training camera's x axis is rendered and warped back with the training render's depth; L1 against the training image (0: off)", 1},
    {"warp_disp", 'd', O(opt.warp_disp), 5, 0.1, 1000, "with --lambda-warp: the shift's disparity at the median target depth, uniform in [-this, this] pixels per iteration", 1},
    {"warp_until", 'i', O(opt.warp_until), 0, 0, 1e8, "with --lambda-warp: the warp loss in iterations up to this (0: all)", 1},
    {"lambda_needle", 'd', O(opt.lambda_needle), 0, 0, 1000, "needle regularizer weight: lambda x the mean over Gaussians of max(0, log(longest / middle axis) - log needle_ratio) (0: off)", 1},
    {"needle_ratio", 'd', O(opt.needle_ratio), 10, 1, 1e6, "with --lambda-needle: the ratio of the longest to the middle axis that is free", 1},
    {"lambda_ray", 'd', O(opt.lambda_ray), 0, 0, 1000, "ray-extent regularizer weight: lambda / (all Gaussians) x the sum over those the step's training view projects of max(0, log(std along its ray / mean std across it) - log ray_ratio) (0: off)", 1},
    {"ray_ratio", 'd', O(opt.ray_ratio), 2, 1, 1e6, "with --lambda-ray: the ratio of the standard deviation along the training ray to the mean one across it that is free", 1},
    {"lambda_mv", 'd', O(opt.lambda_mv), 0, 0, 1000, "multi-view photometric loss weight: each pixel of the training render, at its expected depth, against the colour the other training views see there (the minimum over the views, truncated at mv_tau; 0: off)", 1},
    {"mv_tau", 'd', O(opt.mv_tau), 0.2, 0.001, 3, "with --lambda-mv: the truncation of a pixel's residual (mean absolute colour difference)", 1},
    {"lambda_spread", 'd', O(opt.lambda_spread), 0, 0, 1000, "depth spread regularizer weight: lambda x the mean over the training render's pixels of A cv^2, the squared coefficient of variation of the blended Gaussians' depths along each ray (their weighted variance over their mean squared) times the ray's alpha (0: off)", 1},
    {"coarse_until", 'i', O(opt.coarse_until), 0, 0, 1e8, "coarse-to-fine: iterations before this render and fit the training views at 1/coarse_factor of their size, against box-filtered targets (0: off)", 1},
    {"coarse_factor", 'i', O(opt.coarse_factor), 2, 2, 8, "with --coarse-until: the training views' size divisor in the coarse iterations", 1},
    {"lambda_co", 'd', O(opt.lambda_co), 0, 0, 1000, "pseudo-view co-regularization weight (CoR-GS): a second model (seed xor 2^30, checkpoint OUT.co) trains beside this one, and each step adds lambda x the photometric loss of each model's render of a camera between two consecutive training views against the other model's render (0: off)", 1},
    {"co_from", 'i', O(opt.co_from), 500, 0, 1e8, "with --lambda-co: the co-regularization in iterations after this", 1},
    {"co_factor", 'i', O(opt.co_factor), 2, 1, 8, "with --lambda-co: the pseudo views render at 1/this of the training views' size", 1},
    {"co_spread", 'd', O(opt.co_spread), 0, 0, 20, "with --lambda-co: 0 puts the pseudo views between consecutive training views; S > 0 at a training view's rotation with its centre moved in that view's image plane by up to S scene extents (uniform over the disc), so they reach the frames beyond the training cameras", 1},
    {"topo_extrap", 'd', O(topo.extrap), 0, 0, 10, "hole cameras also beyond the first and the last training camera, up to this many times the end pair's spacing (0: between them only, the paper)", 1},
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
        o->opt.iters = 30000;               /* run_llff.sh: iterations=30000 */
        o->opt.densify_until = 30000;       /* --densify_until_iter $iterations */
        o->opt.lr_pos_steps = 30000;        /* --position_lr_max_steps $iterations */
        o->opt.sh_interval = 500;           /* train.py: oneupSHdegree every 500 */
        o->opt.lr_scaling = 0.03;           /* scaling_lr = 0.03 */
        o->opt.densify_grad = 0.0005;       /* densify_grad_threshold = 0.0005 */
        o->opt.split_n = 4;                 /* split_num=4 */
        o->opt.split_keep_centre = 1;       /* densify_and_split keeps the centre copy */
        o->opt.prune_screen = 0;            /* size_threshold = -1: opacity pruning only */
        o->opt.opacity_reset_first = 2001;  /* (it - start_sample_pseudo - 1) % 3000 == 0, it > 2000 */
        o->opt.opacity_reset_value = 0.05;  /* reset_opacity: min(o, 0.05) */
        *follow_iters = 1;
        return 0;
    }
    return -1;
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
            if (strlen(value) >= sizeof o->srb.labels || strchr(value, '\n')) return -2;
            snprintf((char *)o + d->off, sizeof o->srb.labels, "%s", value);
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

int sem_start(const TrainOpts *o) {
    return o->srb.from >= 0 ? o->srb.from : (int)((2.0 * o->opt.iters) / 3.0);
}

int gnn_start(const TrainOpts *o) { return o->gnn.from >= 0 ? o->gnn.from : o->opt.iters - o->opt.iters / 100; }

int gnn_due(const TrainOpts *o, int it) {
    int s = gnn_start(o);
    return o->gnn.every > 0 && it >= s && (it - s) % o->gnn.every == 0 && it < o->opt.iters;
}

uint64_t gnn_seed(const TrainOpts *o, int it) { return (uint64_t)(uint32_t)o->opt.seed * 1000003u + (uint64_t)it; }
