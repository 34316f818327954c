/* render_blend_fwd.c - the blend forward: front-to-back compositing per tile (render_blend.h). */
#include "render_blend.h"

#ifndef SPAN_CHUNK
#define SPAN_CHUNK 32   /* entries whose spans are computed ahead of their compositing */
#endif

/* ---- blend forward: one tile; want_depth (0; 1: D; 2: D and the second moment S) and
 * want_sig are constants at each call (training renders neither, which saves an accumulator
 * per lane vector and a sum per entry) */
static inline __attribute__((always_inline)) uint64_t blend_tile(RenderCtx *c, int t, const real bg[3], RenderOut *out, const int want_depth,
                                                                  const int want_sig) {
    int W = c->saved.w, H = c->saved.h;
    uint64_t pairs = 0;
    {
        int ox = (t % c->bins.tw) * TILE_W, oy = (t / c->bins.tw) * TILE_H;
        vf T[NVT], C0[NVT], C1[NVT], C2[NVT], D[NVT], S[NVT], last[NVT], px[NBX];
        uint32_t s0 = c->bins.tile_start[t], s1 = c->bins.tile_start[t + 1], kend = 0;
        vi act[NVT];
        int nact = 0;
        uint64_t live = 0;   /* bit v: a lane of vector v still composites */
        for (int v = 0; v < NVT; v++) {
            for (int l = 0; l < VW; l++) {
                int x = ox + PIX_X(v, l), y = oy + PIX_Y(v, l), in = x < W && y < H;
                act[v][l] = in ? -1 : 0;
                nact += in;
                live |= (uint64_t)in << v;
            }
            T[v] = (vf){0} + 1; C0[v] = C1[v] = C2[v] = D[v] = S[v] = (vf){0};
            last[v] = (vf){0} + (real)(s1 - s0);
        }
        for (int v = 0; v < NBX; v++)
            for (int l = 0; l < VW; l++) px[v][l] = (real)(ox + v * BW + l % BW);
        memset(c->saved.pvec + s0, 0, (s1 - s0) * sizeof *c->saved.pvec);
        uint64_t spans[SPAN_CHUNK];
        for (uint32_t k = s0; k < s1 && nact > 0; k++) {
            if ((k - s0) % SPAN_CHUNK == 0) {
                /* the spans of the next entries first, in a loop without data-dependent
                 * branches: the compositing's loops branch on them, and a mispredicted
                 * branch then waits for a value already computed, not for the chords */
                uint32_t m = s1 - k < SPAN_CHUNK ? s1 - k : SPAN_CHUNK;
                for (uint32_t j = 0; j < m; j++) spans[j] = splat_span(&c->bins.psplat[k + j], ox, oy);
                if (TILE_REF_K > 1)   /* the lanes within the splat's 3-sigma rect */
                    for (uint32_t j = 0; j < m; j++) spans[j] &= span_ref_cols(c->bins.eclip[k + j]);
            }
            if (k + 8 < s1) __builtin_prefetch(&c->bins.psplat[k + 8], 0, 3);   /* the record's first load stalled */
            const Splat *s = &c->bins.psplat[k];
            /* vectors whose lanes have all stopped (or are outside the image) are left
             * out: their alpha would be masked to 0, which composites nothing */
            uint64_t span = spans[(k - s0) % SPAN_CHUNK] & live;
            if (!span) continue;
            real b1r[TILE_H], c0r[TILE_H];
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
                    vf dx = gx - px[p / NBY];
                    vf power = splat_power(dx, A, ROWC(b1r, p % NBY), ROWC(c0r, p % NBY));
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
                    if (want_depth == 2) S[p] += w * z * z;
                    if (want_sig) wsum += w;
                    T[p] = vsel(f, T[p], tT);
                    if (vany(f)) {   /* once per pixel: it stops at entry kk */
                        last[p] = vsel(f, (vf){0} + kk, last[p]);
                        act[p] &= ~f;
                        nact -= __builtin_popcountll(vmask(f));
                        if (!vmask(act[p])) live &= ~(1ull << p);
                    }
                }
                if (want_sig) c->saved.esig[k] = hsum(wsum);
            }
            c->saved.pvec[k] = used;
            kend = used ? k - s0 + 1 : kend;
        }
        c->saved.tile_kend[t] = kend;
        const int full = ox + TILE_W <= W && oy + TILE_H <= H;
        for (int v = 0; v < NVT && full; v++) {   /* whole rows of a block's lanes: vector stores */
            size_t i = (size_t)(oy + PIX_Y(v, 0)) * W + ox + PIX_X(v, 0);
            vf r0 = C0[v] + T[v] * bg[0], r1 = C1[v] + T[v] * bg[1], r2 = C2[v] + T[v] * bg[2];
            vstore_block(c->saved.T_final, i, W, T[v]);
            vstore_block(out->rgb, i, W, r0);
            vstore_block(out->rgb + (size_t)W * H, i, W, r1);
            vstore_block(out->rgb + 2 * (size_t)W * H, i, W, r2);
            for (int l = 0; l < VW; l++) c->saved.n_contrib[i + LANE_OFF(l, W)] = (uint32_t)last[v][l];
            if (want_depth) vstore_block(out->depth, i, W, D[v]);
            if (want_depth == 2) vstore_block(out->depth2, i, W, S[v]);
            if (out->alpha) vstore_block(out->alpha, i, W, 1 - T[v]);
        }
        for (int v = 0; v < NVT && !full; v++)
        for (int l = 0; l < VW; l++) {
            int x = ox + PIX_X(v, l), y = oy + PIX_Y(v, l);
            if (x >= W || y >= H) continue;
            size_t i = (size_t)y * W + x;
            real Tp = T[v][l];
            c->saved.T_final[i] = Tp;
            c->saved.n_contrib[i] = (uint32_t)last[v][l];
            out->rgb[i] = C0[v][l] + Tp * bg[0];
            out->rgb[(size_t)W * H + i] = C1[v][l] + Tp * bg[1];
            out->rgb[2 * (size_t)W * H + i] = C2[v][l] + Tp * bg[2];
            if (want_depth) out->depth[i] = D[v][l];
            if (want_depth == 2) out->depth2[i] = S[v][l];
            if (out->alpha) out->alpha[i] = 1 - Tp;
        }
    }
    return pairs;
}
int BLEND_API(blend_forward)(RenderCtx *c, int n, const real bg[3], RenderOut *out) {
    int ntiles = c->bins.tw * c->bins.th;
    uint64_t pairs = 0;
    if (out->sig) {   /* entries that colour nothing keep zero weight */
        if (render_grow((void **)&c->saved.esig, &c->saved.escap, c->bins.npairs + 1, sizeof(real)) < 0) return -1;
        memset(c->saved.esig, 0, c->bins.npairs * sizeof(real));
    }
#pragma omp parallel for schedule(dynamic, 1) num_threads(c->threads) reduction(+ : pairs)
    for (int t = 0; t < ntiles; t++)
        pairs += out->sig ? blend_tile(c, t, bg, out, out->depth ? 1 + (out->depth2 != NULL) : 0, 1)
               : out->depth && out->depth2 ? blend_tile(c, t, bg, out, 2, 0)
               : out->depth ? blend_tile(c, t, bg, out, 1, 0) : blend_tile(c, t, bg, out, 0, 0);
    c->pairs_blended = pairs;
    if (out->sig) {   /* each Gaussian's entries summed in tile order: the same bits at any thread count */
        const real *e = c->saved.esig;
        const uint32_t *goff = c->bins.goff, *lpos = c->bins.lpos;
#pragma omp parallel for schedule(static) num_threads(c->threads)
        for (int i = 0; i < n; i++) {
            real a = 0;
            for (uint32_t r = goff[i]; r < goff[i + 1]; r++) a += e[lpos[r]];
            out->sig[i] += a;
        }
    }
    return 0;
}
