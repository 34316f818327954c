/* hardcases - numerical hard cases for the rasterizer (float, the trainer's build): each
 * scene is rendered forward and backward with a random cotangent; the image, alpha, depth
 * and every gradient must be finite, and each case has a defined result checked here.
 *
 * Cases: Gaussians at, just in front of, behind and far behind the near plane (z <= 0.2
 * culls); straddling the image border and far beyond the 1.3 tan(fov) clamp; scales 1e-8
 * and 1e4; near-singular 2D covariances (a needle seen end-on, a flat disc edge-on);
 * opacity logits at +-30; zero-norm quaternions; 10^6 Gaussians on one pixel; colours far
 * below 0 and far above 1 (SH DC +-1e3); NaN-free with all of them at once. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "core.h"
#include "render.h"
#include "graph.h"
#include "train.h"   /* box_downsample */

static int fails = 0;
#define CHECK(c, ...) do { if (c) { printf("ok   "); } else { printf("FAIL "); fails++; } printf(__VA_ARGS__); printf("\n"); } while (0)

typedef struct { int n; float *mean, *scale, *rot, *opac, *sh; } Set;
static void set_zeros(Set *s, int n) {   /* every value 0 (gradient buffers) */
    s->n = n;
    s->mean = calloc((size_t)n * 3, 4); s->scale = calloc((size_t)n * 3, 4); s->rot = calloc((size_t)n * 4, 4);
    s->opac = calloc((size_t)n, 4); s->sh = calloc((size_t)n * SH_STRIDE, 4);
}
static void set_alloc(Set *s, int n) {   /* unit rotations, scale 0.05, opacity logit 2, grey */
    set_zeros(s, n);
    for (int i = 0; i < n; i++) {
        s->rot[4 * i] = 1;
        for (int k = 0; k < 3; k++) s->scale[3 * i + k] = logf(0.05f);
        s->opac[i] = 2;
        for (int c = 0; c < 3; c++) s->sh[(size_t)i * SH_STRIDE + c] = 0.5f;
    }
}
static void set_free(Set *s) { free(s->mean); free(s->scale); free(s->rot); free(s->opac); free(s->sh); }

static Cam camera(void) {
    Cam c = {0};
    c.w = 64; c.h = 48; c.fx = c.fy = 60; c.cx = 32; c.cy = 24;
    for (int k = 0; k < 9; k++) c.R[k] = k % 4 == 0;   /* identity: camera at the origin looking down +z */
    cam_finish(&c);
    return c;
}

static int finite_all(const float *a, size_t n) { for (size_t i = 0; i < n; i++) if (!isfinite(a[i])) return 0; return 1; }

/* forward + backward; returns 1 if everything is finite. *cover = summed alpha */
static int run(const char *name, Set *s, int sh_degree, double *cover, double *colour_sum) {
    Cam cam = camera();
    RenderCtx rc;
    render_ctx_init(&rc, 2);
    size_t np = (size_t)cam.w * cam.h;
    float *img = malloc(np * 3 * 4), *dep = malloc(np * 4), *alp = malloc(np * 4), *dimg = malloc(np * 3 * 4);
    tg_rng r; tg_rng_seed(&r, 7);
    for (size_t i = 0; i < np * 3; i++) dimg[i] = tg_rng_normal(&r);
    GaussIn g = {s->n, sh_degree, s->mean, s->scale, s->rot, s->opac, s->sh, NULL};
    float bg[3] = {0, 0, 0};
    RenderOut out = {img, dep, alp, NULL, NULL};
    int ok = render_forward(&rc, &g, &cam, bg, &out) == 0;
    Set d; set_zeros(&d, s->n);
    float *m2d = calloc((size_t)s->n * 2, 4);
    GaussGrad gg = {d.mean, d.scale, d.rot, d.opac, d.sh, m2d, NULL};
    ok = ok && render_backward(&rc, &g, &cam, bg, dimg, NULL, &gg) == 0;
    int fin_img = finite_all(img, np * 3) && finite_all(dep, np) && finite_all(alp, np);
    int fin_grad = finite_all(d.mean, (size_t)s->n * 3) && finite_all(d.scale, (size_t)s->n * 3) && finite_all(d.rot, (size_t)s->n * 4) &&
                   finite_all(d.opac, (size_t)s->n) && finite_all(d.sh, (size_t)s->n * SH_STRIDE) && finite_all(m2d, (size_t)s->n * 2);
    double a = 0, col = 0, inrange = 1;
    for (size_t i = 0; i < np; i++) { a += alp[i]; inrange = inrange && alp[i] >= 0 && alp[i] <= 1; }
    for (size_t i = 0; i < np * 3; i++) col += img[i];
    *cover = a; *colour_sum = col;
    CHECK(ok && fin_img && fin_grad && inrange, "%s: %d Gaussians, image/alpha/depth finite, alpha in [0,1], all gradients finite (alpha sum %.3g)",
          name, s->n, a);
    free(img); free(dep); free(alp); free(dimg); free(m2d); set_free(&d);
    render_ctx_free(&rc);
    return ok && fin_img && fin_grad;
}

/* one splat, rendered alone: every pixel's alpha must equal the reference rule evaluated
 * in double from its screen record, min(0.99, o exp(power)), 0 below 1/255 or power > 0.
 * Returns the worst difference, *nfar = pixels whose power lies below the blend's floor
 * (where it evaluates exp(BLEND_POWER_FLOOR), not exp(power)). */
static double alpha_rule_error(Set *s, int *nfar, int *ndrawn) {
    Cam cam = camera();
    RenderCtx rc;
    render_ctx_init(&rc, 2);
    size_t np = (size_t)cam.w * cam.h;
    float *img = malloc(np * 3 * 4), *alp = malloc(np * 4);
    GaussIn g = {s->n, 0, s->mean, s->scale, s->rot, s->opac, s->sh, NULL};
    float bg[3] = {0, 0, 0};
    RenderOut out = {img, NULL, alp, NULL, NULL};
    double worst = render_forward(&rc, &g, &cam, bg, &out) == 0 ? 0 : 1e9;
    const Splat *sp = &rc.proj.splat[0];
    *nfar = *ndrawn = 0;
    for (int y = 0; y < cam.h; y++)
        for (int x = 0; x < cam.w; x++) {
            double dx = sp->x - x, dy = sp->y - y;
            double pw = -0.5 * (sp->ca * dx * dx + sp->cc * dy * dy) - sp->cb * dx * dy;
            double a = fmin(0.99, sp->o * exp(pw));
            if (!rc.proj.radius[0] || pw > 0 || a < 1.0 / 255) a = 0;
            *nfar += rc.proj.radius[0] && pw < BLEND_POWER_FLOOR;
            *ndrawn += a > 0;
            double e = fabs(a - alp[(size_t)y * cam.w + x]);
            if (e > worst) worst = e;
        }
    free(img); free(alp);
    render_ctx_free(&rc);
    return worst;
}

/* The blend evaluates only the lanes inside each splat's alpha >= 1/255 region: bin leaves
 * out the tiles its reach box misses, and the blend the lane vectors off its row chords
 * (render.h, splat_chord). That must drop no pixel the rule draws. 600 random splats, each
 * rendered alone: sizes from sub-pixel to larger than the image, anisotropic and needle-thin
 * at every angle, opacities from just above 1/255 to 1, centres on and off the image. Every
 * pixel's alpha is compared with the rule in double (inside the splat's 3-sigma tile rect,
 * as the reference); pixels within 1e-4 (relative) of the 1/255 cutoff are set aside, as
 * float and double may round those either way. */
static void culling_check(void) {
    Cam cam = camera();
    size_t np = (size_t)cam.w * cam.h;
    float *img = malloc(np * 3 * 4), *alp = malloc(np * 4), bg[3] = {0, 0, 0};
    tg_rng r; tg_rng_seed(&r, 5);
    int missed = 0, drawn = 0, border = 0, splats = 0;
    double worst = 0, lanes = 0;
    for (int it = 0; it < 600; it++) {
        Set s;
        set_alloc(&s, 1);
        s.mean[0] = 2.8f * (tg_rng_uniform(&r) - 0.5f); s.mean[1] = 2.2f * (tg_rng_uniform(&r) - 0.5f);
        s.mean[2] = 1 + 3 * tg_rng_uniform(&r);
        float base = logf(1e-3f) + (logf(0.5f) - logf(1e-3f)) * tg_rng_uniform(&r);
        for (int k = 0; k < 3; k++) s.scale[k] = base + 3 * (tg_rng_uniform(&r) - 0.5f);
        if (it % 4 == 0) { s.scale[it % 3] = logf(1e-5f); s.scale[(it + 1) % 3] = logf(0.6f); }   /* needle or disc */
        for (int k = 0; k < 4; k++) s.rot[k] = tg_rng_normal(&r);
        s.opac[0] = -5.4f + 11.4f * tg_rng_uniform(&r);
        GaussIn g = {1, 0, s.mean, s.scale, s.rot, s.opac, s.sh, NULL};
        RenderCtx rc;
        render_ctx_init(&rc, 1);
        RenderOut out = {img, NULL, alp, NULL, NULL};
        if (render_forward(&rc, &g, &cam, bg, &out) < 0) { missed += 1000000; break; }
        lanes += (double)rc.pairs_blended;
        const Splat *sp = &rc.proj.splat[0];
        splats += rc.proj.radius[0] != 0;
        for (int y = 0; y < cam.h; y++)
            for (int x = 0; x < cam.w; x++) {
                double dx = sp->x - x, dy = sp->y - y;
                double pw = -0.5 * (sp->ca * dx * dx + sp->cc * dy * dy) - sp->cb * dx * dy;
                double a = fmin(0.99, sp->o * exp(pw)), got = alp[(size_t)y * cam.w + x];
                const int *rt = rc.proj.rect;                     /* the reference draws only in its 3-sigma tile rect */
                int intile = splat_rect_holds(rt, x, y);
                if (!rc.proj.radius[0] || pw > 0 || !intile) a = 0;
                if (fabs(a * 255 - 1) < 1e-4) { border++; continue; }
                if (a < 1.0 / 255) a = 0;
                drawn += a > 0;
                missed += a > 0 && got == 0;
                worst = fmax(worst, fabs(a - got));
            }
        render_ctx_free(&rc);
        set_free(&s);
    }
    CHECK(missed == 0 && worst < 3e-5 && drawn > 20000 && splats > 400,
          "culling: %d random splats alone, %d pixels drawn by the rule, %d of them missed, worst alpha error %.2g "
          "(%d pixels at the cutoff set aside; %.0f lane evaluations for %.0f image pixels)",
          splats, drawn, missed, worst, border, lanes, 600.0 * np);
    free(img); free(alp);
}

/* n random splats for the 320x240 view it returns: sub-pixel to larger than the view, every
 * orientation, opacities from just above 1/255 to 1, centres on and far off the view, random
 * colours; with needles, every third needle-thin. *dimg: a random cotangent image (malloc'd) */
static Cam random_splats(Set *sp, int n, uint64_t seed, int needles, float **dimg) {
    Cam cam = {0};
    cam.w = 320; cam.h = 240; cam.fx = cam.fy = 300; cam.cx = 160; cam.cy = 120;
    for (int k = 0; k < 9; k++) cam.R[k] = k % 4 == 0;
    cam_finish(&cam);
    const int K = SH_STRIDE;
    size_t np = (size_t)cam.w * cam.h;
    Set s;
    set_alloc(&s, n);
    tg_rng r; tg_rng_seed(&r, seed);
    for (int i = 0; i < n; i++) {
        float z = 1 + 4 * tg_rng_uniform(&r);
        s.mean[3 * i] = 1.8f * z * (tg_rng_uniform(&r) - 0.5f); s.mean[3 * i + 1] = 1.4f * z * (tg_rng_uniform(&r) - 0.5f);
        s.mean[3 * i + 2] = z;
        float base = logf(1e-3f) + (logf(0.4f) - logf(1e-3f)) * tg_rng_uniform(&r);
        for (int k = 0; k < 3; k++) s.scale[3 * i + k] = base + 3 * (tg_rng_uniform(&r) - 0.5f);
        if (needles && i % 3 == 0) { s.scale[3 * i + i % 3] = logf(1e-5f); s.scale[3 * i + (i + 1) % 3] = logf(0.1f + 0.9f * tg_rng_uniform(&r)); }
        for (int k = 0; k < 4; k++) s.rot[4 * i + k] = tg_rng_normal(&r);
        s.opac[i] = -5.4f + 11.4f * tg_rng_uniform(&r);
        for (int c = 0; c < 3; c++) s.sh[(size_t)i * K + c] = tg_rng_uniform(&r);
    }
    *dimg = malloc(np * 3 * 4);
    for (size_t i = 0; i < np * 3; i++) (*dimg)[i] = tg_rng_normal(&r);
    *sp = s;
    return cam;
}

/* Bin's chord rows (render.h, splat_bin_rows) may drop only list entries that colour
 * nothing. One scene of 3000 random splats in a 320x240 view (300 tiles): sizes from
 * sub-pixel to larger than the view, needle-thin at every angle, opacities from just above
 * 1/255 to 1, centres on and far off the view. Rendered forward and backward three ways:
 * without the rows (bin_rows_min past every rect), with bin's default, and with the rows in
 * every rect of two tiles or more. The image, alpha, the lanes evaluated and every gradient
 * must be the same bits; the rows must drop entries. */
static void bin_rows_check(void) {
    const int n = 3000, K = SH_STRIDE;
    Set s;
    float *dimg;
    Cam cam = random_splats(&s, n, 11, 1, &dimg);
    size_t np = (size_t)cam.w * cam.h;
    GaussIn g = {n, 0, s.mean, s.scale, s.rot, s.opac, s.sh, NULL};
    float bg[3] = {0.2f, 0.5f, 0.9f};
    const int rows_min[3] = {1 << 30, BIN_ROWS_MIN, 1};
    float *img[3], *alp[3], *grad[3];
    size_t npairs[3], lanes[3], glen = (size_t)n * (3 + 3 + 4 + 1 + K + 2);
    int ok = 1;
    for (int v = 0; v < 3; v++) {
        RenderCtx rc;
        render_ctx_init(&rc, 2);
        rc.bin_rows_min = rows_min[v];
        img[v] = malloc(np * 3 * 4); alp[v] = malloc(np * 4); grad[v] = calloc(glen, 4);
        float *d = grad[v];
        GaussGrad gg = {d, d + 3 * n, d + 6 * n, d + 10 * n, d + 11 * n, d + (size_t)(11 + K) * n, NULL};
        RenderOut out = {img[v], NULL, alp[v], NULL, NULL};
        ok = ok && render_forward(&rc, &g, &cam, bg, &out) == 0 && render_backward(&rc, &g, &cam, bg, dimg, NULL, &gg) == 0;
        npairs[v] = rc.bins.npairs; lanes[v] = rc.pairs_blended;
        render_ctx_free(&rc);
    }
    int same = 1;
    for (int v = 1; v < 3; v++)
        same = same && lanes[v] == lanes[0] && !memcmp(img[v], img[0], np * 3 * 4) && !memcmp(alp[v], alp[0], np * 4) &&
               !memcmp(grad[v], grad[0], glen * 4);
    CHECK(ok && same && npairs[1] < npairs[0] && npairs[2] <= npairs[1],
          "bin rows: %d splats, %zu list entries without the rows, %zu with the default (rects > %d tiles), %zu with every rect; "
          "image, alpha, %zu lane evaluations and all gradients the same bits", n, npairs[0], npairs[1], BIN_ROWS_MIN, npairs[2], lanes[0]);
    for (int v = 0; v < 3; v++) { free(img[v]); free(alp[v]); free(grad[v]); }
    free(dimg);
    set_free(&s);
}

/* significance (RenderOut.sig, train --budget): each Gaussian's summed weights alpha T against
 * a double-precision walk of the same tile lists by the rule of the file header of
 * render_blend.c (a weight near the 1/255 and 1e-4 cutoffs may fall on the other side in
 * float: each Gaussian within 1e-2 + 1e-3 of its value); per view the weights sum to the
 * alpha image; the image is the same bits with and without it, and the weights at 1 and 3
 * threads; a white background changes nothing */
static void significance_check(void) {
    Cam cam = {0};
    cam.w = 200; cam.h = 150; cam.fx = cam.fy = 190; cam.cx = 100; cam.cy = 75;
    for (int k = 0; k < 9; k++) cam.R[k] = k % 4 == 0;
    cam_finish(&cam);
    const int n = 2000;
    size_t np = (size_t)cam.w * cam.h;
    Set s;
    set_alloc(&s, n);
    tg_rng r; tg_rng_seed(&r, 5);
    for (int i = 0; i < n; i++) {
        float z = 1 + 4 * tg_rng_uniform(&r);
        s.mean[3 * i] = 1.0f * z * (tg_rng_uniform(&r) - 0.5f); s.mean[3 * i + 1] = 0.75f * z * (tg_rng_uniform(&r) - 0.5f);
        s.mean[3 * i + 2] = z;
        float base = logf(2e-3f) + (logf(0.06f) - logf(2e-3f)) * tg_rng_uniform(&r);
        for (int k = 0; k < 3; k++) s.scale[3 * i + k] = base + 2 * (tg_rng_uniform(&r) - 0.5f);
        for (int k = 0; k < 4; k++) s.rot[4 * i + k] = tg_rng_normal(&r);
        s.opac[i] = -5 + 10 * tg_rng_uniform(&r);
    }
    GaussIn g = {n, 0, s.mean, s.scale, s.rot, s.opac, s.sh, NULL};
    float *img0 = malloc(np * 3 * 4), *img1 = malloc(np * 3 * 4), *alp = malloc(np * 4), *img3 = malloc(np * 3 * 4);
    float *sig = calloc(n, 4), *sig3 = calloc(n, 4), *sigw = calloc(n, 4), bg[3] = {0, 0, 0}, white[3] = {1, 1, 1};
    double *ref = calloc(n, sizeof(double));
    RenderCtx rc, rc3;
    render_ctx_init(&rc, 1); render_ctx_init(&rc3, 3);
    RenderOut plain = {img0, NULL, NULL, NULL, NULL}, with = {img1, NULL, alp, sig, NULL}, with3 = {img3, NULL, NULL, sig3, NULL}, withw = {img3, NULL, NULL, sigw, NULL};
    int ok = render_forward(&rc, &g, &cam, bg, &plain) == 0 && render_forward(&rc3, &g, &cam, bg, &with3) == 0 &&
             render_forward(&rc3, &g, &cam, white, &withw) == 0 && render_forward(&rc, &g, &cam, bg, &with) == 0;
    /* the reference walk over rc's lists (the last forward: with) */
    for (int t = 0; ok && t < rc.bins.tw * rc.bins.th; t++) {
        int ox = (t % rc.bins.tw) * TILE_W, oy = (t / rc.bins.tw) * TILE_H;
        for (int y = oy; y < oy + TILE_H && y < cam.h; y++)
            for (int x = ox; x < ox + TILE_W && x < cam.w; x++) {
                double T = 1;
                for (uint32_t k = rc.bins.tile_start[t]; k < rc.bins.tile_start[t + 1]; k++) {
                    const Splat *p = &rc.bins.psplat[k];
                    if (!splat_rect_holds(rc.proj.rect + 4 * (size_t)rc.bins.list[k], x, y)) continue;   /* its 3-sigma rect */
                    double dx = (double)p->x - x, dy = (double)p->y - y;
                    double power = -0.5 * (p->ca * dx * dx + p->cc * dy * dy) - p->cb * dx * dy;
                    if (power > 0) continue;
                    double a = fmin(0.99, p->o * exp(power));
                    if (a < 1.0 / 255) continue;
                    if (T * (1 - a) < 1e-4) break;
                    ref[rc.bins.list[k]] += a * T;
                    T *= 1 - a;
                }
            }
    }
    double worst = 0, sum = 0, asum = 0, top = 0;
    int nsig = 0;
    for (int i = 0; i < n; i++) {
        double e = fabs(sig[i] - ref[i]) / (1e-2 + 1e-3 * ref[i]);
        worst = e > worst ? e : worst;
        sum += sig[i]; nsig += sig[i] > 0; top = sig[i] > top ? sig[i] : top;
    }
    for (size_t i = 0; i < np; i++) asum += alp[i];
    CHECK(ok && worst <= 1 && nsig > n / 2 && fabs(sum - asum) <= 1e-4 * asum && !memcmp(img0, img1, np * 3 * 4) &&
          !memcmp(sig, sig3, n * 4) && !memcmp(sig, sigw, n * 4),
          "significance: %d splats, %d with weight (largest %.1f px), each within 1e-2 + 1e-3 of a double walk of the lists "
          "(worst %.2f of it); weights sum %.2f = alpha image %.2f; image the same bits with it; 1 and 3 threads, black and white "
          "background the same bits", n, nsig, top, worst, sum, asum);
    render_ctx_free(&rc); render_ctx_free(&rc3);
    free(img0); free(img1); free(img3); free(alp); free(sig); free(sig3); free(sigw); free(ref);
    set_free(&s);
}

/* the 16-lane AVX-512 blend against the 8-lane one (the same lists, per lane the same
 * arithmetic; the backward sums its lanes in another order): 3000 random splats of every
 * size and shape on a coloured background, image and alpha within 1e-6, every gradient
 * within 1e-5 of the largest of its kind, and the same lane evaluations */
static void lanes_check(void) {
    RenderCtx probe;
    render_ctx_init(&probe, 1);
    probe.blend_lanes = 16;
    int wide = render_blend_lanes(&probe);
    probe.blend_lanes = 8;
    int narrow = render_blend_lanes(&probe);
    render_ctx_free(&probe);
    if (wide != 16 || narrow != 8) {   /* a portable build on a CPU without AVX-512, or NATIVE=1 on one with it */
        printf("ok   blend lanes: this CPU and build run one blend, of %d lanes\n", wide);
        return;
    }
    const int n = 3000, K = SH_STRIDE;
    Set s;
    float *dimg;
    Cam cam = random_splats(&s, n, 23, 0, &dimg);
    size_t np = (size_t)cam.w * cam.h;
    GaussIn g = {n, 0, s.mean, s.scale, s.rot, s.opac, s.sh, NULL};
    float bg[3] = {0.2f, 0.5f, 0.9f};
    const int lanes[2] = {8, 16};
    float *img[2], *alp[2], *grad[2];
    size_t glen = (size_t)n * (3 + 3 + 4 + 1 + K + 2);
    uint64_t evals[2];
    int ok = 1;
    for (int v = 0; v < 2; v++) {
        RenderCtx rc;
        render_ctx_init(&rc, 2);
        rc.blend_lanes = lanes[v];
        ok = ok && render_blend_lanes(&rc) == lanes[v];
        img[v] = malloc(np * 3 * 4); alp[v] = malloc(np * 4); grad[v] = calloc(glen, 4);
        float *d = grad[v];
        GaussGrad gg = {d, d + 3 * n, d + 6 * n, d + 10 * n, d + 11 * n, d + (size_t)(11 + K) * n, NULL};
        RenderOut out = {img[v], NULL, alp[v], NULL, NULL};
        ok = ok && render_forward(&rc, &g, &cam, bg, &out) == 0 && render_backward(&rc, &g, &cam, bg, dimg, NULL, &gg) == 0;
        evals[v] = rc.pairs_blended;
        render_ctx_free(&rc);
    }
    double di = 0, dg = 0;
    for (size_t i = 0; i < np * 3; i++) di = fmax(di, fabs(img[0][i] - img[1][i]));
    for (size_t i = 0; i < np; i++) di = fmax(di, fabs(alp[0][i] - alp[1][i]));
    /* per gradient block (mean, scale, rot, opacity, SH, mean2d): relative to its largest */
    const size_t off[7] = {0, 3 * (size_t)n, 6 * (size_t)n, 10 * (size_t)n, 11 * (size_t)n, (size_t)(11 + K) * n, glen};
    for (int b = 0; b < 6; b++) {
        double m = 0, e = 0;
        for (size_t i = off[b]; i < off[b + 1]; i++) { m = fmax(m, fabs(grad[0][i])); e = fmax(e, fabs(grad[0][i] - grad[1][i])); }
        if (m > 0) dg = fmax(dg, e / m);
    }
    CHECK(ok && di <= 1e-6 && dg <= 1e-5 && finite_all(grad[1], glen),
          "blend lanes: 16 (AVX-512) against 8 on %d splats: image and alpha within %.1e, gradients within %.1e of each kind's "
          "largest; lane evaluations %llu and %llu (16 lanes in 4 x 4 blocks)", n, di, dg,
          (unsigned long long)evals[0], (unsigned long long)evals[1]);
    for (int v = 0; v < 2; v++) { free(img[v]); free(alp[v]); free(grad[v]); }
    free(dimg);
    set_free(&s);
}

/* the SIMD blend against its scalar specification (render_blend_ref.c), forward and
 * backward, on 3000 random splats of every size and shape (needles among them) on a
 * coloured background, at every lane width this CPU runs. The two compute alpha with other
 * exp's (the SIMD one's cubic: 2.1e-7 relative) and sum in other orders, so a pixel may
 * take an entry whose alpha sits at the 1/255 or T 1e-4 cut-offs on one side only: such
 * pixels (n_contrib differs) are counted, at most 1 in 5000, and left out of the image
 * comparison (gradcheck's rule for pairs at the cut-offs), and so are the splats with a
 * pixel at the alpha cut-off in the backward (at most 1 in 100). The others: image and
 * alpha within 3e-5 (measured 1.2e-5: T's float product over up to hundreds of entries);
 * the backward, from the SIMD forward's saved state, each of the nine dL/dsplat kinds
 * within 1e-3 of its largest value (measured 1.2e-4 at -O3, 3.0e-4 in the -O1 sanitizer
 * build, in the position gradients: sums of terms of both signs). One term 1% off gives
 * 1e-2. */
static void spec_check(void) {
    const int n = 3000;
    Set s;
    float *dimg;
    Cam cam = random_splats(&s, n, 31, 1, &dimg);
    size_t np = (size_t)cam.w * cam.h;
    GaussIn g = {n, 0, s.mean, s.scale, s.rot, s.opac, s.sh, NULL};
    float bg[3] = {0.2f, 0.5f, 0.9f};
    float *img = malloc(np * 12), *alp = malloc(np * 4), *rimg = malloc(np * 12), *ralp = malloc(np * 4), *rT = malloc(np * 4);
    float *rds = malloc((size_t)n * 9 * 4), *grad = calloc((size_t)n * (11 + SH_STRIDE + 2), 4);
    uint32_t *rnc = malloc(np * 4);
    uint8_t *cut = malloc((size_t)n);
    float *zgrad = malloc(np * 4), *zga = malloc(np * 4), *zgs = malloc(np * 4), *rdz = malloc((size_t)n * 4);
    {
        tg_rng zr;
        tg_rng_seed(&zr, 77);
        for (size_t i = 0; i < np; i++) {
            zgrad[i] = (float)(tg_rng_u32(&zr) / 4294967296.0 - 0.5);
            zga[i] = (float)(2 * (tg_rng_u32(&zr) / 4294967296.0) - 1);
            zgs[i] = (float)(0.2 * (tg_rng_u32(&zr) / 4294967296.0 - 0.5));
        }
    }
    for (int lanes = 8; lanes <= 16; lanes += 8) {
        RenderCtx rc;
        render_ctx_init(&rc, 2);
        rc.blend_lanes = lanes;
        if (render_blend_lanes(&rc) != lanes) { render_ctx_free(&rc); continue; }
        float *d = grad;
        GaussGrad gg = {d, d + 3 * n, d + 6 * n, d + 10 * n, d + 11 * n, d + (size_t)(11 + SH_STRIDE) * n, NULL};
        RenderOut out = {img, NULL, alp, NULL, NULL};
        int ok = render_forward(&rc, &g, &cam, bg, &out) == 0;
        blend_forward_ref(&rc, bg, rimg, ralp, rT, rnc);
        long differ = 0;
        double di = 0;
        for (size_t i = 0; i < np; i++) {
            if (rnc[i] != rc.saved.n_contrib[i]) { differ++; continue; }
            for (int c = 0; c < 3; c++) di = fmax(di, fabs(img[c * np + i] - rimg[c * np + i]));
            di = fmax(di, fabs(alp[i] - ralp[i]));
        }
        /* the backward without, then with a depth term (render.h's DepthTerm: a fourth
         * channel; random dL/dD and dL/dA), then with dL/dS of the second moment too */
        for (int zt = 0; zt < 3; zt++) {
            DepthTerm dt = {zgrad, zga, zt == 2 ? zgs : NULL};
            memset(grad, 0, (size_t)n * (11 + SH_STRIDE + 2) * 4);
            int okb = ok && render_backward(&rc, &g, &cam, bg, dimg, zt ? &dt : NULL, &gg) == 0;
            memset(rds, 0, (size_t)n * 9 * 4);
            memset(rdz, 0, (size_t)n * 4);
            memset(cut, 0, (size_t)n);
            okb = okb && blend_backward_ref(&rc, n, bg, dimg, zt ? &dt : NULL, rc.saved.T_final, rc.saved.n_contrib, rds, rdz, cut) == 0;
            double dg = 0, dgz = 0, mz = 0;
            int ncut = 0;
            for (int i = 0; i < n; i++) ncut += cut[i];
            for (int k = 0; k < 9; k++) {
                double m = 0, e = 0;
                for (int i = 0; i < n; i++) {
                    m = fmax(m, fabs(rds[9 * i + k]));
                    if (!cut[i]) e = fmax(e, fabs((double)rc.proj.dsplat[9 * i + k] - rds[9 * i + k]));
                }
                if (m > 0) dg = fmax(dg, e / m);
            }
            for (int i = 0; zt && i < n; i++) {
                mz = fmax(mz, fabs(rdz[i]));
                if (!cut[i]) dgz = fmax(dgz, fabs((double)rc.proj.dz[i] - rdz[i]));
            }
            if (zt) dgz = mz > 0 ? dgz / mz : 1;   /* a depth term whose gradient is 0 everywhere fails */
            CHECK(okb && differ * 5000 <= (long)np && di <= 3e-5 && ncut * 100 <= n && dg <= 1e-3 && dgz <= 1e-3 && rc.proj.dz_on == (zt > 0),
                  "blend spec: the %d-lane blend against the scalar specification on %d splats%s: %ld of %zu pixels at a cut-off "
                  "(n_contrib differs), the others' image and alpha within %.1e; dL/dsplat within %.1e of each kind's largest, "
                  "dL/dz within %.1e (%d splats with a pixel at the 1/255 cut-off left out)", lanes, n,
                  zt == 2 ? " with a depth term and dL/dS" : zt ? " with a depth term" : "", differ, np, di, dg, dgz, ncut);
        }
        render_ctx_free(&rc);
    }
    free(img); free(alp); free(rimg); free(ralp); free(rT); free(rds); free(grad); free(rnc); free(cut); free(dimg);
    free(zgrad); free(zga); free(zgs); free(rdz);
    set_free(&s);
}

/* the project stage's eight-lane version (the float build's) against the per-Gaussian code:
 * 1003 random Gaussians (a tail block of 3) with some behind the camera, beyond the fov
 * clamp, needle-thin, zero quaternions, colours that clamp; every SH degree. The two round
 * differently (other FMA contractions), which the conic of an ill-conditioned 2D covariance
 * (det = a c - b^2 cancelling: a needle seen from the side) amplifies by its condition
 * kappa = (a c + b^2) / |a c - b^2|: conic and reach must agree to 1e-5 kappa (relative),
 * position and depth to 1e-5 relative, opacity and colour to 1e-5 absolute. The backward
 * is compared where such rounding noise stays small: kappa < 100 and axis scales within
 * 100x of each other (the log-scale gradient of a needle's thin axis is mostly that noise);
 * the others must give finite gradients. */
static double relerr(const float *a, const float *b, size_t n) {
    double m = 0, e = 0;
    for (size_t i = 0; i < n; i++) { m = fmax(m, fabs(b[i])); e = fmax(e, fabs((double)a[i] - b[i])); }
    return m > 0 ? e / m : e;
}
/* a GradSink (render.h) that copies the rows it is handed into a Set and counts them */
typedef struct { GradSink sink; Set *to; int *seen; } CopySink;
static void copy_sink_fn(GradSink *gs, int i0, int n, float *mean, float *scale, float *rot, float *opac, float *sh) {
    CopySink *k = (CopySink *)gs;
    memcpy(k->to->mean + 3 * (size_t)i0, mean, 12 * (size_t)n);
    memcpy(k->to->scale + 3 * (size_t)i0, scale, 12 * (size_t)n);
    memcpy(k->to->rot + 4 * (size_t)i0, rot, 16 * (size_t)n);
    memcpy(k->to->opac + (size_t)i0, opac, 4 * (size_t)n);
    memcpy(k->to->sh + SH_STRIDE * (size_t)i0, sh, 4 * SH_STRIDE * (size_t)n);
    for (int r = 0; r < n; r++) {
#pragma omp atomic
        k->seen[i0 + r]++;
    }
    memset(mean, 0, 12 * (size_t)n); memset(scale, 0, 12 * (size_t)n); memset(rot, 0, 16 * (size_t)n);
    memset(opac, 0, 4 * (size_t)n); memset(sh, 0, 4 * SH_STRIDE * (size_t)n);
}
static int set_same(const Set *a, const Set *b, int n) {
    return !memcmp(a->mean, b->mean, 12 * (size_t)n) && !memcmp(a->scale, b->scale, 12 * (size_t)n) &&
           !memcmp(a->rot, b->rot, 16 * (size_t)n) && !memcmp(a->opac, b->opac, 4 * (size_t)n) &&
           !memcmp(a->sh, b->sh, 4 * SH_STRIDE * (size_t)n);
}
/* project backward with a sink against the accumulating pass (acc, from zero buffers): the
 * same bits, every row handed over once, the buffers left zero */
static void sink_check(RenderCtx *rc, const GaussIn *g, const Cam *cam, const Set *acc, int v8, int deg) {
    int n = g->n;
    Set got, buf, zero;
    set_zeros(&got, n); set_zeros(&buf, n); set_zeros(&zero, n);
    int *seen = calloc((size_t)n, sizeof(int)), once = 1;
    float *m2 = calloc(2 * (size_t)n, 4);
    CopySink k = {{copy_sink_fn}, &got, seen};
    GaussGrad d = {buf.mean, buf.scale, buf.rot, buf.opac, buf.sh, m2, &k.sink};
    if (v8) project_backward_v8(rc, g, cam, &d);
    else project_backward_scalar(rc, g, cam, &d);
    for (int i = 0; i < n; i++) once &= seen[i] == 1;
    CHECK(once && set_same(&got, acc, n) && set_same(&buf, &zero, n),
          "project backward (%s), SH degree %d, with a gradient sink: every row handed over once (%s), bit-identical to the accumulated gradients (%s), buffers left zero (%s)",
          v8 ? "8 lanes" : "per Gaussian", deg, once ? "yes" : "no", set_same(&got, acc, n) ? "yes" : "no", set_same(&buf, &zero, n) ? "yes" : "no");
    set_free(&got); set_free(&buf); set_free(&zero); free(seen); free(m2);
}

static void project_v8_check(void) {
#if PROJECT_V8
    const int n = 1003;
    Set s;
    set_zeros(&s, n);
    tg_rng r; tg_rng_seed(&r, 11);
    for (int i = 0; i < n; i++) {
        s.mean[3 * i] = 3 * tg_rng_normal(&r); s.mean[3 * i + 1] = 3 * tg_rng_normal(&r);
        s.mean[3 * i + 2] = -1 + 11 * tg_rng_uniform(&r);
        float base = -7 + 6 * tg_rng_uniform(&r);
        for (int k = 0; k < 3; k++) s.scale[3 * i + k] = base + (i % 5 ? 1 : 8) * tg_rng_uniform(&r);
        if (i % 17 == 0) s.scale[3 * i] = -18;                     /* needle */
        for (int k = 0; k < 4; k++) s.rot[4 * i + k] = i % 29 == 0 ? 0 : tg_rng_normal(&r);
        s.opac[i] = -8 + 16 * tg_rng_uniform(&r);
        for (int k = 0; k < SH_STRIDE; k++) s.sh[(size_t)i * SH_STRIDE + k] = 0.6f * tg_rng_normal(&r);
    }
    Cam cam = camera();
    /* the opacity multiplier of train --dropout: a tenth dropped, the rest scaled by 1/0.9 */
    float *mul = malloc(sizeof(float) * n);
    for (int i = 0; i < n; i++) mul[i] = tg_rng_uniform(&r) < 0.1f ? 0 : 1 / 0.9f;
    for (int run = 0; run <= 4; run++) {
        int deg = run < 4 ? run : 3;
        RenderCtx rc;
        render_ctx_init(&rc, 2);
        size_t np = (size_t)cam.w * cam.h;
        float *img = malloc(np * 3 * 4), bg[3] = {0, 0, 0};
        GaussIn g = {n, deg, s.mean, s.scale, s.rot, s.opac, s.sh, run == 4 ? mul : NULL};
        if (run == 4) printf("     (with the opacity multiplier of --dropout: the checks below)\n");
        RenderOut out = {img, NULL, NULL, NULL, NULL};
        render_forward(&rc, &g, &cam, bg, &out);                    /* sizes the context */
        project_forward_v8(&rc, &g, &cam);
        /* its binned rects and keys are splat_bin_rect and splat_key of its own records */
        int brect_off = 0, binned = 0;
        for (int i = 0; i < n; i++) {
            int b[4] = {0, 0, 0, 0};
            if (rc.proj.radius[i]) { int lr[4]; splat_list_rect(rc.proj.rect + 4 * (size_t)i, lr); splat_bin_rect(&rc.proj.splat[i], lr, b); }
            binned += b[2] > b[0];
            brect_off += memcmp(b, rc.proj.brect + 4 * (size_t)i, sizeof b) != 0 || (b[2] > b[0] && rc.proj.dkey[i] != splat_key(&rc.proj.splat[i], (uint32_t)i));
        }
        CHECK(!brect_off && binned > 100, "project, 8 lanes, SH degree %d: binned rects and sort keys == splat_bin_rect, splat_key of its records (%d binned, %d differ)",
              deg, binned, brect_off);
        Splat *sp = malloc(sizeof(Splat) * n);
        int *rad = malloc(sizeof(int) * n), *rect = malloc(sizeof(int) * 4 * n);
        uint8_t *cl = malloc(3 * (size_t)n);
        double *kappa = calloc((size_t)n, sizeof(double));
        memcpy(sp, rc.proj.splat, sizeof(Splat) * n); memcpy(rad, rc.proj.radius, sizeof(int) * n);
        memcpy(rect, rc.proj.rect, sizeof(int) * 4 * n); memcpy(cl, rc.proj.clamped, 3 * (size_t)n);
        project_forward_scalar(&rc, &g, &cam);
        int drawn = 0, radius_off = 0, rect_off = 0, clamp_off = 0, nclamp = 0, illcond = 0;
        double worst = 0;
        for (int i = 0; i < n; i++) {
            if ((rad[i] != 0) != (rc.proj.radius[i] != 0)) { radius_off += 1000; continue; }
            if (!rad[i]) continue;
            drawn++;
            radius_off += rad[i] != rc.proj.radius[i];
            rect_off += rad[i] == rc.proj.radius[i] && memcmp(rect + 4 * i, rc.proj.rect + 4 * i, 4 * sizeof(int));
            for (int k = 0; k < 3; k++) { clamp_off += cl[3 * i + k] != rc.proj.clamped[3 * i + k]; nclamp += cl[3 * i + k]; }
            const Splat *b = &rc.proj.splat[i];
            kappa[i] = ((double)b->ca * b->cc + (double)b->cb * b->cb) / fabs((double)b->ca * b->cc - (double)b->cb * b->cb);
            const Splat *a = &sp[i];
            float sa[3] = {s.scale[3 * i], s.scale[3 * i + 1], s.scale[3 * i + 2]};
            float lo = fminf(sa[0], fminf(sa[1], sa[2])), hi = fmaxf(sa[0], fmaxf(sa[1], sa[2]));
            if (kappa[i] >= 100 || hi - lo >= logf(100)) kappa[i] = -kappa[i];   /* not in the backward comparison */
            illcond += kappa[i] < 0;
            double k = fabs(kappa[i]);
#define REL(f, m) worst = fmax(worst, fabs((double)a->f - b->f) / (fabs((double)b->f) + 1e-30) / (m))
#define ABS(f) worst = fmax(worst, fabs((double)a->f - b->f))
            REL(x, 1); REL(y, 1); REL(depth, 1); REL(ca, k); REL(cb, k); REL(cc, k); REL(reach_x, k); REL(reach_y, k);
            REL(ch_ia, k); REL(ch_b, k); REL(ch_k, k); REL(ch_det, k);
            ABS(o); ABS(r); ABS(g); ABS(b);
#undef REL
#undef ABS
        }
        CHECK(drawn > 100 && radius_off <= 1 && !rect_off && !clamp_off && nclamp > 0 && worst < 1e-5,
              "project, 8 lanes vs per Gaussian, SH degree %d: %d of %d drawn (%d ill-conditioned), radii differ %d (float vs double ceil), rects %d, clamp flags %d (%d clamped), worst record err %.1e",
              deg, drawn, n, illcond, radius_off, rect_off, clamp_off, nclamp, worst);
        /* backward from one random dL/dsplat, on the scalar forward's records */
        for (int i = 0; i < n; i++)
            for (int k = 0; k < 9; k++) { float v = tg_rng_normal(&r); rc.proj.dsplat[9 * (size_t)i + k] = kappa[i] > 0 ? v : 0; }
        Set ga, gb;
        set_zeros(&ga, n); set_zeros(&gb, n);
        float *m2a = calloc(2 * (size_t)n, 4), *m2b = calloc(2 * (size_t)n, 4);
        GaussGrad da = {ga.mean, ga.scale, ga.rot, ga.opac, ga.sh, m2a, NULL}, db = {gb.mean, gb.scale, gb.rot, gb.opac, gb.sh, m2b, NULL};
        project_backward_v8(&rc, &g, &cam, &da);
        project_backward_scalar(&rc, &g, &cam, &db);
        double e[6] = {relerr(ga.mean, gb.mean, 3 * (size_t)n), relerr(ga.scale, gb.scale, 3 * (size_t)n),
                       relerr(ga.rot, gb.rot, 4 * (size_t)n), relerr(ga.opac, gb.opac, n),
                       relerr(ga.sh, gb.sh, SH_STRIDE * (size_t)n), relerr(m2a, m2b, 2 * (size_t)n)};
        int fin = finite_all(ga.mean, 3 * (size_t)n) && finite_all(ga.rot, 4 * (size_t)n) && finite_all(ga.sh, SH_STRIDE * (size_t)n);
        double we = 0;
        for (int k = 0; k < 6; k++) we = fmax(we, e[k]);
        CHECK(fin && we < 1e-5 && drawn - illcond > 300, "project backward, 8 lanes vs per Gaussian, SH degree %d, %d well-conditioned: rel err (to each array's max) mean %.1e scale %.1e rot %.1e opacity %.1e sh %.1e mean2d %.1e",
              deg, drawn - illcond, e[0], e[1], e[2], e[3], e[4], e[5]);
        {   /* with a depth term's dL/dz as well (RenderProj.dz, as blend backward leaves it) */
            Set gc, gd;
            set_zeros(&gc, n); set_zeros(&gd, n);
            GaussGrad dc = {gc.mean, gc.scale, gc.rot, gc.opac, gc.sh, NULL, NULL}, dd = {gd.mean, gd.scale, gd.rot, gd.opac, gd.sh, NULL, NULL};
            tg_rng zr;
            tg_rng_seed(&zr, 5);
            int okz = render_grow((void **)&rc.proj.dz, &rc.proj.dzcap, (size_t)n + 1, sizeof(real)) == 0;
            for (int i = 0; okz && i < n; i++) rc.proj.dz[i] = kappa[i] > 0 ? 100 * tg_rng_normal(&zr) : 0;   /* dL/dz of the size of fx / z dL/dx */
            rc.proj.dz_on = 1;
            if (okz) { project_backward_v8(&rc, &g, &cam, &dc); project_backward_scalar(&rc, &g, &cam, &dd); }
            rc.proj.dz_on = 0;
            double ez = relerr(gc.mean, gd.mean, 3 * (size_t)n), dm = relerr(gc.mean, ga.mean, 3 * (size_t)n);
            CHECK(okz && ez < 1e-5 && dm > 1e-3 && finite_all(gc.mean, 3 * (size_t)n),
                  "project backward with a depth term's dL/dz, 8 lanes vs per Gaussian, SH degree %d: mean rel err %.1e (and %.1e from the gradient without it)",
                  deg, ez, dm);
            set_free(&gc); set_free(&gd);
        }
        sink_check(&rc, &g, &cam, &ga, 1, deg);
        sink_check(&rc, &g, &cam, &gb, 0, deg);
        for (int i = 0; i < n; i++)
            for (int k = 0; k < 9; k++) rc.proj.dsplat[9 * (size_t)i + k] = kappa[i] < 0 ? tg_rng_normal(&r) : 0;
        project_backward_v8(&rc, &g, &cam, &da);
        fin = finite_all(ga.mean, 3 * (size_t)n) && finite_all(ga.scale, 3 * (size_t)n) && finite_all(ga.rot, 4 * (size_t)n) &&
              finite_all(ga.opac, n) && finite_all(ga.sh, SH_STRIDE * (size_t)n);
        CHECK(fin, "project backward, 8 lanes, SH degree %d: the %d ill-conditioned Gaussians give finite gradients", deg, illcond);
        set_free(&ga); set_free(&gb); free(m2a); free(m2b);
        free(sp); free(rad); free(rect); free(cl); free(img); free(kappa);
        render_ctx_free(&rc);
    }
    free(mul);
    set_free(&s);
#else
    printf("skip project 8 lanes vs per Gaussian: this build has no eight-lane project (no AVX2)\n");
#endif
}


/* cam_scaled (train --coarse-until): a render with the half-size camera must be the full
 * render box-filtered 2 x 2, up to the splats' own blur (the filter's and the +0.3
 * dilation's, a fraction of a pixel). 400 smooth splats (screen sigma ~2-30 px) in a
 * 320x240 view: the mean error must be smallest with the principal point where cam_scaled
 * puts it, against the same camera with it 0.1 px either way, and well below the error of
 * a quarter pixel off (what a wrong pixel-centre rule gives). */
static void coarse_cam_check(void) {
    Set s;
    float *dimg;
    Cam cam = random_splats(&s, 400, 11, 0, &dimg);
    free(dimg);
    for (int i = 0; i < s.n; i++) for (int k = 0; k < 3; k++) s.scale[3 * i + k] = logf(0.03f + 0.1f * (float)(i % 7) / 6);
    GaussIn g = {s.n, 0, s.mean, s.scale, s.rot, s.opac, s.sh, NULL};
    RenderCtx rc;
    render_ctx_init(&rc, 2);
    const float bg[3] = {0, 0, 0};
    size_t np = (size_t)cam.w * cam.h;
    float *full = malloc(np * 3 * 4), *half = malloc(np * 3 * 4);
    RenderOut of = {full, NULL, NULL, NULL, NULL};
    int ok = render_forward(&rc, &g, &cam, bg, &of) == 0;
    float *box = box_downsample(full, cam.w, cam.h, 2);
    const double off[4] = {0, -0.1, 0.1, 0.25};
    double err[4];
    Cam hc = cam_scaled(cam, 2);
    for (int j = 0; j < 4; j++) {
        Cam c = hc;
        c.cx += off[j]; c.cy += off[j];
        RenderOut oh = {half, NULL, NULL, NULL, NULL};
        ok = ok && render_forward(&rc, &g, &c, bg, &oh) == 0;
        double e = 0;
        size_t nh = (size_t)3 * c.w * c.h;
        for (size_t i = 0; i < nh; i++) e += fabs(half[i] - box[i]);
        err[j] = e / nh;
    }
    CHECK(ok && hc.w == 160 && hc.h == 120 && err[0] < err[1] && err[0] < err[2] && err[0] < 0.4 * err[3] && err[0] < 2.5e-3,
          "coarse camera: the half-size render is the full one box-filtered 2 x 2, mean error %.2e "
          "(principal point off by -0.1 / +0.1 / +0.25 px: %.2e / %.2e / %.2e)", err[0], err[1], err[2], err[3]);
    free(full); free(half); tg_free(box);
    render_ctx_free(&rc);
    set_free(&s);
    /* odd sizes: a 5 x 3 image at f = 2 is 2 x 1, the last column and row dropped */
    float im[45], want[6];
    for (int i = 0; i < 45; i++) im[i] = (float)(i * i % 17);
    for (int c = 0; c < 3; c++)
        for (int x = 0; x < 2; x++)
            want[c * 2 + x] = (im[c * 15 + 2 * x] + im[c * 15 + 2 * x + 1] + im[c * 15 + 5 + 2 * x] + im[c * 15 + 5 + 2 * x + 1]) / 4;
    float *b = box_downsample(im, 5, 3, 2);
    int same = b != NULL;
    for (int i = 0; same && i < 6; i++) same = fabsf(b[i] - want[i]) < 1e-6f;
    CHECK(same, "box_downsample: a 5 x 3 image at f = 2 is the 2 x 1 of its whole boxes, per channel");
    tg_free(b);
}

int main(void) {
    coarse_cam_check();
    project_v8_check();
    culling_check();
    bin_rows_check();
    significance_check();
    lanes_check();
    spec_check();
    double cover, col;
    Set s;
    /* near plane: z = 0.2 exactly, 0.2 - 1e-7, 0 and -5 are culled; 0.2 + 1e-3 is drawn */
    float zs[] = {0.2f, 0.2f - 1e-7f, 0.0f, -5.0f, -1e-30f};
    set_alloc(&s, 5);
    for (int i = 0; i < 5; i++) { s.mean[3 * i + 2] = zs[i]; s.scale[3 * i] = s.scale[3 * i + 1] = s.scale[3 * i + 2] = logf(0.001f); }
    run("at and behind the near plane", &s, 0, &cover, &col);
    CHECK(cover == 0, "at and behind the near plane: nothing drawn (alpha sum %g)", cover);
    set_free(&s);
    set_alloc(&s, 1);
    s.mean[2] = 0.2f + 1e-3f; s.scale[0] = s.scale[1] = s.scale[2] = logf(1e-4f);
    run("just in front of the near plane", &s, 0, &cover, &col);
    CHECK(cover > 0, "just in front of the near plane: drawn (alpha sum %g)", cover);
    set_free(&s);
    /* image border and the 1.3 tan(fov) clamp: centres at the border, just outside, and at
     * x/z = 100 (far outside the clamp) with a large scale so it could reach in */
    set_alloc(&s, 6);
    float xs[][3] = {{-32.0f / 60 * 2, 0, 2}, {32.0f / 60 * 2, 0, 2}, {0, 24.0f / 60 * 2, 2}, {-40.0f / 60 * 2, 0, 2}, {200, 0, 2}, {-200, 300, 2}};
    for (int i = 0; i < 6; i++) { memcpy(s.mean + 3 * i, xs[i], 12); for (int k = 0; k < 3; k++) s.scale[3 * i + k] = logf(i >= 4 ? 50.0f : 0.1f); }
    run("straddling the border and beyond the 1.3 tan(fov) clamp", &s, 0, &cover, &col);
    set_free(&s);
    /* extreme scales */
    float sc[] = {1e-8f, 1e4f};
    for (int j = 0; j < 2; j++) {
        set_alloc(&s, 4);
        for (int i = 0; i < 4; i++) { s.mean[3 * i] = 0.3f * (i - 1.5f); s.mean[3 * i + 2] = 3; for (int k = 0; k < 3; k++) s.scale[3 * i + k] = logf(sc[j]); }
        char nm[64]; snprintf(nm, sizeof nm, "scale %g", sc[j]);
        run(nm, &s, 0, &cover, &col);
        /* the splat is the +0.3 dilation kernel alone: sum of alpha ~ o 2 pi 0.3 per Gaussian */
        double want = 4 * (1 / (1 + exp(-2.0))) * 2 * M_PI * 0.3;
        if (j == 0) CHECK(fabs(cover - want) < 0.05 * want, "scale 1e-8: each is the 0.3 px^2 dilation kernel, alpha sum %.3f ~ 4 o 2pi 0.3 = %.3f", cover, want);
        else CHECK(cover > 0.9 * 64 * 48, "scale 1e4 (camera inside it): covers the image (alpha sum %.0f of %d)", cover, 64 * 48);
        set_free(&s);
    }
    /* a splat far smaller than a pixel: most lanes of the tile rows it touches lie where
     * power < BLEND_POWER_FLOOR, the floor the blend puts under exp() against subnormals */
    for (int j = 0; j < 2; j++) {
        set_alloc(&s, 1);
        s.mean[0] = j ? 0.0123f : 0.31f; s.mean[1] = j ? -0.047f : 0.2f; s.mean[2] = 3;
        for (int k = 0; k < 3; k++) s.scale[k] = logf(j ? 1e-3f : 1e-6f);
        s.opac[0] = j ? 6 : -1;
        int nfar, ndrawn;
        double err = alpha_rule_error(&s, &nfar, &ndrawn);
        CHECK(err < 1e-6 && nfar > 0 && ndrawn > 0, "tiny splat (opacity logit %g): alpha = min(0.99, o exp(power)) at every pixel, "
              "worst error %.2g; %d pixels drawn, %d pixels below the exp floor", s.opac[0], err, ndrawn, nfar);
        set_free(&s);
    }
    /* near-singular 2D covariances: a needle along the view ray, a disc seen edge-on, and a
     * needle rotated by a general quaternion */
    set_alloc(&s, 3);
    s.mean[2] = 2; s.scale[0] = s.scale[1] = logf(1e-7f); s.scale[2] = logf(1.0f);
    s.mean[3] = 0.3f; s.mean[5] = 2; s.scale[3] = logf(1.0f); s.scale[4] = logf(1.0f); s.scale[5] = logf(1e-8f);
    s.rot[4] = 0.7071f; s.rot[5] = 0.7071f;   /* disc normal turned into the image plane: edge-on */
    s.mean[6] = -0.3f; s.mean[8] = 2; s.scale[6] = logf(3.0f); s.scale[7] = s.scale[8] = logf(1e-8f);
    s.rot[8] = 0.3f; s.rot[9] = -0.5f; s.rot[10] = 0.7f; s.rot[11] = 0.1f;
    run("near-singular 2D covariances (det -> 0)", &s, 0, &cover, &col);
    set_free(&s);
    /* opacity logits at +-30 */
    set_alloc(&s, 4);
    for (int i = 0; i < 4; i++) { s.mean[3 * i] = 0.2f * (i - 1.5f); s.mean[3 * i + 2] = 2; s.opac[i] = i % 2 ? 30 : -30; }
    run("opacity logits +-30", &s, 0, &cover, &col);
    CHECK(cover > 0, "opacity logit +30 draws at alpha <= 0.99, -30 draws nothing: alpha sum %.3f", cover);
    set_free(&s);
    /* zero-norm quaternions: taken as the identity rotation */
    set_alloc(&s, 2);
    s.mean[2] = 2; s.mean[5] = 2.5f; s.mean[3] = 0.3f;
    memset(s.rot, 0, 8 * 4);
    run("zero-norm quaternions", &s, 0, &cover, &col);
    double c0 = cover;
    s.rot[0] = 1; s.rot[4] = 1;
    run("unit quaternions (reference for the zero-norm case)", &s, 0, &cover, &col);
    CHECK(fabs(c0 - cover) < 1e-4, "zero-norm quaternion renders as the identity rotation (%.6f vs %.6f)", c0, cover);
    set_free(&s);
    /* 10^6 Gaussians on one pixel */
    set_alloc(&s, 1000000);
    for (int i = 0; i < s.n; i++) { s.mean[3 * i + 2] = 2 + 1e-6f * i; for (int k = 0; k < 3; k++) s.scale[3 * i + k] = logf(1e-4f); s.opac[i] = -3; }
    run("10^6 Gaussians on one pixel", &s, 0, &cover, &col);
    CHECK(cover > 3.9 && cover <= 4.0 + 1e-4, "10^6 Gaussians on one point (a pixel corner): the 4 pixels saturate at alpha <= 1, T stops the blending (sum %.4f)", cover);
    set_free(&s);
    /* very dark and saturated colours, SH degree 3 with large higher coefficients */
    set_alloc(&s, 4);
    for (int i = 0; i < 4; i++) {
        s.mean[3 * i] = 0.2f * (i - 1.5f); s.mean[3 * i + 2] = 2;
        for (int k = 0; k < SH_STRIDE; k++) s.sh[(size_t)i * SH_STRIDE + k] = (i % 2 ? 1e3f : -1e3f) * (k < 3 ? 1 : 0.1f);
    }
    run("colours far below 0 and above 1 (SH DC +-1e3, degree 3)", &s, 3, &cover, &col);
    set_free(&s);
    /* everything at once */
    set_alloc(&s, 64);
    tg_rng r; tg_rng_seed(&r, 11);
    for (int i = 0; i < 64; i++) {
        for (int k = 0; k < 3; k++) s.mean[3 * i + k] = tg_rng_normal(&r) * (k == 2 ? 2 : 1) + (k == 2 ? 1 : 0);
        for (int k = 0; k < 3; k++) s.scale[3 * i + k] = logf(i % 3 == 0 ? 1e-8f : i % 3 == 1 ? 1e4f : 0.1f);
        for (int k = 0; k < 4; k++) s.rot[4 * i + k] = i % 5 == 0 ? 0 : tg_rng_normal(&r);
        s.opac[i] = i % 2 ? 30 : -30;
        for (int k = 0; k < SH_STRIDE; k++) s.sh[(size_t)i * SH_STRIDE + k] = tg_rng_normal(&r) * 100;
    }
    run("all hard cases mixed, SH degree 3", &s, 3, &cover, &col);
    set_free(&s);
    /* the Gaussian graph: all centres on one point, collinear centres, n <= k, zero and
     * extreme scales, zero-norm quaternions; a symmetric graph with valid indices and no
     * self loops, and finite inverse covariances */
    struct { const char *name; int n; int kind; } gc[] = {
        {"graph: 200 Gaussians on one point", 200, 0}, {"graph: 100 collinear Gaussians", 100, 1},
        {"graph: 5 Gaussians, fewer than k = 8", 5, 2}, {"graph: 1 Gaussian", 1, 2},
        {"graph: scales 1e-8, 1e4 and 1e-30, zero-norm quaternions", 150, 3}};
    for (int c = 0; c < 5; c++) {
        set_alloc(&s, gc[c].n);
        tg_rng_seed(&r, 5 + c);
        for (int i = 0; i < s.n; i++) {
            for (int k = 0; k < 3; k++) s.mean[3 * i + k] = gc[c].kind == 0 ? 1.0f : gc[c].kind == 1 ? (k == 0 ? 0.01f * i : 0) : tg_rng_normal(&r);
            if (gc[c].kind == 3) {
                for (int k = 0; k < 3; k++) s.scale[3 * i + k] = logf(i % 3 == 0 ? 1e-8f : i % 3 == 1 ? 1e4f : 1e-30f);
                if (i % 4 == 0) memset(s.rot + 4 * i, 0, 16);
            }
        }
        Graph g;
        int rc = graph_build(s.n, s.mean, s.scale, s.rot, 32, 8, 2, &g);
        int good = rc == 0, sym = 1, loops = 0, range = 1;
        for (int i = 0; good && i < g.n; i++)
            for (int e = g.off[i]; e < g.off[i + 1]; e++) {
                int j = g.adj[e];
                if (j < 0 || j >= g.n) { range = 0; continue; }
                loops += j == i;
                int back = 0;
                for (int f = g.off[j]; f < g.off[j + 1]; f++) back |= g.adj[f] == i;
                sym &= back;
            }
        int fin = 1;
        for (int i = 0; i < s.n; i++) { double inv[9]; gauss_inv_cov(s.scale + 3 * i, s.rot + 4 * i, inv); for (int k = 0; k < 9; k++) fin &= isfinite(inv[k]); }
        CHECK(good && sym && range && !loops && fin, "%s: built (%d edges), symmetric, indices valid, no self loops, inverse covariances finite",
              gc[c].name, good ? g.off[g.n] : -1);
        if (good) graph_free(&g);
        set_free(&s);
    }
    printf("%s\n", fails ? "hard cases FAILED" : "all hard cases finite and as defined");
    return fails != 0;
}
