/* topocheck - the Gaussian graph and the topology cycle (lib/priors/graph.c, lib/priors/topo.c) on
 * synthetic scenes with known answers:
 *   floater     a plane + a detached 20-Gaussian cluster: the cluster is pruned, the plane kept
 *   bridge      two coplanar patches with a gap seen by the cameras: B bridge Gaussians on
 *               the closest cross-patch pair's segment, at t = b / (B + 1)
 *   fill        a tilted plane with a circular hole: fills land inside the hole, normals
 *               within 5 degrees of the plane's
 *   protect     a protected transparent Gaussian survives opacity pruning until its grace ends
 *   degenerate  collinear points, duplicate centres, zero scales, N < k, zero quaternions:
 *               defined results, nothing non-finite
 *   eigen       the 3x3 symmetric eigen-solver on random and rank-deficient matrices
 * Prints "ok"/"FAIL" lines; exit 1 on a failure. */
#include "graph.h"
#include "opts.h"
#include "import.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fails = 0;
#define CHECK(cond, ...) do { if (cond) { printf("ok   "); } else { printf("FAIL "); fails++; } printf(__VA_ARGS__); printf("\n"); } while (0)

static void add_g(Gaussians *gs, const double x[3], double s_in, double s_n, const float q[4], double opac) {
    if (gs->n == gs->cap) gs_reserve(gs, gs->cap ? 2 * gs->cap : 1024);
    int i = gs->n++;
    for (int k = 0; k < 3; k++) gs->p[P_MEAN][3 * i + k] = (float)x[k];
    gs->p[P_SCALE][3 * i] = gs->p[P_SCALE][3 * i + 1] = (float)log(s_in);
    gs->p[P_SCALE][3 * i + 2] = (float)log(s_n);
    memcpy(gs->p[P_ROT] + 4 * i, q, 16);
    gs->p[P_OPAC][i] = (float)log(opac / (1 - opac));
    memset(gs->p[P_SH] + (size_t)SH_STRIDE * i, 0, SH_STRIDE * sizeof(float));
    for (int c = 0; c < 3; c++) gs->p[P_SH][(size_t)SH_STRIDE * i + c] = 0.5f + 0.3f * c;
    gs->protect_until[i] = 0;
}

static Scene two_cams(void) {
    Scene s = {0};
    s.n_images = 2;
    s.img = calloc(2, sizeof(SceneImage));
    for (int v = 0; v < 2; v++) {
        SceneImage *im = &s.img[v];
        snprintf(im->name, sizeof im->name, "v%d.png", v);
        im->w = 160; im->h = 120; im->fx = im->fy = 150; im->cx = 80; im->cy = 60;
        im->R[0] = im->R[4] = im->R[8] = 1;
        im->t[0] = v ? -0.1 : 0.1;
        im->split = SPLIT_TRAIN;
    }
    return s;
}

static TrainOpts opts(void) { TrainOpts o; train_opts_default(&o); return o; }
static const float QI[4] = {1, 0, 0, 0};

static int all_finite(const Gaussians *gs) {
    for (int g = 0; g < P_GROUPS; g++)
        for (size_t i = 0; i < (size_t)gs->n * gs_dim[g]; i++) if (!isfinite(gs->p[g][i])) return 0;
    return 1;
}

static void test_floater(void) {
    Gaussians gs = {0};
    gs.sh_max = 0;
    for (int a = 0; a < 40; a++)
        for (int b = 0; b < 40; b++) add_g(&gs, (double[3]){-1 + a * 0.05, -1 + b * 0.05, 5}, 0.04, 0.004, QI, 0.9);
    for (int a = 0; a < 20; a++) add_g(&gs, (double[3]){0.3 + 0.01 * (a % 5), 0.2 + 0.01 * (a / 5), 3}, 0.01, 0.01, QI, 0.9);
    Scene s = two_cams();
    TrainOpts o = opts();
    o.topo.cams = 0;                /* pruning only */
    float before[1600 * 3];
    memcpy(before, gs.p[P_MEAN], sizeof before);
    TopoReport r;
    int rc = topo_cycle(&gs, &s, &o.topo, 100, 2, &r);
    CHECK(rc == 0 && r.components == 2 && r.pruned_components == 1 && r.pruned_gaussians == 20 && gs.n == 1600 &&
          !memcmp(before, gs.p[P_MEAN], sizeof before),
          "floater: %d components, %d pruned (%d Gaussians); the 1600 plane Gaussians kept unchanged", r.components,
          r.pruned_components, r.pruned_gaussians);
    gs_free(&gs); scene_free(&s);
}

static void test_bridge(void) {
    Gaussians gs = {0};
    gs.sh_max = 0;
    for (int side = 0; side < 2; side++)
        for (int a = 0; a < 28; a++)
            for (int b = 0; b < 41; b++) {
                double x = side ? 0.15 + a * 0.05 : -0.15 - a * 0.05;
                add_g(&gs, (double[3]){x, -1 + b * 0.05, 5}, 0.04, 0.004, QI, 0.95);
            }
    int n0 = gs.n;
    float *X0 = malloc(sizeof(float) * 3 * n0);
    memcpy(X0, gs.p[P_MEAN], sizeof(float) * 3 * n0);
    Scene s = two_cams();
    TrainOpts o = opts();
    TopoReport r;
    int rc = topo_cycle(&gs, &s, &o.topo, 100, 2, &r);
    int nb = gs.n - n0, ok = rc == 0 && r.bridges == o.topo.bridge_n && nb == o.topo.bridge_n;
    /* the closest cross-patch pair overall is 0.3 apart (x = -0.15 and 0.15, same y) */
    double worst = 0;
    if (ok) {
        const float *A = NULL, *B = NULL;
        /* the bridge endpoints: the existing Gaussians at t = 0 and t = 1 of the new points' line */
        const float *p1 = gs.p[P_MEAN] + 3 * (size_t)n0, *pB = gs.p[P_MEAN] + 3 * (size_t)(gs.n - 1);
        double step[3], Bn = o.topo.bridge_n;
        for (int k = 0; k < 3; k++) step[k] = (pB[k] - p1[k]) / (Bn - 1);
        double a[3], b[3];
        for (int k = 0; k < 3; k++) { a[k] = p1[k] - step[k]; b[k] = pB[k] + step[k]; }
        for (int i = 0; i < n0; i++) {
            const float *x = X0 + 3 * i;
            if (fabs(x[0] - a[0]) + fabs(x[1] - a[1]) + fabs(x[2] - a[2]) < 1e-5) A = x;
            if (fabs(x[0] - b[0]) + fabs(x[1] - b[1]) + fabs(x[2] - b[2]) < 1e-5) B = x;
        }
        double d = A && B ? sqrt((A[0] - B[0]) * (A[0] - B[0]) + (A[1] - B[1]) * (A[1] - B[1]) + (A[2] - B[2]) * (A[2] - B[2])) : 0;
        ok = A && B && (A[0] < 0) != (B[0] < 0) && fabs(d - 0.3) < 1e-5;
        for (int j = 0; j < nb && ok; j++) {
            const float *p = gs.p[P_MEAN] + 3 * (size_t)(n0 + j);
            double t = (j + 1.0) / (Bn + 1);
            for (int k = 0; k < 3; k++) worst = fmax(worst, fabs(p[k] - ((1 - t) * A[k] + t * B[k])));
        }
        ok = ok && worst < 1e-5;
        for (int j = 0; j < nb; j++) ok = ok && gs.protect_until[n0 + j] == 100 + o.topo.grace;
    }
    CHECK(ok, "bridge: %d components on the boundary, %d bridge Gaussians on the 0.3-long closest cross-patch segment at "
          "t = b/(B+1) (worst offset %.1e), protected until %d", r.boundary_components, nb, worst, 100 + o.topo.grace);
    free(X0); gs_free(&gs); scene_free(&s);
}

static void test_fill(void) {
    Gaussians gs = {0};
    gs.sh_max = 0;
    double nrm[3] = {0.2, 0.1, 1}, l = sqrt(0.05 + 1);
    for (int k = 0; k < 3; k++) nrm[k] /= l;
    /* plane through (0,0,5) with normal nrm, in-plane axes u, v; a hole of radius 0.6 */
    double u[3] = {nrm[2], 0, -nrm[0]}, lu = sqrt(u[0] * u[0] + u[2] * u[2]);
    for (int k = 0; k < 3; k++) u[k] /= lu;
    double v[3] = {nrm[1] * u[2] - nrm[2] * u[1], nrm[2] * u[0] - nrm[0] * u[2], nrm[0] * u[1] - nrm[1] * u[0]};
    double R[9] = {u[0], v[0], nrm[0], u[1], v[1], nrm[1], u[2], v[2], nrm[2]}, qd[4];
    R_to_quat(R, qd);
    float q[4] = {(float)qd[0], (float)qd[1], (float)qd[2], (float)qd[3]};
    for (int a = -80; a <= 80; a++)
        for (int b = -60; b <= 60; b++) {
            double s = a * 0.04, t = b * 0.04;
            if (s * s + t * t < 0.36) continue;
            double x[3];
            for (int k = 0; k < 3; k++) x[k] = (k == 2 ? 5 : 0) + s * u[k] + t * v[k];
            add_g(&gs, x, 0.035, 0.0035, q, 0.95);
        }
    int n0 = gs.n;
    Scene s = two_cams();
    TrainOpts o = opts();
    TopoReport r;
    int rc = topo_cycle(&gs, &s, &o.topo, 100, 2, &r);
    int nf = gs.n - n0, inside = 0;
    double worst_deg = 0;
    for (int j = 0; j < nf; j++) {
        const float *p = gs.p[P_MEAN] + 3 * (size_t)(n0 + j);
        double d[3] = {p[0], p[1], p[2] - 5}, ps = 0, pt = 0;
        for (int k = 0; k < 3; k++) { ps += d[k] * u[k]; pt += d[k] * v[k]; }
        if (ps * ps + pt * pt < 0.36) inside++;
        double inv[9], Rg[9];
        (void)inv;
        const float *qq = gs.p[P_ROT] + 4 * (size_t)(n0 + j);
        double qn[4] = {qq[0], qq[1], qq[2], qq[3]};
        quat_to_R(qn, Rg);
        double c = fabs(Rg[2] * nrm[0] + Rg[5] * nrm[1] + Rg[8] * nrm[2]);
        worst_deg = fmax(worst_deg, acos(fmin(1, c)) * 180 / M_PI);
    }
    CHECK(rc == 0 && r.boundary_components == 1 && nf > 0 && nf == r.fills && inside == nf && worst_deg < 5,
          "fill: %d hole pixels, %d boundary Gaussians, %d fills, %d inside the hole, worst normal error %.2f deg",
          r.hole_pixels, r.boundary_gaussians, nf, inside, worst_deg);
    gs_free(&gs); scene_free(&s);
}

/* hole cameras beyond the end cameras (topo_extrap): a wall that every camera between the two
 * training cameras sees whole, and one past the right camera sees its right edge of */
static void test_extrap(void) {
    Gaussians gs = {0}, g1 = {0};
    for (double x = -3.5; x <= 2.85; x += 0.04)
        for (double y = -2.5; y <= 2.5; y += 0.04) {
            add_g(&gs, (double[3]){x, y, 5}, 0.035, 0.0035, QI, 0.95);
            add_g(&g1, (double[3]){x, y, 5}, 0.035, 0.0035, QI, 0.95);
        }
    Scene s = two_cams();
    TrainOpts o = opts();
    TopoReport r0, r1;
    int rc0 = topo_cycle(&gs, &s, &o.topo, 100, 2, &r0);
    o.topo.extrap = 2;
    int rc1 = topo_cycle(&g1, &s, &o.topo, 100, 2, &r1);
    CHECK(rc0 == 0 && rc1 == 0 && r0.hole_pixels == 0 && r1.hole_pixels > 500 && r1.hole_pixels < 120 * 160 / 2 &&
          r1.cam_t > 1 && r1.fills > 0,
          "extrapolated hole cameras: between the cameras %d hole pixels; with topo_extrap 2, c* at t = %.2f with %d hole pixels, %d fills",
          r0.hole_pixels, r1.cam_t, r1.hole_pixels, r1.fills);
    gs_free(&gs); gs_free(&g1); scene_free(&s);
}

static void test_protect(void) {
    Gaussians gs = {0};
    gs.sh_max = 0;
    for (int i = 0; i < 4; i++) add_g(&gs, (double[3]){i * 0.1, 0, 5}, 0.01, 0.01, QI, i == 2 ? 0.001 : 0.5);
    gs.protect_until[2] = 1500;
    TrainOpts o = opts();
    tg_rng rng;
    tg_rng_seed(&rng, 1);
    DensifyReport rep;
    for (int i = 0; i < gs.n; i++) gs.denom[i] = 1;
    densify_and_prune(&gs, &o.opt, 1.0, 0, 1000, &rng, &rep);
    int kept = gs.n == 4;
    for (int i = 0; i < gs.n; i++) gs.denom[i] = 1;
    densify_and_prune(&gs, &o.opt, 1.0, 0, 1600, &rng, &rep);
    CHECK(kept && gs.n == 3, "protect: transparent protected Gaussian kept at 1000 (n %d), pruned at 1600 after its grace (n %d)",
          kept ? 4 : -1, gs.n);
    gs_free(&gs);
}

/* a split of a needle whose thin axes are far below the float range of exp (log-scale
 * -120): the reference's log(exp(s) / (0.8 N)) would give -inf; the children keep finite
 * scales, s - log(0.8 N), with NexusGS's N = 4 */
static void test_split_needle(void) {
    Gaussians gs = {0};
    gs.sh_max = 0;
    add_g(&gs, (double[3]){0, 0, 5}, 0.05, 0.001, QI, 0.5);
    gs.p[P_SCALE][1] = gs.p[P_SCALE][2] = -120;
    gs.accum[0] = 1e-2f; gs.denom[0] = 1;
    TrainOpts o = opts();
    o.opt.split_n = 4; o.opt.split_keep_centre = 1;
    tg_rng rng;
    tg_rng_seed(&rng, 1);
    DensifyReport rep;
    densify_and_prune(&gs, &o.opt, 1.0, 0, 1000, &rng, &rep);
    int ok = rep.split == 1 && gs.n == 4;
    double worst = 0;
    for (int i = 0; i < gs.n; i++)
        for (int a = 0; a < 3; a++) {
            float v = gs.p[P_SCALE][3 * i + a];
            ok = ok && isfinite(v);
            if (a) worst = fmax(worst, fabs(v - (-120 - log(3.2))));
        }
    CHECK(ok && worst < 1e-4, "split of a needle with log-scale -120 axes: %d children, every scale finite, thin axes at "
          "-120 - log(3.2) within %.1e", gs.n, worst);
    gs_free(&gs);
}

/* the Gaussian budget (--max-gaussians): 10 small (clone, +1) and 10 large (split N = 2, +1
 * net; N = 4, +3) candidates of distinct gradients; the growth fits the cap and goes to the
 * largest gradients first */
static void test_budget(void) {
    for (int c = 0; c < 3; c++) {
        int N = c == 2 ? 4 : 2, cap = c == 0 ? 0 : 27;
        Gaussians gs = {0};
        gs.sh_max = 0;
        for (int i = 0; i < 20; i++) add_g(&gs, (double[3]){i * 0.1, 0, 5}, i % 2 ? 0.05 : 0.001, 0.001, QI, 0.5);
        for (int i = 0; i < 20; i++) { gs.accum[i] = 1e-3f * (1 + ((i * 7) % 20)); gs.denom[i] = 1; }   /* distinct, above 2e-4 */
        TrainOpts o = opts();
        o.opt.split_n = N; o.opt.max_gaussians = cap;
        tg_rng rng;
        tg_rng_seed(&rng, 1);
        DensifyReport rep;
        densify_and_prune(&gs, &o.opt, 1.0, 0, 1000, &rng, &rep);
        /* the expected growth: candidates by gradient, largest first, while they fit */
        int want = 20, order[20], capped = 0;
        for (int i = 0; i < 20; i++) order[i] = i;
        for (int i = 0; i < 20; i++)
            for (int j = i + 1; j < 20; j++)
                if ((order[j] * 7) % 20 > (order[i] * 7) % 20) { int t = order[i]; order[i] = order[j]; order[j] = t; }
        int stop = 0;
        for (int k = 0; k < 20; k++) {
            int add = order[k] % 2 ? N - 1 : 1;
            if (cap && (stop || want + add > cap)) { stop = 1; capped++; continue; }
            want += add;
        }
        CHECK(gs.n == want && rep.capped == capped && (!cap || gs.n <= cap),
              "budget: cap %d, split N %d: %d Gaussians (expected %d), %d candidates turned away (expected %d)",
              cap, N, gs.n, want, rep.capped, capped);
        gs_free(&gs);
    }
}

static void test_degenerate(void) {
    const char *names[] = {"collinear", "duplicate centres", "zero scales", "N < k", "zero quaternions", "single"};
    for (int c = 0; c < 6; c++) {
        Gaussians gs = {0};
        gs.sh_max = 0;
        int n = c == 3 ? 5 : c == 5 ? 1 : 300;
        float q0[4] = {0, 0, 0, 0};
        for (int i = 0; i < n; i++) {
            double x[3] = {c == 1 ? 0.1 * (i % 3) : 0.01 * i - 1, c == 0 || c == 1 ? 0 : 0.01 * (i % 17), 5};
            add_g(&gs, x, c == 2 ? 1e-30 : 0.02, c == 2 ? 0 : 0.002, c == 4 ? q0 : QI, 0.9);
            if (c == 2) for (int k = 0; k < 3; k++) gs.p[P_SCALE][3 * i + k] = -INFINITY;
        }
        Graph g;
        int rc = graph_build(gs.n, gs.p[P_MEAN], gs.p[P_SCALE], gs.p[P_ROT], 100, 8, 2, &g);
        int sane = rc == 0;
        for (int i = 0; sane && i < g.n; i++)
            for (int a = g.off[i]; a < g.off[i + 1]; a++) sane &= g.adj[a] >= 0 && g.adj[a] < n && g.adj[a] != i;
        if (rc == 0) graph_free(&g);
        Scene s = two_cams();
        TrainOpts o = opts();
        o.topo.smin = 2;
        TopoReport r;
        if (c == 2) for (int i = 0; i < n; i++) for (int k = 0; k < 3; k++) gs.p[P_SCALE][3 * i + k] = -60;   /* the renderer needs finite logs */
        int rc2 = topo_cycle(&gs, &s, &o.topo, 10, 2, &r);
        CHECK(sane && rc2 == 0 && all_finite(&gs), "degenerate (%s, n=%d): graph defined, cycle ran (%d -> %d Gaussians, %d fills, %d bridges), all finite",
              names[c], n, r.n_before, r.n_after, r.fills, r.bridges);
        gs_free(&gs); scene_free(&s);
    }
}

static void test_eigen(void) {
    double worst = 0;
    tg_rng rng;
    tg_rng_seed(&rng, 3);
    for (int t = 0; t < 200; t++) {
        double A[9], B[9], w[3], V[9];
        for (int i = 0; i < 9; i++) B[i] = tg_rng_uniform(&rng) * 2 - 1;
        int rank = t % 3 + 1;   /* rank 1, 2, 3: collinear, coplanar, general */
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) { double v = 0; for (int k = 0; k < rank; k++) v += B[3 * k + i] * B[3 * k + j]; A[3 * i + j] = v; }
        sym3_eigen(A, w, V);
        for (int c = 0; c < 3; c++)
            for (int i = 0; i < 3; i++) {
                double av = 0;
                for (int k = 0; k < 3; k++) av += A[3 * i + k] * V[3 * k + c];
                worst = fmax(worst, fabs(av - w[c] * V[3 * i + c]));
            }
        if (!(w[0] <= w[1] && w[1] <= w[2])) worst = 1;
    }
    double wq = 0;   /* the pose helpers' quaternion convention is the renderer's */
    for (int t = 0; t < 20; t++) {
        double q[4], R1[9];
        float qf[4], R2[9];
        for (int k = 0; k < 4; k++) { q[k] = tg_rng_uniform(&rng) * 2 - 1; qf[k] = (float)q[k]; }
        double nq = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        for (int k = 0; k < 4; k++) q[k] /= nq;
        quat_to_R(q, R1);
        quat_to_rotmat(qf, R2);
        for (int k = 0; k < 9; k++) wq = fmax(wq, fabs(R1[k] - R2[k]));
    }
    CHECK(wq < 1e-5, "quat_to_R (poses) == quat_to_rotmat (renderer) (worst %.1e)", wq);
    CHECK(worst < 1e-10, "eigen: A v = w v on 200 random symmetric matrices of rank 1-3, eigenvalues ascending (worst residual %.1e)", worst);
}

int main(void) {
    test_eigen();
    test_floater();
    test_bridge();
    test_fill();
    test_extrap();
    test_protect();
    test_split_needle();
    test_budget();
    test_degenerate();
    printf("%d failed\n", fails);
    return fails ? 1 : 0;
}
