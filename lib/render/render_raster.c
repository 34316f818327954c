/* render_raster.c - bin and blend stages of the 3DGS rasterizer, forward and backward.
 *
 * bin: every splat is listed in each 16x16 tile its 3-sigma rectangle touches, per tile
 * sorted by (depth, index), the order of the reference's (tile|depth) radix sort; tiles
 * that its alpha >= 1/255 region misses are left out (they would blend nothing).
 * blend: front-to-back compositing C = sum_i c_i a_i T_i, T_{i+1} = T_i (1 - a_i),
 * a_i = min(0.99, o_i exp(power_i)), skipped when power > 0 or a_i < 1/255, and the pixel
 * stops when T (1 - a_i) < 1e-4 (Eq. 2-3 of Kerbl et al.). Backward walks each tile's
 * list back to front from its last colouring entry, each pixel taking the entries before
 * the one at which it stopped, recovering T_i = T_{i+1} / (1 - a_i).
 *
 * CPU layout: a thread owns a tile; the pixels of a tile row are vector lanes (GCC vector
 * extensions, branch-free selects). Per list entry only the lane vectors that meet its
 * alpha >= 1/255 region (its rows, and in each row its chord) are evaluated, and the
 * backward skips entries that coloured no pixel in the forward; both are exact (the skipped
 * work contributes nothing).
 * The forward gathers the splats in tile order so the blend streams them. The backward's
 * tiles go to the threads dynamically; each list entry writes its gradient to a record of its
 * own, and each Gaussian's records are summed in tile order (deterministic, and the same for
 * every thread count). */
#include "render.h"
#include <immintrin.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#define NPIX (TILE * TILE)

static int grow(void **p, size_t *cap, size_t need, size_t elem) {
    if (need <= *cap) return 0;
    size_t nc = need + need / 2 + 1024;
    void *q = tg_alloc(nc * elem);
    if (!q) return -1;
    tg_free(*p);
    *p = q; *cap = nc;
    return 0;
}

int render_ctx_init(RenderCtx *c, int threads) {
    memset(c, 0, sizeof *c);
    c->threads = threads > 0 ? threads : omp_get_max_threads();
    c->bin_rows_min = BIN_ROWS_MIN;
    return 0;
}
void render_ctx_free(RenderCtx *c) {
    tg_free(c->splat); tg_free(c->radius); tg_free(c->rect); tg_free(c->brect); tg_free(c->clamped);
    tg_free(c->tile_start); tg_free(c->list); tg_free(c->T_final); tg_free(c->n_contrib);
    tg_free(c->dsplat); tg_free(c->sort_tmp); tg_free(c->keys); tg_free(c->cursor); tg_free(c->psplat); tg_free(c->pvec); tg_free(c->tile_kend); tg_free(c->hist); tg_free(c->dkey);
    tg_free(c->goff); tg_free(c->rpos); tg_free(c->drec); tg_free(c->bcount); tg_free(c->esig);
    memset(c, 0, sizeof *c);
}

static int ctx_reserve(RenderCtx *c, int n, int w, int h) {
    if ((size_t)n > (size_t)c->ncap) {
        size_t nc = (size_t)n + n / 4 + 256;
        tg_free(c->splat); tg_free(c->radius); tg_free(c->rect); tg_free(c->brect); tg_free(c->bcount); tg_free(c->clamped); tg_free(c->dsplat); tg_free(c->dkey);
        c->splat = tg_alloc(nc * sizeof(Splat));
        c->radius = tg_alloc(nc * sizeof(int));
        c->rect = tg_alloc(nc * 4 * sizeof(int));
        c->brect = tg_alloc(nc * 4 * sizeof(int));
        c->bcount = tg_alloc(nc * sizeof(uint32_t));
        c->clamped = tg_alloc(nc * 3);
        c->dkey = tg_alloc(nc * sizeof(uint64_t));
        c->dsplat = tg_alloc(nc * 9 * sizeof(real));
        if (!c->splat || !c->radius || !c->rect || !c->brect || !c->bcount || !c->clamped || !c->dsplat || !c->dkey) { c->ncap = 0; return -1; }
        c->ncap = (int)nc;
    }
    c->w = w; c->h = h;
    c->tw = (w + TILE - 1) / TILE; c->th = (h + TILE - 1) / TILE;
    size_t tcap = (size_t)c->tcap;
    if (grow((void **)&c->tile_start, &tcap, (size_t)c->tw * c->th + 1, sizeof(uint32_t)) < 0) return -1;
    c->tcap = (int)tcap;
    size_t px = (size_t)w * h, pc = c->pxcap;
    if (px > pc) {
        tg_free(c->T_final); tg_free(c->n_contrib);
        c->T_final = tg_alloc(px * sizeof(real));
        c->n_contrib = tg_alloc(px * sizeof(uint32_t));
        if (!c->T_final || !c->n_contrib) { c->pxcap = 0; return -1; }
        c->pxcap = px;
    }
    return 0;
}

/* ---- bin: per-tile lists sorted by (depth, index) */
static void sort_keys(uint64_t *a, uint64_t *tmp, size_t n) {
    if (n < 48) {                                   /* insertion sort on the full key */
        for (size_t i = 1; i < n; i++) {
            uint64_t v = a[i];
            size_t j = i;
            while (j > 0 && a[j - 1] > v) { a[j] = a[j - 1]; j--; }
            a[j] = v;
        }
        return;
    }
    /* LSD radix on the 32 depth bits; the index bits are already ascending (stable) */
    for (int shift = 32; shift < 64; shift += 8) {
        size_t cnt[256] = {0};
        for (size_t i = 0; i < n; i++) cnt[(a[i] >> shift) & 255]++;
        if (cnt[(a[0] >> shift) & 255] == n) continue;
        size_t s = 0;
        for (int b = 0; b < 256; b++) { size_t t = cnt[b]; cnt[b] = s; s += t; }
        for (size_t i = 0; i < n; i++) tmp[cnt[(a[i] >> shift) & 255]++] = a[i];
        memcpy(a, tmp, n * sizeof *a);
    }
}

/* The same sort by a team of g threads (every thread of the region calls it, thread id):
 * each pass histograms each thread's share, then scatters it behind the shares before it
 * within each digit, so the result is the serial sort's. Returns the buffer that holds the
 * sorted keys (a or tmp). hist: [g][256] scratch. */
static uint64_t *sort_keys_team(uint64_t *a, uint64_t *tmp, size_t n, size_t *hist, int id, int g) {
    if (n < 8192 || g == 1) {
#pragma omp single
        sort_keys(a, tmp, n);
        return a;
    }
    size_t j0 = n * id / g, j1 = n * (id + 1) / g, *h = hist + 256 * id;
    for (int shift = 32; shift < 64; shift += 8) {
        memset(h, 0, 256 * sizeof *h);
        for (size_t j = j0; j < j1; j++) h[(a[j] >> shift) & 255]++;
#pragma omp barrier
        size_t same = 0, off[256], s = 0;
        for (int t = 0; t < g; t++) same += hist[256 * t + ((a[0] >> shift) & 255)];
        if (same != n)   /* else every key has this digit: the pass would not move one */
            for (int b = 0; b < 256; b++)
                for (int t = 0; t < g; t++) {
                    if (t == id) off[b] = s;
                    s += hist[256 * t + b];
                }
#pragma omp barrier   /* every thread has read the histograms before the next pass clears them */
        if (same == n) continue;
        for (size_t j = j0; j < j1; j++) tmp[off[(a[j] >> shift) & 255]++] = a[j];
#pragma omp barrier
        uint64_t *x = a; a = tmp; tmp = x;
    }
    return a;
}

/* bin's fill: Gaussian i's next entry in the tile whose cursor is cur, and its record (the
 * Gaussian's records in tile order) */
static inline void bin_put(uint32_t *restrict list, uint32_t *restrict rpos, uint32_t *cur, uint32_t i, uint32_t *rec) {
    uint32_t q = (*cur)++;
    list[q] = i;
    rpos[q] = (*rec)++;
}
/* The tile lists: every visible Gaussian is sorted once by (depth, index), then appended in
 * that order to the list of each tile its rect covers, so each list comes out in (depth,
 * index) order without a sort per tile (the reference sorts (tile, depth) keys; same lists,
 * less the tiles splat_bin_rect, and in large rects splat_bin_rows, show it cannot colour).
 * One team of threads does it all, each on a share: the pair counts and keys of its
 * Gaussians (project wrote their binned rects, entry counts and keys), its part of the sort, then the list entries of its share of the sorted
 * Gaussians, placed behind those of the shares before it in each tile (per-thread tile
 * counts), and last its share of the entries' splats, copied in list order so the blend
 * streams them (copied in the fill instead, they would be written scattered: slower). The
 * lists do not depend on the thread count. */
int bin_tiles(RenderCtx *c, int n) {
    int ntiles = c->tw * c->th, tw = c->tw, th = c->th, nt = c->threads > 0 ? c->threads : 1;
    if (tw > INT16_MAX || th > INT16_MAX) return tg_err("image too large (%d x %d tiles)", tw, th);   /* srect below */
    if (grow((void **)&c->cursor, &c->ccap, (size_t)nt * ntiles, sizeof(uint32_t)) < 0 ||
        grow((void **)&c->hist, &c->hcap, (size_t)nt * 258, sizeof(size_t)) < 0 ||
        grow((void **)&c->tile_kend, &c->tkcap, ntiles, sizeof(uint32_t)) < 0 ||
        grow((void **)&c->goff, &c->gocap, (size_t)n + 1, sizeof(uint32_t)) < 0)
        return -1;
    uint32_t *start = c->tile_start;
    size_t *hist = c->hist;
    int fail = 0;
#pragma omp parallel num_threads(nt)
    {
        int id = omp_get_thread_num(), g = omp_get_num_threads();
        int i0 = (int)((int64_t)n * id / g), i1 = (int)((int64_t)n * (id + 1) / g);
        size_t tot = 0, vis = 0;
        for (int i = i0; i < i1; i++) {   /* project wrote the entry counts (splat_bin_count) */
            size_t a = c->bcount[i];
            tot += a;
            vis += a > 0;
        }
        hist[256 * g + 2 * id] = tot; hist[256 * g + 2 * id + 1] = vis;   /* past the sort's histograms */
#pragma omp barrier
#pragma omp single
        {
            size_t total = 0, nvis = 0;
            for (int t = 0; t < g; t++) { total += hist[256 * g + 2 * t]; nvis += hist[256 * g + 2 * t + 1]; }
            c->npairs = total;
            c->nvis = nvis;
            if (total > 0xffffffffu) fail = tg_err("too many Gaussian-tile pairs (%zu)", total);
            else if (grow((void **)&c->list, &c->pcap, total + 1, sizeof(uint32_t)) < 0 ||
                     grow((void **)&c->keys, &c->kcap, nvis + 1, sizeof(uint64_t)) < 0 ||
                     grow((void **)&c->psplat, &c->pscap, total + 1, sizeof(Splat)) < 0 ||
                     grow((void **)&c->pvec, &c->pucap, total + 1, sizeof(uint64_t)) < 0 ||
                     grow((void **)&c->rpos, &c->rpcap, total + 1, sizeof(uint32_t)) < 0 ||
                     grow((void **)&c->drec, &c->drcap, 9 * (total + 1), sizeof(real)) < 0 ||
                     grow((void **)&c->sort_tmp, &c->sort_cap, nvis + 1, sizeof(uint64_t)) < 0)
                fail = -1;
        }
        if (!fail) {
            /* the keys of this share at its offset: index order overall; and the first
             * gradient record of each of its Gaussians */
            size_t k = 0, nvis = c->nvis, o = 0;
            for (int t = 0; t < id; t++) { k += hist[256 * g + 2 * t + 1]; o += hist[256 * g + 2 * t]; }
            for (int i = i0; i < i1; i++) {
                uint32_t a = c->bcount[i];
                c->goff[i] = (uint32_t)o;
                if (a > 0) {
                    c->keys[k++] = c->dkey[i];
                    o += a;
                }
            }
            if (id == g - 1) c->goff[n] = (uint32_t)c->npairs;
#pragma omp barrier
            uint64_t *keys = sort_keys_team(c->keys, c->sort_tmp, nvis, hist, id, g);
            /* this share's rects in sorted order (16-bit tile coordinates, in the other
             * buffer), so the fill streams them; and its counts per tile */
            int16_t (*srect)[4] = (int16_t (*)[4])(keys == c->keys ? c->sort_tmp : c->keys);
            uint32_t *cnt = c->cursor + (size_t)ntiles * id;
            memset(cnt, 0, ntiles * sizeof *cnt);
            size_t j0 = nvis * id / g, j1 = nvis * (id + 1) / g;
            for (size_t j = j0; j < j1; j++) {
                if (j + 16 < j1) __builtin_prefetch(c->brect + 4 * (size_t)(uint32_t)keys[j + 16], 0, 3);   /* by depth: scattered */
                uint32_t i = (uint32_t)keys[j];
                const int *r = c->brect + 4 * (size_t)i;
                for (int q = 0; q < 4; q++) srect[j][q] = (int16_t)r[q];
                if ((r[2] - r[0]) * (r[3] - r[1]) > c->bin_rows_min) {   /* few: the chords' tiles found again */
                    BinRows br;
                    splat_bin_rows(&c->splat[i], r, &br);
                    for (int ty = r[1]; ty < r[3]; ty++) {
                        int c0, c1;
                        splat_bin_cols(&br, r, ty, &c0, &c1);
                        for (int tx = c0; tx < c1; tx++) cnt[ty * tw + tx]++;
                    }
                } else
                    for (int ty = r[1]; ty < r[3]; ty++)
                        for (int tx = r[0]; tx < r[2]; tx++) cnt[ty * tw + tx]++;
            }
#pragma omp barrier
#pragma omp single
            {   /* tile starts, and each share's first slot in each tile */
                uint32_t s = 0;
                for (int t = 0; t < ntiles; t++) {
                    start[t] = s;
                    for (int q = 0; q < g; q++) {
                        uint32_t m = c->cursor[(size_t)ntiles * q + t];
                        c->cursor[(size_t)ntiles * q + t] = s;
                        s += m;
                    }
                }
                start[ntiles] = s;
            }
            uint32_t *restrict list = c->list, *restrict rpos = c->rpos, *restrict tcnt = cnt;
            const uint32_t *goff = c->goff;
            for (size_t j = j0; j < j1; j++) {
                if (j + 16 < j1) __builtin_prefetch(goff + (uint32_t)keys[j + 16], 0, 3);
                uint32_t i = (uint32_t)keys[j], rec = goff[i];
                const int16_t *r = srect[j];
                if ((r[2] - r[0]) * (r[3] - r[1]) > c->bin_rows_min) {
                    const int b[4] = {r[0], r[1], r[2], r[3]};
                    BinRows br;
                    splat_bin_rows(&c->splat[i], b, &br);
                    for (int ty = b[1]; ty < b[3]; ty++) {
                        int c0, c1;
                        splat_bin_cols(&br, b, ty, &c0, &c1);
                        for (int tx = c0; tx < c1; tx++) bin_put(list, rpos, tcnt + ty * tw + tx, i, &rec);
                    }
                } else
                    for (int ty = r[1]; ty < r[3]; ty++)
                        for (int tx = r[0]; tx < r[2]; tx++) bin_put(list, rpos, tcnt + ty * tw + tx, i, &rec);
            }
            /* the splats in tile order (written in order: the blend then streams them) */
#pragma omp barrier
            size_t total = c->npairs;
            size_t q1 = total * (id + 1) / g;
            for (size_t q = total * id / g; q < q1; q++) {
                /* the sources are scattered (sorted by depth, listed by tile): fetch ahead */
                if (q + 16 < q1) __builtin_prefetch(&c->splat[c->list[q + 16]], 0, 3);
                c->psplat[q] = c->splat[c->list[q]];
            }
        }
    }
    return fail ? -1 : 0;
}

/* ---- explicit SIMD over the pixels of a row: GCC vector extensions, 32-byte vectors
 * (8 floats; the double-precision test build: 4 doubles). -DBLEND_VB64 on AVX-512 takes
 * 64-byte vectors, one per tile row: measured slower (results/bench/README.md). */
#if defined(__AVX512F__) && !defined(TG_DOUBLE) && defined(BLEND_VB64)
#define VB 64
#else
#define VB 32
#endif
#define VW (VB / (int)sizeof(real))
#define NVR (TILE / VW)          /* vectors per tile row */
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
int blend_forward(RenderCtx *c, int n, const real bg[3], RenderOut *out) {
    int ntiles = c->tw * c->th;
    uint64_t pairs = 0;
    if (out->sig) {   /* entries that colour nothing keep zero weight */
        if (grow((void **)&c->esig, &c->escap, c->npairs + 1, sizeof(real)) < 0) return -1;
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
void blend_backward(RenderCtx *c, int n, const real bg[3], const real *d_rgb) {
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

int render_forward(RenderCtx *c, const GaussIn *g, const Cam *cam, const real bg[3], RenderOut *out) {
    if (ctx_reserve(c, g->n, cam->w, cam->h) < 0) return -1;
    project_forward(c, g, cam);
    if (bin_tiles(c, g->n) < 0) return -1;
    return blend_forward(c, g->n, bg, out);
}

int render_backward(RenderCtx *c, const GaussIn *g, const Cam *cam, const real bg[3],
                    const real *d_rgb, GaussGrad *d) {
    blend_backward(c, g->n, bg, d_rgb);
    project_backward(c, g, cam, d);
    return 0;
}
