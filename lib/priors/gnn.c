/* gnn.c - edge-conditioned GATv2 + MLP head, forward and backward (see gnn.h). */
#include "gnn.h"
#include <omp.h>
#include <stdlib.h>
#include <string.h>


void gnn_shape(GnnShape *s, int d_in, int d_edge, int hidden, const int heads[GNN_LAYERS], int d_out) {
    memset(s, 0, sizeof *s);
    s->d_in = d_in; s->d_edge = d_edge; s->hidden = hidden; s->d_out = d_out;
    size_t o = 0;
    for (int l = 0; l < GNN_LAYERS; l++) {
        int fin = l == 0 ? d_in : hidden;
        s->heads[l] = heads[l];
        s->Wi[l] = o; o += (size_t)fin * hidden;
        s->Wj[l] = o; o += (size_t)fin * hidden;
        s->We[l] = o; o += (size_t)d_edge * hidden;
        s->bz[l] = o; o += hidden;
        s->a[l] = o; o += hidden;
        s->V[l] = o; o += (size_t)fin * hidden;
        s->bv[l] = o; o += hidden;
    }
    s->M1 = o; o += (size_t)hidden * hidden;
    s->c1 = o; o += hidden;
    s->M2 = o; o += (size_t)hidden * d_out;
    s->c2 = o; o += d_out;
    s->n_params = o;
}

static void glorot(real *w, int fin, int fout, tg_rng *r) {
    double lim = sqrt(6.0 / (fin + fout));
    for (size_t i = 0; i < (size_t)fin * fout; i++) w[i] = (real)((2.0 * tg_rng_uniform(r) - 1.0) * lim);
}

int gnn_init(Gnn *g, const GnnShape *s, uint64_t seed) {
    memset(g, 0, sizeof *g);
    for (int l = 0; l < GNN_LAYERS; l++)
        if (s->heads[l] < 1 || s->hidden % s->heads[l]) return tg_err("GNN: hidden %d is not a multiple of %d heads", s->hidden, s->heads[l]);
    g->s = *s;
    size_t n = s->n_params;
    if (!(g->param = tg_alloc(4 * n * sizeof(real)))) return -1;
    g->grad = g->param + n; g->m = g->param + 2 * n; g->v = g->param + 3 * n;
    tg_rng r;
    tg_rng_seed(&r, seed);
    int H = s->hidden;
    for (int l = 0; l < GNN_LAYERS; l++) {
        int fin = l == 0 ? s->d_in : H, F = H / s->heads[l];
        glorot(g->param + s->Wi[l], fin, H, &r);
        glorot(g->param + s->Wj[l], fin, H, &r);
        glorot(g->param + s->We[l], s->d_edge, H, &r);
        for (int h = 0; h < s->heads[l]; h++) glorot(g->param + s->a[l] + (size_t)h * F, F, 1, &r);
        glorot(g->param + s->V[l], fin, H, &r);
    }
    glorot(g->param + s->M1, H, H, &r);
    glorot(g->param + s->M2, H, s->d_out, &r);
    return 0;
}

void gnn_free(Gnn *g) { tg_free(g->param); memset(g, 0, sizeof *g); }

static int find_sorted(const int *a, int n, int v) {
    int lo = 0, hi = n - 1;
    while (lo <= hi) {
        int m = (lo + hi) / 2;
        if (a[m] == v) return m;
        if (a[m] < v) lo = m + 1; else hi = m - 1;
    }
    return -1;
}

int gnn_graph_from_csr(int n, const int *off, const int *adj, GnnGraph *gg) {
    memset(gg, 0, sizeof *gg);
    gg->n = n;
    size_t cap = (size_t)off[n] + n;
    gg->off = malloc(sizeof(int) * (n + 1));
    gg->adj = malloc(sizeof(int) * cap);
    gg->rev = malloc(sizeof(int) * cap);
    if (!gg->off || !gg->adj || !gg->rev) { gnn_graph_free(gg); return tg_err("out of memory"); }
    int e = 0;
    for (int i = 0; i < n; i++) {   /* merge i into its ascending row, dropping duplicates */
        gg->off[i] = e;
        int self = 0, last = -1;
        for (int k = off[i]; k <= off[i + 1]; k++) {
            int j = k < off[i + 1] ? adj[k] : n;
            if (j < 0 || j > n || (j == n && k < off[i + 1])) { gnn_graph_free(gg); return tg_err("GNN graph: neighbour %d of node %d out of range", j, i); }
            if (!self && j >= i) { if (i != last) gg->adj[e++] = i; last = i; self = 1; }
            if (j < n && j != last) { gg->adj[e++] = j; last = j; }
        }
    }
    gg->off[n] = e;
    for (int i = 0; i < n; i++)
        for (int k = gg->off[i]; k < gg->off[i + 1]; k++) {
            int j = gg->adj[k], r = find_sorted(gg->adj + gg->off[j], gg->off[j + 1] - gg->off[j], i);
            if (r < 0) { gnn_graph_free(gg); return tg_err("GNN graph is not symmetric: %d -> %d without %d -> %d", i, j, j, i); }
            gg->rev[k] = gg->off[j] + r;
        }
    return 0;
}

void gnn_graph_free(GnnGraph *gg) { free(gg->off); free(gg->adj); free(gg->rev); memset(gg, 0, sizeof *gg); }

void gnn_cache_free(GnnCache *c) {
    for (int l = 0; l < GNN_LAYERS; l++) { tg_free(c->h[l + 1]); tg_free(c->P[l]); tg_free(c->Q[l]); tg_free(c->R[l]); tg_free(c->alpha[l]); }
    tg_free(c->t1); tg_free(c->out); tg_free(c->dh); tg_free(c->dh2); tg_free(c->dP); tg_free(c->dQ); tg_free(c->dR); tg_free(c->dz);
    memset(c, 0, sizeof *c);
}

static int cache_fit(GnnCache *c, const GnnShape *s, int n, int ne) {
    if (n <= c->cap_n && ne <= c->cap_e) { c->n = n; c->ne = ne; return 0; }
    gnn_cache_free(c);
    int maxh = 1;
    for (int l = 0; l < GNN_LAYERS; l++) if (s->heads[l] > maxh) maxh = s->heads[l];
    size_t nh = (size_t)n * s->hidden * sizeof(real), wide = (size_t)n * (s->d_in > s->hidden ? s->d_in : s->hidden) * sizeof(real);
    int ok = 1;
    for (int l = 0; l < GNN_LAYERS; l++)
        ok &= (c->h[l + 1] = tg_alloc(nh)) && (c->P[l] = tg_alloc(nh)) && (c->Q[l] = tg_alloc(nh)) && (c->R[l] = tg_alloc(nh)) &&
              (c->alpha[l] = tg_alloc((size_t)ne * s->heads[l] * sizeof(real)));
    ok &= (c->t1 = tg_alloc(nh)) && (c->out = tg_alloc((size_t)n * s->d_out * sizeof(real))) && (c->dh = tg_alloc(wide)) &&
          (c->dh2 = tg_alloc(nh)) && (c->dP = tg_alloc(nh)) && (c->dQ = tg_alloc(nh)) && (c->dR = tg_alloc(nh)) &&
          (c->dz = tg_alloc((size_t)ne * maxh * sizeof(real)));
    if (!ok) { gnn_cache_free(c); return -1; }
    c->n = c->cap_n = n; c->ne = c->cap_e = ne;
    return 0;
}

/* Y[n,out] = X[n,in] W[in,out] (+ b) */
static void matmul(real *restrict Y, const real *restrict X, const real *restrict W, const real *restrict b, int n, int in, int out, int threads) {
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (int i = 0; i < n; i++) {
        real *restrict y = Y + (size_t)i * out;
        for (int o = 0; o < out; o++) y[o] = b ? b[o] : 0;
        for (int k = 0; k < in; k++) {
            real x = X[(size_t)i * in + k];
            const real *restrict w = W + (size_t)k * out;
            for (int o = 0; o < out; o++) y[o] += x * w[o];
        }
    }
}
/* dW[in,out] += X^T dY: each thread owns a block of rows of dW (deterministic) and streams
 * X and dY row by row, so its block of dW stays in L1 */
static void matmul_dw(real *restrict dW, const real *restrict X, const real *restrict dY, int n, int in, int out, int threads) {
    #pragma omp parallel num_threads(threads)
    {
        int t = omp_get_thread_num(), nt = omp_get_num_threads();
        int k0 = (int)((long)in * t / nt), k1 = (int)((long)in * (t + 1) / nt);
        for (int i = 0; i < n; i++) {
            const real *restrict x = X + (size_t)i * in, *restrict dy = dY + (size_t)i * out;
            for (int k = k0; k < k1; k++) {
                real xv = x[k];
                real *restrict dw = dW + (size_t)k * out;
                for (int o = 0; o < out; o++) dw[o] += xv * dy[o];
            }
        }
    }
}
/* dX[n,in] (+)= dY[n,out] W^T */
static void matmul_dx(real *restrict dX, const real *restrict dY, const real *restrict W, int n, int in, int out, int add, int threads) {
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (int i = 0; i < n; i++) {
        real *dx = dX + (size_t)i * in;
        const real *dy = dY + (size_t)i * out;
        for (int k = 0; k < in; k++) {
            const real *w = W + (size_t)k * out;
            real s = 0;
            #pragma omp simd reduction(+ : s)
            for (int o = 0; o < out; o++) s += dy[o] * w[o];
            dx[k] = add ? dx[k] + s : s;
        }
    }
}
static void colsum(real *db, const real *dY, int n, int out, int threads) {
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (int o = 0; o < out; o++) {
        real s = 0;
        for (int i = 0; i < n; i++) s += dY[(size_t)i * out + o];
        db[o] += s;
    }
}

/* LeakyReLU 0.2 and its slope without a branch (so the edge loops vectorize):
 * 0.6 z + 0.4 |z| and 0.6 + 0.4 sign(z) */
#ifdef TG_DOUBLE
#define R_FABS fabs
#define R_COPYSIGN copysign
#define R_TANH tanh
#define R_EXPF exp
#else
#define R_FABS fabsf
#define R_COPYSIGN copysignf
#define R_TANH tanhf
#define R_EXPF expf
#endif
static inline real lrelu(real z) { return (real)0.6 * z + (real)0.4 * R_FABS(z); }
static inline real lrelu_d(real z) { return (real)0.6 + R_COPYSIGN((real)0.4, z); }

/* z_e = P_i + Q_j + We e + bz */
static inline void edge_z(real *restrict z, const real *restrict Pi, const real *restrict Qj, const real *restrict We,
                          const real *restrict bz, const real *restrict ee, int de, int H) {
    for (int b = 0; b < H; b++) z[b] = Pi[b] + Qj[b] + bz[b];
    for (int d = 0; d < de; d++) {
        real x = ee[d];
        const real *w = We + (size_t)d * H;
        for (int b = 0; b < H; b++) z[b] += x * w[b];
    }
}

int gnn_forward(const Gnn *g, const GnnGraph *gg, const real *x, const real *e, GnnCache *c, int threads) {
    const GnnShape *s = &g->s;
    int n = gg->n, ne = gg->off[n], H = s->hidden, de = s->d_edge;
    if (H > 1024) return tg_err("GNN: hidden width %d > 1024", H);
    if (threads < 1) threads = 1;
    for (int l = 0; l < GNN_LAYERS; l++) if (s->heads[l] > 64) return tg_err("GNN: %d heads > 64", s->heads[l]);
    if (cache_fit(c, s, n, ne) < 0) return -1;
    c->h[0] = (real *)x;
    const real *P = g->param;
    for (int l = 0; l < GNN_LAYERS; l++) {
        int fin = l == 0 ? s->d_in : H, nh = s->heads[l], F = H / nh;
        const real *hin = c->h[l];
        matmul(c->P[l], hin, P + s->Wi[l], NULL, n, fin, H, threads);
        matmul(c->Q[l], hin, P + s->Wj[l], NULL, n, fin, H, threads);
        matmul(c->R[l], hin, P + s->V[l], P + s->bv[l], n, fin, H, threads);
        const real *We = P + s->We[l], *bz = P + s->bz[l], *a = P + s->a[l];
        real *al = c->alpha[l], *hout = c->h[l + 1];
        #pragma omp parallel for num_threads(threads) schedule(dynamic, 64)
        for (int i = 0; i < n; i++) {
            real z[1024], mx[64], pre[1024];
            int e0 = gg->off[i], e1 = gg->off[i + 1];
            for (int k = e0; k < e1; k++) {
                edge_z(z, c->P[l] + (size_t)i * H, c->Q[l] + (size_t)gg->adj[k] * H, We, bz, e + (size_t)k * de, de, H);
                for (int h = 0; h < nh; h++) {
                    real sc = 0;
                    #pragma omp simd reduction(+ : sc)
                    for (int f = 0; f < F; f++) sc += a[h * F + f] * lrelu(z[h * F + f]);
                    al[(size_t)k * nh + h] = sc;
                }
            }
            for (int h = 0; h < nh; h++) {   /* softmax over the row, max-subtracted */
                mx[h] = -INFINITY;
                for (int k = e0; k < e1; k++) if (al[(size_t)k * nh + h] > mx[h]) mx[h] = al[(size_t)k * nh + h];
                real sum = 0;
                for (int k = e0; k < e1; k++) { real v = R_EXPF(al[(size_t)k * nh + h] - mx[h]); al[(size_t)k * nh + h] = v; sum += v; }
                for (int k = e0; k < e1; k++) al[(size_t)k * nh + h] /= sum;
            }
            for (int b = 0; b < H; b++) pre[b] = 0;
            for (int k = e0; k < e1; k++) {
                const real *Rj = c->R[l] + (size_t)gg->adj[k] * H;
                for (int h = 0; h < nh; h++) {
                    real w = al[(size_t)k * nh + h];
                    for (int f = h * F; f < (h + 1) * F; f++) pre[f] += w * Rj[f];
                }
            }
            for (int b = 0; b < H; b++) hout[(size_t)i * H + b] = R_TANH(pre[b]);
        }
    }
    /* head */
    matmul(c->t1, c->h[GNN_LAYERS], P + s->M1, P + s->c1, n, H, H, threads);
    for (size_t i = 0; i < (size_t)n * H; i++) c->t1[i] = R_TANH(c->t1[i]);
    matmul(c->out, c->t1, P + s->M2, P + s->c2, n, H, s->d_out, threads);
    return 0;
}

int gnn_backward(Gnn *g, const GnnGraph *gg, const real *x, const real *e, GnnCache *c, const real *dout,
                 real *dx, real *de_out, int threads) {
    const GnnShape *s = &g->s;
    int n = gg->n, ne = gg->off[n], H = s->hidden, de = s->d_edge;
    if (n != c->n || ne != c->ne) return tg_err("GNN backward: the cache is of another graph");
    const real *P = g->param;
    real *G = g->grad;
    if (threads < 1) threads = 1;
    /* head: out = M2 t1 + c2, t1 = tanh(M1 h3 + c1) */
    colsum(G + s->c2, dout, n, s->d_out, threads);
    matmul_dw(G + s->M2, c->t1, dout, n, H, s->d_out, threads);
    matmul_dx(c->dh2, dout, P + s->M2, n, H, s->d_out, 0, threads);
    for (size_t i = 0; i < (size_t)n * H; i++) c->dh2[i] *= 1 - c->t1[i] * c->t1[i];
    colsum(G + s->c1, c->dh2, n, H, threads);
    matmul_dw(G + s->M1, c->h[GNN_LAYERS], c->dh2, n, H, H, threads);
    matmul_dx(c->dh, c->dh2, P + s->M1, n, H, H, 0, threads);    /* dh = dL/dh3 */
    /* the attention vector's and edge weights' gradients are summed per block of
     * GNN_SUM_BLOCK nodes, then over the blocks in their order: the same bits at any
     * thread count */
    enum { GNN_SUM_BLOCK = 64 };
    int nblk = (n + GNN_SUM_BLOCK - 1) / GNN_SUM_BLOCK;
    size_t pw = H + (size_t)de * H;
    real *part = tg_alloc(((size_t)nblk + 1) * pw * sizeof(real));
    if (!part) return -1;
    for (int l = GNN_LAYERS - 1; l >= 0; l--) {
        int fin = l == 0 ? s->d_in : H, nh = s->heads[l], F = H / nh;
        const real *hin = c->h[l], *hout = c->h[l + 1], *al = c->alpha[l];
        const real *We = P + s->We[l], *bz = P + s->bz[l], *a = P + s->a[l];
        real *dpre = c->dh2, *ds = c->dz;   /* ds: [ne, nh] */
        for (size_t i = 0; i < (size_t)n * H; i++) dpre[i] = c->dh[i] * (1 - hout[i] * hout[i]);
        colsum(G + s->bv[l], dpre, n, H, threads);
        memset(part, 0, (size_t)nblk * pw * sizeof(real));
        /* pass 1, per node i (its own row): dalpha, softmax backward -> ds, dz -> dP_i, de, da, dWe */
        #pragma omp parallel for num_threads(threads) schedule(static)
        for (int blk = 0; blk < nblk; blk++) {
            real *da = part + (size_t)blk * pw, *dWe = da + H;
            int i0 = blk * GNN_SUM_BLOCK, i1 = i0 + GNN_SUM_BLOCK < n ? i0 + GNN_SUM_BLOCK : n;
            for (int i = i0; i < i1; i++) {
                real z[1024], dot[64];
                int e0 = gg->off[i], e1 = gg->off[i + 1];
                const real *dp = dpre + (size_t)i * H;
                for (int h = 0; h < nh; h++) dot[h] = 0;
                for (int k = e0; k < e1; k++) {
                    const real *Rj = c->R[l] + (size_t)gg->adj[k] * H;
                    for (int h = 0; h < nh; h++) {
                        real d = 0;
                        #pragma omp simd reduction(+ : d)
                        for (int f = 0; f < F; f++) d += dp[h * F + f] * Rj[h * F + f];
                        ds[(size_t)k * nh + h] = d;           /* dL/dalpha for now */
                        dot[h] += al[(size_t)k * nh + h] * d;
                    }
                }
                real *dPi = c->dP + (size_t)i * H;
                for (int b = 0; b < H; b++) dPi[b] = 0;
                for (int k = e0; k < e1; k++) {
                    for (int h = 0; h < nh; h++) ds[(size_t)k * nh + h] = al[(size_t)k * nh + h] * (ds[(size_t)k * nh + h] - dot[h]);
                    edge_z(z, c->P[l] + (size_t)i * H, c->Q[l] + (size_t)gg->adj[k] * H, We, bz, e + (size_t)k * de, de, H);
                    const real *ee = e + (size_t)k * de;
                    for (int h = 0; h < nh; h++) {
                        real sh = ds[(size_t)k * nh + h];
                        for (int b = h * F; b < (h + 1) * F; b++) {
                            real zb = z[b];
                            da[b] += sh * lrelu(zb);
                            z[b] = sh * a[b] * lrelu_d(zb);   /* z <- dz */
                            dPi[b] += z[b];
                        }
                    }
                    for (int d = 0; d < de; d++) {
                        real acc = 0;
                        #pragma omp simd reduction(+ : acc)
                        for (int b = 0; b < H; b++) { dWe[(size_t)d * H + b] += ee[d] * z[b]; acc += z[b] * We[(size_t)d * H + b]; }
                        if (de_out) de_out[(size_t)k * de + d] = (l == GNN_LAYERS - 1 ? 0 : de_out[(size_t)k * de + d]) + acc;
                    }
                }
            }
        }
        for (int blk = 0; blk < nblk; blk++) {   /* the blocks' sums, in block order */
            const real *da = part + (size_t)blk * pw;
            for (int b = 0; b < H; b++) G[s->a[l] + b] += da[b];
            for (int b = 0; b < de * H; b++) G[s->We[l] + b] += da[H + b];
        }
        /* pass 2, per node j: the terms of the edges i -> j, gathered through the reverse edges */
        #pragma omp parallel for num_threads(threads) schedule(static)
        for (int j = 0; j < n; j++) {
            real z[1024];
            real *dQj = c->dQ + (size_t)j * H, *dRj = c->dR + (size_t)j * H;
            for (int b = 0; b < H; b++) dQj[b] = dRj[b] = 0;
            for (int k = gg->off[j]; k < gg->off[j + 1]; k++) {
                int i = gg->adj[k], r = gg->rev[k];   /* r: the edge i -> j in row i */
                edge_z(z, c->P[l] + (size_t)i * H, c->Q[l] + (size_t)j * H, We, bz, e + (size_t)r * de, de, H);
                const real *dp = dpre + (size_t)i * H;
                for (int h = 0; h < nh; h++) {
                    real sh = ds[(size_t)r * nh + h], w = al[(size_t)r * nh + h];
                    for (int b = h * F; b < (h + 1) * F; b++) {
                        dQj[b] += sh * a[b] * lrelu_d(z[b]);
                        dRj[b] += w * dp[b];
                    }
                }
            }
        }
        colsum(G + s->bz[l], c->dP, n, H, threads);
        matmul_dw(G + s->Wi[l], hin, c->dP, n, fin, H, threads);
        matmul_dw(G + s->Wj[l], hin, c->dQ, n, fin, H, threads);
        matmul_dw(G + s->V[l], hin, c->dR, n, fin, H, threads);
        real *dnext = l == 0 ? dx : c->dh;
        if (dnext) {
            matmul_dx(dnext, c->dP, P + s->Wi[l], n, fin, H, 0, threads);
            matmul_dx(dnext, c->dQ, P + s->Wj[l], n, fin, H, 1, threads);
            matmul_dx(dnext, c->dR, P + s->V[l], n, fin, H, 1, threads);
        }
    }
    tg_free(part);
    return 0;
}

void gnn_adam(Gnn *g, double lr, int threads) {
    g->step++;
    double bc1 = 1 - pow(0.9, (double)g->step), bc2 = 1 - pow(0.999, (double)g->step);
    real *p = g->param, *gr = g->grad, *m = g->m, *v = g->v;
    #pragma omp parallel for num_threads(threads) schedule(static)
    for (size_t i = 0; i < g->s.n_params; i++) {
        m[i] = (real)0.9 * m[i] + (real)0.1 * gr[i];
        v[i] = (real)0.999 * v[i] + (real)0.001 * gr[i] * gr[i];
        p[i] -= (real)(lr / bc1) * m[i] / ((real)sqrt((double)v[i] / bc2) + (real)1e-8);
    }
}
