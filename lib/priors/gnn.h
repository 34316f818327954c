/* gnn.h - the appearance-propagation network of paper §4.2 (Eq. 7-8): an edge-conditioned
 * GATv2 (Brody et al. 2022) over the Gaussian graph, 3 layers, hidden 64, heads [4,4,1],
 * then an MLP head. Forward beside backward, llm.c style: parameters, gradients and Adam
 * moments each in one flat slab; activations kept for the backward in a GnnCache.
 *
 * Layer l (input width F_in, H heads of width F = hidden / H), for node i and every j in
 * N(i) (the graph's neighbours plus i itself):
 *   z_ij = Wi h_i + Wj h_j + We e_ij + bz                      [hidden] = H blocks of F
 *   s_ij^h = a_h . LeakyReLU_0.2(z_ij^h)                        (GATv2: a after the nonlinearity)
 *   alpha_ij^h = softmax_j s_ij^h                               (max-subtracted)
 *   h_i' = tanh( ||_h sum_j alpha_ij^h (V h_j + bv)^h )
 * Wi, Wj, We are the blocks of the paper's W applied to [h_i || h_j || U e_ij]; We stands for
 * W_e U (a product of two linear maps is one). Head: out = M2 tanh(M1 h^3 + c1) + c2.
 * Matrices are row-major [in, out]: y = x W. The graph must be symmetric (i in N(j) iff
 * j in N(i)); the backward gathers each node's incoming terms through that symmetry, so it
 * runs node-parallel without atomics and is deterministic for a given thread count. */
#ifndef TG_GNN_H
#define TG_GNN_H
#include "core.h"

#define GNN_LAYERS 3

typedef struct {
    int n;                      /* nodes */
    int *off;                   /* [n + 1] CSR, self loops included, neighbours ascending */
    int *adj;                   /* [ne] */
    int *rev;                   /* [ne] rev[e] = position of the reverse edge */
} GnnGraph;

typedef struct {
    int d_in, d_edge, hidden, d_out;
    int heads[GNN_LAYERS];
    size_t Wi[GNN_LAYERS], Wj[GNN_LAYERS], We[GNN_LAYERS], bz[GNN_LAYERS], a[GNN_LAYERS], V[GNN_LAYERS], bv[GNN_LAYERS];
    size_t M1, c1, M2, c2;
    size_t n_params;
} GnnShape;

typedef struct Gnn {
    GnnShape s;
    real *param, *grad, *m, *v; /* [n_params] each, one allocation */
    uint64_t step;
} Gnn;

typedef struct {
    int n, ne, cap_n, cap_e;
    real *h[GNN_LAYERS + 1];    /* h[0] points at the input; h[l+1] = layer l's output [n, hidden] */
    real *P[GNN_LAYERS], *Q[GNN_LAYERS], *R[GNN_LAYERS];  /* Wi h, Wj h, V h + bv per node [n, hidden] */
    real *alpha[GNN_LAYERS];    /* [ne, heads] */
    real *t1;                   /* tanh(M1 h3 + c1) [n, hidden] */
    real *out;                  /* [n, d_out] */
    real *dh, *dh2, *dP, *dQ, *dR, *dz;   /* backward scratch (dz: [ne, max heads]) */
} GnnCache;

/* the shape of the paper's network for d_in node and d_edge edge features */
void gnn_shape(GnnShape *s, int d_in, int d_edge, int hidden, const int heads[GNN_LAYERS], int d_out);
/* allocates the slabs; Glorot-uniform weights from seed, zero biases */
int gnn_init(Gnn *g, const GnnShape *s, uint64_t seed);
void gnn_free(Gnn *g);

/* CSR with self loops from a neighbour list: rows ascending, without i itself, symmetric */
int gnn_graph_from_csr(int n, const int *off, const int *adj, GnnGraph *gg);
void gnn_graph_free(GnnGraph *gg);

/* x [n, d_in], e [ne, d_edge] (per CSR entry of gg); result in c->out [n, d_out] */
int gnn_forward(const Gnn *g, const GnnGraph *gg, const real *x, const real *e, GnnCache *c, int threads);
/* ADDS dL/dparam to g->grad; dx [n, d_in] and de [ne, d_edge] (may be NULL) are written */
int gnn_backward(Gnn *g, const GnnGraph *gg, const real *x, const real *e, GnnCache *c, const real *dout,
                 real *dx, real *de, int threads);
void gnn_cache_free(GnnCache *c);
/* Adam over the slab (betas 0.9 / 0.999, eps 1e-8) */
void gnn_adam(Gnn *g, double lr, int threads);
#endif
