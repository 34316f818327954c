/* figure.h - contact sheets for the reports: one row per view, panels side by side
 * (ground truth | render | absolute error heat map | depth), box-downscaled, 8-bit PNG. */
#ifndef TG_FIGURE_H
#define TG_FIGURE_H
#include <stdint.h>
#include <stddef.h>

typedef struct {
    int rows, cols, w, h, scale, gap;   /* panel size w x h before downscaling by scale */
    int vw, vh;                         /* size of the view being drawn (<= w x h; sheet_view) */
    int W, H;                           /* sheet size */
    uint8_t *px;                        /* [H,W,3] */
} Sheet;

int sheet_init(Sheet *s, int rows, int cols, int w, int h, int scale);
/* the next panels come from a vw x vh view (at most the panel size; the rest of the panel
 * stays white): views of different sizes share a sheet sized for the largest */
int sheet_view(Sheet *s, int vw, int vh);
/* the sheet_put_* return 0, or -1 with tg_err set (out of memory); planar RGB [3,vh,vw] in [0,1] */
int sheet_put_rgb(Sheet *s, int row, int col, const float *rgb);
/* a scalar map through the heat colour map: v in [lo, hi] -> dark..bright; mask[i] == 0
 * (if mask) is drawn black */
int sheet_put_heat(Sheet *s, int row, int col, const float *v, float lo, float hi, const uint8_t *mask);
int sheet_write(const Sheet *s, const char *path);
void sheet_free(Sheet *s);

void heat_colour(float t, uint8_t out[3]);   /* t in [0,1] (clamped): black-purple-orange-yellow */
/* per-view panels of eval-metrics: the mean absolute 8-bit error and the inverse depth
 * (normalized by its 2nd..98th percentile over pixels with alpha >= 0.5) */
int sheet_put_error(Sheet *s, int row, int col, const float *a, const float *b, size_t np);
int sheet_put_depth(Sheet *s, int row, int col, const float *depth, const float *alpha, size_t np);
#endif
