/* flowcheck - the flow init (lib/vision/flow_init.c) on a synthetic scene with known depth:
 * two textured planes (a slanted one in front of a back wall) ray-cast from 3 known
 * cameras. Checks: (1) with the exact flow, depths are recovered to float precision;
 * (2) endpoints moved off the epipolar line by more than the threshold are rejected,
 * by less are snapped back (depth still exact); (3) with OpenCV DIS flow, the median
 * relative depth error on kept pixels is <= 2%; (4) the forward-backward check removes the
 * worse estimates; (5) multi-view consistency (flow_consistency) keeps nearly every true
 * depth and fuses it exactly, (6) lowers the error tail of the DIS depths, and (7) removes
 * a ghost layer: a block of one view's depths pushed 8% back; (8) stereo on the pairs
 * rectified with the known poses (FLOW_SGBM), the other camera left or right, and (9) above
 * or below, recovers the depths to a median 1.5% / 2.5% (measured 1.0% / 1.8%: SGBM's
 * sub-pixel disparities on these 15-30 px disparities read about 1% short, where DIS's
 * depths are within 0.2%); the init's hard cases: (10) a textureless wall (its flow-made
 * depths pass every geometric test; --flow-texture removes them), (11) a repeated pattern
 * (the consistency check removes most of the aliased depths, not all), (12) a tiny baseline
 * (the least sensitive estimate wins, --flow-pick near takes the tiny pair's; alone,
 * --flow-sens-max removes it), (13) pixels seen by
 * one view only (none gets a depth; with the push-pull fill, each gets one from the surface
 * beside it, within a median 5%); (14) plane-sweep stereo over the known poses (FLOW_SWEEP)
 * recovers the lateral pairs' depths to a median 1% (measured 0.3%) and, where SGBM's
 * rectification fails (a mostly forward baseline: 7% of the pixels kept, at absurd depths),
 * keeps over 40% (measured 77%) at a median 2% (0.3%). Prints "ok"/"FAIL" lines. */
#include "flow.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fails = 0;
#define CHECK(cond, ...) do { if (cond) { printf("ok   "); } else { printf("FAIL "); fails++; } printf(__VA_ARGS__); printf("\n"); } while (0)

enum { W = 320, H = 240 };
/* the bound on the median relative error of the filled one-view pixels (measured 2.7%) */
#define FILL_MED 0.05

static double hash2(int i, int j, int k) {
    uint32_t h = (uint32_t)i * 374761393u + (uint32_t)j * 668265263u + (uint32_t)k * 2147483647u;
    h = (h ^ (h >> 13)) * 1274126177u;
    return ((h ^ (h >> 16)) & 0xffffff) / (double)0xffffff;
}
static double vnoise(double s, double t, int k) {
    int i = (int)floor(s), j = (int)floor(t);
    double fs = s - i, ft = t - j;
    fs = fs * fs * (3 - 2 * fs); ft = ft * ft * (3 - 2 * ft);
    double a = hash2(i, j, k), b = hash2(i + 1, j, k), c = hash2(i, j + 1, k), d = hash2(i + 1, j + 1, k);
    return (a * (1 - fs) + b * fs) * (1 - ft) + (c * (1 - fs) + d * fs) * ft;
}
/* the scene's texture: TEX_NOISE (value noise on both planes), TEX_FLAT_WALL (the back wall
 * one flat grey), TEX_STRIPES (both planes vertical stripes of period 0.1: about 5 px on the
 * wall, where the pair disparities are 10-12 px) */
enum { TEX_NOISE, TEX_FLAT_WALL, TEX_STRIPES };
static int tex_mode = TEX_NOISE;
static void texture(double s, double t, int plane, float *rgb) {
    if (tex_mode == TEX_FLAT_WALL && plane == 0) { rgb[0] = rgb[1] = rgb[2] = 0.5f; return; }
    if (tex_mode == TEX_STRIPES) {
        double v = 0.5 + 0.4 * sin(2 * M_PI * s / 0.1);
        for (int c = 0; c < 3; c++) rgb[c] = (float)v;
        return;
    }
    for (int c = 0; c < 3; c++) {
        double v = 0.5 * vnoise(3 * s, 3 * t, 10 * plane + c) + 0.3 * vnoise(7 * s, 7 * t, 10 * plane + c + 3)
                 + 0.2 * vnoise(15 * s, 15 * t, 10 * plane + c + 6);
        rgb[c] = (float)(0.1 + 0.8 * v);
    }
}

/* first hit of the world ray o + l d: returns l, plane id and (s, t) on the plane */
static double cast(const double o[3], const double d[3], int *plane, double *s, double *t) {
    double best = INFINITY;
    /* front: z = 3.5 + 0.25 x, for x in [-1.6, 0.2], |y| < 1.2 */
    double den = d[2] - 0.25 * d[0];
    if (fabs(den) > 1e-12) {
        double l = (3.5 + 0.25 * o[0] - o[2]) / den;
        double x = o[0] + l * d[0], y = o[1] + l * d[1];
        if (l > 0 && x > -1.6 && x < 0.2 && fabs(y) < 1.2) { best = l; *plane = 1; *s = x; *t = y; }
    }
    double l = (6.0 - o[2]) / d[2];
    if (l > 0 && l < best) { best = l; *plane = 0; *s = o[0] + l * d[0]; *t = o[1] + l * d[1]; }
    return best;
}

static void make_cam_at(SceneImage *im, double cxw, double cyw, double czw, double yaw, const char *name) {
    memset(im, 0, sizeof *im);
    snprintf(im->name, sizeof im->name, "%s", name);
    im->w = W; im->h = H; im->fx = im->fy = 280; im->cx = W / 2.0 + 3; im->cy = H / 2.0 - 2;
    double c = cos(yaw), s = sin(yaw);
    double R[9] = {c, 0, -s, 0, 1, 0, s, 0, c};   /* world -> camera */
    memcpy(im->R, R, sizeof R);
    double C[3] = {cxw, cyw, czw};
    for (int i = 0; i < 3; i++) im->t[i] = -(R[3 * i] * C[0] + R[3 * i + 1] * C[1] + R[3 * i + 2] * C[2]);
    im->split = SPLIT_TRAIN;
}
static void make_cam(SceneImage *im, double cxw, double cyw, double yaw, const char *name) { make_cam_at(im, cxw, cyw, 0, yaw, name); }

static void ray(const SceneImage *im, double px, double py, double o[3], double d[3]) {
    double rc[3] = {(px - im->cx) / im->fx, (py - im->cy) / im->fy, 1};
    for (int k = 0; k < 3; k++) {
        o[k] = -(im->R[k] * im->t[0] + im->R[3 + k] * im->t[1] + im->R[6 + k] * im->t[2]);
        d[k] = im->R[k] * rc[0] + im->R[3 + k] * rc[1] + im->R[6 + k] * rc[2];
    }
}

/* 3x3 supersampled render and the true z-depth at pixel centres */
static void render(const SceneImage *im, float *rgb, float *z) {
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            float acc[3] = {0, 0, 0};
            for (int sy = 0; sy < 3; sy++)
                for (int sx = 0; sx < 3; sx++) {
                    double o[3], d[3], s, t; int pl = 0; float c[3];
                    ray(im, x + (sx + 0.5) / 3, y + (sy + 0.5) / 3, o, d);
                    cast(o, d, &pl, &s, &t);
                    texture(s, t, pl, c);
                    for (int k = 0; k < 3; k++) acc[k] += c[k] / 9;
                }
            memcpy(rgb + 3 * ((size_t)y * W + x), acc, sizeof acc);
            double o[3], d[3], s, t; int pl;
            ray(im, x + 0.5, y + 0.5, o, d);
            z[(size_t)y * W + x] = (float)cast(o, d, &pl, &s, &t);   /* ray z component is 1 in camera */
        }
}

/* exact flow src -> dst from the true depth */
static void true_flow(const SceneImage *a, const SceneImage *b, const float *za, float *flow) {
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t p = (size_t)y * W + x;
            double o[3], d[3], X[3], c[3];
            ray(a, x + 0.5, y + 0.5, o, d);
            for (int k = 0; k < 3; k++) X[k] = o[k] + za[p] * d[k];
            for (int i = 0; i < 3; i++) c[i] = b->R[3 * i] * X[0] + b->R[3 * i + 1] * X[1] + b->R[3 * i + 2] * X[2] + b->t[i];
            flow[2 * p] = (float)(b->fx * c[0] / c[2] + b->cx - (x + 0.5));
            flow[2 * p + 1] = (float)(b->fy * c[1] / c[2] + b->cy - (y + 0.5));
        }
}

static int cmp_f(const void *a, const void *b) { float x = *(const float *)a, y = *(const float *)b; return (x > y) - (x < y); }

/* the inputs of one stereo pair (a, b): both renders as 8-bit grey, a -> b as x_b = R x_a + t
 * from the two world -> camera poses, and the intrinsics as fx fy cx cy */
static void pair_inputs(const SceneImage *a, const float *rgba, const SceneImage *b, const float *rgbb, uint8_t *ga,
                        uint8_t *gb, double Rab[9], double tab[3], double ka[4], double kb[4]) {
    for (size_t p = 0; p < (size_t)W * H; p++) {
        ga[p] = (uint8_t)lrintf(fminf(fmaxf(0.299f * rgba[3 * p] + 0.587f * rgba[3 * p + 1] + 0.114f * rgba[3 * p + 2], 0), 1) * 255);
        gb[p] = (uint8_t)lrintf(fminf(fmaxf(0.299f * rgbb[3 * p] + 0.587f * rgbb[3 * p + 1] + 0.114f * rgbb[3 * p + 2], 0), 1) * 255);
    }
    double Rt[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) Rt[3 * i + j] = a->R[3 * j + i];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) Rab[3 * i + j] = b->R[3 * i] * Rt[j] + b->R[3 * i + 1] * Rt[3 + j] + b->R[3 * i + 2] * Rt[6 + j];
    for (int i = 0; i < 3; i++) tab[i] = b->t[i] - (Rab[3 * i] * a->t[0] + Rab[3 * i + 1] * a->t[1] + Rab[3 * i + 2] * a->t[2]);
    ka[0] = a->fx; ka[1] = a->fy; ka[2] = a->cx; ka[3] = a->cy;
    kb[0] = b->fx; kb[1] = b->fy; kb[2] = b->cx; kb[3] = b->cy;
}

/* the plane id at each pixel centre, and whether its surface point is inside another view */
static void surface(const SceneImage *im, const SceneImage *others, int no, uint8_t *plane, uint8_t *shared) {
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double o[3], d[3], s, t, X[3]; int pl = 0;
            ray(im, x + 0.5, y + 0.5, o, d);
            double l = cast(o, d, &pl, &s, &t);
            for (int k = 0; k < 3; k++) X[k] = o[k] + l * d[k];
            int in = 0;
            for (int j = 0; j < no; j++) {
                const SceneImage *b = &others[j];
                double c[3];
                for (int i = 0; i < 3; i++) c[i] = b->R[3 * i] * X[0] + b->R[3 * i + 1] * X[1] + b->R[3 * i + 2] * X[2] + b->t[i];
                double u = b->fx * c[0] / c[2] + b->cx, v = b->fy * c[1] / c[2] + b->cy;
                in |= c[2] > 0 && u >= 0 && u <= W && v >= 0 && v <= H;
            }
            plane[(size_t)y * W + x] = (uint8_t)pl;
            shared[(size_t)y * W + x] = (uint8_t)in;
        }
}

/* the depths of one view over a mask: pixels in it, kept, median relative error, share
 * within 5%, non-finite or negative */
typedef struct { long n, kept, bad; double med, in5; } MaskStats;
static MaskStats mask_stats(const float *depth, const float *z, const uint8_t *mask, float *rel) {
    MaskStats m = {0};
    long k = 0, w5 = 0;
    for (size_t p = 0; p < (size_t)W * H; p++) {
        if (!mask[p]) continue;
        m.n++;
        if (!isfinite(depth[p]) || depth[p] < 0) { m.bad++; continue; }
        if (depth[p] > 0) { rel[k] = fabsf(depth[p] - z[p]) / z[p]; w5 += rel[k] <= 0.05f; k++; }
    }
    m.kept = k;
    qsort(rel, (size_t)k, 4, cmp_f);
    m.med = k ? rel[k / 2] : 0;
    m.in5 = k ? (double)w5 / k : 0;
    return m;
}


/* relative depth errors of the kept pixels (depth > 0) against the truth: count, median, p90 */
static long depth_errors(float *const *depth, float *const *z, int nv, size_t np, float *rel, double *med, double *p90) {
    long m = 0;
    for (int v = 0; v < nv; v++)
        for (size_t p = 0; p < np; p++)
            if (depth[v][p] > 0) rel[m++] = fabsf(depth[v][p] - z[v][p]) / z[v][p];
    qsort(rel, (size_t)m, 4, cmp_f);
    *med = m ? rel[m / 2] : 1; *p90 = m ? rel[(long)(0.9 * m)] : 1;
    return m;
}

/* the depth maps of every view of s by flow method `method` (2 neighbours, 1 px), scored
 * against the true depths z: the kept count (0 when the maps fail), the median and p90 of the
 * relative error, and how many depths are negative or not finite */
static long method_maps(const Scene *s, float *const *rgb, float *const *z, float **depth, float *rel, int method,
                        double *med, double *p90, long *bad) {
    FlowInitOpts o = {.near_n = 2, .epi_px = 1.0, .method = method};
    FlowInitStats st = {0};
    size_t np = (size_t)W * H;
    *med = *p90 = 1; *bad = 0;
    if (flow_depth_maps(s, (const float *const *)rgb, &o, depth, NULL, &st) != 0) return 0;
    for (int v = 0; v < s->n_images; v++)
        for (size_t p = 0; p < np; p++) *bad += !isfinite(depth[v][p]) || depth[v][p] < 0;
    return depth_errors(depth, z, s->n_images, np, rel, med, p90);
}

/* the DIS depth maps of views im[0..2] (the scene as tex_mode draws it; views not SPLIT_TRAIN
 * get none) with the extra options of x (texture, sens_max, pick_near), raw into depth and, with the
 * consistency check (1 view, 1%, 1 px), into cdepth; true depths into z */
static int dis_maps(SceneImage *im, const FlowInitOpts *x, float **rgb, float **z, float **depth, float **cdepth) {
    Scene s = {.n_images = 3, .img = im};
    for (int v = 0; v < 3; v++) { render(&im[v], rgb[v], z[v]); memset(depth[v], 0, (size_t)W * H * 4); }
    FlowInitOpts o = {.near_n = 2, .epi_px = 1.0, .preset = 2, .texture = x->texture, .sens_max = x->sens_max,
                      .pick_near = x->pick_near};
    FlowInitStats st = {0};
    if (flow_depth_maps(&s, (const float *const *)rgb, &o, depth, NULL, &st) < 0) return -1;
    float *pts[3];
    uint8_t *agree[3];
    for (int v = 0; v < 3; v++) { pts[v] = malloc((size_t)W * H * 12); agree[v] = malloc((size_t)W * H); memcpy(cdepth[v], depth[v], (size_t)W * H * 4); }
    FlowInitOpts oc = o;
    oc.consist_min = 1; oc.consist_rel = 0.01; oc.consist_px = 1;
    int rc = flow_consistency(&s, cdepth, &oc, pts, agree, &st);
    for (int v = 0; v < 3; v++) { free(pts[v]); free(agree[v]); }
    return rc;
}

/* the fill at an occluding edge: a front surface (depth 1) beside a back one (4) with a
 * 10-pixel band of holes between, the pixels an occluder hides from the other views. The
 * blend (--flow-fill 1) puts the band at depths between the two, floaters; the far-biased
 * fill (2) puts every hole on the surface behind. */
static void fill_edge(void) {
    enum { FW = 64, FH = 48 };
    static float d[FW * FH];
    static uint8_t f[FW * FH];
    long between[2] = {0}, behind[2] = {0}, n[2] = {0};
    for (int far = 0; far < 2; far++) {
        for (int y = 0; y < FH; y++)
            for (int x = 0; x < FW; x++) d[y * FW + x] = x < 27 ? 1.0f : x >= 37 ? 4.0f : 0;
        n[far] = flow_fill_depth(d, FW, FH, far, f);
        for (int p = 0; p < FW * FH; p++)
            if (f[p]) { between[far] += d[p] > 1.01f && d[p] < 3.99f; behind[far] += d[p] == 4.0f; }
    }
    CHECK(n[0] == 10 * FH && n[1] == n[0] && between[0] > n[0] / 2 && between[1] == 0 && behind[1] == n[1],
          "fill at an occluding edge (a 10 px band of holes between depths 1 and 4): the blend puts %ld of %ld between "
          "the surfaces, the far-biased fill %ld (%ld on the surface behind)", between[0], n[0], between[1], behind[1]);
}

/* (10)-(13) the init's hard cases, on one view of three: what is kept is finite and bounded
 * in error, what is recoverable stays covered, and where an option is needed it is named */
static void hard_cases(const SceneImage *im0, float *rel) {
    size_t np = (size_t)W * H;
    float *rgb[3], *z[3], *d[3], *c[3];
    for (int v = 0; v < 3; v++) { rgb[v] = malloc(np * 12); z[v] = malloc(np * 4); d[v] = malloc(np * 4); c[v] = malloc(np * 4); }
    uint8_t *plane = malloc(np), *shared = malloc(np), *wall = malloc(np), *front = malloc(np), *all = malloc(np);
    SceneImage im[3];
    memcpy(im, im0, sizeof im);
    const FlowInitOpts none = {0}, tex = {.texture = 1}, sens = {.sens_max = 0.02}, pnear = {.pick_near = 1};
    for (size_t p = 0; p < np; p++) all[p] = 1;
    surface(&im[1], im, 1, plane, shared);
    for (size_t p = 0; p < np; p++) { wall[p] = plane[p] == 0; front[p] = plane[p] == 1; }

    /* (10) a textureless back wall: DIS fills it from the front plane's flow, consistently in
     * every view, so neither the epipolar nor the consistency test removes it; the texture
     * check (--flow-texture 1) does, and keeps the textured plane */
    tex_mode = TEX_FLAT_WALL;
    int rc = dis_maps(im, &none, rgb, z, d, c);
    MaskStats wr = mask_stats(d[1], z[1], wall, rel), wc = mask_stats(c[1], z[1], wall, rel);
    rc |= dis_maps(im, &tex, rgb, z, d, c);
    MaskStats wt = mask_stats(d[1], z[1], wall, rel), ft = mask_stats(d[1], z[1], front, rel);
    CHECK(rc == 0 && wr.bad + wt.bad == 0 && wr.kept > wr.n / 4 && wr.med > 0.1 && wc.kept > wr.kept / 2 &&
          wt.kept <= wt.n / 25 && ft.kept >= (long)(0.95 * ft.n) && ft.med <= 0.01,
          "hard case, a textureless wall: %ld of %ld wall pixels get a depth %.0f%% off (median), %ld after the consistency "
          "check; --flow-texture 1 leaves %ld (the band within 2 px of texture), and the textured plane keeps %ld of %ld at a median %.4f",
          wr.kept, wr.n, 100 * wr.med, wc.kept, wt.kept, ft.kept, ft.n, ft.med);

    /* (11) a repeated pattern: stripes of period 5 px under disparities of 10-12 px. Both
     * neighbours are 0.25 away, so a match one period off is consistent between them too:
     * the consistency check removes most depths, and what it keeps is not bounded */
    tex_mode = TEX_STRIPES;
    rc = dis_maps(im, &none, rgb, z, d, c);
    MaskStats sr = mask_stats(d[1], z[1], all, rel), sc = mask_stats(c[1], z[1], all, rel);
    CHECK(rc == 0 && sr.bad == 0 && sc.kept <= sr.kept / 2,
          "hard case, a repeated pattern: %ld of %ld pixels get a depth (median error %.1f%%, %.0f%% within 5%%); the "
          "consistency check keeps %ld (median %.1f%%, %.0f%% within 5%%)",
          sr.kept, sr.n, 100 * sr.med, 100 * sr.in5, sc.kept, 100 * sc.med, 100 * sc.in5);

    /* (12) a tiny baseline: view 1's other views 5 mm away and 0.25 away: the least
     * sensitive estimate is the wide pair's; with the 5 mm one alone the depths are noise,
     * and --flow-sens-max 0.02 removes them; --flow-pick near takes the 5 mm pair's where
     * both give one (so its depths are that pair's noise, at the same coverage) */
    tex_mode = TEX_NOISE;
    SceneImage tb[3];
    memcpy(tb, im, sizeof tb);
    make_cam(&tb[0], 0.005, 0.04, 0.0, "a.png");
    rc = dis_maps(tb, &none, rgb, z, d, c);
    MaskStats tw = mask_stats(d[1], z[1], all, rel);
    rc |= dis_maps(tb, &pnear, rgb, z, d, c);
    MaskStats tn = mask_stats(d[1], z[1], all, rel);
    CHECK(rc == 0 && tn.bad == 0 && tn.kept == tw.kept && tn.med > 0.02,
          "--flow-pick near: beside the 0.25 baseline the 5 mm pair's estimates are kept (%ld pixels, as many as the "
          "default keeps, at a median %.3f against the default's %.4f)", tn.kept, tn.med, tw.med);
    tb[2].split = SPLIT_UNUSED;
    rc |= dis_maps(tb, &none, rgb, z, d, c);
    MaskStats tt = mask_stats(d[1], z[1], all, rel);
    rc |= dis_maps(tb, &sens, rgb, z, d, c);
    MaskStats ts = mask_stats(d[1], z[1], all, rel);
    CHECK(rc == 0 && tw.bad + tt.bad + ts.bad == 0 && tw.kept >= (long)(0.9 * np) && tw.med <= 0.01 && tt.med > 0.02 &&
          ts.kept <= tt.kept / 10,
          "hard case, a 5 mm baseline: beside a 0.25 one, %ld of %ld pixels at a median %.4f; alone, %ld at %.3f; "
          "--flow-sens-max 0.02 leaves %ld of them", tw.kept, tw.n, tw.med, tt.kept, tt.med, ts.kept);

    /* (13) pixels seen by one view only (view 0's left edge, outside views 1 and 2): their
     * flow endpoints leave the other images, and none gets a depth */
    rc = dis_maps(im, &none, rgb, z, d, c);
    surface(&im[0], im + 1, 2, plane, shared);
    for (size_t p = 0; p < np; p++) plane[p] = !shared[p];
    MaskStats orw = mask_stats(d[0], z[0], plane, rel);
    CHECK(rc == 0 && orw.n > 500 && orw.kept <= orw.n / 100 && orw.bad == 0,
          "hard case, pixels seen by one view only: %ld of %ld get a depth", orw.kept, orw.n);
    /* with the fill (--flow-fill 1) every one of them gets a depth from the surfaces beside
     * them, finite and positive, and the matched depths stay as they were */
    memcpy(c[0], d[0], np * 4);
    uint8_t *fl = malloc(np);
    long nf = flow_fill_depth(d[0], W, H, 0, fl), changed = 0;
    for (size_t p = 0; p < np; p++) changed += c[0][p] > 0 && d[0][p] != c[0][p];
    MaskStats orf = mask_stats(d[0], z[0], plane, rel), allf = mask_stats(d[0], z[0], all, rel);
    CHECK(rc == 0 && nf > 0 && orf.kept == orf.n && orf.bad == 0 && allf.kept == allf.n && changed == 0 && orf.med <= FILL_MED,
          "hard case, pixels seen by one view only, --flow-fill: %ld of %ld get a depth at a median %.1f%% (bound %.0f%%); "
          "%ld holes filled in all, %ld matched depths changed",
          orf.kept, orf.n, 100 * orf.med, 100 * FILL_MED, nf, changed);
    free(fl);
    for (int v = 0; v < 3; v++) { free(rgb[v]); free(z[v]); free(d[v]); free(c[v]); }
    free(plane); free(shared); free(wall); free(front); free(all);
}

int main(void) {
    SceneImage im[3];
    make_cam(&im[0], -0.25, 0.00, 0.04, "a.png");
    make_cam(&im[1], 0.00, 0.04, 0.00, "b.png");
    make_cam(&im[2], 0.25, -0.02, -0.04, "c.png");
    size_t np = (size_t)W * H;
    float *rgb[3], *z[3];
    for (int v = 0; v < 3; v++) { rgb[v] = malloc(np * 12); z[v] = malloc(np * 4); render(&im[v], rgb[v], z[v]); }
    float *flow = malloc(np * 8), *d = malloc(np * 4), *sn = malloc(np * 4), *epi = malloc(np * 4);

    /* (1) exact flow: exact depth */
    true_flow(&im[1], &im[0], z[1], flow);
    flow_pair_depth(&im[1], &im[0], flow, 1.0, d, sn, epi, 0);
    double worst = 0, worst_epi = 0; long kept = 0;
    for (size_t p = 0; p < np; p++) {
        if (epi[p] > worst_epi) worst_epi = epi[p];
        if (d[p] > 0) { kept++; double e = fabs(d[p] - z[1][p]) / z[1][p]; if (e > worst) worst = e; }
    }
    CHECK(kept > (long)(0.9 * np) && worst < 1e-4 && worst_epi < 1e-2,
          "exact flow: %ld/%zu pixels kept, worst relative depth error %.2e, worst epipolar distance %.2e px", kept, np, worst, worst_epi);

    /* (2) off the epipolar line: perpendicular offsets of 2 px are rejected, 0.6 px snapped back */
    float *f2 = malloc(np * 8);
    long kept2 = 0, kept06 = 0; double worst06 = 0;
    /* the epipolar line of each pixel: through the projections of two points on its ray */
    float *nrm = malloc(np * 8);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t p = (size_t)y * W + x;
            double o[3], dd[3], uv[2][2];
            ray(&im[1], x + 0.5, y + 0.5, o, dd);
            for (int q = 0; q < 2; q++) {
                double X[3], c[3], l = q ? 2.0 * z[1][p] : z[1][p];
                for (int k = 0; k < 3; k++) X[k] = o[k] + l * dd[k];
                for (int i = 0; i < 3; i++) c[i] = im[0].R[3 * i] * X[0] + im[0].R[3 * i + 1] * X[1] + im[0].R[3 * i + 2] * X[2] + im[0].t[i];
                uv[q][0] = im[0].fx * c[0] / c[2] + im[0].cx; uv[q][1] = im[0].fy * c[1] / c[2] + im[0].cy;
            }
            double ex = uv[1][0] - uv[0][0], ey = uv[1][1] - uv[0][1], n = sqrt(ex * ex + ey * ey);
            nrm[2 * p] = (float)(-ey / n); nrm[2 * p + 1] = (float)(ex / n);
        }
    for (int pass = 0; pass < 2; pass++) {
        double off = pass == 0 ? 2.0 : 0.6;
        for (size_t p = 0; p < np; p++) {
            f2[2 * p] = (float)(flow[2 * p] + off * nrm[2 * p]);
            f2[2 * p + 1] = (float)(flow[2 * p + 1] + off * nrm[2 * p + 1]);
        }
        flow_pair_depth(&im[1], &im[0], f2, 1.0, d, sn, epi, 0);
        for (size_t p = 0; p < np; p++)
            if (d[p] > 0) {
                if (pass == 0) kept2++;
                else { kept06++; double e = fabs(d[p] - z[1][p]) / z[1][p]; if (e > worst06) worst06 = e; }
            }
    }
    CHECK(kept2 == 0, "endpoints 2 px off the epipolar line: %ld of %zu kept (want 0)", kept2, np);
    CHECK(kept06 > (long)(0.9 * np) && worst06 < 1e-3,
          "endpoints 0.6 px off the line: %ld kept, snapped back, worst relative depth error %.2e", kept06, worst06);

    /* (3) DIS flow, the full depth-map path with two neighbours per view */
    Scene s = {0};
    s.n_images = 3; s.img = im;
    FlowInitOpts o = {.near_n = 2, .epi_px = 1.0, .preset = 2};
    FlowInitStats st = {0};
    float *depth[3];
    for (int v = 0; v < 3; v++) depth[v] = malloc(np * 4);
    int rc = flow_depth_maps(&s, (const float *const *)rgb, &o, depth, NULL, &st);
    CHECK(rc == 0, "flow_depth_maps runs: %s", rc == 0 ? "" : tg_errmsg());
    float *rel = malloc(3 * np * 4);
    double med, p90;
    long m = rc == 0 ? depth_errors(depth, z, 3, np, rel, &med, &p90) : 0;
    CHECK(rc == 0 && m > (long)(0.5 * 3 * np) && med <= 0.02,
          "DIS flow: %.1f%% of pixels kept (epipolar filter kept %.1f%% of pair estimates), median relative depth error %.4f, p90 %.4f",
          100.0 * m / (3 * np), 100.0 * st.pair_kept / (st.pair_pixels ? st.pair_pixels : 1), med, p90);
    /* (4) the same with the forward-backward check (--flow-fb 1): fewer pixels, and the
     * ones it removes were the worse ones (the tail of the error falls) */
    FlowInitOpts ofb = o;
    ofb.fb_px = 1.0;
    FlowInitStats st2 = {0};
    int rc2 = flow_depth_maps(&s, (const float *const *)rgb, &ofb, depth, NULL, &st2);
    double med2, p90b;
    long m2 = rc2 == 0 ? depth_errors(depth, z, 3, np, rel, &med2, &p90b) : 0;
    CHECK(rc2 == 0 && m2 < m && m2 > (long)(0.5 * 3 * np) && st2.pair_fb_rejected > 0 && med2 <= med && p90b <= p90,
          "DIS flow + forward-backward check at 1 px: %.1f%% of pixels kept (%ld estimates removed), median relative depth error %.4f, p90 %.4f",
          100.0 * m2 / (3 * np), st2.pair_fb_rejected, med2, p90b);

    /* (5) consistency on the true depths: nearly all kept, the fused points on the surface */
    FlowInitOpts oc = o;
    oc.consist_min = 1; oc.consist_rel = 0.01; oc.consist_px = 1;
    float *pts[3];
    uint8_t *agree[3];
    for (int v = 0; v < 3; v++) { pts[v] = malloc(np * 12); agree[v] = malloc(np); memcpy(depth[v], z[v], np * 4); }
    FlowInitStats st3 = {0};
    flow_consistency(&s, depth, &oc, pts, agree, &st3);
    double worst5 = 0;
    for (int v = 0; v < 3; v++)
        for (size_t p = 0; p < np; p++)
            if (depth[v][p] > 0) {
                const float *X = &pts[v][3 * p];
                double zc = im[v].R[6] * X[0] + im[v].R[7] * X[1] + im[v].R[8] * X[2] + im[v].t[2];
                double e = fabs(zc - z[v][p]) / z[v][p];
                if (e > worst5) worst5 = e;
            }
    CHECK(st3.consist_checked == (long)(3 * np) && st3.consist_kept > (long)(0.85 * 3 * np) && worst5 < 0.01 &&
          st3.consist_points > st3.consist_kept / 4 && st3.consist_points < st3.consist_kept / 2,
          "consistency on the true depths: %ld of %ld kept (%.2f agreeing views on average) in %ld fused points, "
          "worst fused relative depth error %.2e", st3.consist_kept, st3.consist_checked, st3.consist_agree, st3.consist_points, worst5);

    /* (6) on the DIS depths: fewer pixels, a lower error tail (the fused point's depth) */
    flow_depth_maps(&s, (const float *const *)rgb, &o, depth, NULL, &st);
    float *raw[3];
    for (int v = 0; v < 3; v++) { raw[v] = malloc(np * 4); memcpy(raw[v], depth[v], np * 4); }
    FlowInitStats st4 = {0};
    flow_consistency(&s, depth, &oc, pts, agree, &st4);
    float *fz[3];
    for (int v = 0; v < 3; v++) {
        fz[v] = malloc(np * 4);
        for (size_t p = 0; p < np; p++) {
            const float *X = &pts[v][3 * p];
            fz[v][p] = depth[v][p] > 0 ? (float)(im[v].R[6] * X[0] + im[v].R[7] * X[1] + im[v].R[8] * X[2] + im[v].t[2]) : 0;
        }
    }
    double med6, p906;
    long m6 = depth_errors(fz, z, 3, np, rel, &med6, &p906);
    CHECK(m6 < m && m6 > (long)(0.4 * 3 * np) && med6 <= med && p906 < p90,
          "DIS flow + consistency (1 view, 1%%, 1 px): %.1f%% of pixels kept, median relative depth error %.4f (%.4f without), p90 %.4f (%.4f)",
          100.0 * m6 / (3 * np), med6, med, p906, p90);

    /* (7) a ghost layer: 100 x 80 pixels of view 1's DIS depths 8% too far are removed */
    for (int v = 0; v < 3; v++) memcpy(depth[v], raw[v], np * 4);
    long ghost = 0, ghost_kept = 0;
    for (int y = 80; y < 160; y++)
        for (int x = 110; x < 210; x++)
            if (depth[1][(size_t)y * W + x] > 0) { depth[1][(size_t)y * W + x] *= 1.08f; ghost++; }
    FlowInitStats st5 = {0};
    flow_consistency(&s, depth, &oc, pts, agree, &st5);
    for (int y = 80; y < 160; y++)
        for (int x = 110; x < 210; x++) ghost_kept += depth[1][(size_t)y * W + x] > 0;
    CHECK(ghost > 4000 && ghost_kept <= ghost / 50 && st5.consist_kept > st4.consist_kept - 3 * ghost,
          "a ghost layer (%ld depths of one view 8%% too far): %ld kept; %ld depths kept in all (%ld without the ghost)",
          ghost, ghost_kept, st5.consist_kept, st4.consist_kept);
    /* (8) stereo on the rectified pairs (FLOW_SGBM): view 1 pairs with a camera on its left
     * and one on its right (mirrored for SGBM), both with rotation between them */
    double med8, p908;
    long nonfinite, m8 = method_maps(&s, rgb, z, depth, rel, FLOW_SGBM, &med8, &p908, &nonfinite);
    CHECK(m8 > (long)(0.6 * 3 * np) && med8 <= 0.015 && p908 <= 0.05 && nonfinite == 0,
          "SGBM on the rectified pairs: %.1f%% of pixels kept, median relative depth error %.4f, p90 %.4f, %ld non-finite",
          100.0 * m8 / (3 * np), med8, p908, nonfinite);
    /* (9) a vertical baseline (a camera 0.2 above view 1, and one 0.2 below): transposed for SGBM */
    for (int up = 0; up < 2; up++) {
        SceneImage vb;
        make_cam(&vb, 0.00, up ? -0.16 : 0.24, 0.00, "v.png");
        float *vrgb = malloc(np * 12), *vz = malloc(np * 4);
        render(&vb, vrgb, vz);
        uint8_t *ga = malloc(np), *gb = malloc(np);
        double Rab[9], tab[3], ka[4], kb[4];
        pair_inputs(&im[1], rgb[1], &vb, vrgb, ga, gb, Rab, tab, ka, kb);
        int rc9 = cv_stereo_flow(ga, W, H, ka, gb, W, H, kb, Rab, tab, 80, 5, 100, flow);
        flow_pair_depth(&im[1], &vb, flow, 1.0, d, sn, epi, 0);
        float *one[1] = {d}, *zt[1] = {z[1]};
        double med9 = 1, p909 = 1;
        long m9 = rc9 == 0 ? depth_errors(one, zt, 1, np, rel, &med9, &p909) : 0;
        CHECK(rc9 == 0 && m9 > (long)(0.5 * np) && med9 <= 0.025 && p909 <= 0.05,
              "SGBM, vertical baseline (the other camera %s): %.1f%% of pixels kept, median relative depth error %.4f, p90 %.4f",
              up ? "above" : "below", 100.0 * m9 / np, med9, p909);
        free(vrgb); free(vz); free(ga); free(gb);
    }
    /* (14) plane-sweep stereo over the known poses (FLOW_SWEEP): the lateral pairs of (8), and a
     * pair whose baseline is mostly forward (0.5 along the view axis, 0.05 across), where
     * rectification puts the epipole inside the image; SGBM on that pair for comparison */
    double med14, p9014;
    long nonfinite14, m14 = method_maps(&s, rgb, z, depth, rel, FLOW_SWEEP, &med14, &p9014, &nonfinite14);
    CHECK(m14 > (long)(0.6 * 3 * np) && med14 <= 0.01 && p9014 <= 0.05 && nonfinite14 == 0,
          "plane sweep on the lateral pairs: %.1f%% of pixels kept, median relative depth error %.4f, p90 %.4f, %ld non-finite",
          100.0 * m14 / (3 * np), med14, p9014, nonfinite14);
    {
        SceneImage fw;
        make_cam_at(&fw, 0.05, 0.00, 0.5, 0.00, "f.png");
        float *frgb = malloc(np * 12), *fz = malloc(np * 4);
        render(&fw, frgb, fz);
        uint8_t *ga = malloc(np), *gb = malloc(np);
        double Rab[9], tab[3], ka[4], kb[4];
        pair_inputs(&im[1], rgb[1], &fw, frgb, ga, gb, Rab, tab, ka, kb);
        float *one[1] = {d}, *zt[1] = {z[1]};
        int rcw = cv_sweep_flow(ga, W, H, ka, gb, W, H, kb, Rab, tab, 80, 7, 0.5, flow);
        flow_pair_depth(&im[1], &fw, flow, 1.0, d, sn, epi, 0);
        double medw = 1, p90w = 1;
        long mw = rcw == 0 ? depth_errors(one, zt, 1, np, rel, &medw, &p90w) : 0;
        int rcs = cv_stereo_flow(ga, W, H, ka, gb, W, H, kb, Rab, tab, 80, 5, 100, flow);
        flow_pair_depth(&im[1], &fw, flow, 1.0, d, sn, epi, 0);
        double meds = 1, p90s = 1;
        long ms = rcs == 0 ? depth_errors(one, zt, 1, np, rel, &meds, &p90s) : 0;
        CHECK(rcw == 0 && mw > (long)(0.4 * np) && medw <= 0.02,
              "plane sweep, forward baseline: %.1f%% of pixels kept, median relative depth error %.4f, p90 %.4f "
              "(SGBM on the rectified pair: %.1f%%, %.4f, p90 %.4f)",
              100.0 * mw / np, medw, p90w, 100.0 * ms / np, meds, p90s);
        free(frgb); free(fz); free(ga); free(gb);
    }
    fill_edge();
    hard_cases(im, rel);
    for (int v = 0; v < 3; v++) { free(pts[v]); free(agree[v]); free(raw[v]); free(fz[v]); }
    for (int v = 0; v < 3; v++) { free(rgb[v]); free(z[v]); free(depth[v]); }
    free(flow); free(d); free(sn); free(epi); free(f2); free(nrm); free(rel);
    printf("%d failed\n", fails);
    return fails ? 1 : 0;
}
