/* core.h - shared basics: the numeric type, errors, little-endian bytes,
 * CRC-32, atomic files, the deterministic RNG, the fast exponential.
 *
 * The differentiable code (render, loss) is written against `real`, which is
 * float in the library and double when compiled with -DTG_DOUBLE for the
 * finite-difference gradient checks (tests/gradcheck.c). */
#ifndef TG_CORE_H
#define TG_CORE_H
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <math.h>

#ifdef TG_DOUBLE
typedef double real;
#define R_EXP(x) exp(x)
#define R_SQRT(x) sqrt(x)
#define R_CEIL(x) ceil(x)
#define R_LOG(x) log(x)
#define R_ABS(x) fabs(x)
#else
typedef float real;
#define R_EXP(x) tg_expf(x)
#define R_SQRT(x) sqrtf(x)
#define R_CEIL(x) ceilf(x)
#define R_LOG(x) logf(x)
#define R_ABS(x) fabsf(x)
#endif

/* ---- errors: lib functions return <0 and set a message; commands print it */
int tg_err(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
const char *tg_errmsg(void);

/* ---- messages: warnings and progress of lib code go through one callback (default: the
 * line on stderr); a command or a host program may take them (NULL restores the default) */
enum { TG_LOG_INFO, TG_LOG_WARN };
typedef void (*tg_log_fn)(int level, const char *line, void *user);
void tg_set_log(tg_log_fn fn, void *user);
void tg_log(int level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* ---- memory */
void *tg_alloc(size_t n);          /* zeroed, 64-byte aligned; NULL + tg_err on failure */
void tg_free(void *p);

/* ---- fast, vectorizable expf: |rel err| < 2e-7 over the range used.
 * Clamps x below at -87; inf above ~88.7, NaN for NaN. */
static inline float tg_expf(float x) {
    x = x < -87.0f ? -87.0f : x;
    float k = __builtin_floorf(x * 1.44269504f + 0.5f);
    float r = x - k * 0.693359375f + k * 2.12194440e-4f;  /* Cody-Waite */
    float p = 1.9875691500e-4f;
    p = p * r + 1.3981999507e-3f;
    p = p * r + 8.3334519073e-3f;
    p = p * r + 4.1665795894e-2f;
    p = p * r + 1.6666665459e-1f;
    p = p * r + 5.0000001201e-1f;
    p = p * r * r + r + 1.0f;
    union { float f; int32_t i; } u;
    /* k >= -126 after the clamp; k >= 128 (x > 88.7) gives inf, and a NaN x gives NaN
     * (p is NaN) without a float->int conversion of NaN */
    u.i = ((k < 128.0f ? (int32_t)k : 128) + 127) << 23;
    return p * u.f;
}

/* ---- RNG: xoshiro128** state is 4 words, serialized in checkpoints */
typedef struct { uint32_t s[4]; } tg_rng;
void tg_rng_seed(tg_rng *r, uint64_t seed);
uint32_t tg_rng_u32(tg_rng *r);
float tg_rng_uniform(tg_rng *r);    /* [0,1) */
float tg_rng_normal(tg_rng *r);     /* N(0,1), Box-Muller, one value per call */

/* ---- CRC-32 (IEEE) */
uint32_t tg_crc32(uint32_t crc, const void *buf, size_t n);

/* ---- byte buffer for building little-endian files in memory */
typedef struct { uint8_t *p; size_t n, cap; int fail; } tg_buf;
void tg_buf_put(tg_buf *b, const void *src, size_t n);
void tg_buf_u8(tg_buf *b, uint8_t v);
void tg_buf_u16(tg_buf *b, uint16_t v);
void tg_buf_u32(tg_buf *b, uint32_t v);
void tg_buf_u64(tg_buf *b, uint64_t v);
void tg_buf_f32(tg_buf *b, float v);
void tg_buf_f64(tg_buf *b, double v);
void tg_buf_f32s(tg_buf *b, const float *v, size_t n);
void tg_buf_str(tg_buf *b, const char *s);   /* u32 length + bytes */
void tg_buf_free(tg_buf *b);
void tg_buf_json_str(tg_buf *b, const char *s);              /* "..." with \" and \\ escaped */
char *tg_json_esc(const char *s, char *dst, size_t cap);     /* the same body into dst; returns dst */

/* ---- reader over a byte range; every read checks bounds and sets fail */
typedef struct { const uint8_t *p; size_t n, off; int fail; } tg_rd;
int tg_rd_get(tg_rd *r, void *dst, size_t n);
uint8_t tg_rd_u8(tg_rd *r);
uint16_t tg_rd_u16(tg_rd *r);
uint32_t tg_rd_u32(tg_rd *r);
uint64_t tg_rd_u64(tg_rd *r);
int32_t tg_rd_i32(tg_rd *r);
int64_t tg_rd_i64(tg_rd *r);
float tg_rd_f32(tg_rd *r);
double tg_rd_f64(tg_rd *r);
int tg_rd_f32s(tg_rd *r, float *dst, size_t n);
int tg_rd_str(tg_rd *r, char *dst, size_t cap);   /* u32 length + bytes, NUL-terminated; -1 if it does not fit */

/* ---- files */
int tg_read_file(const char *path, uint8_t **data, size_t *n);  /* caller frees */
/* write to "<path>.tmp.<pid>", fsync, rename over path */
int tg_write_atomic(const char *path, const void *data, size_t n);
/* a framed file: 8-byte magic, u32 version, payload, u32 crc over all before it */
int tg_write_framed(const char *path, const char magic[8], uint32_t version, const tg_buf *payload);
/* reads and validates magic, version <= max_version, crc; *payload points into *data */
int tg_read_framed(const char *path, const char magic[8], uint32_t max_version,
                   uint8_t **data, tg_rd *payload, uint32_t *version);

double tg_now(void);  /* monotonic seconds */

/* rotations of camera poses: unit quaternion (w, x, y, z; normalized first) <-> row-major
 * 3x3, w >= 0 on the way back */
void quat_to_R(const double q[4], double R[9]);
void R_to_quat(const double R[9], double q[4]);
#endif
