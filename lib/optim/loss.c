/* loss.c - L1 and SSIM forward and backward (see loss.h).
 *
 * SSIM map s = (2 m1 m2 + C1)(2 s12 + C2) / ((m1^2 + m2^2 + C1)(s11 + s22 + C2)) with
 * m = G*x, s11 = G*x^2 - m1^2, s12 = G*xy - m1 m2. With a = ds/dm1 - 2 m1 ds/ds11 - m2 ds/ds12,
 * dmean(s)/dx = [G*a + 2x G*(ds/ds11) + y G*(ds/ds12)] / N, G self-adjoint (symmetric window,
 * zero padding). */
#include "loss.h"
#include "render.h"
#include <math.h>
#include <omp.h>
#include <string.h>

int loss_init(LossCtx *l, int w, int h, int threads) {
    memset(l, 0, sizeof *l);
    l->w = w; l->h = h; l->threads = threads;
    double sum = 0, g[SSIM_WIN];
    for (int i = 0; i < SSIM_WIN; i++) {
        double x = i - SSIM_WIN / 2;
        g[i] = exp(-x * x / (2 * 1.5 * 1.5));
        sum += g[i];
    }
    for (int i = 0; i < SSIM_WIN; i++) l->win[i] = (real)(g[i] / sum);
    size_t n = (size_t)3 * w * h * sizeof(real);
    real **bufs[] = {&l->mu2, &l->e22, &l->tmp, &l->da, &l->db, &l->dc};
    for (size_t i = 0; i < sizeof bufs / sizeof *bufs; i++)
        if (!(*bufs[i] = tg_alloc(n))) { loss_free(l); return -1; }
    if (!(l->rowsum = tg_alloc((size_t)3 * (h > 0 ? h : 1) * sizeof(double)))) { loss_free(l); return -1; }
    l->wcap = w;
    size_t per = ((size_t)SSIM_FIELDS * (2 * SSIM_BAND + SSIM_WIN - 1) + 2) * (size_t)(w + 16);
    if (!(l->band = tg_alloc(per * sizeof(real) * (size_t)(threads > 0 ? threads : 1)))) { loss_free(l); return -1; }
    return 0;
}
void loss_free(LossCtx *l) {
    tg_free(l->mu2); tg_free(l->e22); tg_free(l->tmp); tg_free(l->da); tg_free(l->db); tg_free(l->dc);
    tg_free(l->band); tg_free(l->rowsum);
    memset(l, 0, sizeof *l);
}

/* separable blur; the horizontal pass goes to l->tmp, so `out` may be any other buffer */
void ssim_blur(const LossCtx *l, const real *in, real *out, int nch) {
    const int W = l->w, H = l->h, R = SSIM_WIN / 2;
    const real *g = l->win;
    real *hb = l->tmp;   /* horizontal result, [nch,h,w] */
#pragma omp parallel num_threads(l->threads)
    {
#pragma omp for schedule(static)
        for (int row = 0; row < nch * H; row++) {
            const real *src = in + (size_t)row * W;
            real *dst = hb + (size_t)row * W;
            for (int x = 0; x < W; x++) dst[x] = 0;
            for (int k = 0; k < SSIM_WIN; k++) {      /* x + k - R must lie in [0, W) */
                int x0 = R - k > 0 ? R - k : 0, x1 = W + R - k < W ? W + R - k : W;
                real gk = g[k];
                const real *sk = src + k - R;
                for (int x = x0; x < x1; x++) dst[x] += gk * sk[x];
            }
        }
#pragma omp for schedule(static)
        for (int row = 0; row < nch * H; row++) {
            int c = row / H, y = row % H;
            real *dst = out + (size_t)row * W;
            for (int x = 0; x < W; x++) dst[x] = 0;
            for (int k = 0; k < SSIM_WIN; k++) {
                int yy = y + k - R;
                if (yy < 0 || yy >= H) continue;
                const real *src = hb + ((size_t)c * H + yy) * W;
                real gk = g[k];
                for (int x = 0; x < W; x++) dst[x] += gk * src[x];
            }
        }
    }
}

/* The banded blur's two passes, with the sums kept in registers: each output vector adds
 * its 11 taps in order k = 0..10, the order of the plain blur's passes over the row (which
 * keeps the results bit-equal to ssim_blur, `unit loss`). */
typedef real vr __attribute__((vector_size(32)));
#define VL ((int)(32 / sizeof(real)))
static inline vr ldu(const real *p) { vr v; memcpy(&v, p, sizeof v); return v; }
static inline void stu(real *p, vr v) { memcpy(p, &v, sizeof v); }

/* one output row of the vertical blur from the taps' rows rows[k0..k1) */
static inline __attribute__((always_inline)) void vblur_row_k(const real *g, const real *const *rows, int k0, int k1, real *dst, int W) {
    int x = 0;
    /* four output vectors at a time: four independent chains of FMAs (one chain alone waits
     * on the FMA latency at every tap) */
    for (; x + 4 * VL <= W; x += 4 * VL) {
        vr a0 = {0}, a1 = {0}, a2 = {0}, a3 = {0};
#pragma GCC unroll 11
        for (int k = k0; k < k1; k++) {
            const real *r = rows[k] + x;
            real gk = g[k];
            a0 += gk * ldu(r); a1 += gk * ldu(r + VL); a2 += gk * ldu(r + 2 * VL); a3 += gk * ldu(r + 3 * VL);
        }
        stu(dst + x, a0); stu(dst + x + VL, a1); stu(dst + x + 2 * VL, a2); stu(dst + x + 3 * VL, a3);
    }
    for (; x + VL <= W; x += VL) {
        vr acc = {0};
#pragma GCC unroll 11
        for (int k = k0; k < k1; k++) acc += g[k] * ldu(rows[k] + x);
        stu(dst + x, acc);
    }
    for (; x < W; x++) {
        real acc = 0;
        for (int k = k0; k < k1; k++) acc += g[k] * rows[k][x];
        dst[x] = acc;
    }
}
/* all taps (every row but the first and last R): the tap loops unrolled, with the taps'
 * weights and row pointers held across the row; the same sums in the same order */
static inline void vblur_row(const real *g, const real *const *rows, int k0, int k1, real *dst, int W) {
    if (k0 == 0 && k1 == SSIM_WIN) vblur_row_k(g, rows, 0, SSIM_WIN, dst, W);
    else vblur_row_k(g, rows, k0, k1, dst, W);
}
/* one row of the horizontal blur: dst[x] = sum_k g[k] pad[x + k], pad = the source row with
 * R zeros on each side (zero padding): the vertical blur's sum over the taps' shifted rows */
static inline void hblur_row(const real *g, const real *pad, real *dst, int W) {
    const real *rows[SSIM_WIN];
    for (int k = 0; k < SSIM_WIN; k++) rows[k] = pad + k;
    vblur_row(g, rows, 0, SSIM_WIN, dst, W);
}

/* What a band's output goes to: band(ctx, c, y0, y1, vb, ws, row) gets the blurred rows
 * [y0, y1) of channel c, field f's row y at vb[f] + (y - y0) ws, and a free scratch row of
 * the width; called once per band, from the thread that blurred it. */
typedef void (*BandFn)(void *ctx, int c, int y0, int y1, real *const vb[], size_t ws, real *row);

static void blur_bands(const LossCtx *l, int nf, const real *const a[], const real *const b[], BandFn band, void *ctx) {
    const int W = l->w, H = l->h, R = SSIM_WIN / 2, HR = SSIM_BAND + SSIM_WIN - 1;
    const int nband = (H + SSIM_BAND - 1) / SSIM_BAND;
    const real *g = l->win;
    const size_t ws = (size_t)l->wcap + 16, per = ((size_t)SSIM_FIELDS * (2 * SSIM_BAND + SSIM_WIN - 1) + 2) * ws;
#pragma omp parallel num_threads(l->threads)
    {
        real *hb = l->band + per * (size_t)omp_get_thread_num();   /* [nf][HR][ws] */
        real *vbase = hb + (size_t)SSIM_FIELDS * HR * ws;             /* [nf][SSIM_BAND][ws] */
        real *pad = vbase + (size_t)SSIM_FIELDS * SSIM_BAND * ws;     /* one padded source row */
        real *row = pad + ws;                                         /* the band's scratch row */
        real *vb[SSIM_FIELDS];
        for (int f = 0; f < SSIM_FIELDS; f++) vb[f] = vbase + (size_t)f * SSIM_BAND * ws;
        for (int i = 0; i < R; i++) pad[i] = pad[R + W + i] = 0;
#pragma omp for schedule(dynamic, 1)   /* a band's output is its own: any thread may take it */
        for (int item = 0; item < 3 * nband; item++) {
            int c = item / nband, y0 = (item % nband) * SSIM_BAND;
            int y1 = y0 + SSIM_BAND < H ? y0 + SSIM_BAND : H;
            int h0 = y0 - R > 0 ? y0 - R : 0, h1 = y1 + R < H ? y1 + R : H;   /* rows [h0, h1) */
            for (int f = 0; f < nf; f++)
                for (int yy = h0; yy < h1; yy++) {
                    size_t o = ((size_t)c * H + yy) * W;
                    const real *src = a[f] + o;
                    if (b[f]) {
                        const real *sb = b[f] + o;
                        for (int x = 0; x < W; x++) pad[R + x] = src[x] * sb[x];
                    } else {
                        memcpy(pad + R, src, W * sizeof(real));
                    }
                    hblur_row(g, pad, hb + ((size_t)f * HR + (yy - h0)) * ws, W);
                }
            for (int f = 0; f < nf; f++)
                for (int y = y0; y < y1; y++) {
                    const real *rows[SSIM_WIN];
                    int k0 = R - y > 0 ? R - y : 0, k1 = H + R - y < SSIM_WIN ? H + R - y : SSIM_WIN;
                    for (int k = k0; k < k1; k++) rows[k] = hb + ((size_t)f * HR + (y + k - R - h0)) * ws;
                    vblur_row(g, rows, k0, k1, vb[f] + (size_t)(y - y0) * ws, W);
                }
            band(ctx, c, y0, y1, vb, ws, row);
        }
    }
}

typedef struct { const LossCtx *l; int nf; real *const *out; } CopyBand;
static void copy_band(void *ctx, int c, int y0, int y1, real *const vb[], size_t ws, real *row) {
    const CopyBand *k = ctx;
    int W = k->l->w, H = k->l->h;
    for (int f = 0; f < k->nf; f++)
        for (int y = y0; y < y1; y++) memcpy(k->out[f] + ((size_t)c * H + y) * W, vb[f] + (size_t)(y - y0) * ws, W * sizeof(real));
}
void ssim_blur_fields(const LossCtx *l, int nf, const real *const a[], const real *const b[], real *const out[]) {
    CopyBand k = {l, nf, out};
    blur_bands(l, nf, a, b, copy_band, &k);
}

void ssim_target_stats(LossCtx *l, const real *gt, real *mu2, real *e22) {
    const real *a[2] = {gt, gt}, *b[2] = {NULL, gt};
    real *out[2] = {mu2, e22};
    ssim_blur_fields(l, 2, a, b, out);
}

/* sum of v[0..n) in double: four interleaved partial sums (independent add chains), fixed order */
static double sum4(const real *v, int n) {
    double s[4] = {0, 0, 0, 0};
    int i = 0;
    for (; i + 4 <= n; i += 4) for (int k = 0; k < 4; k++) s[k] += v[i + k];
    for (; i < n; i++) s[0] += v[i];
    return (s[0] + s[1]) + (s[2] + s[3]);
}
/* one row of the SSIM map s and of its derivatives (a function of its own, with restrict
 * pointers, so it vectorizes) */
static void ssim_map_row(int w, const real *restrict M1, const real *restrict M2, const real *restrict E11,
                         const real *restrict E22, const real *restrict E12, real sc,
                         real *restrict SM, real *restrict DA, real *restrict DB, real *restrict DC) {
    const real C1 = (real)(0.01 * 0.01), C2 = (real)(0.03 * 0.03);
    for (int i = 0; i < w; i++) {
        real m1 = M1[i], m2 = M2[i];
        real s11 = E11[i] - m1 * m1, s22 = E22[i] - m2 * m2, s12 = E12[i] - m1 * m2;
        real A1 = 2 * m1 * m2 + C1, A2 = 2 * s12 + C2;
        real B1 = m1 * m1 + m2 * m2 + C1, B2 = s11 + s22 + C2;
        real s = (A1 * A2) / (B1 * B2);
        SM[i] = s;
        real d_m1 = (2 * m2 * A2) / (B1 * B2) - s * 2 * m1 / B1;
        real d_s11 = -s / B2;
        real d_s12 = 2 * A1 / (B1 * B2);
        DA[i] = (d_m1 - 2 * m1 * d_s11 - m2 * d_s12) * sc;
        DB[i] = d_s11 * sc;
        DC[i] = d_s12 * sc;
    }
}

/* the SSIM map of a band's rows (mu1, e11, e12 blurred, in vb) and its derivatives da, db,
 * dc; each row's sum of the map into rowsum */
typedef struct { const LossCtx *l; const real *mu2, *e22; real sc; double *rowsum; } MapBand;
static void map_band(void *ctx, int c, int y0, int y1, real *const vb[], size_t ws, real *row) {
    const MapBand *k = ctx;
    const LossCtx *l = k->l;
    for (int y = y0; y < y1; y++) {
        size_t o = ((size_t)c * l->h + y) * l->w, v = (size_t)(y - y0) * ws;
        ssim_map_row(l->w, vb[0] + v, k->mu2 + o, vb[1] + v, k->e22 + o, vb[2] + v, k->sc, row, l->da + o, l->db + o, l->dc + o);
        k->rowsum[(size_t)c * l->h + y] = sum4(row, l->w);
    }
}
/* dSSIM/dx from the blurred derivatives of a band's rows: G*a + 2x G*b + y G*c */
typedef struct { const LossCtx *l; const real *x, *y; real *d; } GradBand;
static void grad_band(void *ctx, int c, int y0, int y1, real *const vb[], size_t ws, real *row) {
    const GradBand *k = ctx;
    int W = k->l->w;
    for (int yy = y0; yy < y1; yy++) {
        size_t o = ((size_t)c * k->l->h + yy) * W, v = (size_t)(yy - y0) * ws;
        const real *ga = vb[0] + v, *gb = vb[1] + v, *gc = vb[2] + v, *x = k->x + o, *y = k->y + o;
        real *d = k->d + o;
        for (int i = 0; i < W; i++) d[i] += ga[i] + 2 * x[i] * gb[i] + y[i] * gc[i];
    }
}

double ssim_forward_backward(LossCtx *l, const real *x, const real *y, const real *gt_mu,
                             const real *gt_e2, real *d_img, real scale) {
    const size_t n = (size_t)3 * l->w * l->h;
    const real *mu2 = gt_mu, *e22 = gt_e2;
    if (!mu2 || !e22) { ssim_target_stats(l, y, l->mu2, l->e22); mu2 = l->mu2; e22 = l->e22; }
    /* the blurs of x, x^2, xy, and per band the map and its derivatives (the blurred
     * fields stay in the band's cache); the map's row sums are added in row order, so the
     * value does not depend on the thread count */
    double *rowsum = l->rowsum;
    {
        const real *a[3] = {x, x, x}, *b[3] = {NULL, x, y};
        MapBand k = {l, mu2, e22, scale * (real)(1.0 / (double)n), rowsum};
        blur_bands(l, 3, a, b, map_band, &k);
    }
    double total = 0;
    for (int r = 0; r < 3 * l->h; r++) total += rowsum[r];
    if (d_img) {
        const real *a[3] = {l->da, l->db, l->dc}, *b[3] = {NULL, NULL, NULL};
        GradBand k = {l, x, y, d_img};
        blur_bands(l, 3, a, b, grad_band, &k);
    }
    return total / (double)n;
}

/* in chunks of L1_CHUNK elements, each summed alone and then in chunk order: the same
 * value for every thread count */
#define L1_CHUNK 4096
/* one chunk: |x - y| into ad, and the gradient sign(x - y) g into d (assign) or added to it */
static void l1_run(int n, const real *restrict x, const real *restrict y, real *restrict ad, real *restrict d, real g, int assign) {
    for (int i = 0; i < n; i++) {
        real e = x[i] - y[i];
        ad[i] = e < 0 ? -e : e;
        real gi = e > 0 ? g : e < 0 ? -g : 0;
        if (d) d[i] = assign ? gi : d[i] + gi;
    }
}
/* assign = 1: writes d_img instead of adding to it */
static double l1_chunked(int n, const real *x, const real *y, real *d_img, real scale, int threads, int assign) {
    real g = scale / (real)n;
    int nc = (n + L1_CHUNK - 1) / L1_CHUNK;
    double part[nc > 0 ? nc : 1];
#pragma omp parallel num_threads(threads > 0 ? threads : 1)
    {
        real ad[L1_CHUNK];
#pragma omp for schedule(dynamic, 4)
        for (int c = 0; c < nc; c++) {
            int i0 = c * L1_CHUNK, m = (c + 1) * L1_CHUNK < n ? L1_CHUNK : n - i0;
            l1_run(m, x + i0, y + i0, ad, d_img ? d_img + i0 : NULL, g, assign);
            part[c] = sum4(ad, m);
        }
    }
    double s = 0;
    for (int c = 0; c < nc; c++) s += part[c];
    return s / n;
}
double l1_forward_backward(int n, const real *x, const real *y, real *d_img, real scale) {
    return l1_chunked(n, x, y, d_img, scale, 1, 0);
}

double photometric_loss(LossCtx *l, const real *img, const real *gt, const real *gt_mu,
                        const real *gt_e2, real lambda, real *d_img, double *l1, double *ssim) {
    int n = 3 * l->w * l->h;
    double a = l1_chunked(n, img, gt, d_img, 1 - lambda, l->threads, 1);
    double b = ssim_forward_backward(l, img, gt, gt_mu, gt_e2, d_img, -lambda);
    if (l1) *l1 = a;
    if (ssim) *ssim = b;
    return (1 - lambda) * a + lambda * (1 - b);
}

double depth_l1_forward_backward(size_t npix, const real *D, const real *A, const real *t, real lambda, real *dD, real *dA) {
    size_t m = 0;
    for (size_t p = 0; p < npix; p++) m += t[p] > 0;
    double sum = 0, k = m ? (double)lambda / (double)m : 0;
    for (size_t p = 0; p < npix; p++) {
        if (!(t[p] > 0)) continue;
        double x = (double)D[p] - (double)A[p] * t[p];
        sum += fabs(x) / t[p];
        double g = x > 0 ? k / t[p] : x < 0 ? -k / t[p] : 0;   /* dL/dx, x = D - A t */
        if (dD) { dD[p] += (real)g; dA[p] -= (real)(g * t[p]); }
    }
    return k * sum;
}

double spread_forward_backward(size_t npix, const real *D, const real *A, const real *S, real lambda, real *dD, real *dA,
                               real *dS) {
    double sum = 0, k = npix ? (double)lambda / (double)npix : 0;
    for (size_t p = 0; p < npix; p++) {
        double a = A[p], d = D[p], s = S[p];
        if (!(a > 0 && d > 0)) continue;
        double r = a / d, sr = s * r;   /* f = s r^2 - a = a cv^2 */
        sum += sr * r - a;
        if (dD) {
            dS[p] += (real)(k * r * r);
            dA[p] += (real)(k * (2 * sr / d - 1));
            dD[p] -= (real)(k * 2 * sr * r / d);
        }
    }
    return k * sum;
}

double warp_l1_forward_backward(int w, int h, const real *V, const real *D, const real *A, const real *gt, double fxb,
                                real lambda, real *dV, real *dD, real *dA) {
    const size_t np = (size_t)w * h;
    size_t m = 0;
    /* the sample position of pixel p, or -1 where it does not count */
#define WARP_XS(p, x, z) ((z) = A[p] >= (real)0.5 ? (double)D[p] / A[p] : 0, \
                          (z) > 0 && (x) - fxb / (z) >= 0 && (x) - fxb / (z) <= w - 1 ? (x) - fxb / (z) : -1)
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t p = (size_t)y * w + x;
            double z, xs = WARP_XS(p, x, z);
            m += xs >= 0;
        }
    if (dV) memset(dV, 0, 3 * np * sizeof(real));
    if (!m) return 0;
    const double k = (double)lambda / (3.0 * (double)m);
    double sum = 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t p = (size_t)y * w + x;
            double z, xs = WARP_XS(p, x, z);
            if (xs < 0) continue;
            int x0 = (int)xs, x1 = x0 + 1 < w ? x0 + 1 : x0;
            double f = xs - x0, dxs = 0;
            size_t q0 = (size_t)y * w + x0, q1 = (size_t)y * w + x1;
            for (int c = 0; c < 3; c++) {
                const real *Vc = V + c * np;
                double v = (1 - f) * Vc[q0] + f * Vc[q1], d = v - gt[c * np + p];
                sum += fabs(d);
                double s = d > 0 ? k : d < 0 ? -k : 0;
                if (dV) { dV[c * np + q0] += (real)(s * (1 - f)); dV[c * np + q1] += (real)(s * f); }
                dxs += s * ((double)Vc[q1] - Vc[q0]);
            }
            if (dD) {   /* xs = x - fxb / z, z = D / A: dxs/dz = fxb / z^2 */
                double dz = dxs * fxb / (z * z);
                dD[p] += (real)(dz / A[p]);
                dA[p] -= (real)(dz * z / A[p]);
            }
        }
#undef WARP_XS
    return k * sum;
}

/* view o's colour at (u, v) inside its pixel centres, and its derivatives in u and v */
static void mv_sample(const MvView *o, double u, double v, double col[3], double du[3], double dv[3]) {
    int x0 = (int)u, y0 = (int)v, x1 = x0 + 1 < o->w ? x0 + 1 : x0, y1 = y0 + 1 < o->h ? y0 + 1 : y0;
    double fx = u - x0, fy = v - y0;
    const size_t np = (size_t)o->w * o->h, q00 = (size_t)y0 * o->w + x0, q01 = (size_t)y0 * o->w + x1,
                 q10 = (size_t)y1 * o->w + x0, q11 = (size_t)y1 * o->w + x1;
    for (int c = 0; c < 3; c++) {
        const real *I = o->rgb + c * np;
        double a = I[q00], b = I[q01], e = I[q10], f = I[q11];
        double top = a + fx * (b - a), bot = e + fx * (f - e);
        col[c] = top + fy * (bot - top);
        du[c] = (1 - fy) * (b - a) + fy * (f - e);
        dv[c] = bot - top;
    }
}

/* pixel p = (x, y) at depth z in view o: its colour residual r_o and dr_o/dz; 0 if o does
 * not see it */
static int mv_residual(const MvView *o, const double ray[3], double z, const real *gt, size_t np, size_t p,
                       double *r, double *drdz) {
    double a[3], X[3];
    for (int k = 0; k < 3; k++) {
        a[k] = o->M[3 * k] * ray[0] + o->M[3 * k + 1] * ray[1] + o->M[3 * k + 2] * ray[2];
        X[k] = z * a[k] + o->c[k];
    }
    if (!(X[2] > 0.2)) return 0;
    double u = o->fx * X[0] / X[2] + o->cx - 0.5, v = o->fy * X[1] / X[2] + o->cy - 0.5;
    if (!(u >= 0 && u <= o->w - 1 && v >= 0 && v <= o->h - 1)) return 0;
    double col[3], du[3], dv[3];
    mv_sample(o, u, v, col, du, dv);
    /* du/dz = fx (a_x X_z - X_x a_z) / X_z^2, the same for v */
    double dudz = o->fx * (a[0] * X[2] - X[0] * a[2]) / (X[2] * X[2]);
    double dvdz = o->fy * (a[1] * X[2] - X[1] * a[2]) / (X[2] * X[2]);
    double s = 0, ds = 0;
    for (int c = 0; c < 3; c++) {
        double d = col[c] - gt[c * np + p], sg = d > 0 ? 1 : d < 0 ? -1 : 0;
        s += fabs(d);
        ds += sg * (du[c] * dudz + dv[c] * dvdz);
    }
    *r = s / 3;
    *drdz = ds / 3;
    return 1;
}

double mv_l1_forward_backward(int w, int h, const real *D, const real *A, const real *gt, double fx, double fy,
                              double cx, double cy, const MvView *v, int nv, real tau, real lambda, real *dD, real *dA,
                              int threads) {
    if (w <= 0 || h <= 0) return 0;
    const size_t np = (size_t)w * h;
    const double k = (double)lambda / (double)np;
    double rowsum[h];
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : 1)
    for (int y = 0; y < h; y++) {
        double sum = 0;
        for (int x = 0; x < w; x++) {
            size_t p = (size_t)y * w + x;
            double z = A[p] >= (real)0.5 ? (double)D[p] / A[p] : 0;
            if (!(z > 0)) continue;
            double ray[3] = {(x + 0.5 - cx) / fx, (y + 0.5 - cy) / fy, 1}, best = INFINITY, bestd = 0, r, dr;
            for (int j = 0; j < nv; j++)
                if (mv_residual(&v[j], ray, z, gt, np, p, &r, &dr) && r < best) { best = r; bestd = dr; }
            if (best == INFINITY) continue;
            if (!(best < tau)) { sum += tau; continue; }
            sum += best;
            if (dD) {   /* z = D / A */
                double dz = k * bestd;
                dD[p] += (real)(dz / A[p]);
                dA[p] -= (real)(dz * z / A[p]);
            }
        }
        rowsum[y] = sum;
    }
    double sum = 0;
    for (int y = 0; y < h; y++) sum += rowsum[y];
    return k * sum;
}

/* A per-Gaussian hinge regularizer: term(i) is Gaussian i's excess (paying only if > 0),
 * and ADDS w x its gradient to d_logscale when that is not NULL. The sum over the Gaussians is
 * taken in chunks of HINGE_CHUNK, each alone and then in chunk order (as opacity_entropy): the
 * same value at every thread count. Returns w x the sum of the excesses, *count the payers. */
typedef double (*HingeTerm)(int i, const void *ctx, double w, real *d_logscale);
#define HINGE_CHUNK 4096
static double hinge_sum(int n, HingeTerm term, const void *ctx, real lambda, real *d_logscale, long *count, int threads) {
    if (count) *count = 0;
    if (n <= 0) return 0;
    const double w = (double)lambda / n;
    const int nc = (n + HINGE_CHUNK - 1) / HINGE_CHUNK;
    double part[nc];
    long cnt[nc];
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : 1)
    for (int c = 0; c < nc; c++) {
        int i0 = c * HINGE_CHUNK, i1 = i0 + HINGE_CHUNK < n ? i0 + HINGE_CHUNK : n;
        double sum = 0;
        long k = 0;
        for (int i = i0; i < i1; i++) {
            double e = term(i, ctx, w, d_logscale);
            if (!(e > 0)) continue;
            sum += e;
            k++;
        }
        part[c] = sum;
        cnt[c] = k;
    }
    double sum = 0;
    long k = 0;
    for (int c = 0; c < nc; c++) { sum += part[c]; k += cnt[c]; }
    if (count) *count = k;
    return w * sum;
}

typedef struct { const real *logscale; double log_r; } NeedleCtx;
static double needle_term(int i, const void *ctx, double w, real *d_logscale) {
    const NeedleCtx *c = ctx;
    const real *l = c->logscale + 3 * (size_t)i;
    int a = 0;   /* the longest axis, then the middle one */
    if (l[1] > l[a]) a = 1;
    if (l[2] > l[a]) a = 2;
    int b = a == 0 ? 1 : 0;
    for (int j = 0; j < 3; j++) if (j != a && l[j] > l[b]) b = j;
    double e = (double)l[a] - l[b] - c->log_r;
    if (e > 0 && d_logscale) { d_logscale[3 * (size_t)i + a] += (real)w; d_logscale[3 * (size_t)i + b] -= (real)w; }
    return e;
}
double needle_reg(int n, const real *logscale, real lambda, double log_r, real *d_logscale, long *count, int threads) {
    NeedleCtx c = {logscale, log_r};
    return hinge_sum(n, needle_term, &c, lambda, d_logscale, count, threads);
}

typedef struct { const real *mean, *logscale, *rot; const int *radius; const real *campos; double log_rho; } RayCtx;
static double ray_term(int i, const void *ctx, double w, real *d_logscale) {
    const RayCtx *c = ctx;
    if (c->radius && c->radius[i] <= 0) return 0;
    double d[3], dn = 0;
    for (int j = 0; j < 3; j++) { d[j] = (double)c->mean[3 * (size_t)i + j] - c->campos[j]; dn += d[j] * d[j]; }
    if (!(dn > 0)) return 0;
    dn = 1 / sqrt(dn);
    for (int j = 0; j < 3; j++) d[j] *= dn;
    real R[9];
    quat_to_rotmat(c->rot + 4 * (size_t)i, R);
    /* per axis (column j of R): v = s^2, p^2 = (r.d)^2 along the ray, q^2 = |r x d|^2 across
     * it (not 1 - p^2: no cancellation for an axis along the ray) */
    double v[3], p2[3], q2[3], a = 0, b = 0;
    for (int j = 0; j < 3; j++) {
        double r0 = R[j], r1 = R[3 + j], r2 = R[6 + j];
        double pd = r0 * d[0] + r1 * d[1] + r2 * d[2];
        double x0 = r1 * d[2] - r2 * d[1], x1 = r2 * d[0] - r0 * d[2], x2 = r0 * d[1] - r1 * d[0];
        v[j] = exp(2 * (double)c->logscale[3 * (size_t)i + j]);
        p2[j] = pd * pd;
        q2[j] = x0 * x0 + x1 * x1 + x2 * x2;
        a += v[j] * p2[j];
        b += v[j] * q2[j];
    }
    if (!(a > 0) || !(b > 0)) return 0;
    double e = 0.5 * (log(a) - log(b / 2)) - c->log_rho;
    if (e > 0 && d_logscale)
        for (int j = 0; j < 3; j++) d_logscale[3 * (size_t)i + j] += (real)(w * v[j] * (p2[j] / a - q2[j] / b));
    return e;
}
double ray_reg(int n, const real *mean, const real *logscale, const real *rot, const int *radius, const real campos[3],
               real lambda, double log_rho, real *d_logscale, long *count, int threads) {
    RayCtx c = {mean, logscale, rot, radius, campos, log_rho};
    return hinge_sum(n, ray_term, &c, lambda, d_logscale, count, threads);
}

/* One Gaussian's entropy term: with e = exp(-|x|), o = sigmoid(x) and q = 1 - o are 1/(1+e)
 * and e/(1+e) (which is which by the sign of x), and softplus(-x), softplus(x) are
 * log1p(e) and |x| + log1p(e): one exp and one log1p, each term without cancellation. */
static inline void entropy_oq(double x, double *o, double *q, double *e) {
    *e = exp(x >= 0 ? -x : x);
    double a = 1 / (1 + *e), b = *e / (1 + *e);
    *o = x >= 0 ? a : b;
    *q = x >= 0 ? b : a;
}

void opacity_entropy_grad(int n, const real *logit, double w, real *d_logit) {
    for (int i = 0; i < n; i++) {
        double x = logit[i], o, q, e;
        entropy_oq(x, &o, &q, &e);
        d_logit[i] += (real)(w * -x * o * q);
    }
}

/* in chunks of ENT_CHUNK Gaussians, each summed alone and then in chunk order: the same
 * value for every thread count */
#define ENT_CHUNK 4096
double opacity_entropy(int n, const real *logit, real lambda, real *d_logit, int threads) {
    if (n <= 0) return 0;
    const double w = (double)lambda / n;
    const int nc = (n + ENT_CHUNK - 1) / ENT_CHUNK;
    double part[nc];
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : 1)
    for (int c = 0; c < nc; c++) {
        int i0 = c * ENT_CHUNK, i1 = i0 + ENT_CHUNK < n ? i0 + ENT_CHUNK : n;
        double sum = 0;
        for (int i = i0; i < i1; i++) {
            double x = logit[i], o, q, e;
            entropy_oq(x, &o, &q, &e);
            double l = log1p(e), ax = x >= 0 ? x : -x;   /* softplus(-|x|), and softplus(|x|) = |x| + l */
            sum += x >= 0 ? o * l + q * (ax + l) : o * (ax + l) + q * l;
        }
        part[c] = sum;
        if (d_logit) opacity_entropy_grad(i1 - i0, logit + i0, w, d_logit + i0);
    }
    double sum = 0;
    for (int c = 0; c < nc; c++) sum += part[c];
    return w * sum;
}
