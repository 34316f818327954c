/* bench_topo - time of one topology cycle (graph build, components, hole detection,
 * repair) on a synthetic surface of N Gaussians: a gently curved sheet seen by two cameras
 * (504x378, like fern at 1/8), with a disc-shaped hole and N/5000 floater clusters of 20.
 * The sheet's extent is fixed; its density grows with N. Prints one JSON line (seconds per
 * phase, medians over the repeats; peak RSS). Not a test: `make bench` runs it. */
#include "opts.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

static int cmp_d(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
static double median(double *v, int n) { qsort(v, n, sizeof *v, cmp_d); return v[n / 2]; }

static void make(Gaussians *gs, int N) {
    memset(gs, 0, sizeof *gs);
    gs_reserve(gs, N + 64);
    double W = 8, H = 6, sp = sqrt(W * H / N);
    int nx = (int)(W / sp), ny = (int)(H / sp), nfl = N / 5000;
    tg_rng r;
    tg_rng_seed(&r, 11);
    int i = 0;
    for (int a = 0; a < nx && i < N - 20 * nfl; a++)
        for (int b = 0; b < ny && i < N - 20 * nfl; b++) {
            double x = -W / 2 + (a + 0.5) * sp, y = -H / 2 + (b + 0.5) * sp;
            if ((x - 0.5) * (x - 0.5) + y * y < 0.25) continue;          /* the hole */
            float *m = gs->p[P_MEAN] + 3 * i;
            m[0] = (float)x; m[1] = (float)y; m[2] = (float)(5 + 0.2 * sin(x) * cos(y));
            for (int k = 0; k < 3; k++) gs->p[P_SCALE][3 * i + k] = (float)log(k == 2 ? 0.1 * sp : 0.8 * sp);
            i++;
        }
    for (int c = 0; c < nfl; c++) {
        double cx = tg_rng_uniform(&r) * 6 - 3, cy = tg_rng_uniform(&r) * 4 - 2;
        for (int a = 0; a < 20 && i < N; a++, i++) {
            float *m = gs->p[P_MEAN] + 3 * i;
            m[0] = (float)(cx + 0.01 * tg_rng_normal(&r)); m[1] = (float)(cy + 0.01 * tg_rng_normal(&r)); m[2] = 3.5f;
            for (int k = 0; k < 3; k++) gs->p[P_SCALE][3 * i + k] = (float)log(0.005);
        }
    }
    gs->n = i;
    for (int j = 0; j < gs->n; j++) {
        gs->p[P_ROT][4 * j] = 1;
        gs->p[P_OPAC][j] = 2.9f;
        for (int c = 0; c < 3; c++) gs->p[P_SH][(size_t)SH_STRIDE * j + c] = 0.4f + 0.1f * c;
    }
}

int main(int argc, char **argv) {
    if (argc < 4) { fprintf(stderr, "usage: bench_topo N THREADS REPEATS\n"); return 2; }
    int N = atoi(argv[1]), threads = atoi(argv[2]), reps = atoi(argv[3]);
    Scene s = {0};
    s.n_images = 2;
    s.img = calloc(2, sizeof(SceneImage));
    for (int v = 0; v < 2; v++) {
        SceneImage *im = &s.img[v];
        snprintf(im->name, sizeof im->name, "v%d.png", v);
        im->w = 504; im->h = 378; im->fx = im->fy = 400; im->cx = 252; im->cy = 189;
        im->R[0] = im->R[4] = im->R[8] = 1;
        im->t[0] = v ? -0.2 : 0.2;
        im->split = SPLIT_TRAIN;
    }
    TrainOpts o;
    train_opts_default(&o);
    double tg[16], tc[16], th[16], tr[16], tt[16];
    TopoReport rep = {0};
    if (reps > 16) reps = 16;
    int n = 0;
    for (int k = 0; k < reps; k++) {
        Gaussians gs;
        make(&gs, N);
        n = gs.n;
        double t0 = tg_now();
        if (topo_cycle(&gs, &s, &o.topo, 1, threads, &rep) < 0) { fprintf(stderr, "bench_topo: %s\n", tg_errmsg()); return 1; }
        tt[k] = tg_now() - t0;
        tg[k] = rep.t_graph; tc[k] = rep.t_components; th[k] = rep.t_holes; tr[k] = rep.t_repair;
        gs_free(&gs);
    }
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    printf("{\"n\": %d, \"threads\": %d, \"repeats\": %d, \"s_graph\": %.4f, \"s_components\": %.4f, \"s_holes\": %.4f, "
           "\"s_repair\": %.4f, \"s_total\": %.4f, \"pruned_gaussians\": %d, \"hole_pixels\": %d, \"boundary_gaussians\": %d, "
           "\"bridges\": %d, \"fills\": %d, \"peak_rss_mb\": %.1f}\n",
           n, threads, reps, median(tg, reps), median(tc, reps), median(th, reps), median(tr, reps), median(tt, reps),
           rep.pruned_gaussians, rep.hole_pixels, rep.boundary_gaussians, rep.bridges, rep.fills, ru.ru_maxrss / 1024.0);
    free(s.img);
    return 0;
}
