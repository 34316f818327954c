/* render_blend.h - the blend stage of the 3DGS rasterizer: what its forward
 * (render_blend_fwd.c) and backward (render_blend_bwd.c) share; render_blend.c picks the
 * 8- or 16-lane copy. Private to lib/render.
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
 * The forward and backward files are compiled twice in the float build (Makefile): for the
 * build's target, and with -march=x86-64-v4 -DBLEND_V4 for 16-lane AVX-512 blends, which
 * blend_forward and blend_backward (render_blend.c) call when RenderCtx.blend_lanes asks
 * for them on a CPU that has them. The
 * build's own blend is the default: the portable build then gives the same bits on every
 * x86-64-v3 CPU (the 16-lane backward sums its lanes in another order). */
#ifndef TG_RENDER_BLEND_H
#define TG_RENDER_BLEND_H
#include "render_simd.h"
#include <omp.h>
#include <stdlib.h>
#include <string.h>

/* the entry points' names in each compilation (BLEND_DISPATCH: the build's own copy, which
 * render_blend.c picks between it and the -DBLEND_V4 one) */
#if defined(BLEND_V4)
#define BLEND_API(f) f##_v4
#elif defined(BLEND_DISPATCH) && !defined(__AVX512F__) && !defined(TG_DOUBLE)
#define BLEND_API(f) f##_base
#define BLEND_PICK 1
#else
#define BLEND_API(f) f
#endif

/* The pixel state of a tile is NVT vectors, each a block of BW x BH pixels: a row of 8 (8
 * lanes), or 4 x 4 (16 lanes: a row of 16 would reach past most splats' chords; results/bench
 * counts 0.71-0.75x the lanes). Column-block major: vector p = q NBY + r holds the pixels
 * x = q BW + l % BW, y = r BH + l / BW of its lanes l (so the vectors of one column block
 * are consecutive bits of a span mask, and share the lanes' dx). */
#if VB == 64 && !defined(TG_DOUBLE)   /* 16 float lanes */
#define BH 4
#else
#define BH 1
#endif
#define BW (VW / BH)
#define NBX (TILE_W / BW)        /* column blocks */
#define NBY (TILE_H / BH)        /* row blocks */
#define PIX_X(p, l) ((p) / NBY * BW + (l) % BW)
#define PIX_Y(p, l) ((p) % NBY * BH + (l) / BW)
/* lane l's pixel in an image of width W, from lane 0's */
#define LANE_OFF(l, W) ((size_t)((l) / BW) * (W) + (l) % BW)
/* a vector's lanes from (load) or to (store) the image at lane 0's pixel i */
static inline vf vload_block(const real *src, size_t i, int W) {
    vf v;
    for (int r = 0; r < BH; r++) memcpy((real *)&v + r * BW, src + i + (size_t)r * W, BW * sizeof(real));
    return v;
}
static inline void vstore_block(real *dst, size_t i, int W, vf v) {
    for (int r = 0; r < BH; r++) memcpy(dst + i + (size_t)r * W, (const real *)&v + r * BW, BW * sizeof(real));
}
/* a row constant (b1, c0 or dy of splat_rows, one per tile row) at the lanes of row block
 * r: a broadcast for row vectors, a permute of the tile's 16 rows for 4 x 4 blocks */
#if BH == 1
typedef real rowc;
#define ROWC(a, r) ((a)[r])
#else
typedef vf rowc;
static inline vf ROWC(const real *a, int r) {
    const __m512i base = _mm512_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3);
    return (vf)_mm512_permutexvar_ps(_mm512_add_epi32(base, _mm512_set1_epi32(BH * r)), _mm512_loadu_ps(a));
}
#endif

#define NRV (TILE_H / VW)        /* vectors of rows */
_Static_assert(NVT <= 64, "a tile's lane vectors are the bits of a span mask (uint64_t)");

/* The span bits of the reference tiles cols (an entry's eclip, render.h): reference tile j
 * holds the column blocks [j TILE_REF / BW, (j + 1) TILE_REF / BW), so the bits of a run */
static inline uint64_t span_ref_cols(unsigned cols) {
#if TILE_REF_K == 1
    (void)cols;
    return ~0ull;
#else
    const int per = TILE_REF / BW * NBY;
    const uint64_t one = per >= 64 ? ~0ull : (1ull << per) - 1;
    uint64_t m = 0;
    for (int j = 0; j < TILE_REF_K; j++) m |= (cols >> j & 1) ? one << (j * per) : 0;
    return m;
#endif
}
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
        vf pad = SPLAT_PAD((xc < 0 ? -xc : xc) + vabs(bv) + h + (real)TILE_W);
        vf lo = mid - h - pad, hi = mid + h + pad;
        vi rows = hh >= 0;   /* within the ellipse's y-extent, inside the reach box */
        for (int q = 0; q < NBX; q++) {
            vi need = rows & (hi >= (real)(q * BW)) & (lo <= (real)(q * BW + BW - 1));
#if BH == 1
            m |= vmask(need) << (q * TILE_H + j * VW);
#else       /* the 16 rows' bits, four to a row block: bit r of the block's 4 if any of them */
            uint64_t b = vmask(need);
            b |= b >> 1; b |= b >> 2;
            m |= (uint64_t)_pext_u32((uint32_t)b, 0x1111u) << (q * NBY);
#endif
        }
    }
    return m;
}

/* The Gaussian falloff of one splat at a row of lanes, and its clamped alpha: the one
 * place forward and backward compute them, so both passes see the same alpha bits. */
static inline vf splat_power(vf dx, real A, rowc b1, rowc c0) {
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
#endif
