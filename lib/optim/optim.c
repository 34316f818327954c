/* optim.c - Adam, learning-rate schedule, densification, opacity reset (see optim.h). */
#include "optim.h"
#include "loss.h"
#include <float.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

int budget_due(const OptimOpts *o, int it) {
    int j = it - 1;
    return o->budget > 0 && j >= o->budget_from && j <= o->densify_until &&
           ((j - o->budget_from) % o->budget_every == 0 || j == o->densify_until);
}

int growth_cap(const OptimOpts *o) {
    int a = o->max_gaussians, b = o->budget;
    return a > 0 && b > 0 ? (a < b ? a : b) : a > 0 ? a : b;
}

int opacity_reset_due(const OptimOpts *o, int it) {
    if (o->opacity_reset <= 0) return 0;
    int first = o->opacity_reset_first > 0 ? o->opacity_reset_first : o->opacity_reset;
    return it >= first && (it - first) % o->opacity_reset == 0;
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
    if (a->ent_w > 0) opacity_entropy_grad(n, a->gs->p[P_OPAC] + i0, a->ent_w, opac);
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

void adam_fuse_begin(AdamSink *a, Gaussians *gs, const AdamLr *lr, double ent_w) {
    a->sink.fn = adam_sink_fn;
    a->ent_w = ent_w;
    a->gs = gs;
    a->nbad = 0;
    a->first_bad = -1;
    adam_plan(&a->plan, gs, lr);
}

void densify_stats(Gaussians *gs, const int *radius, int w, int h, int rscale) {
    for (int i = 0; i < gs->n; i++) {
        if (radius[i] <= 0) continue;
        const float r = (float)radius[i] * (float)rscale;
        if (r > gs->max_radii[i]) gs->max_radii[i] = r;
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

int densify_and_prune(Gaussians *gs, const OptimOpts *o, double extent, double size_threshold,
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
                /* the reference's log(exp(s) / (0.8 N)); where exp(s) leaves the normal floats
                 * (a needle's thin axis below e^-87), log(0) would be -inf: s itself instead */
                float ls = s[a] >= FLT_MIN ? logf(s[a]) : gs->p[P_SCALE][3 * i + a];
                gs->p[P_SCALE][3 * d + a] = ls - shrink;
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
        int transparent = gs->p[P_OPAC][i] < minlogit, kept = gs->score[i] >= 0 && gs->score[i] >= o->prune_score;
        int pr = transparent && !kept;
        if (size_threshold > 0)
            pr |= gs->max_radii[i] > size_threshold || max_scale(gs, i) > o->prune_world * extent;
        if (gs->protect_until[i] > iter) pr = 0;
        rep->kept_by_score += !pr && transparent && kept;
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
