/* lpips_dump - the C LPIPS distance of two raw float images ([3,h,w], f32 little-endian),
 * printed for tests/lpips_ref.py. usage: lpips_dump WEIGHTS A.f32 B.f32 W H */
#include "lpips.h"
#include <stdio.h>
#include <stdlib.h>

static float *load(const char *path, size_t n) {
    FILE *f = fopen(path, "rb");
    float *p = malloc(n * sizeof(float));
    if (!f || !p || fread(p, sizeof(float), n, f) != n) { fprintf(stderr, "lpips_dump: cannot read '%s'\n", path); exit(1); }
    fclose(f);
    return p;
}

int main(int argc, char **argv) {
    if (argc != 6) { fprintf(stderr, "usage: lpips_dump WEIGHTS A.f32 B.f32 W H\n"); return 2; }
    int w = atoi(argv[4]), h = atoi(argv[5]);
    Lpips m;
    if (lpips_load(argv[1], &m) < 0) { fprintf(stderr, "lpips_dump: %s\n", tg_errmsg()); return 1; }
    float *a = load(argv[2], (size_t)3 * w * h), *b = load(argv[3], (size_t)3 * w * h);
    double d = lpips_distance(&m, a, b, w, h, 0);
    if (d < 0) { fprintf(stderr, "lpips_dump: %s\n", tg_errmsg()); return 1; }
    printf("%.9f\n", d);
    lpips_free(&m); free(a); free(b);
    return 0;
}
