/* render_blend_ref.c - the blend as a readable specification: scalar, one pixel at a time,
 * the reference's rules (Kerbl et al., diff-gaussian-rasterization's renderCUDA), over the
 * tile lists bin made. tests/hardcases holds the SIMD blend (render_blend_fwd.c,
 * render_blend_bwd.c) to it. Slow; for tests only.
 *
 * Pixel (x, y) has its centre at (x, y) in screen coordinates (project's convention), and
 * takes its tile's list front to back, the entries whose 3-sigma rect holds its reference tile
 * (TILE_REF, render.h): with dx = sx - x, dy = sy - y (sx, sy the splat's
 * centre), power = -0.5 (ca dx^2 + cc dy^2) - cb dx dy; an entry with power > 0 is skipped;
 * alpha = min(0.99, o exp(power)), skipped when below 1/255; the pixel stops before the
 * entry that would take T under 1e-4; C = sum c alpha T + T_final bg. It computes in double
 * whatever real is, so in the float build it is the exact rule the float blend rounds. */
#include "render.h"
#include <math.h>
#include <stdlib.h>

/* o exp(power) within this relative distance of 1/255 counts as at the cut-off */
#define REF_CUT_EPS 1e-5

/* the falloff and alpha of splat s at pixel (x, y): 0 when the entry is skipped; *cut: the
 * entry sits at the alpha cut-off */
static double ref_alpha(const Splat *s, int x, int y, double *G, double *dx, double *dy, int *cut) {
    *dx = (double)s->x - x; *dy = (double)s->y - y;
    double power = -0.5 * (s->ca * *dx * *dx + s->cc * *dy * *dy) - s->cb * *dx * *dy;
    *cut = 0;
    if (!(power <= 0)) return 0;
    *G = exp(power);
    double a = s->o * *G;
    *cut = fabs(a * 255 - 1) < REF_CUT_EPS;
    a = a < 0.99 ? a : 0.99;
    return a < 1.0 / 255.0 ? 0 : a;
}

/* the reference draws Gaussian i only in the reference tiles of its 3-sigma rect */
static int in_rect(const RenderCtx *c, uint32_t i, int x, int y) { return splat_rect_holds(c->proj.rect + 4 * (size_t)i, x, y); }

void blend_forward_ref(const RenderCtx *c, const real bg[3], real *rgb, real *alpha, real *T_final, uint32_t *n_contrib) {
    int W = c->saved.w, H = c->saved.h;
    size_t np = (size_t)W * H;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            int t = (y / TILE_H) * c->bins.tw + x / TILE_W;
            uint32_t s0 = c->bins.tile_start[t], s1 = c->bins.tile_start[t + 1], k = s0;
            double T = 1, C[3] = {0, 0, 0};
            for (; k < s1; k++) {
                const Splat *s = &c->bins.psplat[k];
                if (!in_rect(c, c->bins.list[k], x, y)) continue;
                int cut;
                double G, dx, dy, a = ref_alpha(s, x, y, &G, &dx, &dy, &cut);
                if (a == 0) continue;
                double Tn = T * (1 - a);
                if (Tn < 1e-4) break;
                C[0] += s->r * a * T; C[1] += s->g * a * T; C[2] += s->b * a * T;
                T = Tn;
            }
            size_t i = (size_t)y * W + x;
            for (int ch = 0; ch < 3; ch++) rgb[ch * np + i] = (real)(C[ch] + T * bg[ch]);
            alpha[i] = (real)(1 - T);
            T_final[i] = (real)T;
            n_contrib[i] = k - s0;
        }
}

int blend_backward_ref(const RenderCtx *c, int n, const real bg[3], const real *d_rgb, const DepthTerm *dz,
                       const real *T_final, const uint32_t *n_contrib, real *dsplat, real *dzs, uint8_t *at_cut) {
    int W = c->saved.w, H = c->saved.h;
    size_t np = (size_t)W * H;
    double *acc = calloc((size_t)n * 10 + 1, sizeof *acc);   /* per Gaussian: dsplat's 9, then dL/dz */
    if (!acc) return tg_err("out of memory");
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            int t = (y / TILE_H) * c->bins.tw + x / TILE_W;
            uint32_t s0 = c->bins.tile_start[t];
            size_t i = (size_t)y * W + x;
            double g[3] = {d_rgb[i], d_rgb[np + i], d_rgb[2 * np + i]};
            /* the depth term: a fourth channel of colour gz z + gs z^2 + ga, gradient 1, no background */
            double gz = dz ? dz->dD[i] : 0, ga = dz ? dz->dA[i] : 0, gs = dz && dz->dS ? dz->dS[i] : 0;
            double T = T_final[i], behind[4] = {0, 0, 0, 0};   /* the colour composited behind the entry */
            double dbg = -T_final[i] * (bg[0] * g[0] + bg[1] * g[1] + bg[2] * g[2]);
            for (int64_t k = (int64_t)n_contrib[i] - 1; k >= 0; k--) {
                const Splat *s = &c->bins.psplat[s0 + k];
                if (!in_rect(c, c->bins.list[s0 + k], x, y)) continue;
                int cut;
                double G, dx, dy, a = ref_alpha(s, x, y, &G, &dx, &dy, &cut);
                if (cut && at_cut) at_cut[c->bins.list[s0 + k]] = 1;
                if (a == 0) continue;
                T /= 1 - a;                                 /* T before this entry */
                const double z = s->depth, col[4] = {s->r, s->g, s->b, gz * z + gs * z * z + ga}, gg[4] = {g[0], g[1], g[2], 1};
                double dal = 0;
                for (int ch = 0; ch < 4; ch++) dal += (col[ch] - behind[ch]) * gg[ch];
                dal = dal * T + dbg / (1 - a);              /* dL/dalpha */
                for (int ch = 0; ch < 4; ch++) behind[ch] += a * (col[ch] - behind[ch]);
                /* alpha = o G: dalpha/do = G; dalpha/dpower = o G; the conic and centre by the chain rule */
                double q = G * dal, *d = acc + 10 * (size_t)c->bins.list[s0 + k];
                d[0] += -s->o * q * (s->ca * dx + s->cb * dy);
                d[1] += -s->o * q * (s->cc * dy + s->cb * dx);
                d[2] += -0.5 * s->o * q * dx * dx;
                d[3] += -s->o * q * dx * dy;
                d[4] += -0.5 * s->o * q * dy * dy;
                d[5] += q;
                for (int ch = 0; ch < 3; ch++) d[6 + ch] += a * T * g[ch];
                d[9] += a * T * (gz + 2 * gs * z);
            }
        }
    for (size_t j = 0; j < (size_t)n; j++) {
        for (int f = 0; f < 9; f++) dsplat[9 * j + f] += (real)acc[10 * j + f];
        if (dzs) dzs[j] += (real)acc[10 * j + 9];
    }
    free(acc);
    return 0;
}
