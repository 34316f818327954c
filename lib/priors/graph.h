/* graph.h - the Gaussian graph (paper §4.1, Eq. 1), shared by topo-repair and the GNN.
 *
 * Candidates: the K Euclidean nearest neighbours of each centre (FLANN kd-tree, exact).
 * Of those, the k with the smallest directional Mahalanobis distance
 *     d_M(i, j) = (x_j - x_i)^T Sigma_i^-1 (x_j - x_i),  Sigma_i = R_i S_i^2 R_i^T
 * are kept, and the adjacency is symmetrized (i~j if either picked the other), stored CSR.
 * Sigma_i^-1 = R_i S_i^-2 R_i^T with each axis scale floored at
 *     max(GRAPH_ANISO_FLOOR x the largest axis of i, GRAPH_SCALE_FLOOR),
 * so a flat or zero-scale Gaussian has a finite inverse (anisotropy capped at 1e3), and a
 * zero-norm quaternion counts as the identity rotation. */
#ifndef TG_GRAPH_H
#define TG_GRAPH_H
#include "gauss.h"

#define GRAPH_ANISO_FLOOR 1e-3
#define GRAPH_SCALE_FLOOR 1e-9

typedef struct {
    int n;
    int *off;                   /* [n + 1] */
    int *adj;                   /* [off[n]] neighbours, ascending per node */
} Graph;

/* the graph over the n Gaussians (means, log scales, quaternions) */
int graph_build(int n, const float *mean, const float *log_scale, const float *rot, int K, int k,
                int threads, Graph *g);
void graph_free(Graph *g);
/* connected components: label[i] in [0, nc), numbered by their smallest member; size[c]
 * (may be NULL, else [n]) the member counts; returns nc */
int graph_components(const Graph *g, int *label, int *size);
/* inverse covariance of one Gaussian with the floors above (row-major 3x3, double) */
void gauss_inv_cov(const float *log_scale, const float *q, double inv[9]);
/* symmetric 3x3 eigen-decomposition (Jacobi): w ascending, V columns the eigenvectors */
void sym3_eigen(const double A[9], double w[3], double V[9]);
#endif
