/* render_simd.h - the blend's vector layer (the blend files only, render_blend.h): GCC vector extensions
 * over the pixels of a tile row, with the few operations that need an instruction of their
 * own written for AVX2 and AVX-512. */
#ifndef TG_RENDER_SIMD_H
#define TG_RENDER_SIMD_H
#include "render.h"
#include <immintrin.h>

#define NPIX (TILE_W * TILE_H)
/* Vectors of 32 bytes (8 floats; the double-precision test build: 4 doubles), or on
 * AVX-512 of 64 bytes, one per tile row (-DBLEND_VB32 keeps 32 there). */
#if defined(__AVX512F__) && !defined(TG_DOUBLE) && !defined(BLEND_VB32)
#define VB 64
#else
#define VB 32
#endif
#define VW (VB / (int)sizeof(real))
#define NVT (NPIX / VW)          /* vectors per tile */
typedef real vf __attribute__((vector_size(VB), aligned(VB)));
#ifdef TG_DOUBLE
typedef int64_t vi __attribute__((vector_size(VB), aligned(VB)));
#else
typedef int32_t vi __attribute__((vector_size(VB), aligned(VB)));
#endif
/* a where m, else b (m's lanes all ones or all zeros, as comparisons give them): one
 * blend on AVX (it reads the lanes' sign bits), else two logic ops and an or */
#if VB == 32 && defined(__AVX__) && !defined(TG_DOUBLE)
static inline vf vsel(vi m, vf a, vf b) { return (vf)_mm256_blendv_ps((__m256)b, (__m256)a, (__m256)m); }
#else
static inline vf vsel(vi m, vf a, vf b) { return (vf)(((vi)a & m) | ((vi)b & ~m)); }
#endif
static inline vf vand(vi m, vf a) { return (vf)((vi)a & m); }   /* a where m, else +0 (one AND, no blend) */
static inline vf vandn(vi m, vf a) { return (vf)((vi)a & ~m); }  /* +0 where m, else a (one ANDN) */
/* a < b ? a : b and a > b ? a : b (b where either is NaN): one instruction on AVX */
#if VB == 32 && defined(__AVX__) && !defined(TG_DOUBLE)
static inline vf vmin(vf a, vf b) { return (vf)_mm256_min_ps((__m256)a, (__m256)b); }
static inline vf vmax(vf a, vf b) { return (vf)_mm256_max_ps((__m256)a, (__m256)b); }
#else
static inline vf vmin(vf a, vf b) { return vsel(a < b, a, b); }
static inline vf vmax(vf a, vf b) { return vsel(a > b, a, b); }
#endif
/* exp of x in [BLEND_POWER_FLOOR, 0] (no clamp: splat_G floors its argument) */
static inline vf vexp(vf x) {
#ifdef TG_DOUBLE
    vf r;
    for (int i = 0; i < VW; i++) r[i] = exp(x[i]);
    return r;
#else
    /* exp(x) = 2^k e^r: k = rint(x log2 e) by adding 1.5 2^23 (k lands in the low mantissa
     * bits, so its integer is the bit difference), r = x - k ln 2 in two parts, and e^r =
     * 1 + r + r^2 p(r) with p a cubic fitted for the least worst relative error on
     * |r| <= ln2/2, in Estrin's form. Worst error over every float in [-32, 0]: 2.1e-7
     * relative, 2.6 ulp (tg_expf's degree-5 p: 1.2e-7, 1.3 ulp, and two FMAs and a
     * multiply more; the blends were 0.89-1.01x with the cubic in paired runs, results/bench). */
    const vf shift = (vf){0} + 12582912.0f;
    vf n = x * 1.44269504f + shift;
    vf k = n - shift;
    vi ki = (vi)n - (vi)shift;
    vf r = x - k * 0.693359375f + k * 2.12194440e-4f;
    vf r2 = r * r;
    vf t0 = r * 0.16667114f + 0.49999234f;
    vf t1 = r * 0.00831257f + 0.04189003f;
    vf p = t0 + r2 * t1;
    p = r2 * p + (r + 1.0f);
    vi e = (ki + 127) << 23;
    return p * (vf)e;
#endif
}
/* horizontal sums by halving (fixed order: deterministic) */
#ifdef __clang__   /* no __builtin_shuffle with a runtime mask: the same sums lane by lane */
#define ROTATE_ADD(v, h) do { __typeof__(v) r_; for (int l = 0; l < VW; l++) r_[l] = v[(l + h) % VW]; v += r_; } while (0)
#else
#define ROTATE_ADD(v, h) do { vi idx_; for (int l = 0; l < VW; l++) idx_[l] = (l + h) % VW; v += __builtin_shuffle(v, idx_); } while (0)
#endif
#if VB == 64 && defined(__AVX512F__) && !defined(TG_DOUBLE)
/* a 16-lane vector's 256-bit halves added (the first step of its sums) */
static inline __m256 vhalves(vf v) {
    return _mm256_add_ps(_mm512_castps512_ps256((__m512)v), _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd((__m512)v), 1)));
}
#endif
static inline real hsum(vf v) {
#if VB == 64 && defined(__AVX512F__) && !defined(TG_DOUBLE)
    /* constant shuffles (the generic form below builds its index vectors at run time for
     * 16 lanes: about a hundred instructions per sum) */
    __m256 h = vhalves(v);
    __m128 q = _mm_add_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps(h, 1));
    q = _mm_add_ps(q, _mm_movehl_ps(q, q));
    q = _mm_add_ss(q, _mm_movehdup_ps(q));
    return _mm_cvtss_f32(q);
#else
    for (int h = VW / 2; h >= 1; h /= 2) ROTATE_ADD(v, h);
    return v[0];
#endif
}
/* any lane set: one vptest instead of a horizontal sum */
static inline int vany(vi m) {
#if VB == 32 && defined(__AVX__)
    return !_mm256_testz_si256((__m256i)m, (__m256i)m);
#elif VB == 64 && defined(__AVX512F__)
    return _mm512_test_epi32_mask((__m512i)m, (__m512i)m) != 0;
#else
    int64_t r = 0;
    for (int l = 0; l < VW; l++) r |= (int64_t)m[l];
    return r != 0;
#endif
}
/* d[j] += sum of the lanes of a[j], j = 0..7: on AVX2 floats a transposing hadd tree
 * (9 shuffles and adds for all eight sums), else eight hsums. Fixed order: deterministic. */
static inline void hsum8_add(const vf a[8], real *d) {
#if (VB == 32 && defined(__AVX__) || VB == 64 && defined(__AVX512F__)) && !defined(TG_DOUBLE)
#if VB == 64   /* 16 lanes: each vector's halves added first, then the 8-lane tree */
    __m256 b[8];
    for (int j = 0; j < 8; j++) b[j] = vhalves(a[j]);
#else
    const __m256 *b = (const __m256 *)a;
#endif
    __m256 h0 = _mm256_hadd_ps(b[0], b[1]), h1 = _mm256_hadd_ps(b[2], b[3]);
    __m256 h2 = _mm256_hadd_ps(b[4], b[5]), h3 = _mm256_hadd_ps(b[6], b[7]);
    __m256 k0 = _mm256_hadd_ps(h0, h1), k1 = _mm256_hadd_ps(h2, h3);
    /* k0 = per 128-bit half the sums of a0..a3, k1 of a4..a7: add the halves */
    __m256 s = _mm256_add_ps(_mm256_permute2f128_ps(k0, k1, 0x20), _mm256_permute2f128_ps(k0, k1, 0x31));
    _mm256_storeu_ps(d, _mm256_add_ps(_mm256_loadu_ps(d), s));
#else
    for (int j = 0; j < 8; j++) d[j] += hsum(a[j]);
#endif
}

static inline vf vabs(vf x) { return vmax(x, -x); }
/* vector sqrt and lane sign mask, one instruction where the ISA has it */
static inline vf vsqrt(vf x) {
#if VB == 32 && defined(__AVX__) && !defined(TG_DOUBLE)
    return (vf)_mm256_sqrt_ps((__m256)x);
#elif VB == 32 && defined(__AVX__)
    return (vf)_mm256_sqrt_pd((__m256d)x);
#elif VB == 64 && defined(__AVX512F__)
    return (vf)_mm512_sqrt_ps((__m512)x);
#else
    for (int l = 0; l < VW; l++) x[l] = R_SQRT(x[l]);
    return x;
#endif
}
static inline uint64_t vmask(vi m) {
#if VB == 32 && defined(__AVX__) && !defined(TG_DOUBLE)
    return (uint32_t)_mm256_movemask_ps((__m256)m);
#elif VB == 32 && defined(__AVX__)
    return (uint32_t)_mm256_movemask_pd((__m256d)m);
#elif VB == 64 && defined(__AVX512F__)
    return _mm512_movepi32_mask((__m512i)m);
#else
    uint64_t r = 0;
    for (int l = 0; l < VW; l++) r |= (uint64_t)(m[l] != 0) << l;
    return r;
#endif
}
#endif
