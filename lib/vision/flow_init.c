/* flow_init.c - dense initial points from optical flow + epipolar geometry (see flow.h). */
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>
#include "flow.h"
#include "image.h"

/* a loop's thread count: FlowInitOpts.threads, or OpenMP's default for 0 */
static int omp_threads(int threads) { return threads > 0 ? threads : omp_get_max_threads(); }

typedef struct {
    double F[9];                /* fundamental matrix src -> dst (COLMAP pixel coordinates) */
    double M[9], B[3];          /* dst homogeneous projection of z * ray(p): M r z + B */
    double ifx, ify, cx, cy;    /* source inverse intrinsics */
} PairGeom;

static void mat3_mul(const double *a, const double *b, double *c) {
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) c[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

/* the pose of camera d relative to camera s: x_d = R x_s + t */
static void relative_pose(const SceneImage *s, const SceneImage *d, double R[9], double t[3]) {
    double Rst[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) Rst[3 * i + j] = s->R[3 * j + i];
    mat3_mul(d->R, Rst, R);
    for (int i = 0; i < 3; i++) t[i] = d->t[i] - (R[3 * i] * s->t[0] + R[3 * i + 1] * s->t[1] + R[3 * i + 2] * s->t[2]);
}

static void pair_geom(const SceneImage *s, const SceneImage *d, PairGeom *g) {
    double R[9], t[3];
    relative_pose(s, d, R, t);
    double tx[9] = {0, -t[2], t[1], t[2], 0, -t[0], -t[1], t[0], 0}, E[9];
    mat3_mul(tx, R, E);
    double Kdi_T[9] = {1 / d->fx, 0, 0, 0, 1 / d->fy, 0, -d->cx / d->fx, -d->cy / d->fy, 1};
    double Ksi[9] = {1 / s->fx, 0, -s->cx / s->fx, 0, 1 / s->fy, -s->cy / s->fy, 0, 0, 1}, T[9];
    mat3_mul(Kdi_T, E, T);
    mat3_mul(T, Ksi, g->F);
    double Kd[9] = {d->fx, 0, d->cx, 0, d->fy, d->cy, 0, 0, 1};
    mat3_mul(Kd, R, g->M);
    for (int i = 0; i < 3; i++) g->B[i] = Kd[3 * i] * t[0] + Kd[3 * i + 1] * t[1] + Kd[3 * i + 2] * t[2];
    g->ifx = 1 / s->fx; g->ify = 1 / s->fy; g->cx = s->cx; g->cy = s->cy;
}

/* z along the source ray whose image in dst is (u, v), in the least-squares sense;
 * also requires positive depth in both cameras */
static double depth_for(const double A[3], const double B[3], double u, double v) {
    double c0 = A[0] - u * A[2], e0 = u * B[2] - B[0];
    double c1 = A[1] - v * A[2], e1 = v * B[2] - B[1];
    double den = c0 * c0 + c1 * c1;
    if (!(den > 0)) return -1;
    double z = (c0 * e0 + c1 * e1) / den;
    if (!(z > 0) || !isfinite(z) || !(A[2] * z + B[2] > 0)) return -1;
    return z;
}

void flow_pair_depth(const SceneImage *src, const SceneImage *dst, const float *flow,
                     double epi_px, float *depth, float *sens, float *epi, int threads) {
    PairGeom g;
    pair_geom(src, dst, &g);
    int W = src->w, H = src->h;
#pragma omp parallel for schedule(static) num_threads(omp_threads(threads))
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t p = (size_t)y * W + x;
            double px = x + 0.5, py = y + 0.5;
            double a = g.F[0] * px + g.F[1] * py + g.F[2];
            double b = g.F[3] * px + g.F[4] * py + g.F[5];
            double c = g.F[6] * px + g.F[7] * py + g.F[8];
            double u = px + flow[2 * p], v = py + flow[2 * p + 1];
            double n2 = a * a + b * b, r = a * u + b * v + c;
            double dist = n2 > 0 ? fabs(r) / sqrt(n2) : INFINITY;
            if (epi) epi[p] = (float)dist;
            depth[p] = 0; sens[p] = INFINITY;
            if (!(dist < epi_px)) continue;
            double us = u - r * a / n2, vs = v - r * b / n2;     /* snapped onto the line */
            if (!(us >= 0 && us <= dst->w && vs >= 0 && vs <= dst->h)) continue;
            double ray[3] = {(px - g.cx) * g.ifx, (py - g.cy) * g.ify, 1}, A[3];
            for (int i = 0; i < 3; i++) A[i] = g.M[3 * i] * ray[0] + g.M[3 * i + 1] * ray[1] + g.M[3 * i + 2] * ray[2];
            double z = depth_for(A, g.B, us, vs);
            if (z <= 0) continue;
            double n = sqrt(n2), ex = -b / n, ey = a / n;          /* unit direction of the line */
            double z1 = depth_for(A, g.B, us + 0.5 * ex, vs + 0.5 * ey);
            double z2 = depth_for(A, g.B, us - 0.5 * ex, vs - 0.5 * ey);
            depth[p] = (float)z;
            sens[p] = (z1 > 0 && z2 > 0) ? (float)fabs(z1 - z2) : INFINITY;
        }
}

static uint8_t *to_grey(const float *rgb, int n) {
    uint8_t *g = malloc((size_t)n + 1);
    if (!g) return NULL;
    for (int i = 0; i < n; i++) {
        float v = 0.299f * rgb[3 * i] + 0.587f * rgb[3 * i + 1] + 0.114f * rgb[3 * i + 2];
        v = v < 0 ? 0 : v > 1 ? 1 : v;
        g[i] = (uint8_t)lrintf(v * 255);
    }
    return g;
}

static double centre_dist2(const SceneImage *a, const SceneImage *b) {
    double d2 = 0;
    for (int k = 0; k < 3; k++) {
        double ca = -(a->R[k] * a->t[0] + a->R[3 + k] * a->t[1] + a->R[6 + k] * a->t[2]);
        double cb = -(b->R[k] * b->t[0] + b->R[3 + k] * b->t[1] + b->R[6 + k] * b->t[2]);
        d2 += (ca - cb) * (ca - cb);
    }
    return d2;
}

/* g (w x h) on a W x H canvas, the last column and row repeated into the margin */
static uint8_t *pad_grey(const uint8_t *g, int w, int h, int W, int H) {
    uint8_t *c = malloc((size_t)W * H);
    if (!c) return NULL;
    for (int y = 0; y < H; y++) {
        const uint8_t *row = g + (size_t)(y < h ? y : h - 1) * w;
        memcpy(c + (size_t)y * W, row, (size_t)w);
        memset(c + (size_t)y * W + w, row[w - 1], (size_t)(W - w));
    }
    return c;
}

/* the flow from a to b at a's pixels (a->w x a->h x 2). Views of different sizes (COLMAP's
 * undistortion gives each camera its own) share a canvas of the larger size with a common
 * top-left origin; endpoints outside b are rejected later by flow_pair_depth. */
static int pair_flow(const SceneImage *a, const uint8_t *ga, const SceneImage *b, const uint8_t *gb, const FlowInitOpts *o, float *flow) {
    int method = o->method, preset = o->preset;
    if (method == FLOW_SGBM || method == FLOW_SWEEP) {   /* stereo over the known poses: either size, no canvas */
        double R[9], t[3];
        relative_pose(a, b, R, t);
        double ka[4] = {a->fx, a->fy, a->cx, a->cy}, kb[4] = {b->fx, b->fy, b->cx, b->cy};
        int maxd = o->max_disp > 0 ? o->max_disp : (a->w + 3) / 4;
        if (method == FLOW_SWEEP)
            return cv_sweep_flow(ga, a->w, a->h, ka, gb, b->w, b->h, kb, R, t, maxd, 7, o->sweep_ncc > 0 ? o->sweep_ncc : FLOW_SWEEP_NCC, flow);
        return cv_stereo_flow(ga, a->w, a->h, ka, gb, b->w, b->h, kb, R, t, maxd, 5, o->speckle_off ? 0 : 100, flow);
    }
    if (a->w == b->w && a->h == b->h) return cv_flow_dense(method, ga, gb, a->w, a->h, preset, flow);
    int W = a->w > b->w ? a->w : b->w, H = a->h > b->h ? a->h : b->h, rc = -1;
    uint8_t *ca = pad_grey(ga, a->w, a->h, W, H), *cb = pad_grey(gb, b->w, b->h, W, H);
    float *f = malloc((size_t)W * H * 2 * sizeof(float));
    if (ca && cb && f && cv_flow_dense(method, ca, cb, W, H, preset, f) == 0) {
        for (int y = 0; y < a->h; y++) memcpy(flow + (size_t)y * a->w * 2, f + (size_t)y * W * 2, (size_t)a->w * 2 * sizeof(float));
        rc = 0;
    }
    free(ca); free(cb); free(f);
    return rc;
}

/* the forward-backward check: a depth of a's pixel p survives when the backward flow
 * (b -> a, bilinear at p's endpoint in b) brings it back within fb_px pixels; returns how
 * many depths it removed */
static long fb_reject(const SceneImage *a, const SceneImage *b, const float *flow, const float *back, double fb_px,
                      float *depth, float *sens) {
    long removed = 0;
    for (int py = 0; py < a->h; py++)
        for (int px = 0; px < a->w; px++) {
            size_t p = (size_t)py * a->w + px;
            if (!(depth[p] > 0)) continue;
            double u = px + flow[2 * p], v = py + flow[2 * p + 1];
            int ok = 0;
            if (u >= 0 && v >= 0 && u <= b->w - 1 && v <= b->h - 1) {
                int x0 = (int)u, y0 = (int)v, x1 = x0 + 1 < b->w ? x0 + 1 : x0, y1 = y0 + 1 < b->h ? y0 + 1 : y0;
                double fx = u - x0, fy = v - y0, r[2];
                for (int c = 0; c < 2; c++)
                    r[c] = (1 - fy) * ((1 - fx) * back[2 * ((size_t)y0 * b->w + x0) + c] + fx * back[2 * ((size_t)y0 * b->w + x1) + c]) +
                           fy * ((1 - fx) * back[2 * ((size_t)y1 * b->w + x0) + c] + fx * back[2 * ((size_t)y1 * b->w + x1) + c]);
                double ex = flow[2 * p] + r[0], ey = flow[2 * p + 1] + r[1];
                ok = ex * ex + ey * ey <= fb_px * fb_px;
            }
            if (!ok) { depth[p] = 0; sens[p] = INFINITY; removed++; }
        }
    return removed;
}

/* no depth where the grey levels of the 5x5 window (inside the image) have a standard
 * deviation below t: a textureless region, where the flow is its surroundings' guess;
 * returns how many depths it removed */
static long texture_reject(const uint8_t *g, int w, int h, double t, float *depth, int threads) {
    long removed = 0;
#pragma omp parallel for schedule(static) reduction(+:removed) num_threads(omp_threads(threads))
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            if (!(depth[(size_t)y * w + x] > 0)) continue;
            double s1 = 0, s2 = 0;
            int n = 0;
            for (int yy = y - 2; yy <= y + 2; yy++)
                for (int xx = x - 2; xx <= x + 2; xx++)
                    if (yy >= 0 && yy < h && xx >= 0 && xx < w) { double v = g[(size_t)yy * w + xx]; s1 += v; s2 += v * v; n++; }
            double var = s2 / n - (s1 / n) * (s1 / n);
            if (!(var >= t * t)) { depth[(size_t)y * w + x] = 0; removed++; }
        }
    return removed;
}

int flow_depth_maps(const Scene *s, const float *const *rgb, const FlowInitOpts *o,
                    float **depth, float **sens, FlowInitStats *st) {
    int n = s->n_images, rc = 0;
    cv_threads(o->threads);
    uint8_t **grey = calloc((size_t)n, sizeof *grey);
    int *nb = malloc(sizeof(int) * (size_t)n + 1);
    if (!grey || !nb) { free(grey); free(nb); return tg_err("out of memory"); }
    for (int v = 0; v < n && rc == 0; v++)
        if (s->img[v].split == SPLIT_TRAIN && !(grey[v] = to_grey(rgb[v], s->img[v].w * s->img[v].h))) rc = tg_err("out of memory");
    for (int v = 0; v < n && rc == 0; v++) {
        const SceneImage *a = &s->img[v];
        if (a->split != SPLIT_TRAIN) continue;
        size_t np = (size_t)a->w * a->h;
        /* neighbours: the other training views by camera-centre distance (ties by index) */
        int m = 0;
        for (int j = 0; j < n; j++)
            if (j != v && s->img[j].split == SPLIT_TRAIN) {
                int k = m++;
                while (k > 0 && centre_dist2(a, &s->img[nb[k - 1]]) > centre_dist2(a, &s->img[j])) { nb[k] = nb[k - 1]; k--; }
                nb[k] = j;
            }
        if (m > o->near_n) m = o->near_n;
        float *flow = malloc(np * 2 * sizeof(float)), *d = malloc(np * sizeof(float)), *sn = malloc(np * sizeof(float));
        float *best = malloc(np * sizeof(float)), *back = NULL;
        if (o->fb_px > 0) {   /* the backward flow lives at the neighbour's pixels: the largest neighbour */
            size_t nmax = 0;
            for (int k = 0; k < m; k++) { size_t nb_np = (size_t)s->img[nb[k]].w * s->img[nb[k]].h; nmax = nb_np > nmax ? nb_np : nmax; }
            back = malloc(nmax * 2 * sizeof(float) + 1);
        }
        if (!flow || !d || !sn || !best || (o->fb_px > 0 && !back)) { free(flow); free(d); free(sn); free(best); free(back); rc = tg_err("out of memory"); break; }
        for (size_t p = 0; p < np; p++) { depth[v][p] = 0; best[p] = INFINITY; }
        for (int k = 0; k < m && rc == 0; k++) {
            const SceneImage *b = &s->img[nb[k]];
            double t0 = tg_now();
            if (pair_flow(a, grey[v], b, grey[nb[k]], o, flow) < 0) { rc = tg_err("OpenCV flow failed on '%s' -> '%s'", a->name, b->name); break; }
            st->flow_s += tg_now() - t0;
            flow_pair_depth(a, b, flow, o->epi_px, d, sn, NULL, o->threads);
            if (o->fb_px > 0) {
                t0 = tg_now();
                if (pair_flow(b, grey[nb[k]], a, grey[v], o, back) < 0) { rc = tg_err("OpenCV flow failed on '%s' -> '%s'", b->name, a->name); break; }
                st->flow_s += tg_now() - t0;
                st->pair_fb_rejected += fb_reject(a, b, flow, back, o->fb_px, d, sn);
            }
            for (size_t p = 0; p < np; p++) {
                st->pair_pixels++;
                /* a depth that a flow error of one pixel along the line moves by more than
                 * sens_max of itself says little (a tiny baseline): none */
                if (o->sens_max > 0 && d[p] > 0 && !(sn[p] <= o->sens_max * d[p])) { d[p] = 0; st->pair_sens_rejected++; }
                if (d[p] > 0) st->pair_kept++;
                /* the estimate least sensitive to flow error wins (pick_near: the nearest
                 * neighbour's, the first valid one: nb is in distance order); a valid one beats none */
                if (d[p] > 0 && (depth[v][p] == 0 || (!o->pick_near && sn[p] < best[p]))) { depth[v][p] = d[p]; best[p] = sn[p]; }
            }
        }
        if (o->texture > 0) st->texture_rejected += texture_reject(grey[v], a->w, a->h, o->texture, depth[v], o->threads);
        for (size_t p = 0; p < np; p++) { st->pixels++; if (depth[v][p] > 0) st->kept++; }
        if (sens) memcpy(sens[v], best, np * sizeof(float));
        free(flow); free(d); free(sn); free(best); free(back);
    }
    for (int v = 0; v < n; v++) free(grey[v]);
    free(grey); free(nb);
    return rc;
}

/* push-pull in inverse depth (flow.h): push builds a pyramid whose cell holds the weighted
 * mean (far: the smallest) of its 2x2 children's and their summed weight capped at 1 (a valid
 * pixel weighs 1, a hole 0); pull goes back down, each cell blended with the bilinear sample
 * (far: the smallest of the four cells around it) of the level above by 1 - its weight */
long flow_fill_depth(float *depth, int w, int h, int far, uint8_t *filled) {
    int L = 1, lw[32], lh[32];
    lw[0] = w; lh[0] = h;
    while ((lw[L - 1] > 1 || lh[L - 1] > 1) && L < 32) { lw[L] = (lw[L - 1] + 1) / 2; lh[L] = (lh[L - 1] + 1) / 2; L++; }
    float *q[32] = {0}, *wt[32] = {0};
    long nf = 0;
    for (int l = 0; l < L; l++)
        if (!(q[l] = malloc(sizeof(float) * (size_t)lw[l] * lh[l])) || !(wt[l] = malloc(sizeof(float) * (size_t)lw[l] * lh[l]))) nf = -1;
    if (nf == 0) {
        for (size_t p = 0; p < (size_t)w * h; p++) { int ok = depth[p] > 0; q[0][p] = ok ? 1 / depth[p] : 0; wt[0][p] = ok; }
        for (int l = 1; l < L; l++)   /* push */
            for (int y = 0; y < lh[l]; y++)
                for (int x = 0; x < lw[l]; x++) {
                    double W = 0, Q = 0, Qmin = INFINITY;
                    for (int j = 0; j < 2; j++)
                        for (int i = 0; i < 2; i++) {
                            int cx = 2 * x + i, cy = 2 * y + j;
                            if (cx >= lw[l - 1] || cy >= lh[l - 1]) continue;
                            size_t c = (size_t)cy * lw[l - 1] + cx;
                            W += wt[l - 1][c]; Q += (double)wt[l - 1][c] * q[l - 1][c];
                            if (wt[l - 1][c] > 0 && q[l - 1][c] < Qmin) Qmin = q[l - 1][c];
                        }
                    size_t k = (size_t)y * lw[l] + x;
                    q[l][k] = W > 0 ? (float)(far ? Qmin : Q / W) : 0; wt[l][k] = W < 1 ? (float)W : 1;
                }
        if (wt[L - 1][0] > 0)
            for (int l = L - 2; l >= 0; l--)   /* pull */
                for (int y = 0; y < lh[l]; y++)
                    for (int x = 0; x < lw[l]; x++) {
                        size_t k = (size_t)y * lw[l] + x;
                        if (wt[l][k] >= 1) continue;
                        /* the level above at this cell's centre, bilinear, clamped to its cells */
                        double u = (x + 0.5) / 2 - 0.5, v = (y + 0.5) / 2 - 0.5;
                        u = u < 0 ? 0 : u > lw[l + 1] - 1 ? lw[l + 1] - 1 : u;
                        v = v < 0 ? 0 : v > lh[l + 1] - 1 ? lh[l + 1] - 1 : v;
                        int x0 = (int)u, y0 = (int)v, x1 = x0 + 1 < lw[l + 1] ? x0 + 1 : x0, y1 = y0 + 1 < lh[l + 1] ? y0 + 1 : y0;
                        double fu = u - x0, fv = v - y0;
                        const float *Q = q[l + 1];
                        float q00 = Q[(size_t)y0 * lw[l + 1] + x0], q01 = Q[(size_t)y0 * lw[l + 1] + x1];
                        float q10 = Q[(size_t)y1 * lw[l + 1] + x0], q11 = Q[(size_t)y1 * lw[l + 1] + x1];
                        double qp = far ? fminf(fminf(q00, q01), fminf(q10, q11))
                                        : (1 - fv) * ((1 - fu) * q00 + fu * q01) + fv * ((1 - fu) * q10 + fu * q11);
                        q[l][k] = (float)(wt[l][k] * q[l][k] + (1 - wt[l][k]) * qp);
                    }
        for (size_t p = 0; p < (size_t)w * h; p++) {
            filled[p] = 0;
            if (depth[p] > 0 || !(q[0][p] > 0) || wt[L - 1][0] <= 0) continue;
            depth[p] = 1 / q[0][p]; filled[p] = 1; nf++;
        }
    }
    for (int l = 0; l < L; l++) { free(q[l]); free(wt[l]); }
    return nf;
}

/* COLMAP camera: world point <-> pixel coordinates (pixel (x, y) at (x + 0.5, y + 0.5)) */
static void backproject(const SceneImage *im, double px, double py, double z, double X[3]) {
    double c[3] = {(px - im->cx) / im->fx * z, (py - im->cy) / im->fy * z, z};
    for (int k = 0; k < 3; k++) c[k] -= im->t[k];
    for (int k = 0; k < 3; k++) X[k] = im->R[k] * c[0] + im->R[3 + k] * c[1] + im->R[6 + k] * c[2];
}

/* the world point of pixel p of im at depth z, as floats */
static void pixel_point(const SceneImage *im, size_t p, double z, float out[3]) {
    double X[3];
    backproject(im, p % im->w + 0.5, p / im->w + 0.5, z, X);
    for (int k = 0; k < 3; k++) out[k] = (float)X[k];
}

static int project(const SceneImage *im, const double X[3], double *u, double *v, double *z) {
    double c[3];
    for (int i = 0; i < 3; i++) c[i] = im->R[3 * i] * X[0] + im->R[3 * i + 1] * X[1] + im->R[3 * i + 2] * X[2] + im->t[i];
    if (!(c[2] > 0)) return 0;
    *u = im->fx * c[0] / c[2] + im->cx; *v = im->fy * c[1] / c[2] + im->cy; *z = c[2];
    return 1;
}

/* the pixel holding (u, v), or -1 outside the image */
static long pixel_at(const SceneImage *im, double u, double v) {
    if (!(u >= 0 && v >= 0 && u < im->w && v < im->h)) return -1;
    return (long)(int)v * im->w + (int)u;
}

int flow_consistency(const Scene *s, float *const *depth, const FlowInitOpts *o, float **xyz,
                     uint8_t **agree, FlowInitStats *st) {
    double rel = o->consist_rel > 0 ? o->consist_rel : 0.01, tol = o->consist_px > 0 ? o->consist_px : 1;
    int n = s->n_images;
    long checked = 0, kept = 0, points = 0;
    double agree_sum = 0;
    for (int v = 0; v < n; v++) {
        const SceneImage *a = &s->img[v];
        if (a->split != SPLIT_TRAIN) continue;
#pragma omp parallel for schedule(static) reduction(+ : checked, kept, points, agree_sum) num_threads(omp_threads(o->threads))
        for (int y = 0; y < a->h; y++)
            for (int x = 0; x < a->w; x++) {
                size_t p = (size_t)y * a->w + x;
                double z = depth[v][p], X[3], sum[3];
                agree[v][p] = 0;
                if (!(z > 0)) continue;
                checked++;
                backproject(a, x + 0.5, y + 0.5, z, X);
                for (int k = 0; k < 3; k++) sum[k] = X[k];
                int cnt = 0, first = v;
                for (int u = 0; u < n; u++) {
                    const SceneImage *b = &s->img[u];
                    if (u == v || b->split != SPLIT_TRAIN) continue;
                    double qu, qv, zu, ru, rv, rz, Y[3];
                    if (!project(b, X, &qu, &qv, &zu)) continue;
                    long q = pixel_at(b, qu, qv);
                    if (q < 0) continue;
                    double du = depth[u][q];
                    if (!(du > 0) || fabs(du - zu) > rel * zu) continue;
                    backproject(b, q % b->w + 0.5, q / b->w + 0.5, du, Y);
                    if (!project(a, Y, &ru, &rv, &rz)) continue;
                    if ((ru - x - 0.5) * (ru - x - 0.5) + (rv - y - 0.5) * (rv - y - 0.5) > tol * tol) continue;
                    cnt++;
                    first = u < first ? u : first;
                    for (int k = 0; k < 3; k++) sum[k] += Y[k];
                }
                int fuse = o->consist_min > 0, dup = fuse && first < v;
                agree[v][p] = (uint8_t)((cnt < FLOW_AGREE_MAX ? cnt : FLOW_AGREE_MAX) | (dup ? FLOW_AGREE_DUP : 0));
                for (int k = 0; k < 3; k++) xyz[v][3 * p + k] = (float)(fuse ? sum[k] / (1 + cnt) : X[k]);
                if (cnt >= o->consist_min) { kept++; points += !dup; agree_sum += cnt; }
            }
    }
    /* only now, so that every view was judged against the unfiltered maps */
    for (int v = 0; v < n; v++) {
        if (s->img[v].split != SPLIT_TRAIN) continue;
        size_t np = (size_t)s->img[v].w * s->img[v].h;
        for (size_t p = 0; p < np; p++)
            if (depth[v][p] > 0 && (agree[v][p] & FLOW_AGREE_MAX) < o->consist_min) depth[v][p] = 0;
    }
    st->consist_checked = checked; st->consist_kept = kept; st->consist_points = points;
    st->consist_agree = kept ? agree_sum / kept : 0;
    return 0;
}

/* One valid pixel of the depth maps: its view and pixel, point and confidence. */
typedef struct {
    int v, agree;
    long p;
    float xyz[3], sens;
    int64_t cell;
} Cand;

static int cmp_conf(const Cand *a, const Cand *b) {
    if (a->agree != b->agree) return b->agree - a->agree;
    if (a->sens != b->sens) return a->sens < b->sens ? -1 : 1;
    if (a->v != b->v) return a->v - b->v;
    return (a->p > b->p) - (a->p < b->p);
}
static int cmp_conf_q(const void *a, const void *b) { return cmp_conf(a, b); }
static int cmp_cell_q(const void *a, const void *b) {
    const Cand *x = a, *y = b;
    if (x->cell != y->cell) return x->cell < y->cell ? -1 : 1;
    return cmp_conf(x, y);
}
static int cmp_int64(const void *a, const void *b) {
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

/* the cells of an h-sized grid from lo, 21 bits an axis; -1 when the grid is finer than that */
static int cells_of(Cand *c, long nc, const double lo[3], double h) {
    for (long i = 0; i < nc; i++) {
        int64_t key = 0;
        for (int k = 0; k < 3; k++) {
            double f = floor((c[i].xyz[k] - lo[k]) / h);
            if (!(f >= 0 && f < (1 << 21))) return -1;
            key = key << 21 | (int64_t)f;
        }
        c[i].cell = key;
    }
    return 0;
}

static long count_cells(Cand *c, long nc, const double lo[3], double h, int64_t *tmp) {
    if (cells_of(c, nc, lo, h) < 0) return nc;
    for (long i = 0; i < nc; i++) tmp[i] = c[i].cell;
    qsort(tmp, (size_t)nc, sizeof *tmp, cmp_int64);
    long k = nc > 0;
    for (long i = 1; i < nc; i++) k += tmp[i] != tmp[i - 1];
    return k;
}


/* FLOW_THIN_VOXEL: the coarsest grid (bisection on the cell size in log space) with >= m
 * occupied cells; the most confident candidate of each cell; c is reordered. Returns the
 * number of candidates chosen, moved to c[0..k) */
static long voxel_thin(Cand *c, long nc, long m, double *cell) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (long i = 0; i < nc; i++)
        for (int k = 0; k < 3; k++) { lo[k] = fmin(lo[k], c[i].xyz[k]); hi[k] = fmax(hi[k], c[i].xyz[k]); }
    double ext = fmax(fmax(hi[0] - lo[0], hi[1] - lo[1]), hi[2] - lo[2]);
    int64_t *tmp = malloc(sizeof *tmp * (size_t)nc + 1);
    if (!tmp) return tg_err("out of memory");
    /* from the finest grid the keys hold (whose count is the most there is) to one cell */
    double a = fmax(ext, 1e-30) / ((1 << 21) - 2), b = fmax(ext, 1e-30) * 1.01;
    if (count_cells(c, nc, lo, a, tmp) >= m)
        for (int it = 0; it < 60; it++) {
            double h = sqrt(a * b);
            if (count_cells(c, nc, lo, h, tmp) >= m) a = h; else b = h;
            if (b / a < 1.001) break;
        }
    free(tmp);
    *cell = a;
    if (cells_of(c, nc, lo, a) < 0) return tg_err("voxel thinning: a grid of %g cells does not fit its keys", a);
    qsort(c, (size_t)nc, sizeof *c, cmp_cell_q);
    long k = 0;
    for (long i = 0; i < nc; i++)
        if (i == 0 || c[i].cell != c[i - 1].cell) c[k++] = c[i];
    return k;
}

static int cmp_vp_q(const void *a, const void *b) {
    const Cand *x = a, *y = b;
    if (x->v != y->v) return x->v - y->v;
    return (x->p > y->p) - (x->p < y->p);
}

static int cmp_float(const void *a, const void *b) {
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* scores the kept depths against o->ref_xyz (see FlowInitStats) */
static int score_ref(const Scene *s, float *const *depth, float *const *xyz, const FlowInitOpts *o, FlowInitStats *st) {
    long cap = 0;
    for (int v = 0; v < s->n_images; v++) cap += s->img[v].split == SPLIT_TRAIN ? o->ref_n : 0;
    float *rel = malloc(sizeof(float) * (size_t)cap + 1);
    if (!rel) return tg_err("out of memory");
    long ns = 0, nr = 0, in1 = 0, in5 = 0;
    for (int v = 0; v < s->n_images; v++) {
        const SceneImage *im = &s->img[v];
        if (im->split != SPLIT_TRAIN) continue;
        for (long i = 0; i < o->ref_n; i++) {
            double X[3] = {o->ref_xyz[3 * i], o->ref_xyz[3 * i + 1], o->ref_xyz[3 * i + 2]}, u, w, z;
            if (!project(im, X, &u, &w, &z)) continue;
            long q = pixel_at(im, u, w);
            if (q < 0) continue;
            ns++;
            if (!(depth[v][q] > 0)) continue;
            double Y[3] = {xyz[v][3 * q], xyz[v][3 * q + 1], xyz[v][3 * q + 2]}, du, dv, dz;
            if (!project(im, Y, &du, &dv, &dz)) dz = 0;
            double e = fabs(dz - z) / z;
            rel[nr++] = (float)e;
            in1 += e <= 0.01; in5 += e <= 0.05;
        }
    }
    qsort(rel, (size_t)nr, sizeof *rel, cmp_float);
    st->ref_samples = ns; st->ref_covered = nr;
    st->ref_med = nr ? rel[nr / 2] : NAN; st->ref_p90 = nr ? rel[(long)(0.9 * nr)] : NAN;
    st->ref_in1 = nr ? (double)in1 / nr : NAN; st->ref_in5 = nr ? (double)in5 / nr : NAN;
    free(rel);
    return 0;
}

static int cmp_long(const void *a, const void *b) {
    long x = *(const long *)a, y = *(const long *)b;
    return (x > y) - (x < y);
}

/* a seeded uniform m of keep[0..nc) (a partial Fisher-Yates shuffle), left in keep[0..m)
 * in ascending order */
static void random_subset(long *keep, long nc, long m, uint64_t seed) {
    tg_rng r;
    tg_rng_seed(&r, seed);
    for (long i = 0; i < m; i++) {
        long j = i + (long)(((uint64_t)tg_rng_u32(&r) << 32 | tg_rng_u32(&r)) % (uint64_t)(nc - i));
        long t = keep[i]; keep[i] = keep[j]; keep[j] = t;
    }
    qsort(keep, (size_t)m, sizeof(long), cmp_long);
}

int flow_init(Scene *s, const FlowInitOpts *o, FlowInitStats *st) {
    memset(st, 0, sizeof *st);
    double t0 = tg_now();
    int n = s->n_images, rc = 0;
    if (scene_count(s, SPLIT_TRAIN) < 2) return tg_err("--init flow needs at least 2 training views");
    float **rgb = calloc((size_t)n, sizeof *rgb), **depth = calloc((size_t)n, sizeof *depth);
    float **sens = calloc((size_t)n, sizeof *sens), **pts = calloc((size_t)n, sizeof *pts);
    uint8_t **agree = calloc((size_t)n, sizeof *agree);
    if (!rgb || !depth || !sens || !pts || !agree) rc = tg_err("out of memory");
    for (int v = 0; v < n && rc == 0; v++) {
        SceneImage *im = &s->img[v];
        if (im->split != SPLIT_TRAIN) continue;
        int w, h;
        if (!(rgb[v] = image_read_rgb(im->path, &w, &h))) { rc = -1; break; }
        if (w != im->w || h != im->h) { rc = tg_err("'%s' is %dx%d, the scene says %dx%d", im->path, w, h, im->w, im->h); break; }
        size_t np = (size_t)w * h;
        if (!(depth[v] = malloc(np * sizeof(float))) || !(sens[v] = malloc(np * sizeof(float))) ||
            !(pts[v] = malloc(np * 3 * sizeof(float))) || !(agree[v] = calloc(np, 1)))
            rc = tg_err("out of memory");
    }
    if (rc == 0) rc = flow_depth_maps(s, (const float *const *)rgb, o, depth, sens, st);
    int consist = o->consist_min > 0 || o->thin != FLOW_THIN_RANDOM;
    if (rc == 0 && consist) rc = flow_consistency(s, depth, o, pts, agree, st);
    else if (rc == 0)
        for (int v = 0; v < n; v++) {
            const SceneImage *im = &s->img[v];
            if (im->split != SPLIT_TRAIN) continue;
            for (size_t p = 0; p < (size_t)im->w * im->h; p++) pixel_point(im, p, depth[v][p], &pts[v][3 * p]);
        }
    /* the candidates: every pixel with a depth, but one per fused group of pixels */
    long total = 0;
    for (int v = 0; v < n && rc == 0; v++)
        if (s->img[v].split == SPLIT_TRAIN)
            for (size_t p = 0; p < (size_t)s->img[v].w * s->img[v].h; p++) total += depth[v][p] > 0 && !(agree[v][p] & FLOW_AGREE_DUP);
    if (rc == 0 && total == 0) rc = tg_err("--init flow: no pixel passed the %s", o->consist_min > 0 ? "epipolar and consistency filters" : "epipolar filter");
    /* --flow-fill: the pixels left without a depth get one from their view's push-pull fill,
     * the least confident candidates (sensitivity infinite, no agreeing view) */
    long nfill = 0;
    for (int v = 0; v < n && rc == 0 && o->fill; v++) {
        const SceneImage *im = &s->img[v];
        if (im->split != SPLIT_TRAIN) continue;
        size_t np = (size_t)im->w * im->h;
        uint8_t *fl = malloc(np);
        long k = fl ? flow_fill_depth(depth[v], im->w, im->h, o->fill == 2, fl) : -1;
        if (k < 0) { free(fl); rc = tg_err("out of memory"); break; }
        for (size_t p = 0; p < np; p++) {
            if (!fl[p]) continue;
            pixel_point(im, p, depth[v][p], &pts[v][3 * p]);
            sens[v][p] = INFINITY; agree[v][p] = 0;
        }
        nfill += k;
        free(fl);
    }
    st->filled = nfill;
    /* the reference judges the depths the cloud is made of: the matched ones and the fills */
    if (rc == 0 && o->ref_n > 0) rc = score_ref(s, depth, pts, o, st);
    Cand *c = NULL;
    long *keep = NULL, m = 0;
    if (rc == 0) {
        /* the valid pixels in view, row, column order; which of them to keep. With fills the
         * target grows by their share, so the matched points keep the density they had */
        long flow_total = total;
        total += nfill;
        long target = o->target > 0 && nfill > 0 ? (long)llround((double)o->target * total / flow_total) : o->target;
        m = (target > 0 && target < total) ? target : total;
        c = malloc(sizeof *c * (size_t)total);
        keep = malloc(sizeof(long) * (size_t)total);
        float *xyz = malloc((size_t)12 * m);
        uint8_t *col = malloc((size_t)3 * m);
        if (!c || !keep || !xyz || !col) { free(xyz); free(col); rc = tg_err("out of memory"); }
        if (rc == 0) {
            long nc = 0;
            for (int v = 0; v < n; v++) {
                const SceneImage *im = &s->img[v];
                if (im->split != SPLIT_TRAIN) continue;
                for (size_t p = 0; p < (size_t)im->w * im->h; p++)
                    if (depth[v][p] > 0 && !(agree[v][p] & FLOW_AGREE_DUP)) {
                        Cand *e = &c[nc++];
                        e->v = v; e->p = (long)p; e->agree = agree[v][p] & FLOW_AGREE_MAX; e->sens = sens[v][p];
                        memcpy(e->xyz, &pts[v][3 * p], sizeof e->xyz);
                    }
            }
            for (long i = 0; i < total; i++) keep[i] = i;
            if (m < total && o->thin == FLOW_THIN_CONFIDENCE) {
                qsort(c, (size_t)total, sizeof *c, cmp_conf_q);
                qsort(c, (size_t)m, sizeof *c, cmp_vp_q);
            } else if (m < total && o->thin == FLOW_THIN_VOXEL) {
                long k = voxel_thin(c, total, m, &st->voxel);
                if (k < 0) rc = -1;
                else {
                    qsort(c, (size_t)k, sizeof *c, cmp_vp_q);
                    if (k > m) random_subset(keep, k, m, o->seed);
                    else m = k;
                }
            } else if (m < total) random_subset(keep, total, m, o->seed);
            for (long i = 0; i < m && rc == 0; i++) {
                const Cand *e = &c[keep[i]];
                memcpy(&xyz[3 * i], e->xyz, sizeof e->xyz);
                for (int k = 0; k < 3; k++) {
                    float cv = rgb[e->v][3 * e->p + k];
                    col[3 * i + k] = (uint8_t)lrintf((cv < 0 ? 0 : cv > 1 ? 1 : cv) * 255);
                }
            }
            if (rc == 0) {
                free(s->xyz); free(s->rgb);
                s->xyz = xyz; s->rgb = col; s->n_points = (int)m;
                st->points = m;
            } else { free(xyz); free(col); }
        }
    }
    free(c); free(keep);
    for (int v = 0; v < n; v++) {
        if (rgb) free(rgb[v]);
        if (depth) free(depth[v]);
        if (sens) free(sens[v]);
        if (pts) free(pts[v]);
        if (agree) free(agree[v]);
    }
    free(rgb); free(depth); free(sens); free(pts); free(agree);
    st->total_s = tg_now() - t0;
    return rc;
}
