/* gnn_dump - the float GATv2 + head (lib/priors/gnn.c) on a random graph, for tests/gnn_ref.py:
 * writes the graph, inputs, parameters, outputs and every gradient of L = sum w * out.
 * usage: gnn_dump OUT N K SEED */
#include "gnn_common.h"

static void put(FILE *f, const void *p, size_t n) { fwrite(p, 1, n, f); }

int main(int argc, char **argv) {
    if (argc != 5) { fprintf(stderr, "usage: gnn_dump OUT N K SEED\n"); return 2; }
    int n = atoi(argv[2]), k = atoi(argv[3]);
    uint64_t seed = (uint64_t)atoll(argv[4]);
    int d_in = 59, d_edge = 5, hidden = 64, d_out = 50, heads[3] = {4, 4, 1};
    int *off, *adj;
    random_graph(n, k, seed, &off, &adj);
    GnnGraph gg;
    if (gnn_graph_from_csr(n, off, adj, &gg) < 0) { fprintf(stderr, "gnn_dump: %s\n", tg_errmsg()); return 1; }
    int ne = gg.off[n];
    GnnShape s;
    gnn_shape(&s, d_in, d_edge, hidden, heads, d_out);
    Gnn g;
    if (gnn_init(&g, &s, seed) < 0) return 1;
    tg_rng r;
    tg_rng_seed(&r, seed + 1);
    random_biases(&g, &r);
    random_fill(g.param + s.c2, d_out, 0.3, &r);
    float *x = malloc(sizeof(float) * n * d_in), *e = malloc(sizeof(float) * ne * d_edge), *w = malloc(sizeof(float) * n * d_out);
    float *dx = malloc(sizeof(float) * n * d_in), *de = malloc(sizeof(float) * ne * d_edge);
    random_fill(x, (size_t)n * d_in, 1.5, &r);
    random_fill(e, (size_t)ne * d_edge, 1.5, &r);
    random_fill(w, (size_t)n * d_out, 1.0, &r);
    GnnCache c = {0};
    if (gnn_forward(&g, &gg, x, e, &c, 2) < 0 || gnn_backward(&g, &gg, x, e, &c, w, dx, de, 2) < 0) { fprintf(stderr, "gnn_dump: %s\n", tg_errmsg()); return 1; }
    FILE *f = fopen(argv[1], "wb");
    if (!f) return 1;
    int hdr[9] = {n, ne, d_in, d_edge, hidden, d_out, heads[0], heads[1], heads[2]};
    put(f, hdr, sizeof hdr);
    put(f, gg.off, sizeof(int) * (n + 1));
    put(f, gg.adj, sizeof(int) * ne);
    put(f, x, sizeof(float) * n * d_in);
    put(f, e, sizeof(float) * ne * d_edge);
    put(f, w, sizeof(float) * n * d_out);
    put(f, g.param, sizeof(float) * s.n_params);
    put(f, c.out, sizeof(float) * n * d_out);
    put(f, g.grad, sizeof(float) * s.n_params);
    put(f, dx, sizeof(float) * n * d_in);
    put(f, de, sizeof(float) * ne * d_edge);
    fclose(f);
    printf("%d nodes, %d edges (self loops included), %zu parameters\n", n, ne, s.n_params);
    gnn_cache_free(&c); gnn_free(&g); gnn_graph_free(&gg); free(off); free(adj);
    free(x); free(e); free(w); free(dx); free(de);
    return 0;
}
