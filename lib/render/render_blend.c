/* render_blend.c - the blend stage of the 3DGS rasterizer, forward and backward.
 *
 * Forward: front-to-back compositing C = sum_i c_i a_i T_i, T_{i+1} = T_i (1 - a_i),
 * a_i = min(0.99, o_i exp(power_i)), skipped when power > 0 or a_i < 1/255, and the pixel
 * stops when T (1 - a_i) < 1e-4 (Eq. 2-3 of Kerbl et al.). Backward walks each tile's
 * list back to front from its last colouring entry, each pixel taking the entries before
 * the one at which it stopped, recovering T_i = T_{i+1} / (1 - a_i).
 *
 * CPU layout: a thread owns a tile; the pixels of a tile row are vector lanes (render_simd.h,
 * branch-free selects). Per list entry only the lane vectors that meet its alpha >= 1/255
 * region (its rows, and in each row its chord) are evaluated, and the backward skips entries
 * that coloured no pixel in the forward; both are exact (the skipped work contributes
 * nothing). The backward's tiles go to the threads dynamically; each list entry writes its
 * gradient to a record of its own, and each Gaussian's records are summed in tile order
 * (deterministic, and the same for every thread count).
 *
 * This file is compiled twice in the float build (Makefile): for the build's target, and
 * with -march=x86-64-v4 -DBLEND_V4 for 16-lane AVX-512 blends, which blend_forward and
 * blend_backward call when RenderCtx.blend_lanes asks for them on a CPU that has them. The
 * build's own blend is the default: the portable build then gives the same bits on every
 * x86-64-v3 CPU (the 16-lane backward sums its lanes in another order). */
#include "render_simd.h"
#include <omp.h>
#include <stdlib.h>
#include <string.h>

/* the entry points' names in each compilation (BLEND_DISPATCH: the build's own copy, which
 * picks between itself and the -DBLEND_V4 one at the end of this file) */
#if defined(BLEND_V4)
#define BLEND_API(f) f##_v4
#elif defined(BLEND_DISPATCH) && !defined(__AVX512F__) && !defined(TG_DOUBLE)
#define BLEND_API(f) f##_base
#define BLEND_PICK 1
#else
#define BLEND_API(f) f
#endif

/* The pixel state of a tile is NVT vectors, column-block major: vector p = q TILE + r holds
 * row r, columns q VW .. q VW + VW - 1 (so the vectors of one column block are consecutive
 * bits of a span mask). */
#define PIX_X(p, l) ((p) / TILE * VW + (l))
#define PIX_Y(p) ((p) % TILE)

#define NRV (TILE / VW)          /* vectors of rows */
/* The falloff's row constants: at row r of the tile (dy = y - py), power = dx (-0.5 A dx +
 * b1[r]) + c0[r] with b1 = -B dy, c0 = -0.5 C dy^2 (the blend then spends two FMAs per
 * lane vector). All sixteen rows at once; dyo (NULL: not wanted) gets dy itself. */
static inline void splat_rows(const Splat *s, int oy, real *b1, real *c0, real *dyo) {
    for (int j = 0; j < NRV; j++) {
        vf row;
        for (int l = 0; l < VW; l++) row[l] = (real)(j * VW + l);
        vf dy = s->y - (row + (real)oy);
        vf vb = -s->cb * dy, vc = (real)-0.5 * s->cc * dy * dy;
        memcpy(b1 + j * VW, &vb, sizeof vb); memcpy(c0 + j * VW, &vc, sizeof vc);
        if (dyo) memcpy(dyo + j * VW, &dy, sizeof dy);
    }
}

/* The lane vectors of the tile a splat can reach with alpha >= 1/255, as a mask over the
 * state vectors (bit p): the rows its ellipse meets (hh >= 0) and, in each, the column blocks
 * its chord meets (splat_chord, render.h: at row v = py - y the pixels x - b v +- (h + pad)).
 * All sixteen rows at once in vectors. Exact: the lanes left out would fail the alpha test:
 * the widened ellipse holds o exp(power) >= 1/255, and the chords hold its rows. (The reach
 * box, the same ellipse's extent padded, needs no test of its own here.) */
static inline uint64_t splat_span(const Splat *s, int ox, int oy) {
    /* no test of the box against the tile: bin listed the splat only in tiles its box meets
     * (splat_bin_rect, with 1/4 px to spare); where the spare lets one through, its rows or
     * chords miss the tile, or its lanes fail the alpha test */
    const real xc = s->x - ox, ia = s->ch_ia, b = s->ch_b, k = s->ch_k, det = s->ch_det;
    uint64_t m = 0;
    for (int j = 0; j < NRV; j++) {
        vf row;
        for (int l = 0; l < VW; l++) row[l] = (real)(j * VW + l);
        vf v = (row + (real)oy) - s->y, hh = k - det * v * v, bv = b * v;
        vf h = vsqrt(vmax(hh, (vf){0})) * ia, mid = xc - bv;
        /* the chord's pad covers the rounding of the pixel coordinates here and in the
         * blend (dx = x - px), relative to the terms' size */
        vf pad = SPLAT_PAD((xc < 0 ? -xc : xc) + vabs(bv) + h + (real)TILE);
        vf lo = mid - h - pad, hi = mid + h + pad;
        vi rows = hh >= 0;   /* within the ellipse's y-extent, inside the reach box */
        for (int q = 0; q < NVR; q++) {
            vi need = rows & (hi >= (real)(q * VW)) & (lo <= (real)(q * VW + VW - 1));
            m |= vmask(need) << (q * TILE + j * VW);
        }
    }
    return m;
}

/* The Gaussian falloff of one splat at a row of lanes, and its clamped alpha: the one
 * place forward and backward compute them, so both passes see the same alpha bits. */
static inline vf splat_power(vf dx, real A, real b1, real c0) {
    /* -0.5 (A dx^2 + C dy^2) - B dx dy in Horner form, b1 and c0 from splat_rows */
    return dx * ((real)-0.5 * A * dx + b1) + c0;
}
static inline vf splat_alpha(vf G, real o) { return vmin(o * G, (vf){0} + (real)0.99); }
/* G = exp(power) over [BLEND_POWER_FLOOR, 0], in both passes. A lane passes the alpha test
 * only if o exp(power) >= 1/255 with o <= 1, i.e. power >= ln(1/255) = -5.54, so the floor
 * changes no passing lane. It keeps G and o G out of the subnormal range, which lanes far
 * from a small splat would reach (power -100 and below): x86 multiplies on subnormals take a
 * microcode assist of about a hundred cycles, and a tile row of lanes is mostly far.
 * Lanes with power > 0 (and NaN) take the floor too: then o G < 1/255, so they fail the
 * alpha test, as the reference's power > 0 test skips them, and the blends need no test of
 * power of their own. A conic made indefinite by float cancellation (a needle-thin Gaussian
 * far away; the reference keeps such splats) gives large positive powers, whose exp would
 * be inf/garbage and turn 0 x G into NaN in the backward sums. */
static inline vf splat_G(vf power) {
    const vf fl = (vf){0} + (real)BLEND_POWER_FLOOR;
    return vexp(vsel(power > 0, fl, vmax(power, fl)));   /* max: fl where power is NaN */
}

/* ---- blend forward: one tile; want_depth and want_sig are constants at each call (training
 * renders neither, which saves an accumulator per lane vector and a sum per entry) */
static inline __attribute__((always_inline)) uint64_t blend_tile(RenderCtx *c, int t, const real bg[3], RenderOut *out, const int want_depth,
                                                                  const int want_sig) {
    int W = c->w, H = c->h;
    uint64_t pairs = 0;
    {
        int ox = (t % c->tw) * TILE, oy = (t / c->tw) * TILE;
        vf T[NVT], C0[NVT], C1[NVT], C2[NVT], D[NVT], last[NVT], px[NVR];
        uint32_t s0 = c->tile_start[t], s1 = c->tile_start[t + 1], kend = 0;
        vi act[NVT];
        int nact = 0;
        for (int v = 0; v < NVT; v++) {
            for (int l = 0; l < VW; l++) {
                int x = ox + PIX_X(v, l), y = oy + PIX_Y(v), in = x < W && y < H;
                act[v][l] = in ? -1 : 0;
                nact += in;
            }
            T[v] = (vf){0} + 1; C0[v] = C1[v] = C2[v] = D[v] = (vf){0};
            last[v] = (vf){0} + (real)(s1 - s0);
        }
        for (int v = 0; v < NVR; v++)
            for (int l = 0; l < VW; l++) px[v][l] = (real)(ox + v * VW + l);
        memset(c->pvec + s0, 0, (s1 - s0) * sizeof *c->pvec);
        for (uint32_t k = s0; k < s1 && nact > 0; k++) {
            if (k + 8 < s1) __builtin_prefetch(&c->psplat[k + 8], 0, 3);   /* the record's first load stalled */
            const Splat *s = &c->psplat[k];
            uint64_t span = splat_span(s, ox, oy);
            if (!span) continue;
            real b1r[TILE], c0r[TILE];
            splat_rows(s, oy, b1r, c0r, NULL);
            uint64_t used = 0;
            const real gx = s->x, A = s->ca, o = s->o;
            const real cr = s->r, cg = s->g, cb = s->b, z = s->depth, kk = (real)(k - s0);
            pairs += (uint64_t)__builtin_popcountll(span) * VW;
            {
                /* two passes: the alphas of every vector first (independent of each other and
                 * of the pixel state: the out-of-order core overlaps their long exp chains),
                 * then the compositing, whose chain through T is short. alv = 0 off the test
                 * and at stopped (or outside) pixels, where the compositing then changes
                 * nothing: T (1 - 0) = T >= 1e-4 (T only ever takes values >= 1e-4), so no
                 * stop, and C += 0 */
                vf alv[NVT], wsum = {0};
                for (uint64_t sp = span; sp; sp &= sp - 1) {
                    int p = __builtin_ctzll(sp);
                    vf dx = gx - px[p / TILE];
                    vf power = splat_power(dx, A, b1r[PIX_Y(p)], c0r[PIX_Y(p)]);
                    vf al = splat_alpha(splat_G(power), o);
                    vi ok = (al >= (real)(1.0 / 255.0)) & act[p];   /* power > 0: al < 1/255 (splat_G) */
                    alv[p] = vand(ok, al);
                    /* bit p: a lane took the entry, or stops at it (a superset of the lanes
                     * composited; the backward's own test leaves the stopping ones out) */
                    used |= (vmask(ok) + ((1u << VW) - 1)) >> VW << p;   /* the mask is < 2^VW */
                }
                for (; span; span &= span - 1) {
                    int p = __builtin_ctzll(span);
                    vf al = alv[p];
                    vf tT = T[p] * (1 - al);
                    vi f = tT < (real)1e-4;
                    vf w = vandn(f, al * T[p]);
                    C0[p] += w * cr; C1[p] += w * cg; C2[p] += w * cb;
                    if (want_depth) D[p] += w * z;
                    if (want_sig) wsum += w;
                    T[p] = vsel(f, T[p], tT);
                    if (vany(f)) {   /* once per pixel: it stops at entry kk */
                        last[p] = vsel(f, (vf){0} + kk, last[p]);
                        act[p] &= ~f;
                        nact -= __builtin_popcountll(vmask(f));
                    }
                }
                if (want_sig) c->esig[c->rpos[k]] = hsum(wsum);
            }
            c->pvec[k] = used;
            kend = used ? k - s0 + 1 : kend;
        }
        c->tile_kend[t] = kend;
        const int full = ox + TILE <= W && oy + TILE <= H;
        for (int v = 0; v < NVT && full; v++) {   /* whole rows of lanes: vector stores */
            size_t i = (size_t)(oy + PIX_Y(v)) * W + ox + PIX_X(v, 0);
            vf r0 = C0[v] + T[v] * bg[0], r1 = C1[v] + T[v] * bg[1], r2 = C2[v] + T[v] * bg[2];
            memcpy(c->T_final + i, &T[v], sizeof(vf));
            memcpy(out->rgb + i, &r0, sizeof(vf));
            memcpy(out->rgb + (size_t)W * H + i, &r1, sizeof(vf));
            memcpy(out->rgb + 2 * (size_t)W * H + i, &r2, sizeof(vf));
            for (int l = 0; l < VW; l++) c->n_contrib[i + l] = (uint32_t)last[v][l];
            if (want_depth) memcpy(out->depth + i, &D[v], sizeof(vf));
            if (out->alpha) { vf a = 1 - T[v]; memcpy(out->alpha + i, &a, sizeof(vf)); }
        }
        for (int v = 0; v < NVT && !full; v++)
        for (int l = 0; l < VW; l++) {
            int x = ox + PIX_X(v, l), y = oy + PIX_Y(v);
            if (x >= W || y >= H) continue;
            size_t i = (size_t)y * W + x;
            real Tp = T[v][l];
            c->T_final[i] = Tp;
            c->n_contrib[i] = (uint32_t)last[v][l];
            out->rgb[i] = C0[v][l] + Tp * bg[0];
            out->rgb[(size_t)W * H + i] = C1[v][l] + Tp * bg[1];
            out->rgb[2 * (size_t)W * H + i] = C2[v][l] + Tp * bg[2];
            if (want_depth) out->depth[i] = D[v][l];
            if (out->alpha) out->alpha[i] = 1 - Tp;
        }
    }
    return pairs;
}
int BLEND_API(blend_forward)(RenderCtx *c, int n, const real bg[3], RenderOut *out) {
    int ntiles = c->tw * c->th;
    uint64_t pairs = 0;
    if (out->sig) {   /* entries that colour nothing keep zero weight */
        if (render_grow((void **)&c->esig, &c->escap, c->npairs + 1, sizeof(real)) < 0) return -1;
        memset(c->esig, 0, c->npairs * sizeof(real));
    }
#pragma omp parallel for schedule(dynamic, 1) num_threads(c->threads) reduction(+ : pairs)
    for (int t = 0; t < ntiles; t++)
        pairs += out->sig ? blend_tile(c, t, bg, out, out->depth != NULL, 1)
               : out->depth ? blend_tile(c, t, bg, out, 1, 0) : blend_tile(c, t, bg, out, 0, 0);
    c->pairs_blended = pairs;
    if (out->sig) {   /* each Gaussian's entries summed in tile order: the same bits at any thread count */
        const real *e = c->esig;
        const uint32_t *goff = c->goff;
#pragma omp parallel for schedule(static) num_threads(c->threads)
        for (int i = 0; i < n; i++) {
            real a = 0;
            for (uint32_t r = goff[i]; r < goff[i + 1]; r++) a += e[r];
            out->sig[i] += a;
        }
    }
    return 0;
}

/* ---- blend backward: a gradient record per list entry, then each Gaussian's summed */
#ifndef BWD_PREFETCH
#define BWD_PREFETCH 4
#endif

/* one tile of the backward: each entry that coloured a pixel writes its record (drec at
 * rpos); has_bg is a constant at each call (a black background, the training default, adds
 * nothing to dL/dalpha) */
static inline __attribute__((always_inline)) uint64_t blend_tile_bwd(RenderCtx *c, int t, const real bg[3], const real *d_rgb,
                                                                      const int has_bg) {
    int W = c->w, H = c->h, ntiles = c->tw * c->th;
    uint64_t bpairs = 0;
    int ox = (t % c->tw) * TILE, oy = (t / c->tw) * TILE;
    if (t + 1 < ntiles) {   /* the next tile's pixel rows (this thread's next tile, mostly) */
        int nx = ((t + 1) % c->tw) * TILE, ny = ((t + 1) / c->tw) * TILE;
        for (int r = 0; r < TILE && ny + r < H; r++) {
            size_t i = (size_t)(ny + r) * W + nx;
            __builtin_prefetch(c->T_final + i, 0, 3); __builtin_prefetch(c->n_contrib + i, 0, 3);
            __builtin_prefetch(d_rgb + i, 0, 3); __builtin_prefetch(d_rgb + (size_t)W * H + i, 0, 3);
            __builtin_prefetch(d_rgb + 2 * (size_t)W * H + i, 0, 3);
        }
    }
    /* n0..n2: the colour behind the next contributor to meet (back to front),
     * n_next = a c + (1 - a) n after each contributor (alpha a, colour c) */
    vf T[NVT], Tf[NVT], n0v[NVT], n1v[NVT], n2v[NVT];
    vf g0[NVT], g1[NVT], g2[NVT], bgTf[NVT], last[NVT], px[NVR];
    const int full = ox + TILE <= W && oy + TILE <= H;
    for (int v = 0; v < NVT; v++) {
        if (full) {   /* whole rows of lanes: vector loads (the lane by lane path stalls on them) */
            size_t i = (size_t)(oy + PIX_Y(v)) * W + ox + PIX_X(v, 0);
            real lr[VW];
            memcpy(&T[v], c->T_final + i, sizeof(vf)); Tf[v] = T[v];
            memcpy(&g0[v], d_rgb + i, sizeof(vf));
            memcpy(&g1[v], d_rgb + (size_t)W * H + i, sizeof(vf));
            memcpy(&g2[v], d_rgb + 2 * (size_t)W * H + i, sizeof(vf));
            for (int l = 0; l < VW; l++) {
                uint32_t nc = c->n_contrib[i + l];
                lr[l] = (real)nc;
            }
            memcpy(&last[v], lr, sizeof(vf));
        } else
        for (int l = 0; l < VW; l++) {
            int x = ox + PIX_X(v, l), y = oy + PIX_Y(v), in = x < W && y < H;
            size_t i = in ? (size_t)y * W + x : 0;
            T[v][l] = Tf[v][l] = in ? c->T_final[i] : 1;
            last[v][l] = in ? (real)c->n_contrib[i] : 0;
            g0[v][l] = in ? d_rgb[i] : 0;
            g1[v][l] = in ? d_rgb[(size_t)W * H + i] : 0;
            g2[v][l] = in ? d_rgb[2 * (size_t)W * H + i] : 0;
        }
        if (has_bg) bgTf[v] = -Tf[v] * (bg[0] * g0[v] + bg[1] * g1[v] + bg[2] * g2[v]);   /* dL/dalpha's background term / (1 - alpha) */
        n0v[v] = n1v[v] = n2v[v] = (vf){0};
    }
    for (int v = 0; v < NVR; v++)
        for (int l = 0; l < VW; l++) px[v][l] = (real)(ox + v * VW + l);
    uint32_t s0 = c->tile_start[t];
    for (int64_t k = (int64_t)c->tile_kend[t] - 1; k >= 0; k--) {
        /* the gradient records are scattered (Gaussian-major), and the splats are read
         * back to front: fetch a few entries ahead */
        if (k >= BWD_PREFETCH) {
            const real *dn = c->drec + 9 * (size_t)c->rpos[s0 + k - BWD_PREFETCH];
            __builtin_prefetch(dn, 1, 3); __builtin_prefetch(dn + 8, 1, 3);
            __builtin_prefetch(&c->psplat[s0 + k - BWD_PREFETCH], 0, 3);
        }
        /* only the lane vectors where the entry coloured a pixel in the forward have
         * gradients (the lanes the backward takes, kf < last and the alpha test, are
         * those the forward composited): the others are skipped, exactly */
        uint64_t span = c->pvec[s0 + k];
        if (!span) continue;
        const Splat *s = &c->psplat[s0 + k];
        const real gx = s->x, A = s->ca, B = s->cb, Cc = s->cc, o = s->o;
        const real cr = s->r, cg = s->g, cb = s->b, kf = (real)k;
        /* with q = G dL/dalpha per lane: acc = sums of q dx, q dy, q dx^2, q dx dy,
         * q dy^2, q, and w g_c; the conic/position terms are assembled from them below */
        vf acc[9];
        bpairs += (uint64_t)__builtin_popcountll(span) * VW;
        {
            /* two passes, as in the forward: the falloff and alpha of every vector (no
             * dependence on the pixel state), then 1/(1 - alpha) and the state updates */
            vf Gv[NVT], alv[NVT];
            real b1r[TILE], c0r[TILE], dyr[TILE];         /* dyr: the sums' pass takes dy per row */
            splat_rows(s, oy, b1r, c0r, dyr);
            for (uint64_t sp = span; sp; sp &= sp - 1) {
                int p = __builtin_ctzll(sp);
                vf dx = gx - px[p / TILE];
                vf power = splat_power(dx, A, b1r[PIX_Y(p)], c0r[PIX_Y(p)]);
                vf G = splat_G(power);
                vf al = splat_alpha(G, o);
                /* kf < last: the forward composited lane l at entry k iff it passes the alpha
                 * test there and k is before the entry at which the pixel stopped (n_contrib) */
                vi ok = (kf < last[p]) & (al >= (real)(1.0 / 255.0));   /* power > 0: al < 1/255 (splat_G) */
                vf alk = vand(ok, al);                     /* lanes the entry does not reach: alpha 0 */
                Gv[p] = G; alv[p] = alk;
            }
            for (uint64_t sp = span; sp; sp &= sp - 1) {
                int p = __builtin_ctzll(sp);
                vf G = Gv[p], alk = alv[p], iom = 1 / (1 - alk);   /* here: off the falloff's long chain */
                vi ok = alk > 0;
                vf Tn = T[p] * iom;
                vf e0 = cr - n0v[p], e1 = cg - n1v[p], e2 = cb - n2v[p];
                vf dal = (e0 * g0[p] + e1 * g1[p] + e2 * g2[p]) * Tn;
                if (has_bg) dal += iom * bgTf[p];   /* a black background adds 0 */
                dal = vand(ok, dal);                       /* no gradient there, and the updates below add 0 */
                vf w = alk * Tn;
                alv[p] = G * dal;
                Gv[p] = w;
                n0v[p] += alk * e0;
                n1v[p] += alk * e1;
                n2v[p] += alk * e2;
                T[p] = vsel(ok, Tn, T[p]);
            }
            /* the sums in a third pass, apart from the state updates (in named
             * locals, which stay in registers; an indexed array of them was kept in
             * memory, at the same measured speed). A column block's lanes share dx, and
             * a vector's lanes share dy: per block, per lane, the sums of q, q dy and q dy^2
             * over its rows; the moments in dx are taken from them once per block. */
            vf a0 = {0}, a1 = {0}, a2 = {0}, a3 = {0}, a4 = {0}, a5 = {0}, a6 = {0}, a7 = {0}, a8 = {0};
            for (int qb = 0; qb < NVR; qb++) {
                uint64_t sb = span >> (qb * TILE) & ((1ull << TILE) - 1);
                if (!sb) continue;
                vf s0 = {0}, s1 = {0}, s2 = {0};
                for (; sb; sb &= sb - 1) {
                    int r = __builtin_ctzll(sb), p = qb * TILE + r;
                    real dy = dyr[r];
                    vf w = Gv[p], q = alv[p], qdy = q * dy;
                    s0 += q;
                    s1 += qdy;
                    s2 += qdy * dy;
                    a6 += w * g0[p];
                    a7 += w * g1[p];
                    a8 += w * g2[p];
                }
                vf dx = gx - px[qb], s0dx = s0 * dx;
                a5 += s0;
                a0 += s0dx;
                a2 += s0dx * dx;
                a1 += s1;
                a3 += s1 * dx;
                a4 += s2;
            }
            acc[0] = a0; acc[1] = a1; acc[2] = a2; acc[3] = a3; acc[4] = a4;
            acc[5] = a5; acc[6] = a6; acc[7] = a7; acc[8] = a8;
        }
        /* dalpha/dx = o G (-A dx - B dy), dalpha/dA = -0.5 o G dx^2, ..., dalpha/do = G */
        real sm[8] = {0}, *d = c->drec + 9 * (size_t)c->rpos[s0 + k];
        hsum8_add(acc, sm);
        d[0] = -(o * (A * sm[0] + B * sm[1]));
        d[1] = -(o * (Cc * sm[1] + B * sm[0]));
        d[2] = -((real)0.5 * o * sm[2]);
        d[3] = -(o * sm[3]);
        d[4] = -((real)0.5 * o * sm[4]);
        d[5] = sm[5];
        d[6] = sm[6]; d[7] = sm[7];
        d[8] = hsum(acc[8]);
    }
    return bpairs;
}

/* The tiles go to the threads dynamically: each entry's record has a slot of its own, so
 * no thread waits on another's share. Then each Gaussian's dL/dsplat is the sum of its
 * records in tile order (from 0; x - y and x + (-y) round alike): the same bits for every
 * thread count and schedule. Entries that coloured nothing keep zero records. */
void BLEND_API(blend_backward)(RenderCtx *c, int n, const real bg[3], const real *d_rgb) {
    int ntiles = c->tw * c->th, nth = c->threads;
    uint64_t bpairs = 0;
    const int has_bg = bg[0] != 0 || bg[1] != 0 || bg[2] != 0;
    const size_t nrec = 9 * (size_t)c->npairs;
#pragma omp parallel num_threads(nth) reduction(+ : bpairs)
    {
        int tid = omp_get_thread_num(), g = omp_get_num_threads();
        memset(c->drec + nrec * tid / g, 0, (nrec * (tid + 1) / g - nrec * tid / g) * sizeof(real));
#pragma omp barrier
#pragma omp for schedule(dynamic, 1)
        for (int t = 0; t < ntiles; t++)
            bpairs += has_bg ? blend_tile_bwd(c, t, bg, d_rgb, 1) : blend_tile_bwd(c, t, bg, d_rgb, 0);
        /* fields 0-7 in one 8-lane vector, field 8 alone */
        typedef real v8r __attribute__((vector_size(8 * sizeof(real))));
        const real *drec = c->drec;
        const uint32_t *goff = c->goff;
#pragma omp for schedule(static)
        for (int i = 0; i < n; i++) {
            v8r a = {0};
            real a8 = 0;
            for (const real *r = drec + 9 * (size_t)goff[i], *e = drec + 9 * (size_t)goff[i + 1]; r < e; r += 9) {
                v8r v;
                memcpy(&v, r, sizeof v);
                a += v;
                a8 += r[8];
            }
            memcpy(c->dsplat + 9 * (size_t)i, &a, sizeof a);
            c->dsplat[9 * (size_t)i + 8] = a8;
        }
    }
    c->pairs_backward = bpairs;
}

#if defined(BLEND_PICK)
int blend_forward_v4(RenderCtx *c, int n, const real bg[3], RenderOut *out);
void blend_backward_v4(RenderCtx *c, int n, const real bg[3], const real *d_rgb);
/* the CPU runs the AVX-512 subset of x86-64-v4 (valgrind's virtual CPU does not) */
static int cpu_v4(void) {
    static int ok = -1;
    if (ok < 0) {
        __builtin_cpu_init();
        ok = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512cd") &&
             __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
    }
    return ok;
}
int render_blend_lanes(const RenderCtx *c) { return c->blend_lanes == 16 && cpu_v4() ? 16 : VW; }
int blend_forward(RenderCtx *c, int n, const real bg[3], RenderOut *out) {
    return render_blend_lanes(c) == 16 ? blend_forward_v4(c, n, bg, out) : blend_forward_base(c, n, bg, out);
}
void blend_backward(RenderCtx *c, int n, const real bg[3], const real *d_rgb) {
    if (render_blend_lanes(c) == 16) blend_backward_v4(c, n, bg, d_rgb);
    else blend_backward_base(c, n, bg, d_rgb);
}
#elif !defined(BLEND_V4)
int render_blend_lanes(const RenderCtx *c) { return VW; }
#endif
