/* ply.h - the standard 3DGS PLY (binary little-endian, the reference's property layout:
 * x y z nx ny nz f_dc_0..2 f_rest_0..44 opacity scale_0..2 rot_0..3; opacity as a logit,
 * log scales, f_rest channel-major: f_rest_{c*15 + k-1} = SH coefficient k of channel c). */
#ifndef TG_PLY_H
#define TG_PLY_H
#include "gauss.h"

int ply_write(const char *path, const Gaussians *gs);
/* reads any binary little-endian vertex PLY with those properties (any order, float or
 * double; f_rest may hold 0, 9, 24 or 45 values, fixing the SH degree) */
int ply_read(const char *path, Gaussians *gs);

/* the compact ".splat" layout many web viewers read: 32 bytes per Gaussian, most important
 * first (volume x opacity, descending; ties by index): f32 position[3], f32 linear scale[3],
 * u8 RGBA (colour = 0.5 + C0 x SH DC, alpha = opacity, x 255, clamped), u8 rotation
 * (w, x, y, z) of the unit quaternion as q x 128 + 128, clamped. View-dependent colour
 * (SH degree >= 1) is dropped by the format. */
int splat_write(const char *path, const Gaussians *gs);
#endif
