/* render_bin.c - the render context and the bin stage of the 3DGS rasterizer, and the
 * full forward and backward (project, bin, blend: render.h).
 *
 * bin: every splat is listed in each blend tile (TILE_W x TILE_H, render.h) that its 3-sigma
 * rect of 16x16 reference tiles touches, per tile sorted by (depth, index), the order of the
 * reference's (tile|depth) radix sort, with the entry's reference tiles inside the rect
 * (eclip: the blend evaluates only their lanes, so each pixel takes the reference's
 * Gaussians); tiles that its alpha >= 1/255 region misses are left out (they would blend
 * nothing). The splats are then gathered in tile order so the blend streams them. */
#include "render.h"
#include <omp.h>
#include <stdlib.h>
#include <string.h>

int render_grow(void **p, size_t *cap, size_t need, size_t elem) {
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
    tg_free(c->proj.splat); tg_free(c->proj.radius); tg_free(c->proj.rect); tg_free(c->proj.brect); tg_free(c->proj.clamped);
    tg_free(c->bins.tile_start); tg_free(c->bins.list); tg_free(c->saved.T_final); tg_free(c->saved.n_contrib);
    tg_free(c->proj.dsplat); tg_free(c->bins.sort_tmp); tg_free(c->bins.keys); tg_free(c->bins.cursor); tg_free(c->bins.psplat); tg_free(c->saved.pvec); tg_free(c->saved.tile_kend); tg_free(c->bins.hist); tg_free(c->proj.dkey);
    tg_free(c->bins.goff); tg_free(c->bins.lpos); tg_free(c->bins.eclip); tg_free(c->bins.drec); tg_free(c->proj.bcount); tg_free(c->saved.esig);
    tg_free(c->bins.zrec); tg_free(c->proj.dz);
    memset(c, 0, sizeof *c);
}

static int ctx_reserve(RenderCtx *c, int n, int w, int h) {
    if ((size_t)n > (size_t)c->proj.ncap) {
        size_t nc = (size_t)n + n / 4 + 256;
        tg_free(c->proj.splat); tg_free(c->proj.radius); tg_free(c->proj.rect); tg_free(c->proj.brect); tg_free(c->proj.bcount); tg_free(c->proj.clamped); tg_free(c->proj.dsplat); tg_free(c->proj.dkey);
        c->proj.splat = tg_alloc(nc * sizeof(Splat));
        c->proj.radius = tg_alloc(nc * sizeof(int));
        c->proj.rect = tg_alloc(nc * 4 * sizeof(int));
        c->proj.brect = tg_alloc(nc * 4 * sizeof(int));
        c->proj.bcount = tg_alloc(nc * sizeof(uint32_t));
        c->proj.clamped = tg_alloc(nc * 3);
        c->proj.dkey = tg_alloc(nc * sizeof(uint64_t));
        c->proj.dsplat = tg_alloc(nc * 9 * sizeof(real));
        if (!c->proj.splat || !c->proj.radius || !c->proj.rect || !c->proj.brect || !c->proj.bcount || !c->proj.clamped || !c->proj.dsplat || !c->proj.dkey) { c->proj.ncap = 0; return -1; }
        c->proj.ncap = (int)nc;
    }
    c->saved.w = w; c->saved.h = h;
    c->bins.tw = (w + TILE_W - 1) / TILE_W; c->bins.th = (h + TILE_H - 1) / TILE_H;
    size_t tcap = (size_t)c->bins.tcap;
    if (render_grow((void **)&c->bins.tile_start, &tcap, (size_t)c->bins.tw * c->bins.th + 1, sizeof(uint32_t)) < 0) return -1;
    c->bins.tcap = (int)tcap;
    size_t px = (size_t)w * h, pc = c->saved.pxcap;
    if (px > pc) {
        tg_free(c->saved.T_final); tg_free(c->saved.n_contrib);
        c->saved.T_final = tg_alloc(px * sizeof(real));
        c->saved.n_contrib = tg_alloc(px * sizeof(uint32_t));
        if (!c->saved.T_final || !c->saved.n_contrib) { c->saved.pxcap = 0; return -1; }
        c->saved.pxcap = px;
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
static inline void bin_put(uint32_t *restrict list, uint32_t *restrict lpos, uint8_t *restrict eclip, uint32_t *cur, uint32_t i,
                           uint32_t *rec, uint8_t cols) {
    uint32_t q = (*cur)++;
    list[q] = i;
    lpos[(*rec)++] = q;
    if (TILE_REF_K > 1) eclip[q] = cols;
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
    int ntiles = c->bins.tw * c->bins.th, tw = c->bins.tw, th = c->bins.th, nt = c->threads > 0 ? c->threads : 1;
    if (tw > INT16_MAX || th > INT16_MAX) return tg_err("image too large (%d x %d tiles)", tw, th);   /* srect below */
    if (render_grow((void **)&c->bins.cursor, &c->bins.ccap, (size_t)nt * ntiles, sizeof(uint32_t)) < 0 ||
        render_grow((void **)&c->bins.hist, &c->bins.hcap, (size_t)nt * 258, sizeof(size_t)) < 0 ||
        render_grow((void **)&c->saved.tile_kend, &c->saved.tkcap, ntiles, sizeof(uint32_t)) < 0 ||
        render_grow((void **)&c->bins.goff, &c->bins.gocap, (size_t)n + 1, sizeof(uint32_t)) < 0)
        return -1;
    uint32_t *start = c->bins.tile_start;
    size_t *hist = c->bins.hist;
    int fail = 0;
#pragma omp parallel num_threads(nt)
    {
        int id = omp_get_thread_num(), g = omp_get_num_threads();
        int i0 = (int)((int64_t)n * id / g), i1 = (int)((int64_t)n * (id + 1) / g);
        size_t tot = 0, vis = 0;
        for (int i = i0; i < i1; i++) {   /* project wrote the entry counts (splat_bin_count) */
            size_t a = c->proj.bcount[i];
            tot += a;
            vis += a > 0;
        }
        hist[256 * g + 2 * id] = tot; hist[256 * g + 2 * id + 1] = vis;   /* past the sort's histograms */
#pragma omp barrier
#pragma omp single
        {
            size_t total = 0, nvis = 0;
            for (int t = 0; t < g; t++) { total += hist[256 * g + 2 * t]; nvis += hist[256 * g + 2 * t + 1]; }
            c->bins.npairs = total;
            c->bins.nvis = nvis;
            if (total > 0xffffffffu) fail = tg_err("too many Gaussian-tile pairs (%zu)", total);
            else if (render_grow((void **)&c->bins.list, &c->bins.pcap, total + 1, sizeof(uint32_t)) < 0 ||
                     render_grow((void **)&c->bins.keys, &c->bins.kcap, nvis + 1, sizeof(uint64_t)) < 0 ||
                     render_grow((void **)&c->bins.psplat, &c->bins.pscap, total + 1, sizeof(Splat)) < 0 ||
                     render_grow((void **)&c->saved.pvec, &c->saved.pucap, total + 1, sizeof(uint64_t)) < 0 ||
                     render_grow((void **)&c->bins.lpos, &c->bins.lpcap, total + 1, sizeof(uint32_t)) < 0 ||
                     (TILE_REF_K > 1 && render_grow((void **)&c->bins.eclip, &c->bins.eccap, total + 1, 1) < 0) ||
                     render_grow((void **)&c->bins.drec, &c->bins.drcap, 9 * (total + 1), sizeof(real)) < 0 ||
                     render_grow((void **)&c->bins.sort_tmp, &c->bins.sort_cap, nvis + 1, sizeof(uint64_t)) < 0)
                fail = -1;
        }
        if (!fail) {
            /* the keys of this share at its offset: index order overall; and the first
             * gradient record of each of its Gaussians */
            size_t k = 0, nvis = c->bins.nvis, o = 0;
            for (int t = 0; t < id; t++) { k += hist[256 * g + 2 * t + 1]; o += hist[256 * g + 2 * t]; }
            for (int i = i0; i < i1; i++) {
                uint32_t a = c->proj.bcount[i];
                c->bins.goff[i] = (uint32_t)o;
                if (a > 0) {
                    c->bins.keys[k++] = c->proj.dkey[i];
                    o += a;
                }
            }
            if (id == g - 1) c->bins.goff[n] = (uint32_t)c->bins.npairs;
#pragma omp barrier
            uint64_t *keys = sort_keys_team(c->bins.keys, c->bins.sort_tmp, nvis, hist, id, g);
            /* this share's rects in sorted order (16-bit tile coordinates, in the other
             * buffer), so the fill streams them; and its counts per tile */
            int16_t (*srect)[4] = (int16_t (*)[4])(keys == c->bins.keys ? c->bins.sort_tmp : c->bins.keys);
            uint32_t *cnt = c->bins.cursor + (size_t)ntiles * id;
            memset(cnt, 0, ntiles * sizeof *cnt);
            size_t j0 = nvis * id / g, j1 = nvis * (id + 1) / g;
            for (size_t j = j0; j < j1; j++) {
                if (j + 16 < j1) __builtin_prefetch(c->proj.brect + 4 * (size_t)(uint32_t)keys[j + 16], 0, 3);   /* by depth: scattered */
                uint32_t i = (uint32_t)keys[j];
                const int *r = c->proj.brect + 4 * (size_t)i;
                for (int q = 0; q < 4; q++) srect[j][q] = (int16_t)r[q];
                if ((r[2] - r[0]) * (r[3] - r[1]) > c->bin_rows_min) {   /* few: the chords' tiles found again */
                    BinRows br;
                    splat_bin_rows(&c->proj.splat[i], r, &br);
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
                        uint32_t m = c->bins.cursor[(size_t)ntiles * q + t];
                        c->bins.cursor[(size_t)ntiles * q + t] = s;
                        s += m;
                    }
                }
                start[ntiles] = s;
            }
            uint32_t *restrict list = c->bins.list, *restrict lpos = c->bins.lpos, *restrict tcnt = cnt;
            uint8_t *restrict eclip = c->bins.eclip;
            const uint32_t *goff = c->bins.goff;
            for (size_t j = j0; j < j1; j++) {
                if (j + 16 < j1) __builtin_prefetch(goff + (uint32_t)keys[j + 16], 0, 3);
                if (TILE_REF_K > 1 && j + 16 < j1) __builtin_prefetch(c->proj.rect + 4 * (size_t)(uint32_t)keys[j + 16], 0, 3);
                uint32_t i = (uint32_t)keys[j], rec = goff[i];
                const int16_t *r = srect[j];
                /* the rect's reference columns (bin_put's eclip; a read only with wider tiles) */
                const int rx0 = TILE_REF_K > 1 ? c->proj.rect[4 * (size_t)i] : 0, rx1 = TILE_REF_K > 1 ? c->proj.rect[4 * (size_t)i + 2] : 0;
                if ((r[2] - r[0]) * (r[3] - r[1]) > c->bin_rows_min) {
                    const int b[4] = {r[0], r[1], r[2], r[3]};
                    BinRows br;
                    splat_bin_rows(&c->proj.splat[i], b, &br);
                    for (int ty = b[1]; ty < b[3]; ty++) {
                        int c0, c1;
                        splat_bin_cols(&br, b, ty, &c0, &c1);
                        for (int tx = c0; tx < c1; tx++) bin_put(list, lpos, eclip, tcnt + ty * tw + tx, i, &rec, splat_ref_cols(rx0, rx1, tx));
                    }
                } else
                    for (int ty = r[1]; ty < r[3]; ty++)
                        for (int tx = r[0]; tx < r[2]; tx++) bin_put(list, lpos, eclip, tcnt + ty * tw + tx, i, &rec, splat_ref_cols(rx0, rx1, tx));
            }
            /* the splats in tile order (written in order: the blend then streams them) */
#pragma omp barrier
            size_t total = c->bins.npairs;
            size_t q1 = total * (id + 1) / g;
            for (size_t q = total * id / g; q < q1; q++) {
                /* the sources are scattered (sorted by depth, listed by tile): fetch ahead */
                if (q + 16 < q1) __builtin_prefetch(&c->proj.splat[c->bins.list[q + 16]], 0, 3);
                c->bins.psplat[q] = c->proj.splat[c->bins.list[q]];
            }
        }
    }
    return fail ? -1 : 0;
}

int render_forward(RenderCtx *c, const GaussIn *g, const Cam *cam, const real bg[3], RenderOut *out) {
    if (ctx_reserve(c, g->n, cam->w, cam->h) < 0) return -1;
    project_forward(c, g, cam);
    if (bin_tiles(c, g->n) < 0) return -1;
    return blend_forward(c, g->n, bg, out);
}

int render_backward(RenderCtx *c, const GaussIn *g, const Cam *cam, const real bg[3],
                    const real *d_rgb, const DepthTerm *dz, GaussGrad *d) {
    if (blend_backward(c, g->n, bg, d_rgb, dz) < 0) return -1;
    project_backward(c, g, cam, d);
    return 0;
}
