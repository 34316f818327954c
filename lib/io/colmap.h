/* colmap.h - COLMAP sparse models (cameras, images, points3D) in binary and text form,
 * following COLMAP's own readers/writers (src/base/reconstruction.cc). */
#ifndef TG_COLMAP_H
#define TG_COLMAP_H
#include "core.h"

enum { CM_SIMPLE_PINHOLE = 0, CM_PINHOLE = 1, CM_SIMPLE_RADIAL = 2, CM_RADIAL = 3, CM_OPENCV = 4 };

typedef struct { uint32_t id; int model; uint64_t w, h; double params[8]; } ColmapCamera;
typedef struct { double x, y; int64_t point3d; } ColmapObs;
typedef struct {
    uint32_t id, camera_id;
    double q[4], t[3];          /* world -> camera, q = (w,x,y,z) */
    char name[256];
    uint64_t n_obs;
    ColmapObs *obs;
} ColmapImage;
typedef struct { uint32_t image_id, point2d; } ColmapTrackEl;
typedef struct {
    uint64_t id;
    double xyz[3];
    uint8_t rgb[3];
    double error;
    uint64_t track_len;
    ColmapTrackEl *track;
} ColmapPoint;
typedef struct {
    int n_cameras, n_images, n_points;
    ColmapCamera *cameras;
    ColmapImage *images;
    ColmapPoint *points;
} ColmapModel;

int colmap_model_nparams(int model);     /* -1 for unsupported models */
const char *colmap_model_name(int model);
int colmap_model_from_name(const char *name);

/* reads DIR/{cameras,images,points3D}.bin, or the .txt files when no .bin exist */
int colmap_read(const char *dir, ColmapModel *m);
int colmap_read_bin(const char *dir, ColmapModel *m);
int colmap_read_txt(const char *dir, ColmapModel *m);
int colmap_write_bin(const char *dir, const ColmapModel *m);
int colmap_write_txt(const char *dir, const ColmapModel *m);
void colmap_free(ColmapModel *m);
const ColmapCamera *colmap_camera(const ColmapModel *m, uint32_t id);
#endif
