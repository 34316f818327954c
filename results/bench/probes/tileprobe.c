/* tileprobe SCENE CKPT: list entries per training view at 16x16 tiles (bin's own count) and
 * what 32x16, 16x32 and 32x32 tiles would hold (a bigger tile is reached iff one of its
 * 16x16 tiles is), summed over the training views. A probe, not project code. */
#include "train.h"
#include <stdlib.h>
int main(int argc, char **argv) {
    Trainer *t = calloc(1, sizeof *t);
    if (trainer_resume(t, argv[1], argv[2], NULL, 1) < 0) { fprintf(stderr, "%s\n", tg_errmsg()); return 1; }
    double e16 = 0, e3216 = 0, e1632 = 0, e3232 = 0, vis = 0, small = 0;
    for (int v = 0; v < t->n_train; v++) {
        Cam cam = scene_cam(&t->scene.img[t->train_idx[v]]);
        GaussIn g = gs_view(&t->gs);
        real bg[3] = {0, 0, 0};
        RenderOut out = {.rgb = t->render};
        if (render_forward(&t->rc, &g, &cam, bg, &out) < 0) { fprintf(stderr, "%s\n", tg_errmsg()); return 1; }
        RenderProj *p = &t->rc.proj;
        for (int i = 0; i < t->gs.n; i++) {
            const int *b = p->brect + 4 * i;
            int nt = (b[2] - b[0]) * (b[3] - b[1]);
            if (nt <= 0) continue;
            vis++;
            e16 += p->bcount[i];
            /* per tile row: the reached columns [c0, c1) */
            int nr = b[3] - b[1], c0s[4096], c1s[4096];
            if (nr > 4096) nr = 4096;
            if (nt <= t->rc.bin_rows_min) { small++; for (int r = 0; r < nr; r++) { c0s[r] = b[0]; c1s[r] = b[2]; } }
            else {
                BinRows br; splat_bin_rows(&p->splat[i], b, &br);
                for (int r = 0; r < nr; r++) splat_bin_cols(&br, b, b[1] + r, &c0s[r], &c1s[r]);
            }
            /* 32 wide: halves of columns per row */
            for (int r = 0; r < nr; r++) if (c1s[r] > c0s[r]) e3216 += (c1s[r] - 1) / 2 - c0s[r] / 2 + 1;
            /* 32 tall: rows paired by (ty / 2); union of the two rows' columns (hull; chords are intervals) */
            for (int r = 0; r < nr; r++) {
                int ty = b[1] + r;
                if (r > 0 && (ty / 2) == ((ty - 1) / 2)) continue;   /* counted with the row above */
                int lo = c0s[r], hi = c1s[r];
                int has2 = r + 1 < nr && (ty + 1) / 2 == ty / 2;
                if (has2 && c1s[r + 1] > c0s[r + 1]) { if (hi <= lo) { lo = c0s[r + 1]; hi = c1s[r + 1]; } else { if (c0s[r + 1] < lo) lo = c0s[r + 1]; if (c1s[r + 1] > hi) hi = c1s[r + 1]; } }
                if (hi > lo) { e1632 += hi - lo; e3232 += (hi - 1) / 2 - lo / 2 + 1; }
            }
        }
    }
    printf("{\"gaussians\": %d, \"views\": %d, \"visible_per_view\": %.0f, \"small_rects\": %.3f, \"entries_16x16\": %.0f, \"32x16\": %.3f, \"16x32\": %.3f, \"32x32\": %.3f}\n",
           t->gs.n, t->n_train, vis / t->n_train, small / vis, e16 / t->n_train, e3216 / e16, e1632 / e16, e3232 / e16);
    return 0;
}
