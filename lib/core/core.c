/* core.c - errors, allocation, RNG, CRC-32, little-endian buffers, atomic files. */
#define _GNU_SOURCE
#include "core.h"
#include <math.h>
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static _Thread_local char errbuf[1024];

int tg_err(const char *fmt, ...) {
    char tmp[sizeof errbuf];   /* the arguments may be tg_errmsg() itself: format aside, then copy */
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    memcpy(errbuf, tmp, sizeof errbuf);
    return -1;
}
const char *tg_errmsg(void) { return errbuf[0] ? errbuf : "unknown error"; }

static void log_stderr(int level, const char *line, void *user) { (void)level; (void)user; fputs(line, stderr); }
static tg_log_fn log_fn = log_stderr;
static void *log_user;
void tg_set_log(tg_log_fn fn, void *user) { log_fn = fn ? fn : log_stderr; log_user = fn ? user : NULL; }
void tg_log(int level, const char *fmt, ...) {
    char line[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    log_fn(level, line, log_user);
}

void *tg_alloc(size_t n) {
    void *p = NULL;
    if (n == 0) n = 64;
    n = (n + 63) & ~(size_t)63;
    if (posix_memalign(&p, 64, n) != 0) { tg_err("out of memory (%zu bytes)", n); return NULL; }
    memset(p, 0, n);
    return p;
}
void tg_free(void *p) { free(p); }

/* ---- xoshiro128** (Blackman & Vigna), seeded by splitmix64 */
static uint64_t splitmix64(uint64_t *x) {
    uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}
void tg_rng_seed(tg_rng *r, uint64_t seed) {
    uint64_t a = splitmix64(&seed), b = splitmix64(&seed);
    r->s[0] = (uint32_t)a; r->s[1] = (uint32_t)(a >> 32);
    r->s[2] = (uint32_t)b; r->s[3] = (uint32_t)(b >> 32);
    if (!(r->s[0] | r->s[1] | r->s[2] | r->s[3])) r->s[0] = 1;
}
static inline uint32_t rotl(uint32_t x, int k) { return (x << k) | (x >> (32 - k)); }
uint32_t tg_rng_u32(tg_rng *r) {
    uint32_t *s = r->s, res = rotl(s[1] * 5, 7) * 9, t = s[1] << 9;
    s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3]; s[2] ^= t; s[3] = rotl(s[3], 11);
    return res;
}
float tg_rng_uniform(tg_rng *r) { return (tg_rng_u32(r) >> 8) * (1.0f / 16777216.0f); }
float tg_rng_normal(tg_rng *r) {
    float u1 = ((tg_rng_u32(r) >> 8) + 1) * (1.0f / 16777217.0f), u2 = tg_rng_uniform(r);
    return sqrtf(-2.0f * logf(u1)) * cosf(6.28318530718f * u2);
}

/* ---- CRC-32, reflected 0xEDB88320, table built once */
static uint32_t crc_table[256];
static void crc_init(void) {
    for (uint32_t i = 0; i < 256; i++) {
        uint32_t c = i;
        for (int k = 0; k < 8; k++) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        crc_table[i] = c;
    }
}
uint32_t tg_crc32(uint32_t crc, const void *buf, size_t n) {
    if (!crc_table[1]) crc_init();
    const uint8_t *p = buf;
    crc = ~crc;
    while (n--) crc = crc_table[(crc ^ *p++) & 0xff] ^ (crc >> 8);
    return ~crc;
}

/* ---- little-endian buffer */
void tg_buf_put(tg_buf *b, const void *src, size_t n) {
    if (b->fail) return;
    if (b->n + n > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->n + n) cap *= 2;
        uint8_t *p = realloc(b->p, cap);
        if (!p) { b->fail = 1; tg_err("out of memory"); return; }
        b->p = p; b->cap = cap;
    }
    if (n) memcpy(b->p + b->n, src, n);   /* src may be NULL when n == 0 */
    b->n += n;
}
void tg_buf_u8(tg_buf *b, uint8_t v) { tg_buf_put(b, &v, 1); }
void tg_buf_u16(tg_buf *b, uint16_t v) { uint8_t x[2] = {v, v >> 8}; tg_buf_put(b, x, 2); }
void tg_buf_u32(tg_buf *b, uint32_t v) {
    uint8_t x[4] = {v, v >> 8, v >> 16, v >> 24};
    tg_buf_put(b, x, 4);
}
void tg_buf_u64(tg_buf *b, uint64_t v) { tg_buf_u32(b, (uint32_t)v); tg_buf_u32(b, (uint32_t)(v >> 32)); }
void tg_buf_f32(tg_buf *b, float v) { uint32_t u; memcpy(&u, &v, 4); tg_buf_u32(b, u); }
void tg_buf_f64(tg_buf *b, double v) { uint64_t u; memcpy(&u, &v, 8); tg_buf_u64(b, u); }
void tg_buf_f32s(tg_buf *b, const float *v, size_t n) {
#if __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    tg_buf_put(b, v, n * 4);
#else
    for (size_t i = 0; i < n; i++) tg_buf_f32(b, v[i]);
#endif
}
void tg_buf_str(tg_buf *b, const char *s) {
    uint32_t n = (uint32_t)strlen(s);
    tg_buf_u32(b, n);
    tg_buf_put(b, s, n);
}
void tg_buf_free(tg_buf *b) { free(b->p); b->p = NULL; b->n = b->cap = 0; }

/* ---- reader */
int tg_rd_get(tg_rd *r, void *dst, size_t n) {
    if (r->fail || n > r->n - r->off) { r->fail = 1; memset(dst, 0, n); return -1; }
    memcpy(dst, r->p + r->off, n);
    r->off += n;
    return 0;
}
uint8_t tg_rd_u8(tg_rd *r) { uint8_t v; tg_rd_get(r, &v, 1); return v; }
uint16_t tg_rd_u16(tg_rd *r) { uint8_t x[2]; tg_rd_get(r, x, 2); return (uint16_t)(x[0] | x[1] << 8); }
uint32_t tg_rd_u32(tg_rd *r) {
    uint8_t x[4]; tg_rd_get(r, x, 4);
    return (uint32_t)x[0] | (uint32_t)x[1] << 8 | (uint32_t)x[2] << 16 | (uint32_t)x[3] << 24;
}
uint64_t tg_rd_u64(tg_rd *r) { uint64_t lo = tg_rd_u32(r); return lo | (uint64_t)tg_rd_u32(r) << 32; }
int32_t tg_rd_i32(tg_rd *r) { return (int32_t)tg_rd_u32(r); }
int64_t tg_rd_i64(tg_rd *r) { return (int64_t)tg_rd_u64(r); }
float tg_rd_f32(tg_rd *r) { uint32_t u = tg_rd_u32(r); float f; memcpy(&f, &u, 4); return f; }
double tg_rd_f64(tg_rd *r) { uint64_t u = tg_rd_u64(r); double f; memcpy(&f, &u, 8); return f; }
int tg_rd_f32s(tg_rd *r, float *dst, size_t n) {
    if (r->fail || n > (r->n - r->off) / 4) { r->fail = 1; return -1; }
#if __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    memcpy(dst, r->p + r->off, n * 4);
    r->off += n * 4;
#else
    for (size_t i = 0; i < n; i++) dst[i] = tg_rd_f32(r);
#endif
    return 0;
}

int tg_rd_str(tg_rd *r, char *dst, size_t cap) {
    uint32_t n = tg_rd_u32(r);
    dst[0] = 0;
    if (r->fail || n >= cap) { r->fail = 1; return -1; }
    tg_rd_get(r, dst, n);
    dst[n] = 0;
    return r->fail ? -1 : 0;
}

/* ---- files */
int tg_read_file(const char *path, uint8_t **data, size_t *n) {
    FILE *f = fopen(path, "rb");
    if (!f) return tg_err("cannot open '%s': %s", path, strerror(errno));
    uint8_t *p = NULL;
    size_t len = 0, cap = 0;
    for (;;) {
        if (len == cap) {
            cap = cap ? cap * 2 : 1 << 16;
            uint8_t *q = realloc(p, cap);
            if (!q) { free(p); fclose(f); return tg_err("'%s': out of memory", path); }
            p = q;
        }
        size_t got = fread(p + len, 1, cap - len, f);
        len += got;
        if (got == 0) break;
    }
    int bad = ferror(f);
    fclose(f);
    if (bad) { free(p); return tg_err("cannot read '%s': %s", path, strerror(errno)); }
    *data = p; *n = len;
    return 0;
}

int tg_write_atomic(const char *path, const void *data, size_t n) {
    char tmp[4096];
    if (snprintf(tmp, sizeof tmp, "%s.tmp.%d", path, (int)getpid()) >= (int)sizeof tmp)
        return tg_err("path too long: '%s'", path);
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return tg_err("cannot create '%s': %s", tmp, strerror(errno));
    const uint8_t *p = data;
    size_t left = n;
    while (left) {
        ssize_t w = write(fd, p, left);
        if (w < 0) {
            if (errno == EINTR) continue;
            int e = errno; close(fd); unlink(tmp);
            return tg_err("cannot write '%s': %s", path, strerror(e));
        }
        p += w; left -= (size_t)w;
    }
    if (fsync(fd) != 0 || close(fd) != 0) {
        int e = errno; unlink(tmp);
        return tg_err("cannot write '%s': %s", path, strerror(e));
    }
    if (rename(tmp, path) != 0) {
        int e = errno; unlink(tmp);
        return tg_err("cannot rename '%s' to '%s': %s", tmp, path, strerror(e));
    }
    return 0;
}

int tg_write_framed(const char *path, const char magic[8], uint32_t version, const tg_buf *payload) {
    if (payload->fail) return tg_err("'%s': out of memory building file", path);
    tg_buf b = {0};
    tg_buf_put(&b, magic, 8);
    tg_buf_u32(&b, version);
    tg_buf_u64(&b, payload->n);
    tg_buf_put(&b, payload->p, payload->n);
    tg_buf_u32(&b, tg_crc32(0, b.p, b.n));
    int rc = b.fail ? tg_err("'%s': out of memory building file", path) : tg_write_atomic(path, b.p, b.n);
    tg_buf_free(&b);
    return rc;
}

int tg_read_framed(const char *path, const char magic[8], uint32_t max_version,
                   uint8_t **data, tg_rd *payload, uint32_t *version) {
    uint8_t *p; size_t n;
    if (tg_read_file(path, &p, &n) < 0) return -1;
    if (n < 24) { free(p); return tg_err("'%s': truncated file (%zu bytes)", path, n); }
    if (memcmp(p, magic, 8) != 0) { free(p); return tg_err("'%s': bad magic (not a %.8s file)", path, magic); }
    tg_rd r = {p, n, 8, 0};
    uint32_t v = tg_rd_u32(&r);
    uint64_t len = tg_rd_u64(&r);
    if (v == 0 || v > max_version) { free(p); return tg_err("'%s': unsupported version %u (max %u)", path, v, max_version); }
    if (len != n - 24) { free(p); return tg_err("'%s': truncated or padded file (payload %llu bytes, file has %zu)", path, (unsigned long long)len, n - 24); }
    tg_rd c = {p + n - 4, 4, 0, 0};
    if (tg_rd_u32(&c) != tg_crc32(0, p, n - 4)) { free(p); return tg_err("'%s': checksum mismatch (corrupt file)", path); }
    *payload = (tg_rd){p + 20, len, 0, 0};
    *data = p;
    if (version) *version = v;
    return 0;
}

double tg_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* JSON string bodies: quote and backslash escaped, control characters dropped; the escaped
 * form of one character into e (0 to 2 bytes) */
static int json_esc_char(char c, char e[2]) {
    if ((unsigned char)c < 0x20) return 0;
    if (c == '"' || c == '\\') { e[0] = '\\'; e[1] = c; return 2; }
    e[0] = c;
    return 1;
}
char *tg_json_esc(const char *s, char *dst, size_t cap) {
    size_t k = 0;
    char e[2];
    for (; *s; s++) {
        int n = json_esc_char(*s, e);
        if (k + (size_t)n >= cap) break;
        memcpy(dst + k, e, (size_t)n);
        k += (size_t)n;
    }
    dst[k] = 0;
    return dst;
}
void tg_buf_json_str(tg_buf *b, const char *s) {
    char e[2];
    tg_buf_put(b, "\"", 1);
    for (; *s; s++) tg_buf_put(b, e, (size_t)json_esc_char(*s, e));
    tg_buf_put(b, "\"", 1);
}

/* ---- rotations (double: camera poses) */
void quat_to_R(const double q[4], double R[9]) {
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    double w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
    R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
}
void R_to_quat(const double R[9], double q[4]) {
    double tr = R[0] + R[4] + R[8];
    if (tr > 0) {
        double s = sqrt(tr + 1) * 2;
        q[0] = 0.25 * s; q[1] = (R[7] - R[5]) / s; q[2] = (R[2] - R[6]) / s; q[3] = (R[3] - R[1]) / s;
    } else if (R[0] > R[4] && R[0] > R[8]) {
        double s = sqrt(1 + R[0] - R[4] - R[8]) * 2;
        q[0] = (R[7] - R[5]) / s; q[1] = 0.25 * s; q[2] = (R[1] + R[3]) / s; q[3] = (R[2] + R[6]) / s;
    } else if (R[4] > R[8]) {
        double s = sqrt(1 + R[4] - R[0] - R[8]) * 2;
        q[0] = (R[2] - R[6]) / s; q[1] = (R[1] + R[3]) / s; q[2] = 0.25 * s; q[3] = (R[5] + R[7]) / s;
    } else {
        double s = sqrt(1 + R[8] - R[0] - R[4]) * 2;
        q[0] = (R[3] - R[1]) / s; q[1] = (R[2] + R[6]) / s; q[2] = (R[5] + R[7]) / s; q[3] = 0.25 * s;
    }
    if (q[0] < 0) for (int k = 0; k < 4; k++) q[k] = -q[k];
}

