/* graph.c - k-NN queries, the Mahalanobis Gaussian graph, components (see graph.h). */
#include "graph.h"
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

void gauss_inv_cov(const float *log_scale, const float *q, double inv[9]) {
    double s[3], smax = 0;
    for (int a = 0; a < 3; a++) { s[a] = exp((double)log_scale[a]); if (!(s[a] < INFINITY)) s[a] = 1e30; if (s[a] > smax) smax = s[a]; }
    double fl = fmax(GRAPH_ANISO_FLOOR * smax, GRAPH_SCALE_FLOOR);
    for (int a = 0; a < 3; a++) s[a] = fmax(s[a], fl);
    double w = q[0], x = q[1], y = q[2], z = q[3], nn = sqrt(w * w + x * x + y * y + z * z);
    if (!(nn > 0) || !isfinite(nn)) { w = 1; x = y = z = 0; nn = 1; }
    w /= nn; x /= nn; y /= nn; z /= nn;
    double R[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                   2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                   2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double v = 0;
            for (int a = 0; a < 3; a++) v += R[3 * i + a] * R[3 * j + a] / (s[a] * s[a]);
            inv[3 * i + j] = v;
        }
}

typedef struct { double d; int j; } Cand;
static int cmp_cand(const void *a, const void *b) {
    const Cand *x = a, *y = b;
    if (x->d < y->d) return -1;
    if (x->d > y->d) return 1;
    return (x->j > y->j) - (x->j < y->j);
}
static int cmp_int(const void *a, const void *b) { int x = *(const int *)a, y = *(const int *)b; return (x > y) - (x < y); }

int graph_build(int n, const float *mean, const float *log_scale, const float *rot, int K, int k,
                int threads, Graph *g) {
    memset(g, 0, sizeof *g);
    if (n < 0 || K < 1 || k < 1) return tg_err("graph: bad sizes (n %d, K %d, k %d)", n, K, k);
    g->n = n;
    g->off = calloc((size_t)n + 1, sizeof(int));
    if (!g->off) return tg_err("out of memory");
    if (n <= 1) { g->adj = malloc(sizeof(int)); return g->adj ? 0 : tg_err("out of memory"); }
    if (K > n) K = n;                       /* the query includes the point itself */
    if (k > K - 1) k = K - 1;
    int *ids = malloc(sizeof(int) * (size_t)n * K);
    int *pick = malloc(sizeof(int) * (size_t)n * k);
    if (!ids || !pick) { free(ids); free(pick); graph_free(g); return tg_err("out of memory"); }
    if (knn_query(mean, n, mean, n, K, ids, NULL, threads) < 0) { free(ids); free(pick); graph_free(g); return -1; }
    int nth = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel num_threads(nth)
    {
        Cand *c = malloc(sizeof(Cand) * (size_t)K);
#pragma omp for schedule(static)
        for (int i = 0; i < n; i++) {
            double inv[9];
            gauss_inv_cov(log_scale + 3 * (size_t)i, rot + 4 * (size_t)i, inv);
            int m = 0;
            for (int a = 0; a < K; a++) {
                int j = ids[(size_t)i * K + a];
                if (j < 0 || j == i) continue;
                double d[3] = {(double)mean[3 * (size_t)j] - mean[3 * (size_t)i], (double)mean[3 * (size_t)j + 1] - mean[3 * (size_t)i + 1],
                               (double)mean[3 * (size_t)j + 2] - mean[3 * (size_t)i + 2]};
                double v = 0;
                for (int r = 0; r < 3; r++) v += d[r] * (inv[3 * r] * d[0] + inv[3 * r + 1] * d[1] + inv[3 * r + 2] * d[2]);
                c[m++] = (Cand){isfinite(v) ? v : 1e300, j};
            }
            qsort(c, (size_t)m, sizeof *c, cmp_cand);
            for (int a = 0; a < k; a++) pick[(size_t)i * k + a] = a < m ? c[a].j : -1;
        }
        free(c);
    }
    free(ids);
    /* symmetrize: count both directions, fill, sort and dedupe each row */
    int *deg = calloc((size_t)n + 1, sizeof(int));
    if (!deg) { free(pick); graph_free(g); return tg_err("out of memory"); }
    for (int i = 0; i < n; i++)
        for (int a = 0; a < k; a++) { int j = pick[(size_t)i * k + a]; if (j >= 0) { deg[i]++; deg[j]++; } }
    size_t tot = 0;
    for (int i = 0; i < n; i++) { g->off[i] = (int)tot; tot += deg[i]; }
    g->off[n] = (int)tot;
    g->adj = malloc(sizeof(int) * (tot + 1));
    if (!g->adj) { free(deg); free(pick); graph_free(g); return tg_err("out of memory"); }
    memset(deg, 0, sizeof(int) * (size_t)n);
    for (int i = 0; i < n; i++)
        for (int a = 0; a < k; a++) {
            int j = pick[(size_t)i * k + a];
            if (j < 0) continue;
            g->adj[g->off[i] + deg[i]++] = j;
            g->adj[g->off[j] + deg[j]++] = i;
        }
    free(pick);
    size_t w = 0;
    for (int i = 0; i < n; i++) {
        int a0 = g->off[i], a1 = g->off[i] + deg[i];
        qsort(g->adj + a0, (size_t)(a1 - a0), sizeof(int), cmp_int);
        g->off[i] = (int)w;
        for (int a = a0; a < a1; a++)
            if (a == a0 || g->adj[a] != g->adj[a - 1]) g->adj[w++] = g->adj[a];
    }
    g->off[n] = (int)w;
    free(deg);
    return 0;
}

void graph_free(Graph *g) { free(g->off); free(g->adj); memset(g, 0, sizeof *g); }

static int uf_find(int *p, int x) {
    while (p[x] != x) { p[x] = p[p[x]]; x = p[x]; }
    return x;
}

int graph_components(const Graph *g, int *label, int *size) {
    int n = g->n, nc = 0;
    int *p = malloc(sizeof(int) * ((size_t)n + 1));
    if (!p) return tg_err("out of memory");
    for (int i = 0; i < n; i++) p[i] = i;
    for (int i = 0; i < n; i++)
        for (int a = g->off[i]; a < g->off[i + 1]; a++) {
            int x = uf_find(p, i), y = uf_find(p, g->adj[a]);
            if (x != y) { if (x < y) p[y] = x; else p[x] = y; }   /* the smaller root wins */
        }
    for (int i = 0; i < n; i++) label[i] = -1;
    int *map = p;   /* reuse: roots are their own smallest member, visited in order */
    for (int i = 0; i < n; i++) {
        int r = uf_find(p, i);
        if (r == i) label[i] = nc++;
        else label[i] = label[r];
    }
    (void)map;
    if (size) {
        memset(size, 0, sizeof(int) * (size_t)n);
        for (int i = 0; i < n; i++) size[label[i]]++;
    }
    free(p);
    return nc;
}

void sym3_eigen(const double A[9], double w[3], double V[9]) {
    double a[9];
    memcpy(a, A, sizeof a);
    for (int i = 0; i < 9; i++) V[i] = (i % 4 == 0);
    for (int sweep = 0; sweep < 50; sweep++) {
        double off = a[1] * a[1] + a[2] * a[2] + a[5] * a[5];
        if (!(off > 1e-30 * (a[0] * a[0] + a[4] * a[4] + a[8] * a[8]) + 1e-300)) break;
        for (int p = 0; p < 2; p++)
            for (int q = p + 1; q < 3; q++) {
                double apq = a[3 * p + q];
                if (apq == 0) continue;
                double th = (a[3 * q + q] - a[3 * p + p]) / (2 * apq);
                double t = (th >= 0 ? 1 : -1) / (fabs(th) + sqrt(th * th + 1));
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < 3; k++) {          /* a <- J^T a J */
                    double akp = a[3 * k + p], akq = a[3 * k + q];
                    a[3 * k + p] = c * akp - s * akq; a[3 * k + q] = s * akp + c * akq;
                }
                for (int k = 0; k < 3; k++) {
                    double apk = a[3 * p + k], aqk = a[3 * q + k];
                    a[3 * p + k] = c * apk - s * aqk; a[3 * q + k] = s * apk + c * aqk;
                }
                for (int k = 0; k < 3; k++) {
                    double vkp = V[3 * k + p], vkq = V[3 * k + q];
                    V[3 * k + p] = c * vkp - s * vkq; V[3 * k + q] = s * vkp + c * vkq;
                }
            }
    }
    double d[3] = {a[0], a[4], a[8]};
    int o[3] = {0, 1, 2};
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (d[o[j]] < d[o[i]]) { int t = o[i]; o[i] = o[j]; o[j] = t; }
    double Vs[9];
    for (int c = 0; c < 3; c++) { w[c] = d[o[c]]; for (int r = 0; r < 3; r++) Vs[3 * r + c] = V[3 * r + o[c]]; }
    memcpy(V, Vs, sizeof Vs);
}
