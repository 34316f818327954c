/* render.h - the 3DGS rasterizer on the CPU, forward beside backward.
 *
 * Stages (names match diff-gaussian-rasterization; backward runs them in reverse):
 *   project   world Gaussians -> screen ellipses, colours from SH   (render_project.c)
 *   bin       ellipses -> per-tile lists sorted by depth (32x16 tiles, each entry clipped
 *             to its splat's 3-sigma rect of 16x16 reference tiles) (render_bin.c)
 *   blend     front-to-back alpha compositing per pixel              (render_blend_fwd.c,
 *             back to front in the backward, render_blend_bwd.c; the 8/16-lane pick: render_blend.c)
 * Forward saves what backward needs: per pixel the final T and the list position at
 * which it stopped; per tile its last colouring entry; per list entry the lane vectors it
 * coloured; per Gaussian the screen record and the SH clamp flags.
 * Backward recomputes alpha per pixel-Gaussian pair from the saved records.
 *
 * Everything is `real` (float, or double under -DTG_DOUBLE for gradient checks). */
#ifndef TG_RENDER_H
#define TG_RENDER_H
#include "core.h"
#include <string.h>

/* The reference's tile, TILE_REF x TILE_REF pixels: the reference draws a Gaussian only in
 * the tiles its 3-sigma square meets (getRect), and project's rect is in these units. */
#define TILE_REF 16
/* The blend's tiles, TILE_W x TILE_H pixels, TILE_REF_K reference tiles side by side: bin
 * lists each splat in the tiles its rect and its alpha >= 1/255 region meet, each list in
 * depth order, and clips each entry's lanes to the reference tiles of its rect
 * (RenderBins.eclip); so every pixel composites the reference's Gaussians in the
 * reference's order. Wider tiles hold fewer entries (results/bench/README.md). */
#ifndef TILE_W
#ifdef TG_DOUBLE
#define TILE_W 16               /* the double build's 4-lane vectors: 64 to a 16 x 16 tile, a span's bits */
#else
#define TILE_W 32
#endif
#endif
#define TILE_H TILE_REF
#define TILE_REF_K (TILE_W / TILE_REF)
typedef char tile_w_is_1_to_8_reference_tiles[TILE_W % TILE_REF == 0 && TILE_REF_K >= 1 && TILE_REF_K <= 8 ? 1 : -1];
/* the blend evaluates exp() of the falloff exponent floored here (render_blend.h, splat_G):
 * below it o exp(power) is far under 1/255, and the floor keeps the products normal floats */
#define BLEND_POWER_FLOOR (-32)
#define SH_COEFFS 16            /* degree 3: 16 coefficients per colour channel */
#define SH_STRIDE (SH_COEFFS * 3)

/* A pinhole camera: p_cam = R p_world + t, pixel centres at integer coordinates
 * (u = fx x/z + cx - 0.5, the reference's ndc2Pix with the principal point). */
typedef struct {
    int w, h;
    real fx, fy, cx, cy;
    real R[9], t[3];            /* world -> camera, row-major */
    real campos[3];             /* camera centre in world = -R^T t */
} Cam;
void cam_finish(Cam *c);        /* fills campos from R, t */
/* the same view at 1/f of the size (w / f x h / f): pixel centres at integer coordinates, so
 * each f x f box of c's pixels is one pixel of the camera with fx, fy, cx, cy / f */
Cam cam_scaled(Cam c, int f);

/* Gaussian parameters as the optimizer stores them (activations applied inside). */
typedef struct {
    int n;
    int sh_degree;              /* active degree 0..3 */
    const real *mean;           /* [n,3] world position */
    const real *scale;          /* [n,3] log of the axis scales */
    const real *rot;            /* [n,4] quaternion (w,x,y,z), not necessarily unit */
    const real *opac;           /* [n] logit of opacity */
    const real *sh;             /* [n,16,3] SH coefficients, coefficient-major */
    const real *opac_mul;       /* [n] or NULL: opacity = sigmoid(opac) x opac_mul, which may
                                 * pass 1 (alpha's 0.99 cap still holds); 0 drops the Gaussian
                                 * from the render (train --dropout) */
} GaussIn;

/* A consumer of finished per-Gaussian gradients (the optimizer's fused step, optim.h). */
typedef struct GradSink {
    /* the gradients of Gaussians [i0, i0 + n), rows laid out as GaussIn's from row i0 on;
     * fn may overwrite them, and leaves them zero */
    void (*fn)(struct GradSink *s, int i0, int n, real *mean, real *scale, real *rot, real *opac, real *sh);
} GradSink;

/* Gradients, accumulated (+=) into buffers the caller zeroes. With sink set, project_backward
 * instead hands each Gaussian's gradient to sink->fn exactly once (the Gaussians it culled
 * too, with zeros), in runs of rows from several threads at once (disjoint runs), after
 * adding its mean2d. mean..sh are still zeroed buffers: the eight-lane project keeps each
 * run in scratch of its own and never touches them, the one-at-a-time one fills them first. */
typedef struct {
    real *mean, *scale, *rot, *opac, *sh;   /* shapes as GaussIn */
    real *mean2d;               /* [n,2] dL/d(screen position) in pixels, for densification */
    GradSink *sink;
} GaussGrad;

/* Per-Gaussian screen record written by project, read by bin/blend. */
typedef struct {
    real x, y;                  /* screen position, pixels */
    real ca, cb, cc;            /* conic: power = -0.5 (ca dx^2 + cc dy^2) - cb dx dy */
    real o;                     /* opacity (after sigmoid) */
    real r, g, b;               /* colour (after SH, +0.5, clamp at 0) */
    real depth;                 /* view-space z */
    real reach_x, reach_y;      /* half-extents of {alpha >= 1/255}, widened as the chords (+ pad), < 0: none */
    /* the rows of that region (splat_chord): at pixel row py, v = py - y, alpha >= 1/255 is
     * possible only for px within x - ch_b v +- (sqrt(max(0, ch_k - ch_det v^2)) ch_ia + pad) */
    real ch_ia, ch_b, ch_k, ch_det;
} Splat;
/* The pad of the reach box and the chords (in pixels): the float rounding of pixel
 * coordinates of size m, with room to spare */
#define SPLAT_PAD(m) ((real)1e-3 + (real)4e-7 * (m))
/* The relative widening of 2 L ca (below), 1e-5 + 4e-6 ca cc / det, with constants of type
 * T: a macro so the eight-lane project takes it on float vectors too */
#define SPLAT_WIDEN(T, ca, cc, det) ((T)1 + (T)1e-5 + (T)4e-6 * (ca) * (cc) / (det))
/* The chord fields from the conic and L = ln(255 o) > 0. The ellipse d^T Q d <= 2L meets row
 * v in x - (cb/ca) v +- sqrt(2 L ca - det v^2) / ca, det = ca cc - cb^2 taken without
 * cancellation (double here, a compensated FMA product in the eight-lane project). 2 L ca
 * is widened by 1e-5 + 4e-6 ca cc / det, relative: the float falloff of a pixel on the
 * ellipse has rounding error below 2e-6 L ca cc / det (its terms sum to at most 8 L ca cc /
 * det), and SPLAT_PAD on the chord (the blend's splat_span) covers the float pixel
 * offsets. The reach box is the extent of the same widened ellipse, padded likewise. A
 * conic that is not positive definite gets a chord over the whole row (no culling). */
static inline double splat_widen(double ca, double cc, double det) { return SPLAT_WIDEN(double, ca, cc, det); }
static inline void splat_chord(Splat *s, real L, double det) {
    if (det > 0 && s->ca > 0) {
        s->ch_ia = 1 / s->ca; s->ch_b = s->cb / s->ca; s->ch_det = (real)det;
        s->ch_k = (real)(2 * L * s->ca * splat_widen(s->ca, s->cc, det));
    } else {
        s->ch_ia = 1; s->ch_b = 0; s->ch_det = 0; s->ch_k = (real)1e30;
    }
}

/* The blend's tiles that hold a part of the 3-sigma rect r (reference tiles): lr */
static inline void splat_list_rect(const int *r, int *lr) {
    lr[0] = r[0] / TILE_REF_K; lr[1] = r[1]; lr[2] = (r[2] + TILE_REF_K - 1) / TILE_REF_K; lr[3] = r[3];
}
/* The reference tiles of rect r (x0, x1) in blend tile column tx, as bits (bit j: the pixel
 * columns TILE_W tx + TILE_REF j ..+ TILE_REF - 1): an entry's eclip */
static inline uint8_t splat_ref_cols(int x0, int x1, int tx) {
    int lo = x0 - TILE_REF_K * tx, hi = x1 - TILE_REF_K * tx;
    lo = lo < 0 ? 0 : lo; hi = hi > TILE_REF_K ? TILE_REF_K : hi;
    return hi > lo ? (uint8_t)(((1u << hi) - 1) & ~((1u << lo) - 1)) : 0;
}
/* pixel (x, y) lies in the 3-sigma rect r (reference tiles): the reference draws the splat there */
static inline int splat_rect_holds(const int *r, int x, int y) {
    return x / TILE_REF >= r[0] && x / TILE_REF < r[2] && y / TILE_REF >= r[1] && y / TILE_REF < r[3];
}
/* The tiles of a splat's rect r (blend tiles: splat_list_rect) that its alpha >= 1/255 box (reach_x, reach_y) meets, into
 * b (x0,y0,x1,y1; all 0: none): the blend's box test (splat_span) rejects the others in
 * every pixel, so bin leaves them out. The same test with 1/4 px to spare (other
 * roundings); huge or infinite reaches clamp to the rect. Project writes it. */
static inline void splat_bin_rect(const Splat *s, const int *r, int *b) {
    b[0] = b[1] = b[2] = b[3] = 0;
    real ex = s->reach_x, ey = s->reach_y;
    if (!(ey >= 0)) return;
    /* tile t's pixels [TILE_W t, TILE_W t + TILE_W - 1] meet [x - ex, x + ex] (rows likewise) */
    real fx0 = (s->x - ex - (TILE_W - 1) - (real)0.25) / TILE_W, fx1 = (s->x + ex + (real)0.25) / TILE_W + 1;
    real fy0 = (s->y - ey - (TILE_H - 1) - (real)0.25) / TILE_H, fy1 = (s->y + ey + (real)0.25) / TILE_H + 1;
    if (!(fx0 < r[2] && fx1 > r[0] && fy0 < r[3] && fy1 > r[1])) return;
    int x0 = fx0 <= r[0] ? r[0] : (int)R_CEIL(fx0), x1 = fx1 >= r[2] ? r[2] : (int)fx1;
    int y0 = fy0 <= r[1] ? r[1] : (int)R_CEIL(fy0), y1 = fy1 >= r[3] ? r[3] : (int)fy1;
    if (x0 >= x1 || y0 >= y1) return;
    b[0] = x0; b[1] = y0; b[2] = x1; b[3] = y1;
}
/* The tiles of the binned rect b that a splat's chords reach, tile row by tile row: a tile
 * left out is one where the blend's splat_span finds no lane. Tile row ty's pixel rows lie
 * in the band v = row - y in [TILE_H ty - y, TILE_H ty + TILE_H - y]; splat_span takes those
 * within the ellipse's y-extent |v| <= vm (widened for its float hh). There the chord's
 * left end is convex and its right end concave in v, so over the band they take their
 * extremes at the band's ends (clipped to +-vm) or at the ellipse's leftmost and rightmost
 * points, where those lie in the band: that hull holds every chord. It is padded by 1/4 px
 * and by splat_span's own pads. In double, from the stored float fields; a square root per
 * band edge. A conic without chords reaches all of b. */
typedef struct {
    double ia, bb, k, det, x, y, vm, vL, xL, pad;
    double elo, ehi;            /* the chord's ends at the next band's top edge (splat_bin_cols) */
    int all;
} BinRows;
/* the chord's ends (relative to x) at the band edge v, clipped to the ellipse's extent */
static inline void splat_bin_edge(const BinRows *br, double v, double *lo, double *hi) {
    v = v < -br->vm ? -br->vm : v > br->vm ? br->vm : v;
    double hh = br->k - br->det * v * v, h = br->ia * sqrt(hh > 0 ? hh : 0), mid = -br->bb * v;
    *lo = mid - h; *hi = mid + h;
}
static inline void splat_bin_rows(const Splat *s, const int *b, BinRows *br) {
    *br = (BinRows){.all = 1};
    if (!(s->ch_k < (real)1e29) || !(s->ch_det > 0)) return;
    const double ia = s->ch_ia, bb = s->ch_b, k = s->ch_k, det = s->ch_det, x = s->x, y = s->y;
    /* the ellipse's y-extent (hh = k - det v^2 >= 0), widened for splat_span's float hh */
    const double vm = sqrt(k / det) * (1 + 1e-5) + 1e-3;
    /* v of the leftmost point (the rightmost is at -vL, by symmetry at x + xR = x - xL):
     * f(v) = -b v - ia sqrt(k - det v^2) has f'(v) = 0 at v = b sqrt(k / (ia^2 det^2 + b^2 det)) */
    const double vL = bb * sqrt(k / (ia * ia * det * det + bb * bb * det));
    const double hL = k - det * vL * vL, xL = -bb * vL - ia * sqrt(hL > 0 ? hL : 0);
    if (!isfinite(vm) || !isfinite(xL) || !(fabs(y) + vm < 1e9)) return;
    /* splat_span's pads: SPLAT_PAD of its terms at their largest here, and the float
     * rounding of hh near 0 (sqrt of a relative 1e-6 of k) */
    const double pad = 0.25 + SPLAT_PAD(fabs(x) + TILE_W * (b[2] + 1) + fabs(bb) * (fabs(y) + vm + TILE_H * b[3]) + ia * sqrt(k) + TILE_W)
                     + 1e-3 * ia * sqrt(k);
    *br = (BinRows){ia, bb, k, det, x, y, vm, vL, xL, pad, 0, 0, 0};
    splat_bin_edge(br, TILE_H * b[1] - y, &br->elo, &br->ehi);   /* the top of b's first tile row */
}
/* The tile columns [*c0, *c1) of b reached in tile row ty (empty: *c0 = *c1). Called for b's
 * tile rows in order: br holds the chord's ends at the band's top edge and gets those at its
 * bottom edge, the next band's top. */
static inline void splat_bin_cols(BinRows *br, const int *b, int ty, int *c0, int *c1) {
    *c0 = b[0]; *c1 = b[2];
    if (br->all) return;
    double v0 = TILE_H * ty - br->y, v1 = v0 + TILE_H, lo, hi;
    splat_bin_edge(br, v1, &lo, &hi);
    double l = br->elo < lo ? br->elo : lo, h = br->ehi > hi ? br->ehi : hi;
    br->elo = lo; br->ehi = hi;
    if (v0 > br->vm || v1 < -br->vm) { *c1 = *c0; return; }
    if (br->vL >= v0 && br->vL <= v1) l = br->xL;      /* the leftmost point */
    if (-br->vL >= v0 && -br->vL <= v1) h = -br->xL;   /* the rightmost */
    l += br->x - br->pad; h += br->x + br->pad;
    /* tile tx's pixels [TILE_W tx, TILE_W tx + TILE_W - 1] meet [l, h] */
    double f0 = ceil((l - (TILE_W - 1)) / TILE_W), f1 = floor(h / TILE_W) + 1;
    if (f0 > *c0) *c0 = f0 < *c1 ? (int)f0 : *c1;
    if (f1 < *c1) *c1 = f1 > *c0 ? (int)f1 : *c0;
}
/* Bin takes the chords row by row (splat_bin_cols) only in rects of more than this many
 * tiles (RenderCtx.bin_rows_min): the fewer large splats, which make most of the entries the
 * chords miss. In smaller rects the rows cost project and bin more than the entries they
 * drop cost the blend (results/bench/README.md: 16 against 4 and 64). */
#ifndef BIN_ROWS_MIN
#define BIN_ROWS_MIN 16
#endif
/* The list entries of a splat with binned rect b (project writes them: bin's pair counts) */
static inline uint32_t splat_bin_count(const Splat *s, const int *b, int rows_min) {
    int nt = (b[2] - b[0]) * (b[3] - b[1]);
    if (nt <= rows_min) return nt > 0 ? (uint32_t)nt : 0;
    BinRows br;
    splat_bin_rows(s, b, &br);
    uint32_t n = 0;
    for (int ty = b[1]; ty < b[3]; ty++) {
        int c0, c1;
        splat_bin_cols(&br, b, ty, &c0, &c1);
        n += (uint32_t)(c1 - c0);
    }
    return n;
}
/* bin's sort key of Gaussian i: (depth, index), the float bits of depth > 0 ordering as it */
static inline uint64_t splat_key(const Splat *s, uint32_t i) {
    float z = (float)s->depth;
    uint32_t u;
    memcpy(&u, &z, 4);
    return (uint64_t)u << 32 | i;
}

/* project's output: per Gaussian (capacity ncap), and the backward's per-Gaussian sums */
typedef struct {
    int ncap;
    Splat *splat;               /* [n] */
    int *radius;                /* [n] 0 = culled */
    int *rect;                  /* [n,4] the 3-sigma rect x0,y0,x1,y1 (exclusive), reference tiles (TILE_REF) */
    int *brect;                 /* [n,4] the blend tiles of rect that reach_x/y reach (splat_bin_rect), empty: none */
    uint32_t *bcount;           /* [n] the list entries of each splat (splat_bin_count) */
    uint64_t *dkey;             /* [n] bin's sort key (splat_key) where brect is not empty */
    uint8_t *clamped;           /* [n,3] colour clamped at 0 (gradient blocked) */
    /* [ncap][9] dL/dsplat (x y ca cb cc o r g b) of each Gaussian: blend backward sums each
     * one's records in tile order (the same bits for every thread count), project backward
     * reads it (tests may fill it themselves) */
    real *dsplat;
    /* [dzcap] dL/d(view-space z) of each Gaussian, from a backward with a depth term
     * (dz_on: the last backward had one; project backward then adds it to the mean) */
    real *dz;
    size_t dzcap;
    int dz_on;
} RenderProj;

/* bin's tile lists, its scratch, and the backward's per-entry gradient records */
typedef struct {
    int tw, th, tcap;           /* tiles in x, y */
    uint32_t *tile_start;       /* [tw*th+1] */
    uint32_t *list;             /* [npairs] Gaussian indices, per tile sorted by depth */
    uint64_t *keys;             /* [visible] (depth bits << 32 | index), sorted */
    Splat *psplat;              /* [npairs] the splat of each list entry, gathered in tile order */
    uint32_t *cursor;           /* [threads][tiles] bin: each thread's tile counts, then fill cursors */
    size_t *hist;               /* [threads][256] bin: radix histograms, then [threads][2] share sizes */
    size_t hcap, nvis;          /* nvis: Gaussians listed in some tile */
    /* the backward's gradient records, one per list entry in list order (the blend writes
     * them in sequence); Gaussian i's entries, in tile order, are the entries lpos[r] for
     * r = goff[i] .. goff[i+1]-1, which the per-Gaussian sums read (bin fills both) */
    uint32_t *goff;             /* [n+1] */
    uint32_t *lpos;             /* [npairs] */
    uint8_t *eclip;             /* [npairs] each entry's reference tiles within its splat's rect (splat_ref_cols;
                                 * TILE_REF_K > 1): the blend evaluates only their lanes */
    real *drec;                 /* [npairs][9] dL/dsplat of each entry: x y ca cb cc o r g b (36 bytes a
                                 * Gaussian-tile pair: 10.6 MB for fern's 295k pairs at 100k Gaussians) */
    real *zrec;                 /* [npairs] dL/dz of each entry (a backward with a depth term) */
    size_t npairs, pcap, kcap, ccap, pscap, gocap, lpcap, eccap, drcap, zrcap;
    uint64_t *sort_tmp;         /* scratch for sorting */
    size_t sort_cap;
} RenderBins;

/* what the forward saves for the backward: per pixel (capacity pxcap), per tile, per entry */
typedef struct {
    int w, h;
    size_t pxcap;
    real *T_final;              /* [h*w] */
    uint32_t *n_contrib;        /* [h*w] the pixel took (at most) the entries of its tile list before this
                                 * position: the entry at which T fell below 1e-4, or the list's length */
    uint32_t *tile_kend;        /* [tiles] 1 + the position of the tile's last entry that coloured a pixel (0: none) */
    uint64_t *pvec;             /* [npairs] the lane vectors (bits, as blend's span) in which the entry
                                 * coloured a pixel or stopped one; the backward evaluates only these (0: skips it) */
    real *esig;                 /* [npairs] the forward's weight sum of each list entry, when
                                 * RenderOut.sig is asked for */
    size_t pucap, tkcap, escap;
} RenderSaved;

typedef struct {
    int threads;
    int blend_lanes;            /* 16: the 16-lane AVX-512 blend where the CPU has it (faster, other
                                 * last bits); else the build's own, 8 floats in the portable build
                                 * (render_blend_lanes: the width in use) */
    int bin_rows_min;           /* bin finds the chords' tiles in rects of more tiles than this (init:
                                 * BIN_ROWS_MIN; tests vary it: the lists drop only entries that colour nothing) */
    RenderProj proj;            /* project -> bin, blend; project backward <- blend backward */
    RenderBins bins;            /* bin -> blend, blend backward */
    RenderSaved saved;          /* blend forward -> blend backward */
    uint64_t pairs_blended;     /* statistic: Gaussian-pixel (lane) evaluations in the last forward */
    uint64_t pairs_backward;    /* statistic: lane evaluations in the last backward */
} RenderCtx;

int render_ctx_init(RenderCtx *c, int threads);
/* floats per vector in the blend as c is set (double build: 4) */
int render_blend_lanes(const RenderCtx *c);
/* grows *p (tg_alloc'd, contents dropped) to hold need elements of elem bytes, with room to spare */
int render_grow(void **p, size_t *cap, size_t need, size_t elem);
void render_ctx_free(RenderCtx *c);

/* Outputs of a forward pass: planar images [3,h,w]; depth and alpha optional (NULL). */
typedef struct {
    real *rgb;                  /* [3,h,w] */
    real *depth;                /* [h,w] or NULL: sum of w_i z_i (not normalized) */
    real *alpha;                /* [h,w] or NULL: 1 - T_final */
    real *sig;                  /* [n] or NULL: += each Gaussian's blending weights in this view,
                                 * sum over pixels of alpha_i T_i (its significance, as LightGaussian
                                 * scores it; the weights of a pixel sum to 1 - T_final) */
    real *depth2;               /* [h,w] or NULL (with depth): sum of w_i z_i^2, the depths' second moment */
} RenderOut;

/* A depth term of the loss, for the backward: per pixel [h,w] the gradients dL/dD and
 * dL/dA of the render's depth D = sum_i w_i z_i and alpha A = sum_i w_i (RenderOut's depth
 * and alpha, w_i the blending weights), and where dS is not NULL dL/dS of the second moment
 * S = sum_i w_i z_i^2 (RenderOut's depth2). Their sum dD D + dS S + dA A = sum_i w_i (dD z_i
 * + dS z_i^2 + dA) is the blend of a fourth channel of colour dD z_i + dS z_i^2 + dA with
 * gradient 1 and no background; through z_i it adds w_i (dD + 2 dS z_i) to dL/dz_i. */
typedef struct { const real *dD, *dA, *dS; } DepthTerm;

/* Full forward: project, bin, blend. bg = background colour [3]. */
int render_forward(RenderCtx *c, const GaussIn *g, const Cam *cam, const real bg[3], RenderOut *out);
/* Full backward from dL/drgb [3,h,w] and, where dz is not NULL, a depth term; needs the
 * ctx state of the matching forward (0, or -1 + tg_err when out of memory). */
int render_backward(RenderCtx *c, const GaussIn *g, const Cam *cam, const real bg[3],
                    const real *d_rgb, const DepthTerm *dz, GaussGrad *d);

/* The stages, exposed for tests and benchmarks. */
void project_forward(RenderCtx *c, const GaussIn *g, const Cam *cam);
void project_backward(RenderCtx *c, const GaussIn *g, const Cam *cam, GaussGrad *d);
/* project's two implementations: one Gaussian at a time (render_project.c: the double build
 * and the reference of the other) and eight at a time (render_project_v8.c: the float build
 * on AVX2, which project_forward/backward call there) */
#if !defined(TG_DOUBLE) && defined(__AVX2__)
#define PROJECT_V8 1
void project_forward_v8(RenderCtx *c, const GaussIn *g, const Cam *cam);
void project_backward_v8(RenderCtx *c, const GaussIn *g, const Cam *cam, GaussGrad *d);
#else
#define PROJECT_V8 0
#endif
void project_forward_scalar(RenderCtx *c, const GaussIn *g, const Cam *cam);
void project_backward_scalar(RenderCtx *c, const GaussIn *g, const Cam *cam, GaussGrad *d);
int bin_tiles(RenderCtx *c, int n);
int blend_forward(RenderCtx *c, int n, const real bg[3], RenderOut *out);   /* n: Gaussians (for out->sig) */
int blend_backward(RenderCtx *c, int n, const real bg[3], const real *d_rgb, const DepthTerm *dz);
/* The blend's specification (render_blend_ref.c): scalar, per pixel, over the lists of the
 * last render_forward. Forward: rgb [3,h,w] (with the background), alpha, T_final and
 * n_contrib [h,w], as blend_forward computes them; backward adds each of the n Gaussians'
 * dL/dsplat (x y ca cb cc o r g b) to dsplat [n][9] from the forward's T_final and
 * n_contrib (0, or -1 + tg_err), with dz set also the depth term's dL/dsplat and dL/dz (to
 * dzs [n]), and
 * sets at_cut[i] (NULL: not wanted) for each Gaussian with a pixel whose o exp(power) lies
 * within a relative 1e-5 of the 1/255 cut-off, where another exp may decide the other way. */
void blend_forward_ref(const RenderCtx *c, const real bg[3], real *rgb, real *alpha, real *T_final, uint32_t *n_contrib);
int blend_backward_ref(const RenderCtx *c, int n, const real bg[3], const real *d_rgb, const DepthTerm *dz,
                       const real *T_final, const uint32_t *n_contrib, real *dsplat, real *dzs, uint8_t *at_cut);

/* Small differentiable helpers, each beside its vector-Jacobian product. */
void quat_to_rotmat(const real q[4], real R[9]);                 /* q normalized inside */
void quat_to_rotmat_vjp(const real q[4], const real dR[9], real dq[4]);
void cov3d_forward(const real logscale[3], const real q[4], real S[9]);
void cov3d_vjp(const real logscale[3], const real q[4], const real dS[9], real dlogscale[3], real dq[4]);
/* screen covariance with the EWA Jacobian, tan-fov clamp and +0.3 dilation */
void cov2d_forward(const Cam *cam, const real tview[3], const real S[9], real cov[3]);
void cov2d_vjp(const Cam *cam, const real tview[3], const real S[9], const real dcov[3],
               real dtview[3], real dS[9]);
void conic_forward(const real cov[3], real conic[3]);
void conic_vjp(const real cov[3], const real dconic[3], real dcov[3]);
/* SH colour: returns rgb (+0.5, clamped at 0), sets clamped flags */
void sh_forward(int deg, const real *sh, const real dir_unnorm[3], real rgb[3], uint8_t clamped[3]);
void sh_vjp(int deg, const real *sh, const real dir_unnorm[3], const uint8_t clamped[3],
            const real drgb[3], real *dsh, real ddir[3]);
#endif
