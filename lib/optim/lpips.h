/* lpips.h - LPIPS (Zhang et al. 2018, v0.1) in C: the AlexNet or VGG16 feature layers of
 * torchvision and the LPIPS linear layers, read from one weights file.
 *
 * d(a, b) = sum_l mean_hw( w_l . (n(f_l(a)) - n(f_l(b)))^2 ), f_l the ReLU outputs at the
 * five taps (alex: relu1..relu5; vgg: relu1_2, 2_2, 3_3, 4_3, 5_3), n() the unit norm
 * over channels (eps 1e-10), inputs mapped [0,1] -> [-1,1] then (x - shift) / scale with
 * shift (-.030, -.088, -.188), scale (.458, .448, .450), as the lpips package does.
 *
 * Weights file "TGLPIPS1" (the project's framing: magic, u32 version, u64 length, payload,
 * CRC-32), payload little-endian: u32 net (0 alex, 1 vgg), u32 nconv, per conv u32 cout,
 * cin, k then f32 weight [cout, cin, k, k] and f32 bias [cout]; u32 nlin (5), per lin u32 c
 * then f32 [c]. tests/lpips_convert.py writes it from torchvision + LPIPS .pth files. */
#ifndef TG_LPIPS_H
#define TG_LPIPS_H
#include "core.h"

enum { LPIPS_ALEX = 0, LPIPS_VGG = 1 };

typedef struct { int cout, cin, k; float *w, *b; } LpipsConv;
typedef struct {
    int net, nconv;
    LpipsConv conv[13];
    int lin_c[5];
    float *lin[5];
    uint8_t *blob;
} Lpips;

int lpips_load(const char *path, Lpips *m);
void lpips_free(Lpips *m);
/* a, b: [3, h, w] in [0, 1]; returns the distance, or a negative value with tg_err set */
double lpips_distance(const Lpips *m, const float *a, const float *b, int w, int h, int threads);
const char *lpips_net_name(int net);
#endif
