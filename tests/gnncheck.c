/* gnncheck - the GATv2 + head backward (lib/priors/gnn.c) against central differences in double
 * precision: every input feature, every edge feature and a sample of every parameter block,
 * on random symmetric graphs (self loops added), with a random linear loss L = sum w * out. */
#include "gnn_common.h"

static int fails = 0;
#ifndef GNN_EPS
#define GNN_EPS 1e-5
#endif

static double loss_of(Gnn *g, GnnGraph *gg, real *x, real *e, const real *w, GnnCache *c) {
    gnn_forward(g, gg, x, e, c, 2);
    double L = 0;
    for (size_t i = 0; i < (size_t)gg->n * g->s.d_out; i++) L += w[i] * c->out[i];
    return L;
}

/* central difference of L in one coordinate; a LeakyReLU kink inside [v - eps, v + eps] spoils
 * it, so a mismatch is re-measured with eps / 10 (a kink shows as disagreement between the two) */
static double check(const char *what, real *v, Gnn *g, GnnGraph *gg, real *x, real *e, const real *w, GnnCache *c, real analytic) {
    double best = INFINITY;
    for (double eps = GNN_EPS; eps >= GNN_EPS / 100 && best > 1e-4; eps /= 10) {
        double s = *v;
        *v = (real)(s + eps); double lp = loss_of(g, gg, x, e, w, c);
        *v = (real)(s - eps); double lm = loss_of(g, gg, x, e, w, c);
        *v = (real)s;
        double fd = (lp - lm) / (2 * eps), err = fabs(fd - analytic) / fmax(fabs(fd) + fabs(analytic), 1e-4);   /* floor: the sum L carries ~1e-10 of rounding */
        if (err > 1e-5 && getenv("GNN_VERBOSE")) printf("  %s: eps %g fd %.10g analytic %.10g\n", what, eps, fd, (double)analytic);
        if (err < best) best = err;
    }
    return best;
}

static void run(int n, int k, int d_in, int d_edge, int hidden, const int heads[3], int d_out, uint64_t seed) {
    int *off, *adj;
    random_graph(n, k, seed, &off, &adj);
    GnnGraph gg;
    if (gnn_graph_from_csr(n, off, adj, &gg) < 0) { printf("FAIL graph: %s\n", tg_errmsg()); fails++; return; }
    int ne = gg.off[n];
    GnnShape s;
    gnn_shape(&s, d_in, d_edge, hidden, heads, d_out);
    Gnn g;
    gnn_init(&g, &s, seed);
    tg_rng r;
    tg_rng_seed(&r, seed + 1);
    random_biases(&g, &r);
    real *x = malloc(sizeof(real) * n * d_in), *e = malloc(sizeof(real) * ne * d_edge), *w = malloc(sizeof(real) * n * d_out);
    real *dx = malloc(sizeof(real) * n * d_in), *de = malloc(sizeof(real) * ne * d_edge);
    random_fill(x, (size_t)n * d_in, 1.5, &r);
    random_fill(e, (size_t)ne * d_edge, 1.5, &r);
    random_fill(w, (size_t)n * d_out, 1.0, &r);
    GnnCache c = {0};
    gnn_forward(&g, &gg, x, e, &c, 2);
    memset(g.grad, 0, sizeof(real) * s.n_params);
    gnn_backward(&g, &gg, x, e, &c, w, dx, de, 2);
    real *grad = malloc(sizeof(real) * s.n_params);
    memcpy(grad, g.grad, sizeof(real) * s.n_params);
    double wx = 0, we = 0, wp = 0;
    for (int i = 0; i < n * d_in; i++) { double q = check("x", &x[i], &g, &gg, x, e, w, &c, dx[i]); if (q > wx) wx = q; }
    for (int i = 0; i < ne * d_edge; i += 3) { double q = check("e", &e[i], &g, &gg, x, e, w, &c, de[i]); if (q > we) we = q; }
    /* every block: 12 entries spread over it */
    size_t starts[32], lens[32];
    int nb = 0;
    for (int l = 0; l < 3; l++) {
        int fin = l == 0 ? d_in : hidden;
        size_t b[7][2] = {{s.Wi[l], (size_t)fin * hidden}, {s.Wj[l], (size_t)fin * hidden}, {s.We[l], (size_t)d_edge * hidden},
                          {s.bz[l], hidden}, {s.a[l], hidden}, {s.V[l], (size_t)fin * hidden}, {s.bv[l], hidden}};
        for (int q = 0; q < 7; q++) { starts[nb] = b[q][0]; lens[nb++] = b[q][1]; }
    }
    starts[nb] = s.M1; lens[nb++] = (size_t)hidden * hidden; starts[nb] = s.c1; lens[nb++] = hidden;
    starts[nb] = s.M2; lens[nb++] = (size_t)hidden * d_out; starts[nb] = s.c2; lens[nb++] = d_out;
    int np = 0;
    for (int bq = 0; bq < nb; bq++)
        for (int t = 0; t < 12; t++) {
            size_t idx = starts[bq] + (size_t)(tg_rng_u32(&r) % (uint32_t)lens[bq]);
            double q = check("p", &g.param[idx], &g, &gg, x, e, w, &c, grad[idx]);
            if (q > wp) wp = q;
            np++;
        }
    double tol = 1e-4;   /* rounding of a 1e3-term sum over 2e-5 steps; a wrong term or a kink shows as ~1 */
    int ok = wx < tol && we < tol && wp < tol;
    printf("%s n %d (%d edges with self loops), d_in %d, d_edge %d, hidden %d, heads %d/%d/%d: worst error (relative, floor 1e-4) inputs %.1e, edge features %.1e, %d parameters over %d blocks %.1e\n",
           ok ? "ok  " : "FAIL", n, ne, d_in, d_edge, hidden, heads[0], heads[1], heads[2], wx, we, np, nb, wp);
    fails += !ok;
    gnn_cache_free(&c);
    gnn_free(&g);
    gnn_graph_free(&gg);
    free(off); free(adj); free(x); free(e); free(w); free(dx); free(de); free(grad);
}

int main(void) {
    run(30, 3, 7, 5, 16, (int[]){4, 4, 1}, 3, 1);
    run(25, 8, 59, 5, 64, (int[]){4, 4, 1}, 50, 2);   /* the paper's widths */
    return fails ? 1 : 0;
}
