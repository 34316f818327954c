/* render_project_v8.c - the project stage eight Gaussians at a time (float build, AVX2).
 *
 * The same steps as the per-Gaussian code of render_project.c (which the double-precision
 * test build, and so the gradient checks, run): view transform, Sigma = R S S^T R^T, EWA
 * with the 1.3 tan(fov) clamp and +0.3 dilation, conic, 3-sigma radius, tile rect, SH
 * colour, and their vector-Jacobian products, lane-wise on GCC vector extensions. Lanes
 * are Gaussians: inputs are gathered from the [n,3]/[n,4]/[n,48] arrays (the SH block by
 * 8x8 transposes), every branch of the scalar code is a lane select, and the results are
 * scattered back per lane. A block past the end repeats the last Gaussian in its dead
 * lanes and writes nothing for them. tests/hardcases checks it against the scalar code
 * (project_forward_scalar / project_backward_scalar) on random and degenerate Gaussians.
 * Differences from the scalar float code: the radius is 3 sqrt(lambda1) rounded up in float
 * (the reference's float arithmetic; the scalar code takes it in double), the sigmoid uses
 * tg_expf, and the compiler contracts other products into FMAs, so results agree to float
 * rounding (amplified where the 2D covariance is ill-conditioned), not bit for bit. */
#include "render.h"
#if PROJECT_V8
#include <immintrin.h>
#include <string.h>

typedef float v8 __attribute__((vector_size(32), aligned(32)));
typedef int32_t v8i __attribute__((vector_size(32), aligned(32)));
#define V8(x) ((v8){0} + (float)(x))

static inline v8 sel8(v8i m, v8 a, v8 b) { return (v8)_mm256_blendv_ps((__m256)b, (__m256)a, (__m256)m); }
static inline v8 sqrt8(v8 x) { return (v8)_mm256_sqrt_ps((__m256)x); }
/* a > b ? a : b, as the scalar `disc > 0.1 ? disc : 0.1` (NaN -> b) */
static inline v8 max8(v8 a, v8 b) { return (v8)_mm256_max_ps((__m256)a, (__m256)b); }
static inline v8 exp8(v8 x) { v8 r; for (int l = 0; l < 8; l++) r[l] = tg_expf(x[l]); return r; }
static inline v8 abs8(v8 x) { return max8(x, -x); }
static inline v8i finite8(v8 x) { return (x - x) == 0; }   /* inf - inf and NaN - NaN are NaN */
static inline int any8(v8i m) { return !_mm256_testz_si256((__m256i)m, (__m256i)m); }
static inline v8 vdot3(const v8 a[3], const v8 b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

#define SHB_T v8
#define SHB_S float
#define SHB_FN sh_basis8
#include "render_sh_basis.h"

/* r[j][l] = m[l][j]: the standard unpack / shuffle / lane-permute 8x8 transpose */
static inline void transpose8(v8 r[8]) {
    __m256 t[8], u[8];
    for (int k = 0; k < 4; k++) {
        t[2 * k] = _mm256_unpacklo_ps((__m256)r[2 * k], (__m256)r[2 * k + 1]);
        t[2 * k + 1] = _mm256_unpackhi_ps((__m256)r[2 * k], (__m256)r[2 * k + 1]);
    }
    for (int k = 0; k < 2; k++) {
        u[4 * k + 0] = _mm256_shuffle_ps(t[4 * k], t[4 * k + 2], 0x44);
        u[4 * k + 1] = _mm256_shuffle_ps(t[4 * k], t[4 * k + 2], 0xEE);
        u[4 * k + 2] = _mm256_shuffle_ps(t[4 * k + 1], t[4 * k + 3], 0x44);
        u[4 * k + 3] = _mm256_shuffle_ps(t[4 * k + 1], t[4 * k + 3], 0xEE);
    }
    for (int k = 0; k < 4; k++) {
        r[k] = (v8)_mm256_permute2f128_ps(u[k], u[k + 4], 0x20);
        r[k + 4] = (v8)_mm256_permute2f128_ps(u[k], u[k + 4], 0x31);
    }
}
/* the first 8*ng of the 48 SH floats of the eight Gaussians idx[] as coefficient vectors */
static void sh_gather(const float *sh, const int idx[8], int ng, v8 out[48]) {
    for (int g = 0; g < ng; g++) {
        v8 *r = out + 8 * g;
        for (int l = 0; l < 8; l++) memcpy(&r[l], sh + SH_STRIDE * (size_t)idx[l] + 8 * g, sizeof(v8));
        transpose8(r);
    }
}
/* the reverse, adding: sh[idx[l]][8g + j] += in[8g + j][l] for the live lanes */
static void sh_scatter_add(float *sh, const int idx[8], int live_mask, int ng, v8 in[48]) {
    for (int g = 0; g < ng; g++) {
        v8 r[8];
        memcpy(r, in + 8 * g, sizeof r);
        transpose8(r);
        for (int l = 0; l < 8; l++) {
            if (!(live_mask >> l & 1)) continue;
            float *d = sh + SH_STRIDE * (size_t)idx[l] + 8 * g;
            v8 cur;
            memcpy(&cur, d, sizeof cur);
            cur += r[l];
            memcpy(d, &cur, sizeof cur);
        }
    }
}
static inline void gather(const float *a, int stride, const int idx[8], int nf, v8 *out) {
    for (int f = 0; f < nf; f++)
        for (int l = 0; l < 8; l++) out[f][l] = a[(size_t)stride * idx[l] + f];
}
static inline int mask_bits(v8i m) { return _mm256_movemask_ps((__m256)m); }

/* the block's lane indices (the last Gaussian repeated past n) and its lane mask */
static int block_lanes(int i0, int n, int idx[8], v8i *in) {
    int bits = 0;
    for (int l = 0; l < 8; l++) {
        int i = i0 + l;
        (*in)[l] = i < n ? -1 : 0;
        bits |= (i < n) << l;
        idx[l] = i < n ? i : n - 1;
    }
    return bits;
}

/* shared by forward and backward: view point, rotation, scales, Sigma, EWA T and cov2d */
typedef struct {
    v8 t[3];                         /* view-space position */
    v8 qn, qinv, qu[4];              /* |q|, 1/|q| (0 if |q| = 0), the unit quaternion */
    v8 R[9], s[3], M[9], S[9];       /* rotation, axis scales, M = R diag(s), Sigma = M M^T */
    v8 T[6], txc, tyc;               /* EWA T = J W, the clamped view x/y */
    v8i mx, my;                      /* inside the x/y clamp (gradient passes) */
    v8 cov[3];
} Geo8;

static void geo8(const Cam *cam, const v8 p[3], const v8 ls[3], const v8 q[4], Geo8 *e) {
    const float *W = cam->R;
    for (int k = 0; k < 3; k++) e->t[k] = W[3 * k] * p[0] + W[3 * k + 1] * p[1] + W[3 * k + 2] * p[2] + cam->t[k];
    /* quat_to_rotmat */
    e->qn = sqrt8(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    v8i pos = e->qn > 0;
    e->qinv = sel8(pos, 1 / e->qn, V8(0));
    for (int k = 0; k < 4; k++) e->qu[k] = q[k] * e->qinv;
    e->qu[0] = sel8(pos, e->qu[0], V8(1));
    v8 w = e->qu[0], x = e->qu[1], y = e->qu[2], z = e->qu[3], *R = e->R;
    R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
    /* cov3d_forward */
    for (int j = 0; j < 3; j++) {
        e->s[j] = exp8(ls[j]);
        for (int i = 0; i < 3; i++) e->M[i * 3 + j] = R[i * 3 + j] * e->s[j];
    }
    const v8 *M = e->M;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            e->S[i * 3 + j] = M[i * 3] * M[j * 3] + M[i * 3 + 1] * M[j * 3 + 1] + M[i * 3 + 2] * M[j * 3 + 2];
    /* ewa_jacobian */
    float limx = 1.3f * (float)(0.5 * cam->w / cam->fx), limy = 1.3f * (float)(0.5 * cam->h / cam->fy);
    v8 zz = e->t[2], txtz = e->t[0] / zz, tytz = e->t[1] / zz;
    e->mx = ~((txtz < -limx) | (txtz > limx));
    e->my = ~((tytz < -limy) | (tytz > limy));
    txtz = sel8(txtz < -limx, V8(-limx), sel8(txtz > limx, V8(limx), txtz));
    tytz = sel8(tytz < -limy, V8(-limy), sel8(tytz > limy, V8(limy), tytz));
    e->txc = txtz * zz; e->tyc = tytz * zz;
    v8 J00 = cam->fx / zz, J02 = -cam->fx * e->txc / (zz * zz);
    v8 J11 = cam->fy / zz, J12 = -cam->fy * e->tyc / (zz * zz);
    for (int k = 0; k < 3; k++) {
        e->T[k] = J00 * W[k] + J02 * W[6 + k];
        e->T[3 + k] = J11 * W[3 + k] + J12 * W[6 + k];
    }
    /* cov2d_forward */
    const v8 *S = e->S, *T = e->T;
    v8 ST0[3], ST1[3];
    for (int i = 0; i < 3; i++) {
        ST0[i] = S[i * 3] * T[0] + S[i * 3 + 1] * T[1] + S[i * 3 + 2] * T[2];
        ST1[i] = S[i * 3] * T[3] + S[i * 3 + 1] * T[4] + S[i * 3 + 2] * T[5];
    }
    e->cov[0] = T[0] * ST0[0] + T[1] * ST0[1] + T[2] * ST0[2] + 0.3f;
    e->cov[1] = T[3] * ST0[0] + T[4] * ST0[1] + T[5] * ST0[2];
    e->cov[2] = T[3] * ST1[0] + T[4] * ST1[1] + T[5] * ST1[2] + 0.3f;
}

static inline v8 sh_dir(const Cam *cam, const v8 p[3], v8 u[3]) {
    v8 d[3] = {p[0] - cam->campos[0], p[1] - cam->campos[1], p[2] - cam->campos[2]};
    v8 n = sqrt8(vdot3(d, d)), inv = sel8(n > 0, 1 / n, V8(0));
    for (int a = 0; a < 3; a++) u[a] = d[a] * inv;
    return inv;
}

/* prefetch the SH rows of block blk (8 Gaussians x 48 floats, contiguous): both projects
 * take the next block's, whose loads were their largest stall */
static inline void sh_prefetch_block(const GaussIn *g, int blk) {
    const char *a = (const char *)(g->sh + (size_t)SH_STRIDE * 8 * blk);
    for (int j = 0; j < 8 * SH_STRIDE * (int)sizeof(float); j += 64) __builtin_prefetch(a + j, 0, 3);
}
void project_forward_v8(RenderCtx *c, const GaussIn *g, const Cam *cam) {
    const int tw = (cam->w + TILE_REF - 1) / TILE_REF, th = (cam->h + TILE_REF - 1) / TILE_REF, nb = (g->n + 7) / 8;   /* the reference's grid */
    const int K = (g->sh_degree + 1) * (g->sh_degree + 1), ng = (3 * K + 7) / 8;
    /* dynamic: a block's records do not depend on which thread writes them, and on a shared
     * machine one core can run slower than the other for a while */
#pragma omp parallel for schedule(dynamic, 32) num_threads(c->threads)
    for (int blk = 0; blk < nb; blk++) {
        int idx[8];
        v8i live;
        int bits = block_lanes(8 * blk, g->n, idx, &live);
        if (blk + 1 < nb) sh_prefetch_block(g, blk + 1);
        v8 p[3], ls[3], q[4], op;
        gather(g->mean, 3, idx, 3, p);
        gather(g->scale, 3, idx, 3, ls);
        gather(g->rot, 4, idx, 4, q);
        gather(g->opac, 1, idx, 1, &op);
        Geo8 e;
        geo8(cam, p, ls, q, &e);
        live &= e.t[2] > 0.2f;                                   /* near cull z <= 0.2 */
        v8 det = e.cov[0] * e.cov[2] - e.cov[1] * e.cov[1];
        live &= (det != 0) & finite8(det);
        v8 inv = 1 / det, ca = e.cov[2] * inv, cb = -e.cov[1] * inv, cc = e.cov[0] * inv;
        v8 mid = 0.5f * (e.cov[0] + e.cov[2]);
        v8 lambda1 = mid + sqrt8(max8(mid * mid - det, V8(0.1f)));
        v8 radf = (v8)_mm256_ceil_ps((__m256)(3 * sqrt8(lambda1)));
        v8i radius = __builtin_convertvector(radf, v8i);
        v8 iz = 1 / e.t[2];
        v8 sx = cam->fx * e.t[0] * iz + cam->cx - 0.5f, sy = cam->fy * e.t[1] * iz + cam->cy - 0.5f;
        live &= finite8(sx) & finite8(sy);
        /* getRect: truncation toward zero, clamped to the grid */
        v8 rf = __builtin_convertvector(radius, v8);
        v8i x0 = __builtin_convertvector((sx - rf) / TILE_REF, v8i), x1 = __builtin_convertvector((sx + rf + TILE_REF - 1) / TILE_REF, v8i);
        v8i y0 = __builtin_convertvector((sy - rf) / TILE_REF, v8i), y1 = __builtin_convertvector((sy + rf + TILE_REF - 1) / TILE_REF, v8i);
#define CLAMP8(v, hi) v = (v8i)_mm256_min_epi32(_mm256_max_epi32((__m256i)(v), _mm256_setzero_si256()), _mm256_set1_epi32(hi))
        CLAMP8(x0, tw); CLAMP8(x1, tw); CLAMP8(y0, th); CLAMP8(y1, th);
#undef CLAMP8
        live &= (x1 - x0) * (y1 - y0) != 0;
        int lb = mask_bits(live);
        for (int l = 0; l < 8; l++) {
            if (!(bits >> l & 1) || (lb >> l & 1)) continue;
            int i = idx[l];
            c->proj.radius[i] = 0;
            memset(c->proj.rect + 4 * (size_t)i, 0, 4 * sizeof(int));
            memset(c->proj.brect + 4 * (size_t)i, 0, 4 * sizeof(int));
            c->proj.bcount[i] = 0;
        }
        if (!lb) continue;
        /* colour: SH at the view direction, +0.5, clamped at 0 */
        v8 u[3], sh[48], b[16];
        sh_dir(cam, p, u);
        sh_basis8(g->sh_degree, u[0], u[1], u[2], b, NULL);
        sh_gather(g->sh, idx, ng, sh);
        v8 rgb[3];
        v8i clamp[3];
        for (int ch = 0; ch < 3; ch++) {
            v8 v = V8(0);
            for (int k = 0; k < K; k++) v += b[k] * sh[k * 3 + ch];
            v += 0.5f;
            clamp[ch] = v < 0;
            rgb[ch] = sel8(clamp[ch], V8(0), v);
        }
        v8 o = 1 / (1 + exp8(-op));
        if (g->opac_mul) {
            v8 m;
            gather(g->opac_mul, 1, idx, 1, &m);
            o *= m;
        }
        /* half-extents of {o exp(power) >= 1/255} as in the scalar code */
        v8 L;
        for (int l = 0; l < 8; l++) L[l] = logf(255 * o[l]);
        /* ca cc - cb^2 compensated (Kahan): w = cb^2 rounded, e its rounding error, exact */
        v8 w2 = cb * cb, e2 = (v8)_mm256_fmsub_ps((__m256)cb, (__m256)cb, (__m256)w2);
        v8 cdet = (v8)_mm256_fmsub_ps((__m256)ca, (__m256)cc, (__m256)w2) - e2;
        v8i Lpos = L > 0, good = (cdet > 0);
        /* the extents of the widened ellipse (splat_chord's margin), + the rounding pad */
        v8 wid = SPLAT_WIDEN(float, ca, cc, cdet), pm = abs8(sx) + abs8(sy);
        v8 ey = sqrt8(2 * L * wid * ca / cdet), ex = sqrt8(2 * L * wid * cc / cdet);
        v8 ry = sel8(Lpos, sel8(good & (ca > 0), ey + SPLAT_PAD(pm + ey), V8(1e30f)), V8(-1));
        v8 rx = sel8(Lpos, sel8(good & (cc > 0), ex + SPLAT_PAD(pm + ex), V8(1e30f)), V8(-1));
        /* splat_bin_rect (render.h) in eight lanes, the same operations in the same order */
        v8i bx0, by0, bx1, by1;
        {
            v8 rxv = rx, ryv = ry;
            v8 fx0 = (sx - rxv - (TILE_W - 1) - 0.25f) / TILE_W, fx1 = (sx + rxv + 0.25f) / TILE_W + 1;
            v8 fy0 = (sy - ryv - (TILE_H - 1) - 0.25f) / TILE_H, fy1 = (sy + ryv + 0.25f) / TILE_H + 1;
            /* the blend tiles of the rect (splat_list_rect) */
            v8 X0 = __builtin_convertvector(x0 / TILE_REF_K, v8), X1 = __builtin_convertvector((x1 + TILE_REF_K - 1) / TILE_REF_K, v8);
            v8 Y0 = __builtin_convertvector(y0, v8), Y1 = __builtin_convertvector(y1, v8);
            v8i meet = (ryv >= 0) & (fx0 < X1) & (fx1 > X0) & (fy0 < Y1) & (fy1 > Y0);
            /* fx1 etc. may be huge or inf where they clamp: convert only the selected values */
            v8 cx0 = sel8(fx0 <= X0, X0, (v8)_mm256_ceil_ps((__m256)sel8(meet, fx0, V8(0))));
            v8 cy0 = sel8(fy0 <= Y0, Y0, (v8)_mm256_ceil_ps((__m256)sel8(meet, fy0, V8(0))));
            v8 cx1 = sel8(fx1 >= X1, X1, sel8(meet, fx1, V8(0))), cy1 = sel8(fy1 >= Y1, Y1, sel8(meet, fy1, V8(0)));
            bx0 = __builtin_convertvector(cx0, v8i); by0 = __builtin_convertvector(cy0, v8i);
            bx1 = __builtin_convertvector(cx1, v8i); by1 = __builtin_convertvector(cy1, v8i);
            meet &= (bx0 < bx1) & (by0 < by1);
            bx0 &= meet; by0 &= meet; bx1 &= meet; by1 &= meet;
        }
        v8i bnt = (bx1 - bx0) * (by1 - by0);   /* 0 where none */
        for (int l = 0; l < 8; l++) {
            if (!(lb >> l & 1)) continue;
            int i = idx[l];
            Splat *s = &c->proj.splat[i];
            s->x = sx[l]; s->y = sy[l];
            s->ca = ca[l]; s->cb = cb[l]; s->cc = cc[l];
            s->r = rgb[0][l]; s->g = rgb[1][l]; s->b = rgb[2][l];
            s->o = o[l];
            s->reach_x = rx[l]; s->reach_y = ry[l];
            splat_chord(s, L[l], cdet[l]);
            s->depth = e.t[2][l];
            for (int ch = 0; ch < 3; ch++) c->proj.clamped[3 * (size_t)i + ch] = clamp[ch][l] != 0;
            c->proj.radius[i] = radius[l];
            int *rect = c->proj.rect + 4 * (size_t)i;
            rect[0] = x0[l]; rect[1] = y0[l]; rect[2] = x1[l]; rect[3] = y1[l];
            int *br = c->proj.brect + 4 * (size_t)i;
            br[0] = bx0[l]; br[1] = by0[l]; br[2] = bx1[l]; br[3] = by1[l];
            c->proj.bcount[i] = bnt[l] > c->bin_rows_min ? splat_bin_count(s, br, c->bin_rows_min) : (uint32_t)bnt[l];
            c->proj.dkey[i] = splat_key(s, (uint32_t)i);
        }
    }
}

void project_backward_v8(RenderCtx *c, const GaussIn *g, const Cam *cam, GaussGrad *d) {
    const int nb = (g->n + 7) / 8;
    const int K = (g->sh_degree + 1) * (g->sh_degree + 1), ng = (3 * K + 7) / 8;
    const float *W = cam->R;
    /* with a sink, each run of RUNB blocks writes its gradients to scratch rows (row r =
     * Gaussian 8 RUNB run + r), which then go to the sink in one call, culled Gaussians
     * included (long runs: the sink's streams over its arrays stay long) */
    enum { RUNB = 8 };
    const int nrun = (nb + RUNB - 1) / RUNB;
#pragma omp parallel for schedule(dynamic, 4) num_threads(c->threads)   /* each run's gradients are its own */
    for (int run = 0; run < nrun; run++) {
        float sm[RUNB * 8 * 3], ssc[RUNB * 8 * 3], sr[RUNB * 8 * 4], so[RUNB * 8], ssh[RUNB * 8 * SH_STRIDE];
        const int b0 = run * RUNB, b1 = b0 + RUNB < nb ? b0 + RUNB : nb;
        if (d->sink) {
            memset(sm, 0, sizeof sm); memset(ssc, 0, sizeof ssc); memset(sr, 0, sizeof sr);
            memset(so, 0, sizeof so); memset(ssh, 0, sizeof ssh);
        }
        for (int blk = b0; blk < b1; blk++) {
            int idx[8];
            v8i live;
            block_lanes(8 * blk, g->n, idx, &live);
            if (blk + 1 < nb) {   /* the next block's SH rows and gradient slots */
                sh_prefetch_block(g, blk + 1);
                const char *ds = (const char *)(c->proj.dsplat + 9 * 8 * (size_t)(blk + 1));
                for (int j = 0; j < 8 * 9 * (int)sizeof(float); j += 64) __builtin_prefetch(ds + j, 0, 3);
            }
            for (int l = 0; l < 8; l++) live[l] = live[l] && c->proj.radius[idx[l]] != 0 ? -1 : 0;
            int lb = mask_bits(live);
            if (!lb) continue;
            v8 ds[9], p[3], ls[3], q[4], o;
            gather(c->proj.dsplat, 9, idx, 9, ds);
            for (int j = 0; j < 9; j++) ds[j] = sel8(live, ds[j], V8(0));
            gather(g->mean, 3, idx, 3, p);
            gather(g->scale, 3, idx, 3, ls);
            gather(g->rot, 4, idx, 4, q);
            for (int l = 0; l < 8; l++) o[l] = c->proj.splat[idx[l]].o;
            Geo8 e;
            geo8(cam, p, ls, q, &e);
            const v8 *t = e.t;
            /* screen position u = fx tx/tz + cx - 0.5 */
            v8 iz = 1 / t[2], dt[3];
            dt[0] = ds[0] * cam->fx * iz;
            dt[1] = ds[1] * cam->fy * iz;
            dt[2] = -(ds[0] * cam->fx * t[0] + ds[1] * cam->fy * t[1]) * iz * iz;
            /* conic_vjp */
            v8 a = e.cov[0], bb = e.cov[1], cc = e.cov[2];
            v8 det = a * cc - bb * bb, i2 = 1 / (det * det + 1e-7f);
            v8 ga = i2 * (-cc * cc * ds[2] + bb * cc * ds[3] - bb * bb * ds[4]);
            v8 gb = i2 * (2 * bb * cc * ds[2] - (det + 2 * bb * bb) * ds[3] + 2 * a * bb * ds[4]);
            v8 gc = i2 * (-bb * bb * ds[2] + a * bb * ds[3] - a * a * ds[4]);
            /* cov2d_vjp */
            const v8 *T0 = e.T, *T1 = e.T + 3, *S = e.S;
            v8 dS[9], dT[6];
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++) dS[i * 3 + j] = ga * T0[i] * T0[j] + gb * T1[i] * T0[j] + gc * T1[i] * T1[j];
            for (int i = 0; i < 3; i++) {
                v8 s0 = S[i * 3] * T0[0] + S[i * 3 + 1] * T0[1] + S[i * 3 + 2] * T0[2];
                v8 s1 = S[i * 3] * T1[0] + S[i * 3 + 1] * T1[1] + S[i * 3 + 2] * T1[2];
                dT[i] = 2 * ga * s0 + gb * s1;
                dT[3 + i] = 2 * gc * s1 + gb * s0;
            }
            v8 dJ00 = dT[0] * W[0] + dT[1] * W[1] + dT[2] * W[2];
            v8 dJ02 = dT[0] * W[6] + dT[1] * W[7] + dT[2] * W[8];
            v8 dJ11 = dT[3] * W[3] + dT[4] * W[4] + dT[5] * W[5];
            v8 dJ12 = dT[3] * W[6] + dT[4] * W[7] + dT[5] * W[8];
            v8 z = t[2], z2 = 1 / (z * z), z3 = z2 / z;
            dt[0] += sel8(e.mx, -cam->fx * z2 * dJ02, V8(0));
            dt[1] += sel8(e.my, -cam->fy * z2 * dJ12, V8(0));
            dt[2] += -cam->fx * z2 * dJ00 - cam->fy * z2 * dJ11 + 2 * cam->fx * e.txc * z3 * dJ02 + 2 * cam->fy * e.tyc * z3 * dJ12;
            /* cov3d_vjp: dM = (dS + dS^T) M, then through M = R diag(s) */
            const v8 *M = e.M, *R = e.R;
            v8 dR[9], dls[3];
            for (int j = 0; j < 3; j++) {
                v8 dsj = V8(0);
                for (int i = 0; i < 3; i++) {
                    v8 dM = V8(0);
                    for (int k = 0; k < 3; k++) dM += (dS[i * 3 + k] + dS[k * 3 + i]) * M[k * 3 + j];
                    dR[i * 3 + j] = dM * e.s[j];
                    dsj += dM * R[i * 3 + j];
                }
                dls[j] = dsj * e.s[j];
            }
            /* quat_to_rotmat_vjp */
            v8 w = e.qu[0], x = e.qu[1], y = e.qu[2], zq = e.qu[3];
            v8 gw = 2 * (-zq * dR[1] + y * dR[2] + zq * dR[3] - x * dR[5] - y * dR[6] + x * dR[7]);
            v8 gx = 2 * (y * dR[1] + zq * dR[2] + y * dR[3] - 2 * x * dR[4] - w * dR[5] + zq * dR[6] + w * dR[7] - 2 * x * dR[8]);
            v8 gy = 2 * (-2 * y * dR[0] + x * dR[1] + w * dR[2] + x * dR[3] + zq * dR[5] - w * dR[6] + zq * dR[7] - 2 * y * dR[8]);
            v8 gz = 2 * (-2 * zq * dR[0] - w * dR[1] + x * dR[2] + w * dR[3] - 2 * zq * dR[4] + y * dR[5] + x * dR[6] + y * dR[7]);
            v8 dot = w * gw + x * gx + y * gy + zq * gz;
            v8i qpos = e.qn > 0;
            v8 dq[4] = {sel8(qpos, (gw - w * dot) * e.qinv, V8(0)), sel8(qpos, (gx - x * dot) * e.qinv, V8(0)),
                        sel8(qpos, (gy - y * dot) * e.qinv, V8(0)), sel8(qpos, (gz - zq * dot) * e.qinv, V8(0))};
            v8 dop;
            if (g->opac_mul) {   /* through the multiplier: the sigmoid again, m sig (1 - sig) */
                v8 op, m;
                gather(g->opac, 1, idx, 1, &op);
                gather(g->opac_mul, 1, idx, 1, &m);
                v8 sg = 1 / (1 + exp8(-op));
                dop = ds[5] * m * sg * (1 - sg);
            } else dop = ds[5] * o * (1 - o);
            /* sh_vjp: dsh[k][c] = b_k g_c; du = sum_k (sum_c sh[k][c] g_c) db_k; through u = d/|d| */
            v8 u[3], sh[48], b[16], db[16][3], gcol[3], dsh[48];
            v8 inv = sh_dir(cam, p, u);
            sh_basis8(g->sh_degree, u[0], u[1], u[2], b, db);
            sh_gather(g->sh, idx, ng, sh);
            for (int ch = 0; ch < 3; ch++) {
                v8i cl;
                for (int l = 0; l < 8; l++) cl[l] = c->proj.clamped[3 * (size_t)idx[l] + ch] ? -1 : 0;
                gcol[ch] = sel8(cl, V8(0), ds[6 + ch]);
            }
            v8 du[3] = {V8(0), V8(0), V8(0)};
            for (int k = 0; k < K; k++) {
                v8 s = V8(0);
                for (int ch = 0; ch < 3; ch++) { dsh[k * 3 + ch] = b[k] * gcol[ch]; s += sh[k * 3 + ch] * gcol[ch]; }
                for (int ax = 0; ax < 3; ax++) du[ax] += s * db[k][ax];
            }
            for (int j = 3 * K; j < 8 * ng; j++) dsh[j] = V8(0);
            v8 udu = vdot3(u, du), dmean[3];
            for (int k = 0; k < 3; k++) dmean[k] = W[k] * dt[0] + W[3 + k] * dt[1] + W[6 + k] * dt[2] + (du[k] - u[k] * udu) * inv;
            if (c->proj.dz_on) {   /* the depth term's dL/dt_z (the splat's depth is t_z), through p_view = W p + t */
                v8 dzv;
                gather(c->proj.dz, 1, idx, 1, &dzv);
                dzv = sel8(live, dzv, V8(0));
                for (int k = 0; k < 3; k++) dmean[k] += W[6 + k] * dzv;
            }
            /* scatter: += into the gradient arrays (or the scratch rows), live lanes only */
            float *gm = d->mean, *gsc = d->scale, *grt = d->rot, *gop = d->opac, *gsh = d->sh;
            int ridx[8];
            for (int l = 0; l < 8; l++) ridx[l] = idx[l];
            if (d->sink)
                for (int l = 0; l < 8; l++) ridx[l] = 8 * (blk - b0) + l;
            if (d->sink) { gm = sm; gsc = ssc; grt = sr; gop = so; gsh = ssh; }
            for (int l = 0; l < 8; l++) {
                if (!(lb >> l & 1)) continue;
                size_t i = (size_t)idx[l], r = (size_t)ridx[l];
                if (d->mean2d) { d->mean2d[2 * i] += ds[0][l]; d->mean2d[2 * i + 1] += ds[1][l]; }
                for (int k = 0; k < 3; k++) gsc[3 * r + k] += dls[k][l];
                for (int k = 0; k < 4; k++) grt[4 * r + k] += dq[k][l];
                gop[r] += dop[l];
                for (int k = 0; k < 3; k++) gm[3 * r + k] += dmean[k][l];
            }
            sh_scatter_add(gsh, ridx, lb, ng, dsh);
        }
        if (d->sink) {
            int r0 = 8 * b0, r1 = 8 * b1 < g->n ? 8 * b1 : g->n;
            d->sink->fn(d->sink, r0, r1 - r0, sm, ssc, sr, so, ssh);
        }
    }
}
#endif
