/* gauss.c - Gaussian storage, compaction, initialization from points. */
#include "gauss.h"
#include <flann/flann.h>
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

const int gs_dim[P_GROUPS] = {3, 3, 4, 1, SH_STRIDE};
const char *const gs_group_name[P_GROUPS] = {"xyz", "scaling", "rotation", "opacity", "sh"};

/* every per-Gaussian float array with its width, in one table */
typedef struct { float **ptr; int dim; } Arr;
static int gs_arrays(Gaussians *gs, Arr *a) {
    int k = 0;
    for (int g = 0; g < P_GROUPS; g++) {
        a[k++] = (Arr){&gs->p[g], gs_dim[g]};
        a[k++] = (Arr){&gs->g[g], gs_dim[g]};
        a[k++] = (Arr){&gs->m[g], gs_dim[g]};
        a[k++] = (Arr){&gs->v[g], gs_dim[g]};
    }
    a[k++] = (Arr){&gs->grad2d, 2};
    a[k++] = (Arr){&gs->accum, 1};
    a[k++] = (Arr){&gs->denom, 1};
    a[k++] = (Arr){&gs->max_radii, 1};
    a[k++] = (Arr){(float **)&gs->protect_until, 1};   /* int32, same width as float */
    a[k++] = (Arr){&gs->score, 1};
    return k;
}

int gs_reserve(Gaussians *gs, int cap) {
    if (cap <= gs->cap) return 0;
    Arr a[32];
    int na = gs_arrays(gs, a);
    for (int i = 0; i < na; i++) {
        float *q = tg_alloc((size_t)cap * a[i].dim * sizeof(float));
        if (!q) return -1;
        if (*a[i].ptr) memcpy(q, *a[i].ptr, (size_t)gs->n * a[i].dim * sizeof(float));
        tg_free(*a[i].ptr);
        *a[i].ptr = q;
    }
    for (int i = gs->n; i < cap; i++) gs->score[i] = -1;   /* unscored until the GNN runs */
    gs->cap = cap;
    return 0;
}

void gs_free(Gaussians *gs) {
    Arr a[32];
    int na = gs_arrays(gs, a);
    for (int i = 0; i < na; i++) tg_free(*a[i].ptr);
    memset(gs, 0, sizeof *gs);
}

void gs_compact(Gaussians *gs, const uint8_t *keep) {
    Arr a[32];
    int na = gs_arrays(gs, a), j = 0;
    for (int i = 0; i < gs->n; i++) {
        if (!keep[i]) continue;
        if (i != j)
            for (int k = 0; k < na; k++)
                memcpy(*a[k].ptr + (size_t)j * a[k].dim, *a[k].ptr + (size_t)i * a[k].dim, a[k].dim * sizeof(float));
        j++;
    }
    gs->n = j;
}

int gs_append_copy(Gaussians *gs, int src) {
    if (gs->n == gs->cap && gs_reserve(gs, gs->cap + gs->cap / 2 + 1024) < 0) return -1;
    Arr a[32];
    int na = gs_arrays(gs, a), d = gs->n++;
    for (int k = 0; k < na; k++) memset(*a[k].ptr + (size_t)d * a[k].dim, 0, a[k].dim * sizeof(float));
    for (int g = 0; g < P_GROUPS; g++)
        memcpy(gs->p[g] + (size_t)d * gs_dim[g], gs->p[g] + (size_t)src * gs_dim[g], gs_dim[g] * sizeof(float));
    gs->score[d] = gs->score[src];
    return d;
}

void gs_zero_grad(Gaussians *gs) {
    if (!gs->grad_zero)
        for (int g = 0; g < P_GROUPS; g++) memset(gs->g[g], 0, (size_t)gs->n * gs_dim[g] * sizeof(float));
    gs->grad_zero = 1;
    memset(gs->grad2d, 0, (size_t)gs->n * 2 * sizeof(float));
}

#ifndef TG_DOUBLE
GaussIn gs_view(const Gaussians *gs) {
    return (GaussIn){gs->n, gs->sh_degree, gs->p[P_MEAN], gs->p[P_SCALE], gs->p[P_ROT], gs->p[P_OPAC], gs->p[P_SH], NULL};
}
GaussGrad gs_grad(Gaussians *gs) {
    gs->grad_zero = 0;
    return (GaussGrad){gs->g[P_MEAN], gs->g[P_SCALE], gs->g[P_ROT], gs->g[P_OPAC], gs->g[P_SH], gs->grad2d, NULL};
}
#endif

int knn_query(const float *pts, int n, const float *q, int nq, int k, int *ids, float *d2, int threads) {
    if (k <= 0 || nq <= 0) return 0;
    if (n <= 0) {
        for (size_t i = 0; i < (size_t)nq * k; i++) { ids[i] = -1; if (d2) d2[i] = INFINITY; }
        return 0;
    }
    int kk = k < n ? k : n;
    struct FLANNParameters p = DEFAULT_FLANN_PARAMETERS;
    p.algorithm = FLANN_INDEX_KDTREE_SINGLE;
    p.leaf_max_size = 10;
    p.checks = FLANN_CHECKS_UNLIMITED;
    p.cores = 1;
    float speedup;
    flann_index_t idx = flann_build_index((float *)pts, n, 3, &speedup, &p);
    if (!idx) return tg_err("flann: cannot build a kd-tree over %d points", n);
    int nth = threads > 0 ? threads : omp_get_max_threads(), bad = 0;
    const int CH = 4096;
    int *ti = malloc(sizeof(int) * (size_t)CH * kk * nth);
    float *td = malloc(sizeof(float) * (size_t)CH * kk * nth);
    if (!ti || !td) { free(ti); free(td); flann_free_index(idx, &p); return tg_err("out of memory"); }
#pragma omp parallel for schedule(dynamic, 1) num_threads(nth) reduction(| : bad)
    for (int c0 = 0; c0 < nq; c0 += CH) {
        int m = nq - c0 < CH ? nq - c0 : CH, t = omp_get_thread_num();
        int *ci = ti + (size_t)t * CH * kk;
        float *cd = td + (size_t)t * CH * kk;
        if (flann_find_nearest_neighbors_index(idx, (float *)q + 3 * (size_t)c0, m, ci, cd, kk, &p) < 0) { bad = 1; continue; }
        for (int a = 0; a < m; a++) {
            int *oi = ids + (size_t)(c0 + a) * k;
            float *od = d2 ? d2 + (size_t)(c0 + a) * k : NULL;
            /* FLANN returns ascending distances; make ties deterministic by index */
            int *si = ci + (size_t)a * kk;
            float *sd = cd + (size_t)a * kk;
            for (int x = 1; x < kk; x++) {
                int vi = si[x]; float vd = sd[x]; int y = x;
                while (y > 0 && (sd[y - 1] > vd || (sd[y - 1] == vd && si[y - 1] > vi))) { si[y] = si[y - 1]; sd[y] = sd[y - 1]; y--; }
                si[y] = vi; sd[y] = vd;
            }
            for (int x = 0; x < k; x++) {
                oi[x] = x < kk ? si[x] : -1;
                if (od) od[x] = x < kk ? sd[x] : INFINITY;
            }
        }
    }
    free(ti); free(td);
    flann_free_index(idx, &p);
    return bad ? tg_err("flann: nearest-neighbour search failed") : 0;
}

int knn_sqdist(const float *xyz, int n, int k, float *out) {
    if (n <= k) {   /* too few points: brute force with what there is, pad with the last */
        for (int i = 0; i < n; i++) {
            float best[16];
            int nb = 0;
            for (int j = 0; j < n; j++) {
                if (j == i) continue;
                float dx = xyz[3 * j] - xyz[3 * i], dy = xyz[3 * j + 1] - xyz[3 * i + 1], dz = xyz[3 * j + 2] - xyz[3 * i + 2];
                float d = dx * dx + dy * dy + dz * dz;
                int p = nb < k ? nb++ : k;
                if (p == k && d >= best[k - 1]) continue;
                if (p == k) p = k - 1;
                while (p > 0 && best[p - 1] > d) { best[p] = best[p - 1]; p--; }
                best[p] = d;
            }
            for (int j = 0; j < k; j++) out[(size_t)i * k + j] = nb ? best[j < nb ? j : nb - 1] : 1e-7f;
        }
        return 0;
    }
    int *ids = malloc((size_t)n * (k + 1) * sizeof(int));
    float *d = malloc((size_t)n * (k + 1) * sizeof(float));
    if (!ids || !d) { free(ids); free(d); return tg_err("out of memory"); }
    if (knn_query(xyz, n, xyz, n, k + 1, ids, d, 1) < 0) { free(ids); free(d); return -1; }
    for (int i = 0; i < n; i++) {
        int o = 0;
        for (int j = 0; j <= k && o < k; j++) {
            if (ids[(size_t)i * (k + 1) + j] == i && o == 0 && j == 0) continue;   /* self */
            out[(size_t)i * k + o++] = d[(size_t)i * (k + 1) + j];
        }
        while (o < k) { out[(size_t)i * k + o] = out[(size_t)i * k + o - 1]; o++; }
    }
    free(ids); free(d);
    return 0;
}

int gs_init_points(Gaussians *gs, int n, const float *xyz, const uint8_t *rgb, int sh_max) {
    if (n <= 0) return tg_err("no initial points");
    if (gs_reserve(gs, n) < 0) return -1;
    float *d2 = malloc((size_t)n * 3 * sizeof(float));
    if (!d2) return tg_err("out of memory");
    if (knn_sqdist(xyz, n, 3, d2) < 0) { free(d2); return -1; }
    gs->n = n;
    gs->sh_max = sh_max;
    gs->sh_degree = 0;
    const float C0 = 0.28209479177387814f;
    for (int i = 0; i < n; i++) {
        float m = (d2[3 * i] + d2[3 * i + 1] + d2[3 * i + 2]) / 3;
        if (!(m > 1e-7f)) m = 1e-7f;
        float ls = logf(sqrtf(m));
        for (int k = 0; k < 3; k++) {
            gs->p[P_MEAN][3 * i + k] = xyz[3 * i + k];
            gs->p[P_SCALE][3 * i + k] = ls;
        }
        float *q = gs->p[P_ROT] + 4 * i;
        q[0] = 1; q[1] = q[2] = q[3] = 0;
        gs->p[P_OPAC][i] = logf(0.1f / 0.9f);
        gs->score[i] = -1;
        float *sh = gs->p[P_SH] + (size_t)SH_STRIDE * i;
        memset(sh, 0, SH_STRIDE * sizeof(float));
        for (int c = 0; c < 3; c++) sh[c] = (rgb[3 * i + c] / 255.0f - 0.5f) / C0;
    }
    free(d2);
    return 0;
}
