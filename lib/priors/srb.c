/* srb.c - rare set, boundary weights and the SRB-weighted L1 (see srb.h). */
#include "srb.h"
#include <stdlib.h>
#include <string.h>

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double srb_percentile(double *v, int n, double p) {
    if (n <= 0) return 0;
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    double pos = p / 100.0 * (n - 1);
    int lo = (int)floor(pos);
    if (lo >= n - 1) return v[n - 1];
    if (lo < 0) return v[0];
    double f = pos - lo;
    return v[lo] + f * (v[lo + 1] - v[lo]);
}

int srb_rare_set(SrbWeights *sw, int n_classes, const uint64_t *counts, double percentile, int background) {
    if (n_classes <= 0 || n_classes > SRB_MAX_CLASSES) return tg_err("SRB: %d classes (1..%d)", n_classes, SRB_MAX_CLASSES);
    if (!(percentile >= 0 && percentile <= 100)) return tg_err("SRB: percentile %g is not in 0..100", percentile);
    sw->n_classes = n_classes;
    memset(sw->rare, 0, sizeof sw->rare);
    double *v = malloc(sizeof(double) * n_classes);
    if (!v) return tg_err("out of memory");
    int m = 0;
    for (int c = 0; c < n_classes; c++)
        if (c != background && counts[c] > 0) v[m++] = (double)counts[c];
    double q = srb_percentile(v, m, percentile);
    free(v);
    int nr = 0;
    for (int c = 0; c < n_classes; c++)
        if (c != background && counts[c] > 0 && (double)counts[c] < q) { sw->rare[c] = 1; nr++; }
    return nr;
}

double srb_l1_forward_backward(const SrbWeights *sw, const uint16_t *lab, int w, int h, const real *img,
                               const real *gt, real *d_img, real scale, int threads) {
    size_t n = (size_t)w * h;
    double inv = 1.0 / (3.0 * (double)n), sum = 0;
    #pragma omp parallel for num_threads(threads) reduction(+ : sum) schedule(static)
    for (int y = 0; y < h; y++) {
        double row = 0;
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * w + x;
            double wt = srb_weight(sw, lab, w, h, x, y);
            for (int c = 0; c < 3; c++) {
                real d = img[c * n + i] - gt[c * n + i];
                row += wt * fabs((double)d);
                if (d_img) d_img[c * n + i] += (real)(scale * wt * inv) * (real)((d > 0) - (d < 0));
            }
        }
        sum += row;
    }
    return sum * inv;
}
