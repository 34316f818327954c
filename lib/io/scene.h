/* scene.h - the project's scene file: cameras, poses, image paths at the working
 * resolution, the train/test split and the initial points. Written by colmap-import,
 * read by train and eval-metrics. Magic "TGSSCEN1", little-endian, CRC, atomic. */
#ifndef TG_SCENE_H
#define TG_SCENE_H
#include "core.h"
#include "render.h"

enum { SPLIT_TRAIN = 0, SPLIT_TEST = 1, SPLIT_UNUSED = 2 };

typedef struct {
    char name[256];             /* image file name, the sort key of the split */
    char path[1024];            /* image at the working resolution */
    int w, h;
    double fx, fy, cx, cy;      /* pinhole, COLMAP convention (pixel centre at +0.5) */
    double R[9], t[3];          /* world -> camera (OpenCV axes: x right, y down, z forward) */
    int split;
} SceneImage;

typedef struct {
    int n_images;
    SceneImage *img;
    int n_points;
    float *xyz;                 /* [n_points,3] */
    uint8_t *rgb;               /* [n_points,3] */
    char source[1024];          /* where it came from, free text */
} Scene;

int scene_write(const char *path, const Scene *s);
int scene_read(const char *path, Scene *s);
void scene_free(Scene *s);
/* CRC-32 of the scene file as 8 hex digits: ties a checkpoint to its scene */
int scene_id(const char *path, char out[9]);

/* The sparse-view protocol: n images sorted by name; test = index % 8 == 0; train =
 * rint(linspace(0, len(rest) - 1, views)) over the rest (round half to even);
 * views == 0: every non-test image. split[i] for the i-th image in sorted order. */
int split_views(int n, int views, int *split);
/* sorts s->img by name, then applies split_views */
int scene_apply_split(Scene *s, int views);

Cam scene_cam(const SceneImage *im);
/* the camera between a and b at t in [0, 1] (a's intrinsics and size): slerp of the rotation,
 * lerp of the centre */
SceneImage scene_cam_between(const SceneImage *a, const SceneImage *b, double t);
/* 1.1 x max distance of the training camera centres from their mean (reference extent) */
double scene_extent(const Scene *s);
int scene_count(const Scene *s, int split);
#endif
