/* lpips.c - LPIPS forward (see lpips.h): direct convolutions, one output channel row at a
 * time in a buffer, channels in parallel; fixed summation order (deterministic). */
#include "lpips.h"
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

/* the layer programs: 'c' conv (stride, pad) + ReLU, 'p' max pool (k, s), 't' tap */
typedef struct { char op; int a, b; } Op;
static const Op ALEX[] = {{'c', 4, 2}, {'t', 0, 0}, {'p', 3, 2}, {'c', 1, 2}, {'t', 0, 0}, {'p', 3, 2},
                          {'c', 1, 1}, {'t', 0, 0}, {'c', 1, 1}, {'t', 0, 0}, {'c', 1, 1}, {'t', 0, 0}};
static const Op VGG[] = {{'c', 1, 1}, {'c', 1, 1}, {'t', 0, 0}, {'p', 2, 2},
                         {'c', 1, 1}, {'c', 1, 1}, {'t', 0, 0}, {'p', 2, 2},
                         {'c', 1, 1}, {'c', 1, 1}, {'c', 1, 1}, {'t', 0, 0}, {'p', 2, 2},
                         {'c', 1, 1}, {'c', 1, 1}, {'c', 1, 1}, {'t', 0, 0}, {'p', 2, 2},
                         {'c', 1, 1}, {'c', 1, 1}, {'c', 1, 1}, {'t', 0, 0}};
static const int ALEX_C[5][3] = {{64, 3, 11}, {192, 64, 5}, {384, 192, 3}, {256, 384, 3}, {256, 256, 3}};
static const int VGG_C[13][2] = {{64, 3}, {64, 64}, {128, 64}, {128, 128}, {256, 128}, {256, 256}, {256, 256},
                                 {512, 256}, {512, 512}, {512, 512}, {512, 512}, {512, 512}, {512, 512}};

const char *lpips_net_name(int net) { return net == LPIPS_ALEX ? "alex" : net == LPIPS_VGG ? "vgg" : "?"; }

int lpips_load(const char *path, Lpips *m) {
    memset(m, 0, sizeof *m);
    tg_rd r;
    uint8_t *data;
    if (tg_read_framed(path, "TGLPIPS1", 1, &data, &r, NULL) < 0) return -1;
    m->blob = data;
    m->net = (int)tg_rd_u32(&r);
    m->nconv = (int)tg_rd_u32(&r);
    int want = m->net == LPIPS_ALEX ? 5 : m->net == LPIPS_VGG ? 13 : -1;
    if (want < 0 || m->nconv != want) { lpips_free(m); return tg_err("'%s': unknown network %d with %d convolutions", path, m->net, m->nconv); }
    for (int i = 0; i < m->nconv; i++) {
        LpipsConv *c = &m->conv[i];
        c->cout = (int)tg_rd_u32(&r); c->cin = (int)tg_rd_u32(&r); c->k = (int)tg_rd_u32(&r);
        int ec = m->net == LPIPS_ALEX ? ALEX_C[i][0] : VGG_C[i][0], ei = m->net == LPIPS_ALEX ? ALEX_C[i][1] : VGG_C[i][1];
        int ek = m->net == LPIPS_ALEX ? ALEX_C[i][2] : 3;
        if (r.fail || c->cout != ec || c->cin != ei || c->k != ek) { lpips_free(m); return tg_err("'%s': convolution %d has shape %dx%dx%d, %s needs %dx%dx%d", path, i, c->cout, c->cin, c->k, lpips_net_name(m->net), ec, ei, ek); }
        size_t nw = (size_t)c->cout * c->cin * c->k * c->k;
        if (r.off + 4 * (nw + c->cout) > r.n) { lpips_free(m); return tg_err("'%s': truncated weights", path); }
        c->w = (float *)(r.p + r.off); r.off += 4 * nw;       /* the payload is 4-byte aligned: all fields are 4 bytes */
        c->b = (float *)(r.p + r.off); r.off += 4 * (size_t)c->cout;
    }
    int nl = (int)tg_rd_u32(&r);
    if (nl != 5) { lpips_free(m); return tg_err("'%s': %d linear layers, LPIPS has 5", path, nl); }
    for (int l = 0; l < 5; l++) {
        m->lin_c[l] = (int)tg_rd_u32(&r);
        if (r.fail || r.off + 4 * (size_t)m->lin_c[l] > r.n) { lpips_free(m); return tg_err("'%s': truncated linear layers", path); }
        m->lin[l] = (float *)(r.p + r.off); r.off += 4 * (size_t)m->lin_c[l];
    }
    if (r.fail || r.off != r.n) { lpips_free(m); return tg_err("'%s': %zu bytes left after the weights", path, r.n - r.off); }
    return 0;
}

void lpips_free(Lpips *m) { free(m->blob); memset(m, 0, sizeof *m); }

static void conv_relu(const float *in, int C, int H, int W, const LpipsConv *cv, int s, int p, float *out, int Ho, int Wo, int threads) {
    int k = cv->k;
#pragma omp parallel num_threads(threads)
    {
        float *acc = malloc(sizeof(float) * (size_t)Wo);
#pragma omp for schedule(dynamic, 1) collapse(2)
        for (int co = 0; co < cv->cout; co++)
            for (int oy = 0; oy < Ho; oy++) {
                for (int ox = 0; ox < Wo; ox++) acc[ox] = cv->b[co];
                for (int ci = 0; ci < C; ci++)
                    for (int ky = 0; ky < k; ky++) {
                        int iy = oy * s + ky - p;
                        if (iy < 0 || iy >= H) continue;
                        const float *row = in + ((size_t)ci * H + iy) * W;
                        const float *wr = cv->w + (((size_t)co * C + ci) * k + ky) * k;
                        for (int kx = 0; kx < k; kx++) {
                            int ox0 = kx >= p ? 0 : (p - kx + s - 1) / s;
                            int ox1 = (W - 1 - kx + p) / s + 1;
                            if (ox1 > Wo) ox1 = Wo;
                            float w = wr[kx];
                            if (s == 1) { const float *rr = row + kx - p; for (int ox = ox0; ox < ox1; ox++) acc[ox] += w * rr[ox]; }
                            else for (int ox = ox0; ox < ox1; ox++) acc[ox] += w * row[ox * s + kx - p];
                        }
                    }
                float *o = out + ((size_t)co * Ho + oy) * Wo;
                for (int ox = 0; ox < Wo; ox++) o[ox] = acc[ox] > 0 ? acc[ox] : 0;
            }
        free(acc);
    }
}

static void maxpool(const float *in, int C, int H, int W, int k, int s, float *out, int Ho, int Wo) {
    for (int c = 0; c < C; c++)
        for (int oy = 0; oy < Ho; oy++)
            for (int ox = 0; ox < Wo; ox++) {
                float m = -INFINITY;
                for (int ky = 0; ky < k; ky++)
                    for (int kx = 0; kx < k; kx++) {
                        float v = in[((size_t)c * H + oy * s + ky) * W + ox * s + kx];
                        if (v > m) m = v;
                    }
                out[((size_t)c * Ho + oy) * Wo + ox] = m;
            }
}

/* features at the five taps: taps[l] [c, h, w], sizes in tc/th/tw; caller frees */
static int features(const Lpips *m, const float *img, int w, int h, int threads, float **taps, int *tc, int *th, int *tw) {
    static const float shift[3] = {-.030f, -.088f, -.188f}, scale[3] = {.458f, .448f, .450f};
    int C = 3, H = h, W = w, nt = 0, ci = 0;
    float *x = malloc(sizeof(float) * 3 * (size_t)w * h);
    if (!x) return tg_err("out of memory");
    for (int c = 0; c < 3; c++)
        for (size_t i = 0; i < (size_t)w * h; i++) x[(size_t)c * w * h + i] = ((2 * img[(size_t)c * w * h + i] - 1) - shift[c]) / scale[c];
    const Op *prog = m->net == LPIPS_ALEX ? ALEX : VGG;
    int nops = m->net == LPIPS_ALEX ? (int)(sizeof ALEX / sizeof *ALEX) : (int)(sizeof VGG / sizeof *VGG);
    for (int i = 0; i < nops; i++) {
        const Op *op = &prog[i];
        if (op->op == 't') { taps[nt] = x; tc[nt] = C; th[nt] = H; tw[nt] = W; nt++; x = NULL; 
            if (i + 1 < nops) { x = malloc(sizeof(float) * (size_t)C * H * W); if (!x) return tg_err("out of memory"); memcpy(x, taps[nt - 1], sizeof(float) * (size_t)C * H * W); }
            continue; }
        int Ho, Wo;
        float *y;
        if (op->op == 'c') {
            const LpipsConv *cv = &m->conv[ci++];
            Ho = (H + 2 * op->b - cv->k) / op->a + 1; Wo = (W + 2 * op->b - cv->k) / op->a + 1;
            if (Ho < 1 || Wo < 1) { free(x); return tg_err("image too small for LPIPS-%s (%dx%d)", lpips_net_name(m->net), w, h); }
            y = malloc(sizeof(float) * (size_t)cv->cout * Ho * Wo);
            if (!y) { free(x); return tg_err("out of memory"); }
            conv_relu(x, C, H, W, cv, op->a, op->b, y, Ho, Wo, threads);
            C = cv->cout;
        } else {
            Ho = (H - op->a) / op->b + 1; Wo = (W - op->a) / op->b + 1;
            if (Ho < 1 || Wo < 1) { free(x); return tg_err("image too small for LPIPS-%s (%dx%d)", lpips_net_name(m->net), w, h); }
            y = malloc(sizeof(float) * (size_t)C * Ho * Wo);
            if (!y) { free(x); return tg_err("out of memory"); }
            maxpool(x, C, H, W, op->a, op->b, y, Ho, Wo);
        }
        free(x);
        x = y; H = Ho; W = Wo;
    }
    free(x);
    return nt == 5 ? 0 : tg_err("LPIPS program has %d taps", nt);
}

double lpips_distance(const Lpips *m, const float *a, const float *b, int w, int h, int threads) {
    if (threads <= 0) threads = omp_get_max_threads();
    float *fa[5] = {0}, *fb[5] = {0};
    int c[5], hh[5], ww[5];
    double d = 0;
    if (features(m, a, w, h, threads, fa, c, hh, ww) < 0 || features(m, b, w, h, threads, fb, c, hh, ww) < 0) d = -1;
    for (int l = 0; l < 5 && d >= 0; l++) {
        if (c[l] != m->lin_c[l]) { d = tg_err("LPIPS linear layer %d has %d channels, the features %d", l, m->lin_c[l], c[l]); break; }
        size_t np = (size_t)hh[l] * ww[l];
        double s = 0;
        for (size_t p = 0; p < np; p++) {
            double na = 0, nb = 0;
            for (int k = 0; k < c[l]; k++) { double x = fa[l][k * np + p], y = fb[l][k * np + p]; na += x * x; nb += y * y; }
            na = sqrt(na) + 1e-10; nb = sqrt(nb) + 1e-10;
            double v = 0;
            for (int k = 0; k < c[l]; k++) { double e = fa[l][k * np + p] / na - fb[l][k * np + p] / nb; v += m->lin[l][k] * e * e; }
            s += v;
        }
        d += s / np;
    }
    for (int l = 0; l < 5; l++) { free(fa[l]); free(fb[l]); }
    return d;
}
