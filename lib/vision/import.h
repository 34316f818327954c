/* import.h - building a Scene from an LLFF folder or a COLMAP model, the sparse-view
 * split, undistortion/resizing, and the initial point cloud (COLMAP triangulation with
 * known poses, random box, or the model's points). Used by cmd/colmap-import.c. */
#ifndef TG_IMPORT_H
#define TG_IMPORT_H
#include "scene.h"
#include "colmap.h"
#include "flow.h"

/* .npy reader: 2-D little-endian float64 or float32, C order; *out [rows,cols], caller frees */
int npy_read_f64(const char *path, double **out, int *rows, int *cols);

typedef struct {
    const char *llff;           /* LLFF folder (poses_bounds.npy + images_N/) or NULL */
    const char *colmap;         /* COLMAP folder (sparse/0 + images/) or NULL */
    const char *work;           /* folder for resized images and COLMAP runs */
    int views;                  /* training views, 0 = all non-test */
    int downsample;             /* 1, 2, 4, 8, ... */
    const char *init;           /* "colmap", "random", "sparse", "flow", "none" */
    int init_points;            /* random: number of points; flow: keep at most this many (0 = all) */
    int flow_near;              /* flow: neighbour views per view */
    int flow_pick_near;         /* flow: 1: a pixel keeps its nearest neighbour's estimate (0: the least sensitive) */
    double flow_epi_px;         /* flow: epipolar distance threshold, pixels */
    int flow_method;            /* flow: FLOW_* (flow.h) */
    int flow_preset;            /* flow: DIS preset 0..3 */
    int stereo_max_disp;        /* flow with FLOW_SGBM or FLOW_SWEEP: the largest disparity (0: width / 4) */
    double sweep_ncc;           /* flow with FLOW_SWEEP: the lowest NCC kept (0: 0.5) */
    int stereo_speckle_off;     /* flow with FLOW_SGBM: keep speckles */
    double flow_fb_px;          /* flow: forward-backward consistency threshold, pixels (0: off) */
    double flow_texture;        /* flow: no depth below this 5x5 grey standard deviation (0: off) */
    double flow_sens_max;       /* flow: no pair estimate more sensitive than this (0: off) */
    int flow_consist;           /* flow: agreeing views a depth needs (0: no multi-view check) */
    double flow_consist_rel, flow_consist_px; /* flow: its tolerances (0: 0.01, 1 px) */
    int flow_thin;              /* flow: FLOW_THIN_* */
    int flow_fill;              /* flow: 1, 2 fill the pixels without a depth (FlowInitOpts.fill) */
    const char *depth_ref;      /* flow: a scene whose points score the depth maps (or NULL) */
    FlowInitStats *flow_stats;       /* flow: filled when not NULL */
    uint64_t seed;
    int threads;
    const char *colmap_exe;     /* "colmap" */
} ImportOpts;

int import_scene(const ImportOpts *o, Scene *s);

/* file helpers: is_dir/is_file (1 or 0), mkdirs (mkdir -p; 0 or -1 + tg_err) */
int is_dir(const char *p);
int is_file(const char *p);
int mkdirs(const char *p);
/* the image files of dir (png, jpg, jpeg, exr, tif, tiff; any case), sorted by name: their
 * count, or -1 + tg_err; the caller frees each name and the array */
int list_images(const char *dir, char ***names);

/* run argv with stdout/stderr appended to log; returns the exit status or -1 */
int run_logged(const char *log, char *const argv[]);

/* COLMAP triangulation of the training views with their known poses (feature_extractor,
 * exhaustive_matcher, point_triangulator; GPU off); the model lands in work/triangulated */
int triangulate_train_views(const ImportOpts *o, Scene *s);

#endif
