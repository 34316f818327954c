/* gnnprop - appearance propagation with a known answer (appear.h): a plane of Gaussians with
 * a smooth colour ramp; a square patch is marked invisible and its SH colours corrupted.
 * After one refinement the patch's colour error must fall by >= 50% (mode 1, the default),
 * and visible Gaussians must not change; the paper's mode 0 is measured and reported.
 * usage: gnnprop [steps [threads]] */
#include "opts.h"
#include <stdlib.h>
#include <string.h>

#define G 40
static const float C0 = 0.28209479177387814f;

static void true_rgb(int ix, int iy, float rgb[3]) { rgb[0] = 0.1f + 0.8f * ix / (G - 1); rgb[1] = 0.1f + 0.8f * iy / (G - 1); rgb[2] = 0.5f; }
static int in_patch(int ix, int iy) { return ix >= 14 && ix < 26 && iy >= 14 && iy < 26; }

static void make_plane(Gaussians *gs, uint8_t *vis, uint64_t seed) {
    memset(gs, 0, sizeof *gs);
    gs_reserve(gs, G * G);
    gs->n = G * G; gs->sh_max = 3; gs->sh_degree = 3;
    tg_rng r;
    tg_rng_seed(&r, seed);
    for (int iy = 0; iy < G; iy++)
        for (int ix = 0; ix < G; ix++) {
            int i = iy * G + ix;
            float *m = gs->p[P_MEAN] + 3 * i, *s = gs->p[P_SCALE] + 3 * i, *q = gs->p[P_ROT] + 4 * i, *sh = gs->p[P_SH] + SH_STRIDE * i;
            m[0] = ix * 0.025f; m[1] = iy * 0.025f; m[2] = 0;
            s[0] = s[1] = logf(0.012f); s[2] = logf(0.001f);
            q[0] = 1; q[1] = q[2] = q[3] = 0;
            gs->p[P_OPAC][i] = 2.0f;
            memset(sh, 0, sizeof(float) * SH_STRIDE);
            float rgb[3];
            true_rgb(ix, iy, rgb);
            vis[i] = !in_patch(ix, iy);
            for (int c = 0; c < 3; c++) sh[c] = vis[i] ? (rgb[c] - 0.5f) / C0 : (tg_rng_uniform(&r) - 0.5f) * 3.0f / C0;
        }
}

/* mean |colour - ramp| over the patch (inv = 1) or the rest (inv = 0) */
static double colour_err(const Gaussians *gs, int inv) {
    double e = 0;
    int n = 0;
    for (int iy = 0; iy < G; iy++)
        for (int ix = 0; ix < G; ix++) {
            if (in_patch(ix, iy) != inv) continue;
            float rgb[3];
            true_rgb(ix, iy, rgb);
            for (int c = 0; c < 3; c++) e += fabs(C0 * gs->p[P_SH][SH_STRIDE * (iy * G + ix) + c] + 0.5 - rgb[c]);
            n += 3;
        }
    return e / n;
}

int main(int argc, char **argv) {
    /* usage: gnnprop [STEPS [THREADS [BAR]]]: mode 1 must cut the patch error by BAR (0.5) */
    int steps = argc > 1 ? atoi(argv[1]) : 300, threads = argc > 2 ? atoi(argv[2]) : 2, fails = 0;
    double bar = argc > 3 ? atof(argv[3]) : 0.5;
    for (int mode = 1; mode >= 0; mode--) {
        Gaussians gs;
        uint8_t vis[G * G];
        make_plane(&gs, vis, 11);
        float *before = malloc(sizeof(float) * SH_STRIDE * G * G), opac0 = gs.p[P_OPAC][0];
        memcpy(before, gs.p[P_SH], sizeof(float) * SH_STRIDE * G * G);
        TrainOpts o;
        train_opts_default(&o);
        o.gnn.mode = mode; o.gnn.ratio = 1; o.gnn.steps = steps; o.gnn.lr = 3e-3;
        Gnn *gnn = NULL;
        GnnReport rep = {0};
        double e0 = colour_err(&gs, 1), v0 = colour_err(&gs, 0);
        if (gnn_refine_vis(&gs, vis, &gnn, &o.gnn, 5, threads, &rep) < 0) { printf("FAIL gnn_refine: %s\n", tg_errmsg()); return 1; }
        double e1 = colour_err(&gs, 1), v1 = colour_err(&gs, 0), vmax = 0;
        for (int i = 0; i < G * G; i++)
            if (vis[i]) for (int c = 0; c < 3; c++) { double d = fabs(C0 * (gs.p[P_SH][SH_STRIDE * i + c] - before[SH_STRIDE * i + c])); if (d > vmax) vmax = d; }
        double red = 1 - e1 / e0;
        int ok = mode == 1 ? red >= bar && vmax == 0 : 1;
        printf("%s mode %d (%s): patch colour error %.4f -> %.4f (%.0f%% lower), visible colours moved by at most %.2g (mean error %.4f -> %.4f), "
               "loss %.4g -> %.4g, mean survival score %.3f, %d nodes, %d edges, %.2f s\n",
               ok ? "ok  " : "FAIL", mode, mode ? "masked visible inputs" : "the paper's residual losses", e0, e1, 100 * red, vmax, v0, v1,
               rep.loss_first, rep.loss_last, rep.mean_score, rep.nodes, rep.edges, rep.seconds);
        (void)opac0;
        fails += !ok;
        gnn_free(gnn); free(gnn); free(before); gs_free(&gs);
    }
    return fails ? 1 : 0;
}
