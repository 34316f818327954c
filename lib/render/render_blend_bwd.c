/* render_blend_bwd.c - the blend backward: back to front per tile, a gradient record per
 * list entry, each Gaussian's records summed in tile order (render_blend.h). */
#include "render_blend.h"

/* ---- blend backward: a gradient record per list entry, then each Gaussian's summed */
#ifndef BWD_PREFETCH
#define BWD_PREFETCH 4
#endif
#ifndef RED_PREFETCH
#define RED_PREFETCH 8
#endif

/* one tile of the backward: each entry that coloured a pixel writes its record (drec, and
 * with a depth term its dL/dz to zrec, at the entry's list position); has_bg and has_z (0;
 * 1: a depth term; 2: one with dL/dS) are constants at each call (a black background, the
 * training default, adds nothing to dL/dalpha; the depth term is a fourth channel, render.h's
 * DepthTerm) */
static inline __attribute__((always_inline)) uint64_t blend_tile_bwd(RenderCtx *c, int t, const real bg[3], const real *d_rgb,
                                                                      const DepthTerm *dz, const int has_bg, const int has_z) {
    int W = c->saved.w, H = c->saved.h, ntiles = c->bins.tw * c->bins.th;
    uint64_t bpairs = 0;
    int ox = (t % c->bins.tw) * TILE_W, oy = (t / c->bins.tw) * TILE_H;
    if (t + 1 < ntiles) {   /* the next tile's pixel rows (this thread's next tile, mostly) */
        int nx = ((t + 1) % c->bins.tw) * TILE_W, ny = ((t + 1) / c->bins.tw) * TILE_H;
        for (int r = 0; r < TILE_H && ny + r < H; r++) {
            size_t i = (size_t)(ny + r) * W + nx;
            __builtin_prefetch(c->saved.T_final + i, 0, 3); __builtin_prefetch(c->saved.n_contrib + i, 0, 3);
            __builtin_prefetch(d_rgb + i, 0, 3); __builtin_prefetch(d_rgb + (size_t)W * H + i, 0, 3);
            __builtin_prefetch(d_rgb + 2 * (size_t)W * H + i, 0, 3);
        }
    }
    /* n0..n2: the colour behind the next contributor to meet (back to front),
     * n_next = a c + (1 - a) n after each contributor (alpha a, colour c) */
    vf T[NVT], Tf[NVT], n0v[NVT], n1v[NVT], n2v[NVT];
    vf g0[NVT], g1[NVT], g2[NVT], bgTf[NVT], last[NVT], px[NBX];
    vf gz[NVT], ga[NVT], gs[NVT], n3v[NVT];   /* the depth term's dL/dD, dL/dA, dL/dS, and its channel behind */
    const int full = ox + TILE_W <= W && oy + TILE_H <= H;
    for (int v = 0; v < NVT; v++) {
        if (full) {   /* whole rows of a block's lanes: vector loads (the lane by lane path stalls on them) */
            size_t i = (size_t)(oy + PIX_Y(v, 0)) * W + ox + PIX_X(v, 0);
            real lr[VW];
            T[v] = Tf[v] = vload_block(c->saved.T_final, i, W);
            g0[v] = vload_block(d_rgb, i, W);
            g1[v] = vload_block(d_rgb + (size_t)W * H, i, W);
            g2[v] = vload_block(d_rgb + 2 * (size_t)W * H, i, W);
            if (has_z) { gz[v] = vload_block(dz->dD, i, W); ga[v] = vload_block(dz->dA, i, W); }
            if (has_z == 2) gs[v] = vload_block(dz->dS, i, W);
            for (int l = 0; l < VW; l++) {
                uint32_t nc = c->saved.n_contrib[i + LANE_OFF(l, W)];
                lr[l] = (real)nc;
            }
            memcpy(&last[v], lr, sizeof(vf));
        } else
        for (int l = 0; l < VW; l++) {
            int x = ox + PIX_X(v, l), y = oy + PIX_Y(v, l), in = x < W && y < H;
            size_t i = in ? (size_t)y * W + x : 0;
            T[v][l] = Tf[v][l] = in ? c->saved.T_final[i] : 1;
            last[v][l] = in ? (real)c->saved.n_contrib[i] : 0;
            g0[v][l] = in ? d_rgb[i] : 0;
            g1[v][l] = in ? d_rgb[(size_t)W * H + i] : 0;
            g2[v][l] = in ? d_rgb[2 * (size_t)W * H + i] : 0;
            if (has_z) { gz[v][l] = in ? dz->dD[i] : 0; ga[v][l] = in ? dz->dA[i] : 0; }
            if (has_z == 2) gs[v][l] = in ? dz->dS[i] : 0;
        }
        if (has_bg) bgTf[v] = -Tf[v] * (bg[0] * g0[v] + bg[1] * g1[v] + bg[2] * g2[v]);   /* dL/dalpha's background term / (1 - alpha) */
        n0v[v] = n1v[v] = n2v[v] = (vf){0};
        if (has_z) n3v[v] = (vf){0};
    }
    for (int v = 0; v < NBX; v++)
        for (int l = 0; l < VW; l++) px[v][l] = (real)(ox + v * BW + l % BW);
    uint32_t s0 = c->bins.tile_start[t];
    {   /* the entries after the last that coloured a pixel: zero records (so are those
         * that coloured none, below) */
        uint32_t ke = c->saved.tile_kend[t], n1 = c->bins.tile_start[t + 1] - s0;
        memset(c->bins.drec + 9 * (size_t)(s0 + ke), 0, 9 * (size_t)(n1 - ke) * sizeof(real));
        if (has_z) memset(c->bins.zrec + s0 + ke, 0, (size_t)(n1 - ke) * sizeof(real));
    }
    for (int64_t k = (int64_t)c->saved.tile_kend[t] - 1; k >= 0; k--) {
        /* the splats are read back to front: fetch a few entries ahead */
        if (k >= BWD_PREFETCH) __builtin_prefetch(&c->bins.psplat[s0 + k - BWD_PREFETCH], 0, 3);
        /* only the lane vectors where the entry coloured a pixel in the forward have
         * gradients (the lanes the backward takes, kf < last and the alpha test, are
         * those the forward composited): the others are skipped, exactly */
        uint64_t span = c->saved.pvec[s0 + k];
        if (!span) {   /* zero records */
            memset(c->bins.drec + 9 * (size_t)(s0 + k), 0, 9 * sizeof(real));
            if (has_z) c->bins.zrec[s0 + k] = 0;
            continue;
        }
        const Splat *s = &c->bins.psplat[s0 + k];
        const real gx = s->x, A = s->ca, B = s->cb, Cc = s->cc, o = s->o;
        const real cr = s->r, cg = s->g, cb = s->b, kf = (real)k, z = s->depth;
        /* with q = G dL/dalpha per lane: acc = sums of q dx, q dy, q dx^2, q dx dy,
         * q dy^2, q, and w g_c; the conic/position terms are assembled from them below */
        vf acc[9];
        bpairs += (uint64_t)__builtin_popcountll(span) * VW;
        {
            /* two passes, as in the forward: the falloff and alpha of every vector (no
             * dependence on the pixel state), then 1/(1 - alpha) and the state updates */
            vf Gv[NVT], alv[NVT];
            real b1r[TILE_H], c0r[TILE_H], dyr[TILE_H];         /* dyr: the sums' pass takes dy per row */
            splat_rows(s, oy, b1r, c0r, dyr);
            for (uint64_t sp = span; sp; sp &= sp - 1) {
                int p = __builtin_ctzll(sp);
                vf dx = gx - px[p / NBY];
                vf power = splat_power(dx, A, ROWC(b1r, p % NBY), ROWC(c0r, p % NBY));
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
                vf e3 = {0};
                if (has_z == 1) e3 = (z * gz[p] + ga[p]) - n3v[p];   /* the depth term's channel: gradient 1 */
                if (has_z == 2) e3 = (z * (gz[p] + z * gs[p]) + ga[p]) - n3v[p];
                vf dal = (has_z ? e0 * g0[p] + e1 * g1[p] + e2 * g2[p] + e3 : e0 * g0[p] + e1 * g1[p] + e2 * g2[p]) * Tn;
                if (has_bg) dal += iom * bgTf[p];   /* a black background adds 0 */
                dal = vand(ok, dal);                       /* no gradient there, and the updates below add 0 */
                vf w = alk * Tn;
                alv[p] = G * dal;
                Gv[p] = w;
                n0v[p] += alk * e0;
                n1v[p] += alk * e1;
                n2v[p] += alk * e2;
                if (has_z) n3v[p] += alk * e3;
                T[p] = vsel(ok, Tn, T[p]);
            }
            /* the sums in a third pass, apart from the state updates (in named
             * locals, which stay in registers; an indexed array of them was kept in
             * memory, at the same measured speed). The vectors of a column block have the
             * same dx lane by lane, and those of a row block the same dy (one value for a
             * row vector, four rows for a 4 x 4 block): per column block, per lane, the sums
             * of q, q dy and q dy^2 over its vectors; the moments in dx are taken from them
             * once per column block. */
            vf a0 = {0}, a1 = {0}, a2 = {0}, a3 = {0}, a4 = {0}, a5 = {0}, a6 = {0}, a7 = {0}, a8 = {0}, a9 = {0};
            for (int qb = 0; qb < NBX; qb++) {
                uint64_t sb = span >> (qb * NBY) & ((1ull << NBY) - 1);
                if (!sb) continue;
                vf s0 = {0}, s1 = {0}, s2 = {0};
                for (; sb; sb &= sb - 1) {
                    int r = __builtin_ctzll(sb), p = qb * NBY + r;
                    rowc dy = ROWC(dyr, r);
                    vf w = Gv[p], q = alv[p], qdy = q * dy;
                    s0 += q;
                    s1 += qdy;
                    s2 += qdy * dy;
                    a6 += w * g0[p];
                    a7 += w * g1[p];
                    a8 += w * g2[p];
                    if (has_z == 1) a9 += w * gz[p];
                    if (has_z == 2) a9 += w * (gz[p] + 2 * z * gs[p]);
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
            if (has_z) c->bins.zrec[s0 + k] = hsum(a9);
        }
        /* dalpha/dx = o G (-A dx - B dy), dalpha/dA = -0.5 o G dx^2, ..., dalpha/do = G */
        real sm[8] = {0}, *d = c->bins.drec + 9 * (size_t)(s0 + k);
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
 * thread count and schedule. Each tile writes every record of its list: entries that
 * coloured nothing get zeros (written there in list order, not cleared beforehand). */
int BLEND_API(blend_backward)(RenderCtx *c, int n, const real bg[3], const real *d_rgb, const DepthTerm *dz) {
    int ntiles = c->bins.tw * c->bins.th, nth = c->threads;
    uint64_t bpairs = 0;
    const int has_bg = bg[0] != 0 || bg[1] != 0 || bg[2] != 0;
    c->proj.dz_on = 0;
    if (dz) {   /* the depth term's records and sums */
        if (render_grow((void **)&c->bins.zrec, &c->bins.zrcap, c->bins.npairs + 1, sizeof(real)) < 0 ||
            render_grow((void **)&c->proj.dz, &c->proj.dzcap, (size_t)n + 1, sizeof(real)) < 0) return -1;
    }
#pragma omp parallel num_threads(nth) reduction(+ : bpairs)
    {
#pragma omp for schedule(dynamic, 1)
        for (int t = 0; t < ntiles; t++)
            bpairs += dz && dz->dS ? (has_bg ? blend_tile_bwd(c, t, bg, d_rgb, dz, 1, 2) : blend_tile_bwd(c, t, bg, d_rgb, dz, 0, 2))
                    : dz ? (has_bg ? blend_tile_bwd(c, t, bg, d_rgb, dz, 1, 1) : blend_tile_bwd(c, t, bg, d_rgb, dz, 0, 1))
                         : has_bg ? blend_tile_bwd(c, t, bg, d_rgb, dz, 1, 0) : blend_tile_bwd(c, t, bg, d_rgb, dz, 0, 0);
        /* fields 0-7 in one 8-lane vector, field 8 alone. The records are read scattered
         * (through lpos, fetched a few ahead), where the blend would write them scattered
         * otherwise: results/bench measured the blend's scattered writes at 12-15% of it. */
        typedef real v8r __attribute__((vector_size(8 * sizeof(real))));
        const real *drec = c->bins.drec;
        const uint32_t *goff = c->bins.goff, *lpos = c->bins.lpos;
#pragma omp for schedule(static)
        for (int i = 0; i < n; i++) {
            v8r a = {0};
            real a8 = 0;
            for (uint32_t r = goff[i], e = goff[i + 1]; r < e; r++) {
                if (r + RED_PREFETCH < e) {
                    const real *f = drec + 9 * (size_t)lpos[r + RED_PREFETCH];
                    __builtin_prefetch(f, 0, 0); __builtin_prefetch(f + 8, 0, 0);
                }
                const real *rec = drec + 9 * (size_t)lpos[r];
                v8r v;
                memcpy(&v, rec, sizeof v);
                a += v;
                a8 += rec[8];
            }
            memcpy(c->proj.dsplat + 9 * (size_t)i, &a, sizeof a);
            c->proj.dsplat[9 * (size_t)i + 8] = a8;
            if (dz) {
                real az = 0;
                for (uint32_t r = goff[i]; r < goff[i + 1]; r++) az += c->bins.zrec[lpos[r]];
                c->proj.dz[i] = az;
            }
        }
    }
    c->pairs_backward = bpairs;
    c->proj.dz_on = dz != NULL;
    return 0;
}
