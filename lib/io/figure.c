/* figure.c - contact sheets (figure.h). */
#include "figure.h"
#include "core.h"
#include "image.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

int sheet_init(Sheet *s, int rows, int cols, int w, int h, int scale) {
    memset(s, 0, sizeof *s);
    if (rows <= 0 || cols <= 0 || w <= 0 || h <= 0 || scale <= 0) return tg_err("contact sheet: bad size");
    s->rows = rows; s->cols = cols; s->w = s->vw = w; s->h = s->vh = h; s->scale = scale; s->gap = 2;
    s->W = cols * (w / scale) + (cols - 1) * s->gap;
    s->H = rows * (h / scale) + (rows - 1) * s->gap;
    s->px = malloc((size_t)s->W * s->H * 3);
    if (!s->px) return tg_err("contact sheet: out of memory (%dx%d)", s->W, s->H);
    memset(s->px, 255, (size_t)s->W * s->H * 3);   /* white gaps */
    return 0;
}

int sheet_view(Sheet *s, int vw, int vh) {
    if (vw <= 0 || vh <= 0 || vw > s->w || vh > s->h) return tg_err("contact sheet: a %dx%d view in %dx%d panels", vw, vh, s->w, s->h);
    s->vw = vw; s->vh = vh;
    return 0;
}

/* box filter of scale x scale source pixels into each sheet pixel of the panel's
 * top-left (vw / scale) x (vh / scale) */
static void put(Sheet *s, int row, int col, const uint8_t *rgb /* [vh,vw,3] */) {
    int pw = s->w / s->scale, ph = s->h / s->scale, k = s->scale;
    int x0 = col * (pw + s->gap), y0 = row * (ph + s->gap);
    for (int y = 0; y < s->vh / k; y++)
        for (int x = 0; x < s->vw / k; x++)
            for (int c = 0; c < 3; c++) {
                int sum = 0;
                for (int dy = 0; dy < k; dy++)
                    for (int dx = 0; dx < k; dx++) sum += rgb[((size_t)(y * k + dy) * s->vw + x * k + dx) * 3 + c];
                s->px[((size_t)(y0 + y) * s->W + x0 + x) * 3 + c] = (uint8_t)((sum + k * k / 2) / (k * k));
            }
}
static uint8_t to8(float v) { v = v * 255.0f + 0.5f; return v <= 0 ? 0 : v >= 255 ? 255 : (uint8_t)v; }

int sheet_put_rgb(Sheet *s, int row, int col, const float *rgb) {
    size_t np = (size_t)s->vw * s->vh;
    uint8_t *b = malloc(np * 3);
    if (!b) return tg_err("contact sheet: out of memory");
    for (size_t p = 0; p < np; p++)
        for (int c = 0; c < 3; c++) b[3 * p + c] = to8(rgb[c * np + p]);
    put(s, row, col, b);
    free(b);
    return 0;
}

void heat_colour(float t, uint8_t out[3]) {
    static const float stops[5][3] = {{0, 0, 0}, {0.33f, 0.06f, 0.43f}, {0.80f, 0.25f, 0.33f}, {0.98f, 0.62f, 0.03f}, {0.99f, 1.0f, 0.64f}};
    t = t < 0 ? 0 : t > 1 ? 1 : (isfinite(t) ? t : 0);
    float f = t * 4;
    int i = f >= 4 ? 3 : (int)f;
    float u = f - i;
    for (int c = 0; c < 3; c++) out[c] = to8(stops[i][c] + u * (stops[i + 1][c] - stops[i][c]));
}

int sheet_put_heat(Sheet *s, int row, int col, const float *v, float lo, float hi, const uint8_t *mask) {
    size_t np = (size_t)s->vw * s->vh;
    uint8_t *b = malloc(np * 3);
    if (!b) return tg_err("contact sheet: out of memory");
    float inv = hi > lo ? 1.0f / (hi - lo) : 0;
    for (size_t p = 0; p < np; p++) {
        if (mask && !mask[p]) { b[3 * p] = b[3 * p + 1] = b[3 * p + 2] = 0; continue; }
        heat_colour((v[p] - lo) * inv, b + 3 * p);
    }
    put(s, row, col, b);
    free(b);
    return 0;
}

int sheet_put_error(Sheet *s, int row, int col, const float *a, const float *b, size_t np) {
    float *e = malloc(np * sizeof *e);
    if (!e) return tg_err("contact sheet: out of memory");
    for (size_t p = 0; p < np; p++)
        e[p] = (fabsf(a[p] - b[p]) + fabsf(a[np + p] - b[np + p]) + fabsf(a[2 * np + p] - b[2 * np + p])) / 3;
    int rc = sheet_put_heat(s, row, col, e, 0, 0.25f, NULL);   /* 0.25 (64 levels) and above: brightest */
    free(e);
    return rc;
}

static int cmp_f(const void *x, const void *y) { float a = *(const float *)x, b = *(const float *)y; return (a > b) - (a < b); }

int sheet_put_depth(Sheet *s, int row, int col, const float *depth, const float *alpha, size_t np) {
    float *inv = malloc(np * sizeof *inv), *sorted = malloc(np * sizeof *sorted);
    uint8_t *mask = malloc(np);
    if (!inv || !sorted || !mask) { free(inv); free(sorted); free(mask); return tg_err("contact sheet: out of memory"); }
    size_t n = 0;
    for (size_t p = 0; p < np; p++) {
        float d = alpha[p] > 1e-6f ? depth[p] / alpha[p] : 0;   /* expected depth of the visible part */
        mask[p] = alpha[p] >= 0.5f && d > 0 && isfinite(d);
        inv[p] = mask[p] ? 1.0f / d : 0;
        if (mask[p]) sorted[n++] = inv[p];
    }
    float lo = 0, hi = 1;
    if (n) {
        qsort(sorted, n, sizeof *sorted, cmp_f);
        lo = sorted[(size_t)(0.02 * (n - 1))]; hi = sorted[(size_t)(0.98 * (n - 1))];
    }
    int rc = sheet_put_heat(s, row, col, inv, lo, hi, mask);   /* near: bright, far: dark, empty: black */
    free(inv); free(sorted); free(mask);
    return rc;
}

int sheet_write(const Sheet *s, const char *path) { return image_write(path, s->W, s->H, 3, 8, s->px); }
void sheet_free(Sheet *s) { free(s->px); memset(s, 0, sizeof *s); }
