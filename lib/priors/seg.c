/* seg.c - the graph method's scene-wide colour classes, and the label files (see seg.h). */
#include "seg.h"
#include "srb.h"
#include "image.h"
#include <stdlib.h>
#include <string.h>

/* sRGB 8-bit -> CIE Lab (D65) */
static void rgb_to_lab(const uint8_t *p, double lab[3]) {
    double c[3];
    for (int i = 0; i < 3; i++) {
        double v = p[i] / 255.0;
        c[i] = v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4);
    }
    double X = (0.4124 * c[0] + 0.3576 * c[1] + 0.1805 * c[2]) / 0.95047;
    double Y = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    double Z = (0.0193 * c[0] + 0.1192 * c[1] + 0.9505 * c[2]) / 1.08883;
    double f[3], t[3] = {X, Y, Z};
    for (int i = 0; i < 3; i++) f[i] = t[i] > 0.008856 ? cbrt(t[i]) : 7.787 * t[i] + 16.0 / 116;
    lab[0] = 116 * f[1] - 16;
    lab[1] = 500 * (f[0] - f[1]);
    lab[2] = 200 * (f[1] - f[2]);
}

#define DESC 6   /* Lab mean, Lab standard deviation (x 0.5: texture counts half as much as colour) */

static double dist2(const double *a, const double *b) {
    double s = 0;
    for (int d = 0; d < DESC; d++) s += (a[d] - b[d]) * (a[d] - b[d]);
    return s;
}

/* weighted k-means with k-means++ seeding; assign[n]; centres[k*DESC] */
static void kmeans(int n, const double *x, const double *wt, int k, uint64_t seed, int *assign, double *cen) {
    tg_rng rng;
    tg_rng_seed(&rng, seed);
    double *d2 = malloc(sizeof(double) * n), *acc = malloc(sizeof(double) * k * (DESC + 1)), tot = 0;
    if (!d2 || !acc) { free(d2); free(acc); for (int i = 0; i < n; i++) assign[i] = 0; return; }
    for (int i = 0; i < n; i++) tot += wt[i];
    double r = tg_rng_uniform(&rng) * tot;   /* first centre: weighted by size */
    int first = n - 1;
    for (int i = 0; i < n; i++) { r -= wt[i]; if (r < 0) { first = i; break; } }
    memcpy(cen, x + (size_t)first * DESC, sizeof(double) * DESC);
    for (int i = 0; i < n; i++) d2[i] = dist2(x + (size_t)i * DESC, cen);
    for (int c = 1; c < k; c++) {
        double s = 0;
        for (int i = 0; i < n; i++) s += wt[i] * d2[i];
        int pick = n - 1;
        if (s > 0) {
            double u = tg_rng_uniform(&rng) * s;
            for (int i = 0; i < n; i++) { u -= wt[i] * d2[i]; if (u < 0) { pick = i; break; } }
        }
        memcpy(cen + (size_t)c * DESC, x + (size_t)pick * DESC, sizeof(double) * DESC);
        for (int i = 0; i < n; i++) { double d = dist2(x + (size_t)i * DESC, cen + (size_t)c * DESC); if (d < d2[i]) d2[i] = d; }
    }
    for (int iter = 0; iter < 100; iter++) {
        int changed = 0;
        for (int i = 0; i < n; i++) {
            int b = 0; double bd = INFINITY;
            for (int c = 0; c < k; c++) { double d = dist2(x + (size_t)i * DESC, cen + (size_t)c * DESC); if (d < bd) { bd = d; b = c; } }
            if (iter == 0 || assign[i] != b) changed++;
            assign[i] = b;
        }
        if (!changed) break;
        memset(acc, 0, sizeof(double) * k * (DESC + 1));
        for (int i = 0; i < n; i++) {
            double *a = acc + (size_t)assign[i] * (DESC + 1);
            for (int d = 0; d < DESC; d++) a[d] += wt[i] * x[(size_t)i * DESC + d];
            a[DESC] += wt[i];
        }
        for (int c = 0; c < k; c++) {   /* an empty cluster keeps its centre */
            double *a = acc + (size_t)c * (DESC + 1);
            if (a[DESC] > 0) for (int d = 0; d < DESC; d++) cen[(size_t)c * DESC + d] = a[d] / a[DESC];
        }
    }
    free(acc);
    free(d2);
}

int seg_graph_classes(int n, uint8_t *const *rgb, const int *w, const int *h, const SegGraphOpts *o, uint16_t *const *labels) {
    if (o->n_classes < 1 || o->n_classes > SRB_MAX_CLASSES) return tg_err("--classes %d is not in 1..%d", o->n_classes, SRB_MAX_CLASSES);
    int32_t **seg = calloc(n, sizeof *seg);
    int *nseg = calloc(n, sizeof(int)), *base = calloc(n + 1, sizeof(int));
    if (!seg || !nseg || !base) { free(seg); free(nseg); free(base); return tg_err("out of memory"); }
    int rc = 0;
    #pragma omp parallel for num_threads(o->threads) schedule(dynamic)
    for (int i = 0; i < n; i++) {
        seg[i] = malloc(sizeof(int32_t) * (size_t)w[i] * h[i]);
        nseg[i] = seg[i] ? seg_graph_segments(rgb[i], w[i], h[i], o->sigma, o->k, o->min_size, seg[i]) : tg_err("out of memory");
        if (nseg[i] < 0) {
            #pragma omp atomic write
            rc = -1;
        }
    }
    for (int i = 0; i < n && rc < 0; i++)   /* the message of a failed worker: redo it here */
        if (nseg[i] < 0) { seg_graph_segments(rgb[i], w[i], h[i], o->sigma, o->k, o->min_size, seg[i]); break; }
    int total = 0;
    for (int i = 0; i < n && rc == 0; i++) { base[i] = total; total += nseg[i]; }
    double *desc = NULL, *wt = NULL;
    int *assign = NULL;
    if (rc == 0 && (!(desc = calloc((size_t)total * DESC, sizeof(double))) || !(wt = calloc(total, sizeof(double))) ||
                    !(assign = calloc(total, sizeof(int)))))
        rc = tg_err("out of memory");
    if (rc == 0) {
        /* per segment: sums of Lab and Lab^2, then mean and std */
        double *s2 = calloc((size_t)total * 3, sizeof(double));
        if (!s2) rc = tg_err("out of memory");
        for (int i = 0; i < n && rc == 0; i++)
            for (size_t p = 0; p < (size_t)w[i] * h[i]; p++) {
                int s = base[i] + seg[i][p];
                double lab[3];
                rgb_to_lab(rgb[i] + 3 * p, lab);
                for (int d = 0; d < 3; d++) { desc[(size_t)s * DESC + d] += lab[d]; s2[(size_t)s * 3 + d] += lab[d] * lab[d]; }
                wt[s] += 1;
            }
        for (int s = 0; s < total && rc == 0; s++) {
            if (wt[s] == 0) continue;
            for (int d = 0; d < 3; d++) {
                double m = desc[(size_t)s * DESC + d] / wt[s], v = s2[(size_t)s * 3 + d] / wt[s] - m * m;
                desc[(size_t)s * DESC + d] = m;
                desc[(size_t)s * DESC + 3 + d] = 0.5 * sqrt(v > 0 ? v : 0);
            }
        }
        free(s2);
    }
    if (rc == 0) {
        int k = o->n_classes < total ? o->n_classes : total;
        double *cen = calloc((size_t)(k > 0 ? k : 1) * DESC, sizeof(double));
        if (!cen) rc = tg_err("out of memory");
        else if (k > 0) kmeans(total, desc, wt, k, o->seed, assign, cen);
        free(cen);
        /* classes by total pixel count, largest first (ties by cluster index) */
        double *cnt = calloc(o->n_classes, sizeof(double));
        int *order = calloc(o->n_classes, sizeof(int)), *rank = calloc(o->n_classes, sizeof(int));
        if (rc == 0 && cnt && order && rank) {
            for (int s = 0; s < total; s++) cnt[assign[s]] += wt[s];
            for (int c = 0; c < o->n_classes; c++) order[c] = c;
            for (int a = 1; a < o->n_classes; a++)   /* insertion sort, stable */
                for (int b = a; b > 0 && cnt[order[b]] > cnt[order[b - 1]]; b--) { int t = order[b]; order[b] = order[b - 1]; order[b - 1] = t; }
            for (int c = 0; c < o->n_classes; c++) rank[order[c]] = c;
            for (int i = 0; i < n; i++)
                for (size_t p = 0; p < (size_t)w[i] * h[i]; p++) labels[i][p] = (uint16_t)rank[assign[base[i] + seg[i][p]]];
        } else if (rc == 0) rc = tg_err("out of memory");
        free(cnt); free(order); free(rank);
    }
    for (int i = 0; i < n; i++) free(seg[i]);
    free(seg); free(nseg); free(base); free(desc); free(wt); free(assign);
    return rc < 0 ? rc : total;
}

void labels_path(const char *dir, const char *image_name, char *out, size_t cap) {
    char stem[256];
    snprintf(stem, sizeof stem, "%s", image_name);
    char *slash = strrchr(stem, '/'), *s = slash ? slash + 1 : stem;
    char *dot = strrchr(s, '.');
    if (dot && dot != s) *dot = 0;
    snprintf(out, cap, "%s/%s.png", dir, s);
}

/* the integer after "key": in a JSON text (labels.json is written by seg-labels with these keys at top level) */
static int json_int(const char *text, const char *key, long *v) {
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\":", key);
    const char *p = strstr(text, pat);
    if (!p) return -1;
    p += strlen(pat);
    while (*p == ' ') p++;
    if (!strncmp(p, "null", 4)) { *v = SRB_NO_BACKGROUND; return 0; }
    char *e;
    *v = strtol(p, &e, 10);
    return e == p ? -1 : 0;
}

int labels_info_read(const char *dir, LabelInfo *li) {
    char path[1200];
    snprintf(path, sizeof path, "%s/labels.json", dir);
    uint8_t *data;
    size_t n;
    if (tg_read_file(path, &data, &n) < 0) return -1;
    char *text = malloc(n + 1);
    if (!text) { free(data); return tg_err("out of memory"); }
    memcpy(text, data, n);
    text[n] = 0;
    free(data);
    long nc, bg;
    int rc = json_int(text, "n_classes", &nc) < 0 || json_int(text, "background", &bg) < 0 ? -1 : 0;
    free(text);
    if (rc < 0) return tg_err("'%s': no \"n_classes\" / \"background\" (write it with seg-labels)", path);
    if (nc < 1 || nc > SRB_MAX_CLASSES) return tg_err("'%s': n_classes %ld is not in 1..%d", path, nc, SRB_MAX_CLASSES);
    if (bg < SRB_NO_BACKGROUND || bg >= nc) return tg_err("'%s': background %ld is not a class", path, bg);
    li->n_classes = (int)nc;
    li->background = (int)bg;
    return 0;
}

uint16_t *labels_load(const char *dir, const SceneImage *im, const LabelInfo *li) {
    char path[1400];
    labels_path(dir, im->name, path, sizeof path);
    int w, h;
    uint16_t *lab = image_read_labels(path, &w, &h);
    if (!lab) return NULL;
    if (w != im->w || h != im->h) {
        free(lab);
        tg_err("label map '%s' is %dx%d but its image is %dx%d", path, w, h, im->w, im->h);
        return NULL;
    }
    for (size_t i = 0; i < (size_t)w * h; i++)
        if (lab[i] >= li->n_classes) {
            int v = lab[i];
            free(lab);
            tg_err("label map '%s' has label %d, outside the %d classes of labels.json", path, v, li->n_classes);
            return NULL;
        }
    return lab;
}

void labels_count(const uint16_t *lab, size_t n, int n_classes, uint64_t *counts, uint64_t *other) {
    for (size_t i = 0; i < n; i++) {
        if (lab[i] < n_classes) counts[lab[i]]++;
        else if (other) (*other)++;
    }
}
