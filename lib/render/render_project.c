/* render_project.c - project stage: 3D Gaussians to screen-space splats and back.
 *
 * Implements the reference 3DGS preprocess (Kerbl et al. 2023, diff-gaussian-rasterization
 * forward.cu/backward.cu): Sigma = R S S^T R^T (Eq. 6 of the paper), the EWA screen
 * covariance Sigma' = J W Sigma W^T J^T (Eq. 5, Zwicker et al.) with the 1.3 tan(fov)
 * clamp on t, the +0.3 low-pass dilation, the conic (inverse), the 3-sigma radius and
 * view-dependent colour from degree-3 spherical harmonics. */
#include "render.h"
#include <string.h>

void cam_finish(Cam *c) {
    const real *R = c->R, *t = c->t;
    for (int i = 0; i < 3; i++) c->campos[i] = -(R[0 + i] * t[0] + R[3 + i] * t[1] + R[6 + i] * t[2]);
}

Cam cam_scaled(Cam c, int f) {
    c.w /= f; c.h /= f;
    c.fx /= f; c.fy /= f; c.cx /= f; c.cy /= f;
    return c;
}

/* ---- quaternion -> rotation matrix (q = (w,x,y,z), normalized here) */
void quat_to_rotmat(const real q[4], real R[9]) {
    real n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    real inv = n > 0 ? 1 / n : 0;
    real w = q[0] * inv, x = q[1] * inv, y = q[2] * inv, z = q[3] * inv;
    if (!(n > 0)) w = 1;
    R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
}
void quat_to_rotmat_vjp(const real q[4], const real dR[9], real dq[4]) {
    real n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(n > 0)) { dq[0] = dq[1] = dq[2] = dq[3] = 0; return; }
    real inv = 1 / n;
    real w = q[0] * inv, x = q[1] * inv, y = q[2] * inv, z = q[3] * inv;
    /* gradient w.r.t. the unit quaternion */
    real gw = 2 * (-z * dR[1] + y * dR[2] + z * dR[3] - x * dR[5] - y * dR[6] + x * dR[7]);
    real gx = 2 * (y * dR[1] + z * dR[2] + y * dR[3] - 2 * x * dR[4] - w * dR[5] + z * dR[6] + w * dR[7] - 2 * x * dR[8]);
    real gy = 2 * (-2 * y * dR[0] + x * dR[1] + w * dR[2] + x * dR[3] + z * dR[5] - w * dR[6] + z * dR[7] - 2 * y * dR[8]);
    real gz = 2 * (-2 * z * dR[0] - w * dR[1] + x * dR[2] + w * dR[3] - 2 * z * dR[4] + y * dR[5] + x * dR[6] + y * dR[7]);
    /* through the normalization: (I - u u^T) g / |q| */
    real dot = w * gw + x * gx + y * gy + z * gz;
    dq[0] = (gw - w * dot) * inv; dq[1] = (gx - x * dot) * inv;
    dq[2] = (gy - y * dot) * inv; dq[3] = (gz - z * dot) * inv;
}

/* ---- Sigma = M M^T, M = R diag(exp(logscale)) */
void cov3d_forward(const real logscale[3], const real q[4], real S[9]) {
    real R[9], M[9];
    quat_to_rotmat(q, R);
    for (int j = 0; j < 3; j++) {
        real s = R_EXP(logscale[j]);
        for (int i = 0; i < 3; i++) M[i * 3 + j] = R[i * 3 + j] * s;
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            S[i * 3 + j] = M[i * 3] * M[j * 3] + M[i * 3 + 1] * M[j * 3 + 1] + M[i * 3 + 2] * M[j * 3 + 2];
}
void cov3d_vjp(const real logscale[3], const real q[4], const real dS[9], real dlogscale[3], real dq[4]) {
    real R[9], M[9], s[3], dM[9], dR[9];
    quat_to_rotmat(q, R);
    for (int j = 0; j < 3; j++) {
        s[j] = R_EXP(logscale[j]);
        for (int i = 0; i < 3; i++) M[i * 3 + j] = R[i * 3 + j] * s[j];
    }
    /* dM = (dS + dS^T) M */
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            real a = 0;
            for (int k = 0; k < 3; k++) a += (dS[i * 3 + k] + dS[k * 3 + i]) * M[k * 3 + j];
            dM[i * 3 + j] = a;
        }
    for (int j = 0; j < 3; j++) {
        real ds = 0;
        for (int i = 0; i < 3; i++) { dR[i * 3 + j] = dM[i * 3 + j] * s[j]; ds += dM[i * 3 + j] * R[i * 3 + j]; }
        dlogscale[j] = ds * s[j];
    }
    quat_to_rotmat_vjp(q, dR, dq);
}

/* ---- EWA: cov2d = T Sigma T^T + 0.3 I with T = J W, J at the clamped view point */
typedef struct { real T[6], txc, tyc, mx, my; } EwaJac;
static void ewa_jacobian(const Cam *cam, const real t[3], EwaJac *e) {
    real limx = (real)1.3 * (real)(0.5 * cam->w / cam->fx), limy = (real)1.3 * (real)(0.5 * cam->h / cam->fy);
    real z = t[2], txtz = t[0] / z, tytz = t[1] / z;
    e->mx = (txtz < -limx || txtz > limx) ? 0 : 1;
    e->my = (tytz < -limy || tytz > limy) ? 0 : 1;
    txtz = txtz < -limx ? -limx : txtz > limx ? limx : txtz;
    tytz = tytz < -limy ? -limy : tytz > limy ? limy : tytz;
    e->txc = txtz * z; e->tyc = tytz * z;
    real J00 = cam->fx / z, J02 = -cam->fx * e->txc / (z * z);
    real J11 = cam->fy / z, J12 = -cam->fy * e->tyc / (z * z);
    const real *W = cam->R;
    for (int k = 0; k < 3; k++) {
        e->T[k] = J00 * W[k] + J02 * W[6 + k];
        e->T[3 + k] = J11 * W[3 + k] + J12 * W[6 + k];
    }
}
void cov2d_forward(const Cam *cam, const real t[3], const real S[9], real cov[3]) {
    EwaJac e;
    ewa_jacobian(cam, t, &e);
    real ST0[3], ST1[3];
    for (int i = 0; i < 3; i++) {
        ST0[i] = S[i * 3] * e.T[0] + S[i * 3 + 1] * e.T[1] + S[i * 3 + 2] * e.T[2];
        ST1[i] = S[i * 3] * e.T[3] + S[i * 3 + 1] * e.T[4] + S[i * 3 + 2] * e.T[5];
    }
    cov[0] = e.T[0] * ST0[0] + e.T[1] * ST0[1] + e.T[2] * ST0[2] + (real)0.3;
    cov[1] = e.T[3] * ST0[0] + e.T[4] * ST0[1] + e.T[5] * ST0[2];
    cov[2] = e.T[3] * ST1[0] + e.T[4] * ST1[1] + e.T[5] * ST1[2] + (real)0.3;
}
void cov2d_vjp(const Cam *cam, const real t[3], const real S[9], const real dcov[3],
               real dt[3], real dS[9]) {
    EwaJac e;
    ewa_jacobian(cam, t, &e);
    const real *T0 = e.T, *T1 = e.T + 3;
    real ga = dcov[0], gb = dcov[1], gc = dcov[2];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            dS[i * 3 + j] += ga * T0[i] * T0[j] + gb * T1[i] * T0[j] + gc * T1[i] * T1[j];
    /* dT0 = 2 ga S T0 + gb S T1 ; dT1 = 2 gc S T1 + gb S T0 (S symmetric) */
    real dT[6];
    for (int i = 0; i < 3; i++) {
        real s0 = S[i * 3] * T0[0] + S[i * 3 + 1] * T0[1] + S[i * 3 + 2] * T0[2];
        real s1 = S[i * 3] * T1[0] + S[i * 3 + 1] * T1[1] + S[i * 3 + 2] * T1[2];
        dT[i] = 2 * ga * s0 + gb * s1;
        dT[3 + i] = 2 * gc * s1 + gb * s0;
    }
    /* T = J W : dJ = dT W^T, only J00 J02 J11 J12 are nonzero */
    const real *W = cam->R;
    real dJ00 = dT[0] * W[0] + dT[1] * W[1] + dT[2] * W[2];
    real dJ02 = dT[0] * W[6] + dT[1] * W[7] + dT[2] * W[8];
    real dJ11 = dT[3] * W[3] + dT[4] * W[4] + dT[5] * W[5];
    real dJ12 = dT[3] * W[6] + dT[4] * W[7] + dT[5] * W[8];
    real z = t[2], z2 = 1 / (z * z), z3 = z2 / z;
    /* as the reference: the clamp zeroes the x/y gradient, z sees the clamped point */
    dt[0] += e.mx * (-cam->fx * z2 * dJ02);
    dt[1] += e.my * (-cam->fy * z2 * dJ12);
    dt[2] += -cam->fx * z2 * dJ00 - cam->fy * z2 * dJ11
             + 2 * cam->fx * e.txc * z3 * dJ02 + 2 * cam->fy * e.tyc * z3 * dJ12;
}

/* ---- conic = inverse of the 2x2 covariance (a b; b c) */
void conic_forward(const real cov[3], real conic[3]) {
    real det = cov[0] * cov[2] - cov[1] * cov[1], inv = 1 / det;
    conic[0] = cov[2] * inv; conic[1] = -cov[1] * inv; conic[2] = cov[0] * inv;
}
/* As the reference's backward: 1 / (det^2 + 1e-7), which keeps a near-singular covariance
 * (det^2 underflowing, e.g. a needle-thin Gaussian far away) from giving inf/NaN gradients;
 * for the det of splats a few pixels wide (>= ~1 px^2) the term changes nothing measurable. */
void conic_vjp(const real cov[3], const real dcn[3], real dcov[3]) {
    real a = cov[0], b = cov[1], c = cov[2];
    real det = a * c - b * b, i2 = 1 / (det * det + (real)1e-7);
    dcov[0] = i2 * (-c * c * dcn[0] + b * c * dcn[1] - b * b * dcn[2]);
    dcov[1] = i2 * (2 * b * c * dcn[0] - (det + 2 * b * b) * dcn[1] + 2 * a * b * dcn[2]);
    dcov[2] = i2 * (-b * b * dcn[0] + a * b * dcn[1] - a * a * dcn[2]);
}

/* ---- spherical harmonics, degree <= 3: sh_basis from the shared template */
#define SHB_T real
#define SHB_S real
#define SHB_FN sh_basis
#include "render_sh_basis.h"
static int sh_count(int deg) { return (deg + 1) * (deg + 1); }

void sh_forward(int deg, const real *sh, const real d[3], real rgb[3], uint8_t clamped[3]) {
    real n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), inv = n > 0 ? 1 / n : 0;
    real b[16];
    sh_basis(deg, d[0] * inv, d[1] * inv, d[2] * inv, b, NULL);
    int K = sh_count(deg);
    for (int c = 0; c < 3; c++) {
        real v = 0;
        for (int k = 0; k < K; k++) v += b[k] * sh[k * 3 + c];
        v += (real)0.5;
        clamped[c] = v < 0;
        rgb[c] = v < 0 ? 0 : v;
    }
}
void sh_vjp(int deg, const real *sh, const real d[3], const uint8_t clamped[3],
            const real drgb_in[3], real *dsh, real ddir[3]) {
    real n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), inv = n > 0 ? 1 / n : 0;
    real u[3] = {d[0] * inv, d[1] * inv, d[2] * inv};
    real b[16], db[16][3];
    sh_basis(deg, u[0], u[1], u[2], b, db);
    real g[3];
    for (int c = 0; c < 3; c++) g[c] = clamped[c] ? 0 : drgb_in[c];
    int K = sh_count(deg);
    real du[3] = {0, 0, 0};
    for (int k = 0; k < K; k++) {
        real s = 0;
        for (int c = 0; c < 3; c++) { dsh[k * 3 + c] += b[k] * g[c]; s += sh[k * 3 + c] * g[c]; }
        for (int a = 0; a < 3; a++) du[a] += s * db[k][a];
    }
    /* through normalization u = d/|d| */
    real dot = u[0] * du[0] + u[1] * du[1] + u[2] * du[2];
    for (int a = 0; a < 3; a++) ddir[a] = (du[a] - u[a] * dot) * inv;
}

static inline real sigmoid(real x) { return 1 / (1 + exp(-x)); }

/* ---- the project stage over all Gaussians: the float build runs the eight-lane version of
 * render_project_v8.c; these per-Gaussian loops are the double build's and its reference */
void project_forward(RenderCtx *c, const GaussIn *g, const Cam *cam) {
#if PROJECT_V8
    project_forward_v8(c, g, cam);
#else
    project_forward_scalar(c, g, cam);
#endif
}
void project_backward(RenderCtx *c, const GaussIn *g, const Cam *cam, GaussGrad *d) {
#if PROJECT_V8
    project_backward_v8(c, g, cam, d);
#else
    project_backward_scalar(c, g, cam, d);
#endif
}

void project_forward_scalar(RenderCtx *c, const GaussIn *g, const Cam *cam) {
    int tw = (cam->w + TILE_REF - 1) / TILE_REF, th = (cam->h + TILE_REF - 1) / TILE_REF;   /* the reference's grid */
    const real *R = cam->R;
#pragma omp parallel for schedule(static) num_threads(c->threads)
    for (int i = 0; i < g->n; i++) {
        const real *p = g->mean + 3 * i;
        real t[3];
        for (int k = 0; k < 3; k++) t[k] = R[3 * k] * p[0] + R[3 * k + 1] * p[1] + R[3 * k + 2] * p[2] + cam->t[k];
        c->proj.radius[i] = 0;
        int *rect = c->proj.rect + 4 * i, *brect = c->proj.brect + 4 * i;
        rect[0] = rect[1] = rect[2] = rect[3] = 0;
        brect[0] = brect[1] = brect[2] = brect[3] = 0;
        c->proj.bcount[i] = 0;
        if (!(t[2] > (real)0.2)) continue;               /* near cull z <= 0.2 */
        real S[9], cov[3];
        cov3d_forward(g->scale + 3 * i, g->rot + 4 * i, S);
        cov2d_forward(cam, t, S, cov);
        real det = cov[0] * cov[2] - cov[1] * cov[1];
        if (det == 0 || !isfinite(det)) continue;
        Splat *s = &c->proj.splat[i];
        real cn[3];
        conic_forward(cov, cn);
        s->ca = cn[0]; s->cb = cn[1]; s->cc = cn[2];
        real mid = (real)0.5 * (cov[0] + cov[2]);
        real disc = mid * mid - det;
        real lambda1 = mid + sqrt(disc > (real)0.1 ? disc : (real)0.1);
        int radius = (int)ceil(3 * sqrt(lambda1));
        real iz = 1 / t[2];
        s->x = cam->fx * t[0] * iz + cam->cx - (real)0.5;
        s->y = cam->fy * t[1] * iz + cam->cy - (real)0.5;
        if (!isfinite(s->x) || !isfinite(s->y)) continue;
        /* getRect of the reference: truncation toward zero, clamped to the grid */
        int x0 = (int)((s->x - radius) / TILE_REF), x1 = (int)((s->x + radius + TILE_REF - 1) / TILE_REF);
        int y0 = (int)((s->y - radius) / TILE_REF), y1 = (int)((s->y + radius + TILE_REF - 1) / TILE_REF);
        x0 = x0 < 0 ? 0 : x0 > tw ? tw : x0; x1 = x1 < 0 ? 0 : x1 > tw ? tw : x1;
        y0 = y0 < 0 ? 0 : y0 > th ? th : y0; y1 = y1 < 0 ? 0 : y1 > th ? th : y1;
        if ((x1 - x0) * (y1 - y0) == 0) continue;
        real dir[3] = {p[0] - cam->campos[0], p[1] - cam->campos[1], p[2] - cam->campos[2]};
        real rgb[3];
        sh_forward(g->sh_degree, g->sh + SH_STRIDE * (size_t)i, dir, rgb, c->proj.clamped + 3 * i);
        s->r = rgb[0]; s->g = rgb[1]; s->b = rgb[2];
        s->o = sigmoid(g->opac[i]);
        if (g->opac_mul) s->o *= g->opac_mul[i];
        /* half-extents of {o exp(power) >= 1/255}: power >= -L, L = log(255 o); the ellipse
         * d^T Q d <= 2L has |dy| <= sqrt(2L Q^-1_yy), |dx| <= sqrt(2L Q^-1_xx) */
        real L = R_LOG(255 * s->o);
        double ddet = (double)s->ca * s->cc - (double)s->cb * s->cb;
        real cdet = (real)ddet;
        /* the extents of the widened ellipse (splat_chord's margin), + the rounding pad */
        real wid = cdet > 0 ? (real)splat_widen(s->ca, s->cc, ddet) : 1, ext;
        real pm = R_ABS(s->x) + R_ABS(s->y);
        ext = R_SQRT(2 * L * wid * s->ca / cdet);
        s->reach_y = !(L > 0) ? -1 : (cdet > 0 && s->ca > 0) ? ext + SPLAT_PAD(pm + ext) : (real)1e30;
        ext = R_SQRT(2 * L * wid * s->cc / cdet);
        s->reach_x = !(L > 0) ? -1 : (cdet > 0 && s->cc > 0) ? ext + SPLAT_PAD(pm + ext) : (real)1e30;
        splat_chord(s, L, ddet);
        s->depth = t[2];
        c->proj.radius[i] = radius;
        rect[0] = x0; rect[1] = y0; rect[2] = x1; rect[3] = y1;
        int lr[4];
        splat_list_rect(rect, lr);
        splat_bin_rect(s, lr, brect);
        c->proj.bcount[i] = splat_bin_count(s, brect, c->bin_rows_min);
        c->proj.dkey[i] = splat_key(s, (uint32_t)i);
    }
}

/* Reads c->proj.dsplat (blend_backward's sums); recomputes cov, T, SH. */
static void project_backward_add(RenderCtx *c, const GaussIn *g, const Cam *cam, GaussGrad *d) {
    const real *R = cam->R;
#pragma omp parallel for schedule(static) num_threads(c->threads)
    for (int i = 0; i < g->n; i++) {
        if (c->proj.radius[i] == 0) continue;
        const real *ds = c->proj.dsplat + 9 * (size_t)i;
        const real *p = g->mean + 3 * i;
        real t[3];
        for (int k = 0; k < 3; k++) t[k] = R[3 * k] * p[0] + R[3 * k + 1] * p[1] + R[3 * k + 2] * p[2] + cam->t[k];
        real dt[3] = {0, 0, 0}, dS[9] = {0};
        /* screen position u = fx tx/tz + cx - 0.5 */
        real iz = 1 / t[2];
        dt[0] += ds[0] * cam->fx * iz;
        dt[1] += ds[1] * cam->fy * iz;
        dt[2] += -(ds[0] * cam->fx * t[0] + ds[1] * cam->fy * t[1]) * iz * iz;
        if (c->proj.dz_on) dt[2] += c->proj.dz[i];   /* the depth term: the splat's depth is t_z */
        if (d->mean2d) { d->mean2d[2 * i] += ds[0]; d->mean2d[2 * i + 1] += ds[1]; }
        /* conic <- cov2d <- (t, Sigma) <- (scale, rot) */
        real S[9], cov[3], dcov[3];
        cov3d_forward(g->scale + 3 * i, g->rot + 4 * i, S);
        cov2d_forward(cam, t, S, cov);
        conic_vjp(cov, ds + 2, dcov);
        cov2d_vjp(cam, t, S, dcov, dt, dS);
        real dls[3], dq[4];
        cov3d_vjp(g->scale + 3 * i, g->rot + 4 * i, dS, dls, dq);
        for (int k = 0; k < 3; k++) d->scale[3 * i + k] += dls[k];
        for (int k = 0; k < 4; k++) d->rot[4 * i + k] += dq[k];
        /* opacity through the sigmoid (and the multiplier) */
        if (g->opac_mul) {
            real o = sigmoid(g->opac[i]);
            d->opac[i] += ds[5] * g->opac_mul[i] * o * (1 - o);
        } else {
            real o = c->proj.splat[i].o;
            d->opac[i] += ds[5] * o * (1 - o);
        }
        /* colour through SH, and the view direction back to the mean */
        real dir[3] = {p[0] - cam->campos[0], p[1] - cam->campos[1], p[2] - cam->campos[2]}, ddir[3];
        sh_vjp(g->sh_degree, g->sh + SH_STRIDE * (size_t)i, dir, c->proj.clamped + 3 * i, ds + 6,
               d->sh + SH_STRIDE * (size_t)i, ddir);
        /* view space -> world: p_view = R p + t  =>  dp = R^T dt */
        for (int k = 0; k < 3; k++)
            d->mean[3 * i + k] += R[k] * dt[0] + R[3 + k] * dt[1] + R[6 + k] * dt[2] + ddir[k];
    }
}

/* with a sink (render.h), it fills the buffers and then hands them over in runs of rows */
void project_backward_scalar(RenderCtx *c, const GaussIn *g, const Cam *cam, GaussGrad *d) {
    project_backward_add(c, g, cam, d);
    GradSink *sink = d->sink;
    if (!sink) return;
    enum { RUN = 64 };
#pragma omp parallel for schedule(static) num_threads(c->threads)
    for (int i0 = 0; i0 < g->n; i0 += RUN) {
        size_t i = (size_t)i0;
        sink->fn(sink, i0, g->n - i0 < RUN ? g->n - i0 : RUN, d->mean + 3 * i, d->scale + 3 * i,
                 d->rot + 4 * i, d->opac + i, d->sh + SH_STRIDE * i);
    }
}
