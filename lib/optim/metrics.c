/* metrics.c - 8-bit quantization and PSNR (metrics.h). */
#include "metrics.h"
#include <math.h>

void quantize8(const float *img, size_t np, uint8_t *q, float *qf) {
    for (size_t p = 0; p < np; p++)
        for (int c = 0; c < 3; c++) {
            float v = img[c * np + p] * 255.0f + 0.5f;
            uint8_t b = v <= 0 ? 0 : v >= 255 ? 255 : (uint8_t)v;
            if (q) q[3 * p + c] = b;
            if (qf) qf[c * np + p] = b / 255.0f;
        }
}

double psnr_masked(const float *a, const float *b, size_t np, const uint8_t *mask, size_t *n_px) {
    double se = 0;
    size_t n = 0;
    for (size_t p = 0; p < np; p++) {   /* pixel by pixel, channels inside: one fixed order */
        if (mask && !mask[p]) continue;
        for (int c = 0; c < 3; c++) { double d = a[c * np + p] - b[c * np + p]; se += d * d; }
        n++;
    }
    if (n_px) *n_px = n;
    if (n == 0) return 0;
    return se > 0 ? -10 * log10(se / (3.0 * n)) : 100;
}
