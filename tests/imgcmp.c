/* imgcmp - PSNR between two 8-bit renders of the same camera, over the model's footprint:
 * the pixels where either image is brighter than a threshold on a black background (so a
 * splat missing from one image or added to it counts).
 *   imgcmp REF TEST [THRESHOLD/255 = 10]   ->   one JSON line; exit 0 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "image.h"
#include "core.h"

int main(int argc, char **argv) {
    if (argc < 3) { fprintf(stderr, "usage: imgcmp REF TEST [THRESHOLD]\n"); return 2; }
    double thr = (argc > 3 ? atof(argv[3]) : 10) / 255.0;
    int w, h, w2, h2;
    float *a = image_read_rgb(argv[1], &w, &h), *b = image_read_rgb(argv[2], &w2, &h2);
    if (!a || !b) { fprintf(stderr, "imgcmp: %s\n", tg_errmsg()); return 1; }
    if (w != w2 || h != h2) { fprintf(stderr, "imgcmp: '%s' is %dx%d, '%s' is %dx%d\n", argv[1], w, h, argv[2], w2, h2); return 1; }
    double se_fp = 0, se_all = 0;
    long nfp = 0, n = (long)w * h;
    for (long i = 0; i < n; i++) {
        double e = 0, mx = 0;
        for (int c = 0; c < 3; c++) {
            double d = a[3 * i + c] - b[3 * i + c];
            e += d * d;
            mx = fmax(mx, fmax(a[3 * i + c], b[3 * i + c]));
        }
        se_all += e;
        if (mx > thr) { se_fp += e; nfp++; }
    }
    double mse_fp = nfp ? se_fp / (3.0 * nfp) : 0, mse = se_all / (3.0 * n);
    printf("{\"psnr_footprint\": %.3f, \"footprint_fraction\": %.4f, \"psnr_all\": %.3f}\n",
           mse_fp > 0 ? -10 * log10(mse_fp) : 99.0, (double)nfp / n, mse > 0 ? -10 * log10(mse) : 99.0);
    free(a); free(b);
    return 0;
}
