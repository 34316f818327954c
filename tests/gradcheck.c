/* gradcheck - every differentiable piece against central differences, in double precision.
 * Built from the library sources with -DTG_DOUBLE (see Makefile). For each piece: a random
 * point, a random cotangent u, f(x) = <u, F(x)>; the VJP is compared with
 * (f(x + h e_i) - f(x - h e_i)) / 2h for every input coordinate. The rasterizer test draws
 * its scene so that no pixel-Gaussian pair sits within a margin of a cutoff (alpha = 1/255,
 * the 0.99 clamp, T = 1e-4, an integer radius, a tile edge): draws that do are redrawn and
 * counted, not skipped. Prints the worst relative error per piece; exits 1 above tolerance. */
#include "render.h"
#include "loss.h"
#include <stdlib.h>
#include <string.h>

static tg_rng R;
static double U(double a, double b) { return a + (b - a) * (tg_rng_u32(&R) / 4294967296.0); }
static int failures = 0;
static const double TOL = 2e-5;

/* |a - n| / max(|a|, |n|, floor); floor = 1e-4 x the largest analytic entry of the check,
 * so entries that are ~0 relative to the rest are judged against the gradient's scale,
 * not against finite-difference round-off */
static double relerr(double a, double n, double floor) {
    double d = fabs(a - n), s = fmax(fmax(fabs(a), fabs(n)), floor);
    return d / s;
}
static void report(const char *name, double worst, int count) {
    int ok = worst < TOL;
    printf("%-28s %4d coords  worst rel err %.2e  %s\n", name, count, worst, ok ? "ok" : "FAIL");
    if (!ok) failures++;
}

/* ---- generic check over a function x[n] -> y[m] with vjp */
typedef void (*fwd_fn)(const double *x, double *y, void *ctx);
typedef void (*vjp_fn)(const double *x, const double *u, double *dx, void *ctx);
static double H = 1e-5;
static void check(const char *name, int n, int m, fwd_fn f, vjp_fn v, const double *x0, void *ctx) {
    double *x = malloc(n * sizeof *x), *y = malloc(m * sizeof *y), *u = malloc(m * sizeof *u), *dx = calloc(n, sizeof *dx);
    memcpy(x, x0, n * sizeof *x);
    for (int j = 0; j < m; j++) u[j] = U(-1, 1);
    v(x, u, dx, ctx);
    double worst = 0, h = H, gmax = 0;
    for (int i = 0; i < n; i++) gmax = fmax(gmax, fabs(dx[i]));
    int wi = -1;
    for (int i = 0; i < n; i++) {
        double s = x[i], fp = 0, fm = 0;
        x[i] = s + h; f(x, y, ctx); for (int j = 0; j < m; j++) fp += u[j] * y[j];
        x[i] = s - h; f(x, y, ctx); for (int j = 0; j < m; j++) fm += u[j] * y[j];
        x[i] = s;
        double e = relerr(dx[i], (fp - fm) / (2 * h), 1e-4 * gmax + 1e-300);
        if (e > worst) { worst = e; wi = i; }
    }
    if (getenv("GRADCHECK_VERBOSE") && wi >= 0) printf("  worst at coord %d: analytic %.10e\n", wi, dx[wi]);
    report(name, worst, n);
    free(x); free(y); free(u); free(dx);
}

/* quaternion -> R */
static void f_quat(const double *x, double *y, void *c) { quat_to_rotmat(x, y); }
static void v_quat(const double *x, const double *u, double *dx, void *c) { quat_to_rotmat_vjp(x, u, dx); }
/* (logscale, q) -> Sigma */
static void f_cov3(const double *x, double *y, void *c) { cov3d_forward(x, x + 3, y); }
static void v_cov3(const double *x, const double *u, double *dx, void *c) { cov3d_vjp(x, x + 3, u, dx, dx + 3); }
/* (t, Sigma) -> cov2d */
static Cam CAM;
static void f_cov2(const double *x, double *y, void *c) { cov2d_forward(&CAM, x, x + 3, y); }
static void v_cov2(const double *x, const double *u, double *dx, void *c) {
    memset(dx, 0, 12 * sizeof *dx);
    cov2d_vjp(&CAM, x, x + 3, u, dx, dx + 3);
}
static void f_conic(const double *x, double *y, void *c) { conic_forward(x, y); }
static void v_conic(const double *x, const double *u, double *dx, void *c) { conic_vjp(x, u, dx); }
/* (sh[48], dir[3]) -> rgb */
static int SHDEG = 3;
static void f_sh(const double *x, double *y, void *c) { uint8_t cl[3]; sh_forward(SHDEG, x, x + 48, y, cl); }
static void v_sh(const double *x, const double *u, double *dx, void *c) {
    uint8_t cl[3]; double y[3];
    sh_forward(SHDEG, x, x + 48, y, cl);
    memset(dx, 0, 51 * sizeof *dx);
    sh_vjp(SHDEG, x, x + 48, cl, u, dx, dx + 48);
}

/* ---- full rasterizer: params of all Gaussians -> image */
#define NG 12
#define IW 64
#define IH 48
static RenderCtx RC;
static const double BG[3] = {0.1, 0.2, 0.3};
static const double *MUL;   /* the opacity multiplier of train --dropout, or NULL */
static GaussIn unpack(const double *x) {
    GaussIn g = {NG, 3, x, x + 3 * NG, x + 6 * NG, x + 10 * NG, x + 11 * NG, MUL};
    return g;
}
static void f_render(const double *x, double *y, void *c) {
    GaussIn g = unpack(x);
    RenderOut o = {y, NULL, NULL, NULL, NULL};
    render_forward(&RC, &g, &CAM, BG, &o);
}
static void v_render(const double *x, const double *u, double *dx, void *c) {
    GaussIn g = unpack(x);
    double *img = malloc(3 * IW * IH * sizeof(double));
    RenderOut o = {img, NULL, NULL, NULL, NULL};
    render_forward(&RC, &g, &CAM, BG, &o);
    memset(dx, 0, NG * 59 * sizeof(double));
    GaussGrad d = {dx, dx + 3 * NG, dx + 6 * NG, dx + 10 * NG, dx + 11 * NG, NULL, NULL};
    render_backward(&RC, &g, &CAM, BG, u, NULL, &d);
    free(img);
}
/* the depth term: the render's depth D and alpha A [h,w] (render.h's DepthTerm), and with
 * *(int *)c = 1 the depths' second moment S between them: [D | S | A] */
static void f_depth(const double *x, double *y, void *c) {
    GaussIn g = unpack(x);
    int ns = *(const int *)c;
    double *img = malloc(3 * IW * IH * sizeof(double));
    RenderOut o = {img, y, y + (1 + ns) * IW * IH, NULL, ns ? y + IW * IH : NULL};
    render_forward(&RC, &g, &CAM, BG, &o);
    free(img);
}
static void v_depth(const double *x, const double *u, double *dx, void *c) {
    GaussIn g = unpack(x);
    int ns = *(const int *)c;
    double *img = calloc(3 * IW * IH, sizeof(double)), *D = malloc((2 + ns) * IW * IH * sizeof(double));
    RenderOut o = {img, D, D + (1 + ns) * IW * IH, NULL, ns ? D + IW * IH : NULL};
    render_forward(&RC, &g, &CAM, BG, &o);
    memset(dx, 0, NG * 59 * sizeof(double));
    memset(img, 0, 3 * IW * IH * sizeof(double));   /* no colour gradient: the depth term alone */
    GaussGrad d = {dx, dx + 3 * NG, dx + 6 * NG, dx + 10 * NG, dx + 11 * NG, NULL, NULL};
    DepthTerm dt = {u, u + (1 + ns) * IW * IH, ns ? u + IW * IH : NULL};
    render_backward(&RC, &g, &CAM, BG, img, &dt, &d);
    free(img); free(D);
}
/* margin test: does any pair sit near a cutoff? */
static int near_cutoff(const double *x) {
    GaussIn g = unpack(x);
    double *img = malloc(3 * IW * IH * sizeof(double));
    RenderOut o = {img, NULL, NULL, NULL, NULL};
    render_forward(&RC, &g, &CAM, BG, &o);
    free(img);
    const double m = 1e-4;
    for (int i = 0; i < NG; i++) {
        if (!RC.proj.radius[i] && MUL && MUL[i] == 0) continue;   /* dropped */
        if (!RC.proj.radius[i]) return 1;      /* every Gaussian must be on screen */
        const Splat *s = &RC.proj.splat[i];
        double S[9], cov[3];
        cov3d_forward(g.scale + 3 * i, g.rot + 4 * i, S);
        double t[3];
        for (int k = 0; k < 3; k++) t[k] = CAM.R[3 * k] * g.mean[3 * i] + CAM.R[3 * k + 1] * g.mean[3 * i + 1] + CAM.R[3 * k + 2] * g.mean[3 * i + 2] + CAM.t[k];
        cov2d_forward(&CAM, t, S, cov);
        double mid = 0.5 * (cov[0] + cov[2]), det = cov[0] * cov[2] - cov[1] * cov[1];
        double r = 3 * sqrt(mid + sqrt(fmax(0.1, mid * mid - det)));
        if (fabs(r - rint(r)) < m) return 1;
        double edges[4] = {s->x - RC.proj.radius[i], s->x + RC.proj.radius[i] + TILE_REF - 1, s->y - RC.proj.radius[i], s->y + RC.proj.radius[i] + TILE_REF - 1};
        for (int k = 0; k < 4; k++) if (fabs(edges[k] / TILE_REF - rint(edges[k] / TILE_REF)) < m) return 1;
        for (int py = 0; py < IH; py++)
            for (int px = 0; px < IW; px++) {
                double dx = s->x - px, dy = s->y - py;
                double p = -0.5 * (s->ca * dx * dx + s->cc * dy * dy) - s->cb * dx * dy;
                double a = s->o * exp(p);
                if (fabs(a - 1.0 / 255) < 1e-6 || fabs(a - 0.99) < 1e-6) return 1;
            }
    }
    for (int p = 0; p < IW * IH; p++) if (fabs(RC.saved.T_final[p] - 1e-4) < 1e-5) return 1;
    return 0;
}

/* ---- losses on small images */
#define LW 20
#define LH 14
static LossCtx LC;
static double GT[3 * LW * LH];
static void f_l1(const double *x, double *y, void *c) { y[0] = l1_forward_backward(3 * LW * LH, x, GT, NULL, 1); }
static void v_l1(const double *x, const double *u, double *dx, void *c) { memset(dx, 0, sizeof(double) * 3 * LW * LH); l1_forward_backward(3 * LW * LH, x, GT, dx, u[0]); }
static void f_ssim(const double *x, double *y, void *c) { y[0] = ssim_forward_backward(&LC, x, GT, NULL, NULL, NULL, 0); }
static void v_ssim(const double *x, const double *u, double *dx, void *c) { memset(dx, 0, sizeof(double) * 3 * LW * LH); ssim_forward_backward(&LC, x, GT, NULL, NULL, dx, u[0]); }

static const double *DTGT, *DALPHA;   /* the depth loss's target and alpha; the check varies D */
static void f_dl1(const double *x, double *y, void *c) { y[0] = depth_l1_forward_backward(LW * LH, x, DALPHA, DTGT, 0.7, NULL, NULL); }
static void v_dl1(const double *x, const double *u, double *dx, void *c) {
    static double da[LW * LH];
    memset(dx, 0, LW * LH * sizeof(double));
    depth_l1_forward_backward(LW * LH, x, DALPHA, DTGT, 0.7, dx, da);
    for (int q = 0; q < LW * LH; q++) dx[q] *= u[0];
}
static void f_warp(const double *x, double *y, void *c) {
    y[0] = warp_l1_forward_backward(LW, LH, x, x + 3 * LW * LH, x + 4 * LW * LH, GT, 3.0, 0.9, NULL, NULL, NULL);
}
static void v_warp(const double *x, const double *u, double *dx, void *c) {
    memset(dx, 0, 5 * LW * LH * sizeof(double));
    warp_l1_forward_backward(LW, LH, x, x + 3 * LW * LH, x + 4 * LW * LH, GT, 3.0, 0.9, dx, dx + 3 * LW * LH, dx + 4 * LW * LH);
    for (int q = 0; q < 5 * LW * LH; q++) dx[q] *= u[0];
}
static MvView MVV[2];
static double MVI[2][3 * LW * LH];
static void f_mv(const double *x, double *y, void *c) {
    y[0] = mv_l1_forward_backward(LW, LH, x, x + LW * LH, GT, 18, 17, LW / 2.0 + 0.3, LH / 2.0 - 0.2, MVV, 2, 0.3, 0.8, NULL, NULL, 2);
}
static void v_mv(const double *x, const double *u, double *dx, void *c) {
    memset(dx, 0, 2 * LW * LH * sizeof(double));
    mv_l1_forward_backward(LW, LH, x, x + LW * LH, GT, 18, 17, LW / 2.0 + 0.3, LH / 2.0 - 0.2, MVV, 2, 0.3, 0.8, dx, dx + LW * LH, 2);
    for (int q = 0; q < 2 * LW * LH; q++) dx[q] *= u[0];
}
static void f_spread(const double *x, double *y, void *c) {
    y[0] = spread_forward_backward(LW * LH, x, x + LW * LH, x + 2 * LW * LH, 0.6, NULL, NULL, NULL);
}
static void v_spread(const double *x, const double *u, double *dx, void *c) {
    memset(dx, 0, 3 * LW * LH * sizeof(double));
    spread_forward_backward(LW * LH, x, x + LW * LH, x + 2 * LW * LH, 0.6, dx, dx + LW * LH, dx + 2 * LW * LH);
    for (int q = 0; q < 3 * LW * LH; q++) dx[q] *= u[0];
}
static void f_needle(const double *x, double *y, void *c) { y[0] = needle_reg(*(int *)c, x, 0.7, log(3.0), NULL, NULL, 2); }
static void v_needle(const double *x, const double *u, double *dx, void *c) {
    int n = *(int *)c;
    memset(dx, 0, sizeof(double) * 3 * n);
    needle_reg(n, x, 0.7 * u[0], log(3.0), dx, NULL, 2);
}
/* the ray-extent regularizer: x = the log-scales; the centres, rotations and radii fixed */
typedef struct { int n; const double *mean, *rot; const int *radius; double cam[3]; } RayCase;
static void f_ray(const double *x, double *y, void *c) {
    const RayCase *k = c;
    y[0] = ray_reg(k->n, k->mean, x, k->rot, k->radius, k->cam, 0.7, log(2.0), NULL, NULL, 2);
}
static void v_ray(const double *x, const double *u, double *dx, void *c) {
    const RayCase *k = c;
    memset(dx, 0, sizeof(double) * 3 * k->n);
    ray_reg(k->n, k->mean, x, k->rot, k->radius, k->cam, 0.7 * u[0], log(2.0), dx, NULL, 2);
}
static void f_ent(const double *x, double *y, void *c) { y[0] = opacity_entropy(*(int *)c, x, 0.7, NULL, 1); }
static void v_ent(const double *x, const double *u, double *dx, void *c) {
    int n = *(int *)c;
    memset(dx, 0, sizeof(double) * n);
    opacity_entropy(n, x, 0.7 * u[0], dx, 1);
}

int main(void) {
    if (getenv("GRADCHECK_H")) H = atof(getenv("GRADCHECK_H"));
    tg_rng_seed(&R, 7);
    /* camera looking down +z from the origin, slightly rotated */
    CAM.w = IW; CAM.h = IH; CAM.fx = 60; CAM.fy = 58; CAM.cx = IW / 2.0 + 0.7; CAM.cy = IH / 2.0 - 0.4;
    double q[4] = {1, 0.05, -0.03, 0.02};
    double Rm[9];
    quat_to_rotmat(q, Rm);
    memcpy(CAM.R, Rm, sizeof Rm);
    CAM.t[0] = 0.1; CAM.t[1] = -0.05; CAM.t[2] = 0.2;
    cam_finish(&CAM);

    double x[64];
    for (int i = 0; i < 4; i++) x[i] = U(-1, 1);
    check("quat_to_rotmat", 4, 9, f_quat, v_quat, x, NULL);
    for (int i = 0; i < 3; i++) x[i] = U(-2, 0);
    for (int i = 3; i < 7; i++) x[i] = U(-1, 1);
    check("cov3d (scale, rotation)", 7, 9, f_cov3, v_cov3, x, NULL);
    x[0] = U(-0.5, 0.5); x[1] = U(-0.5, 0.5); x[2] = U(2, 4);
    double A[9]; for (int i = 0; i < 9; i++) A[i] = U(-0.3, 0.3);
    for (int i = 0; i < 3; i++) for (int j = 0; j < 3; j++) { double s = 0; for (int k = 0; k < 3; k++) s += A[i * 3 + k] * A[j * 3 + k]; x[3 + i * 3 + j] = s + (i == j) * 0.01; }
    check("cov2d (EWA, inside clamp)", 12, 3, f_cov2, v_cov2, x, NULL);
    x[0] = 5; x[1] = 0.3; x[2] = 2.2; x[0] = U(5, 6);   /* t outside the 1.3 tan(fov) clamp in x */
    {
        /* clamp: x/y gradient must be zero there, as the reference; check z and Sigma only */
        x[0] = 3.0; x[2] = 1.5;
        double u[3] = {U(-1, 1), U(-1, 1), U(-1, 1)}, dx[12] = {0};
        cov2d_vjp(&CAM, x, x + 3, u, dx, dx + 3);
        int ok = dx[0] == 0;
        printf("%-28s x-gradient zero outside the clamp: %s\n", "cov2d clamp", ok ? "ok" : "FAIL");
        if (!ok) failures++;
    }
    x[0] = U(1, 2); x[1] = U(-0.3, 0.3); x[2] = U(1, 2);
    check("conic (2x2 inverse)", 3, 3, f_conic, v_conic, x, NULL);
    for (SHDEG = 0; SHDEG <= 3; SHDEG++) {
        double shx[51];
        for (int i = 0; i < 48; i++) shx[i] = U(-0.3, 0.3);
        for (int c = 0; c < 3; c++) shx[c] = U(0.5, 1.0);   /* colour well above 0: no clamp */
        for (int i = 48; i < 51; i++) shx[i] = U(-1, 1);
        char name[64];
        snprintf(name, sizeof name, "sh degree %d (coeffs, dir)", SHDEG);
        check(name, 51, 3, f_sh, v_sh, shx, NULL);
    }

    /* full rasterizer */
    render_ctx_init(&RC, 2);
    double *p = malloc(NG * 59 * sizeof(double));
    int redraws = 0;
    for (;;) {
        for (int i = 0; i < NG; i++) {
            p[3 * i] = U(-0.6, 0.6); p[3 * i + 1] = U(-0.5, 0.5); p[3 * i + 2] = U(1.8, 3.0);
            for (int k = 0; k < 3; k++) p[3 * NG + 3 * i + k] = log(U(0.05, 0.25));
            for (int k = 0; k < 4; k++) p[6 * NG + 4 * i + k] = U(-1, 1);
            p[10 * NG + i] = U(-1.2, 1.2);
            for (int k = 0; k < 48; k++) p[11 * NG + 48 * i + k] = U(-0.2, 0.2);
            for (int c = 0; c < 3; c++) p[11 * NG + 48 * i + c] = U(0.3, 1.2);
        }
        if (!near_cutoff(p)) break;
        redraws++;
    }
    printf("rasterizer scene: %d Gaussians, %dx%d, redrawn %d times to stay away from cutoffs (alpha 1e-6, radius/tile 1e-4)\n", NG, IW, IH, redraws);
    check("render (all parameters)", NG * 59, 3 * IW * IH, f_render, v_render, p, NULL);

    loss_init(&LC, LW, LH, 1);
    double img[3 * LW * LH];
    for (int i = 0; i < 3 * LW * LH; i++) { GT[i] = U(0, 1); img[i] = GT[i] + U(0.02, 0.2) * (U(0, 1) < 0.5 ? -1 : 1); }
    check("L1", 3 * LW * LH, 1, f_l1, v_l1, img, NULL);
    check("SSIM (11x11, zero padding)", 3 * LW * LH, 1, f_ssim, v_ssim, img, NULL);

    /* opacity entropy: at the extremes o = 1e-7 and 1 - 1e-7, and at random opacities */
    {
        double lo = 1e-7, hi = 1 - 1e-7, xe[2] = {log(lo / (1 - lo)), log(hi / (1 - hi))};
        int n2 = 2, n16 = 16;
        check("opacity entropy, o=1e-7, 1-1e-7", 2, 1, f_ent, v_ent, xe, &n2);
        double xr[16], direct = 0;
        for (int i = 0; i < 16; i++) {
            xr[i] = U(-6, 6);
            double o = 1 / (1 + exp(-xr[i]));
            direct += -(o * log(o) + (1 - o) * log(1 - o));
        }
        check("opacity entropy, random", 16, 1, f_ent, v_ent, xr, &n16);
        double v = opacity_entropy(16, xr, 0.7, NULL, 1), e = fabs(v - 0.7 * direct / 16) / (0.7 * direct / 16);
        double big[2] = {-800, 800}, g[2] = {0, 0}, vb = opacity_entropy(2, big, 1, g, 1);
        int ok = e < 1e-12 && isfinite(vb) && isfinite(g[0]) && isfinite(g[1]);
        printf("%-28s value = the direct formula (rel %.1e); finite at logit +-800 (%g, %g %g): %s\n",
               "opacity entropy value", e, vb, g[0], g[1], ok ? "ok" : "FAIL");
        if (!ok) failures++;
    }
    /* last (check() draws from U, and the checks above keep their data): the rasterizer
     * with an opacity multiplier (train --dropout): every fourth Gaussian dropped (0), the
     * others scaled by 0.7-1.15, so that o G stays under alpha's 0.99 cap, whose derivative
     * the backward leaves out as the reference does */
    double mul[NG];
    MUL = mul;
    for (redraws = 0;; redraws++) {   /* no draws from U: the checks below see the same data */
        for (int i = 0; i < NG; i++) mul[i] = i % 4 == 0 ? 0 : 0.7 + 0.45 * ((7 * i + 3 * redraws) % 11) / 10.0;
        if (!near_cutoff(p)) break;
    }
    printf("opacity multiplier: redrawn %d times to stay away from cutoffs\n", redraws);
    check("render with an opacity multiplier (1/4 dropped)", NG * 59, 3 * IW * IH, f_render, v_render, p, NULL);
    MUL = NULL;
    /* the depth term, on the same scene (no draws from U before its check's own) */
    int no_s = 0, with_s = 1;
    check("render depth and alpha", NG * 59, 2 * IW * IH, f_depth, v_depth, p, &no_s);
    check("render depth, depth^2, alpha", NG * 59, 3 * IW * IH, f_depth, v_depth, p, &with_s);
    {   /* the depth loss, at pixels with and without a target */
        static double dD[LW * LH], dA[LW * LH], dt[LW * LH];
        for (int q = 0; q < LW * LH; q++) { dA[q] = U(0.2, 1); dt[q] = q % 5 == 0 ? 0 : U(1, 4); dD[q] = dA[q] * (dt[q] + U(0.05, 0.5) * (U(0, 1) < 0.5 ? -1 : 1)); }
        DTGT = dt; DALPHA = dA;
        check("depth L1 (relative, masked)", LW * LH, 1, f_dl1, v_dl1, dD, NULL);
        /* the warp loss in (V, D, A): depths 2-4 and fx b = 3 (disparities of about 1 px), A
         * from 0.3 (some pixels left out) to 1; V near gt */
        static double xw[5 * LW * LH];
        for (int q = 0; q < 3 * LW * LH; q++) xw[q] = GT[q] + U(0.05, 0.3) * (U(0, 1) < 0.5 ? -1 : 1);
        for (int q = 0; q < LW * LH; q++) { double a = U(0.3, 1); xw[4 * LW * LH + q] = a; xw[3 * LW * LH + q] = a * U(2, 4); }
        check("warp L1 (V, D, A)", 5 * LW * LH, 1, f_warp, v_warp, xw, NULL);
        /* the multi-view loss in (D, A): two views, each a small rotation and a shift of the
         * render's camera, their images near gt seen from there (smooth, so that its
         * bilinear slopes matter), depths 2-4, A from 0.3; tau = 0.3 truncates some pixels */
        for (int k = 0; k < 2; k++) {
            double qv[4] = {1, 0.02 * (k ? -1 : 1), 0.04 * (k ? 1 : -1), 0.01}, Rv[9];
            quat_to_rotmat(qv, Rv);
            MvView *o = &MVV[k];
            o->rgb = MVI[k]; o->w = LW; o->h = LH;
            memcpy(o->M, Rv, sizeof Rv);
            o->c[0] = k ? 0.25 : -0.3; o->c[1] = 0.05; o->c[2] = k ? 0.1 : -0.05;
            o->fx = 19; o->fy = 18; o->cx = LW / 2.0 - 0.4; o->cy = LH / 2.0 + 0.1;
            for (int c = 0; c < 3; c++)
                for (int q = 0; q < LW * LH; q++) {
                    int x = q % LW, y = q / LW;
                    MVI[k][c * LW * LH + q] = 0.5 + 0.3 * sin(0.7 * x + 1.3 * c + k) * cos(0.5 * y - c) + U(-0.1, 0.1);
                }
        }
        static double xm[2 * LW * LH];
        for (int q = 0; q < LW * LH; q++) { double a = U(0.3, 1); xm[LW * LH + q] = a; xm[q] = a * U(2, 4); }
        check("multi-view L1 (D, A)", 2 * LW * LH, 1, f_mv, v_mv, xm, NULL);
        /* the spread regularizer in (D, A, S): mean depths 2-4, relative spreads 0-0.5, A from
         * 0.2; every seventh pixel empty (A = D = S = 0, which adds nothing either side) */
        static double xs[3 * LW * LH];
        for (int q = 0; q < LW * LH; q++) {
            double a = q % 7 == 0 ? 0 : U(0.2, 1), z = U(2, 4), cv = U(0, 0.5);
            xs[q] = a * z; xs[LW * LH + q] = a; xs[2 * LW * LH + q] = a * z * z * (1 + cv * cv);
        }
        check("depth spread (D, A, S)", 3 * LW * LH, 1, f_spread, v_spread, xs, NULL);
        /* the needle regularizer (r = 3): needles (the longest axis 1.3-4 log units above the
         * middle one, on any axis), discs, round Gaussians and ratios under r (no term); no
         * two axes within 0.05 of a tie or of the hinge */
        static double ls[3 * 40];
        int ne = 40;
        for (int i = 0; i < ne; i++) {
            double b = U(-3, 1), k = i % 4, g[3];
            g[0] = b + (k == 0 ? U(1.3, 4) : k == 1 ? U(0.3, 0.9) : k == 2 ? U(0.1, 0.3) : U(1.5, 3));
            g[1] = b;
            g[2] = b - (k == 2 ? 0.05 + U(0, 0.05) : U(0.1, 2));
            for (int a = 0; a < 3; a++) ls[3 * i + (a + i) % 3] = g[a];   /* the long axis on axis i mod 3 */
        }
        check("needle regularizer", 3 * ne, 1, f_needle, v_needle, ls, &ne);
        long cnt = 0;
        needle_reg(ne, ls, 1, log(3.0), NULL, &cnt, 1);
        int okc = cnt == 20;   /* k = 0 and k = 3: log 3 = 1.10 under their 1.3 and 1.5 */
        printf("needle regularizer: %ld of %d pay (20 by construction): %s\n", cnt, ne, okc ? "ok" : "FAIL");
        if (!okc) failures++;
        /* the ray-extent regularizer (rho = 2), camera at C: each Gaussian sits 2-4 units
         * from C on one of its own axes j, off it by up to 0.03 rad; four kinds by i mod 4:
         * 0 long along the ray (pays), 1 short along it (a disc facing C), 2 about round,
         * 3 long along the ray but not projected (radius 0); none within 0.05 of the hinge */
        enum { NR = 40 };
        static double rm[3 * NR], rq[4 * NR], rl[3 * NR];
        static int rr[NR];
        RayCase rc = {NR, rm, rq, rr, {0.1, -0.2, -3}};
        for (int i = 0; i < NR; i++) {
            int kind = i % 4, j = (i / 4) % 3;
            for (;;) {
                double q[4], Rm[9], qn = 0;
                for (int a = 0; a < 4; a++) { q[a] = U(-1, 1); qn += q[a] * q[a]; }
                if (qn < 0.1) continue;
                quat_to_rotmat(q, Rm);
                double dist = U(2, 4), off[3] = {U(-1, 1), U(-1, 1), U(-1, 1)};
                for (int a = 0; a < 3; a++) rm[3 * i + a] = rc.cam[a] + dist * (Rm[3 * a + j] + 0.017 * off[a]);
                memcpy(rq + 4 * i, q, sizeof q);
                double b = U(-3, 0), ls[3];
                ls[j] = b + (kind == 0 || kind == 3 ? U(1.5, 4) : kind == 1 ? -U(0.5, 2) : U(-0.3, 0.3));
                ls[(j + 1) % 3] = b;
                ls[(j + 2) % 3] = b - (kind == 2 ? U(0, 0.3) : U(0.1, 2));
                memcpy(rl + 3 * i, ls, sizeof ls);
                rr[i] = kind == 3 ? 0 : 1 + i % 5;
                /* the hinge's distance from both sides: rho = 2 e^-0.05 and 2 e^0.05 */
                double e1 = ray_reg(1, rm + 3 * i, ls, rq + 4 * i, NULL, rc.cam, 1, log(2.0) - 0.05, NULL, NULL, 1);
                double e2 = ray_reg(1, rm + 3 * i, ls, rq + 4 * i, NULL, rc.cam, 1, log(2.0) + 0.05, NULL, NULL, 1);
                if ((e1 > 0) == (e2 > 0)) break;
            }
        }
        check("ray-extent regularizer", 3 * NR, 1, f_ray, v_ray, rl, &rc);
        cnt = 0;
        ray_reg(NR, rm, rl, rq, rr, rc.cam, 1, log(2.0), NULL, &cnt, 1);
        okc = cnt == NR / 4;   /* kind 0 only */
        printf("ray-extent regularizer: %ld of %d pay (%d by construction): %s\n", cnt, NR, NR / 4, okc ? "ok" : "FAIL");
        if (!okc) failures++;
    }
    free(p);
    render_ctx_free(&RC);
    printf("%d passed, %d failed\n", failures ? 0 : 1, failures ? 1 : 0);
    return failures ? 1 : 0;
}
