/* sfm.h - from a folder of photos to an undistorted COLMAP model on the CPU: COLMAP's
 * feature_extractor, a matcher, mapper, the largest model, image_undistorter (GPU off).
 * The reconstruction is kept in WORK/sfm and reused by a later call with the same options
 * and images (COLMAP's matching and mapping are not reproducible, so a rerun must not make
 * another scene); other options or images on the same folder are refused. */
#ifndef TG_SFM_H
#define TG_SFM_H

enum { SFM_FEATURES, SFM_MATCHER, SFM_MAPPER, SFM_UNDISTORT, SFM_NSTAGES };

/* the exhaustive matcher is chosen up to this many images (auto), the sequential above */
#define SFM_EXHAUSTIVE_MAX 200

typedef struct {
    const char *dir;            /* DIR/images holds the photos */
    const char *work;           /* the reconstruction lives in WORK/sfm */
    const char *camera_model;   /* SIMPLE_RADIAL, OPENCV, PINHOLE, ... (COLMAP's names) */
    int single_camera;          /* 1: one camera shared by every image */
    int max_image_size;         /* SIFT extraction: longest side in pixels (0: COLMAP's 3200) */
    const char *matcher;        /* "auto", "exhaustive", "sequential" */
    int overlap;                /* sequential: each image is matched with this many next ones */
    double min_registered;      /* fewer registered images than this share of the photos fails */
    int threads;                /* 0: COLMAP's default (all cores) */
    const char *colmap_exe;
    /* called after each stage (reused: the stage's output came from an earlier call) */
    void (*progress)(void *ctx, const char *stage, double seconds, int reused);
    void *ctx;
} SfmOpts;

typedef struct {
    int images, registered, models, points;
    double mean_reproj_px;      /* over all observations of the chosen model's points */
    double seconds[SFM_NSTAGES];
    int reused[SFM_NSTAGES];
    char matcher[16];           /* the matcher that ran */
    int n_unregistered;
    char **unregistered;        /* photo names missing from the chosen model */
    char model_dir[4096];       /* the undistorted COLMAP folder (images/, sparse/) */
    char log[4096];             /* COLMAP's own output */
} SfmReport;

extern const char *const sfm_stage_names[SFM_NSTAGES];

/* 0 and r filled, or -1 + tg_err (naming the log where COLMAP failed); r is freed by
 * sfm_report_free in both cases */
int sfm_reconstruct(const SfmOpts *o, SfmReport *r);
void sfm_report_free(SfmReport *r);
#endif
