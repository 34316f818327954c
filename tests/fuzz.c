/* fuzz.c - libFuzzer harnesses for every file parser, one binary per FUZZ_<TARGET> macro
 * (see `make fuzz`): the readers take paths, so each input is written to a file in a
 * private tmpfs folder and read back with the library's own reader.
 *
 *   colmap_bin, colmap_txt  the input is cameras, images and points3D separated by "@@@@"
 *   npy                     poses_bounds.npy (npy_read_f64)
 *   ply                     a 3DGS PLY (ply_read)
 *   scene, ckpt             framed files: with byte 0 even, bytes 1..4 are the version and
 *                           the rest the payload, framed here with the right magic, length
 *                           and CRC so the mutations reach the payload parser; with byte 0
 *                           odd the rest is the file as-is (header and CRC checks)
 *
 * Beyond the sanitizers, a successful read is checked for the invariants the tools rely on. */
#define _GNU_SOURCE   /* memmem */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <sys/stat.h>
#include "core.h"
#include "colmap.h"
#include "import.h"
#include "ply.h"
#include "scene.h"
#include "ckpt.h"

static char dir[256];

static void put(const char *name, const uint8_t *d, size_t n) {
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "wb");
    if (!f) { perror(p); abort(); }
    if (n && fwrite(d, 1, n, f) != n) abort();
    fclose(f);
}
static const char *path(const char *name) {
    static char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return p;
}
#define REQUIRE(c) do { if (!(c)) { fprintf(stderr, "fuzz: invariant failed: %s\n", #c); abort(); } } while (0)

static void cleanup(void) {
    static const char *names[] = {"cameras.bin", "images.bin", "points3D.bin", "cameras.txt", "images.txt",
                                  "points3D.txt", "poses_bounds.npy", "in.ply", "in.scene", "in.ckpt"};
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) unlink(path(names[i]));
    rmdir(dir);
}
int LLVMFuzzerInitialize(int *argc, char ***argv) {
    snprintf(dir, sizeof dir, "%s/tgfuzz.%d", access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp", (int)getpid());
    mkdir(dir, 0700);
    atexit(cleanup);
    return 0;
}

#if defined(FUZZ_COLMAP_BIN) || defined(FUZZ_COLMAP_TXT)
static void check_model(const ColmapModel *m) {
    REQUIRE(m->n_cameras >= 0 && m->n_images >= 0 && m->n_points >= 0);
    for (int i = 0; i < m->n_cameras; i++) REQUIRE(colmap_model_nparams(m->cameras[i].model) > 0);
    for (int i = 0; i < m->n_images; i++) REQUIRE(memchr(m->images[i].name, 0, sizeof m->images[i].name));
    for (int i = 0; i < m->n_images; i++)   /* every observation readable */
        for (uint64_t k = 0; k < m->images[i].n_obs; k++) { volatile double x = m->images[i].obs[k].x; (void)x; }
    for (int i = 0; i < m->n_points; i++)
        for (uint64_t k = 0; k < m->points[i].track_len; k++) { volatile uint32_t x = m->points[i].track[k].image_id; (void)x; }
}
int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) {
#ifdef FUZZ_COLMAP_BIN
    static const char *names[3] = {"cameras.bin", "images.bin", "points3D.bin"};
#else
    static const char *names[3] = {"cameras.txt", "images.txt", "points3D.txt"};
#endif
    const uint8_t *p = d, *end = d + n;
    for (int k = 0; k < 3; k++) {
        const uint8_t *q = k < 2 ? memmem(p, (size_t)(end - p), "@@@@", 4) : NULL;
        size_t len = q ? (size_t)(q - p) : (size_t)(end - p);
        put(names[k], p, len);
        p = q ? q + 4 : end;
    }
    ColmapModel m;
#ifdef FUZZ_COLMAP_BIN
    int rc = colmap_read_bin(dir, &m);
#else
    int rc = colmap_read_txt(dir, &m);
#endif
    if (rc == 0) { check_model(&m); colmap_free(&m); }
    else REQUIRE(strstr(tg_errmsg(), dir) || strstr(tg_errmsg(), "out of memory"));
    return 0;
}
#endif

#ifdef FUZZ_NPY
int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) {
    put("poses_bounds.npy", d, n);
    double *v = NULL; int rows = 0, cols = 0;
    if (npy_read_f64(path("poses_bounds.npy"), &v, &rows, &cols) == 0) {
        REQUIRE(rows >= 0 && cols >= 0);
        double s = 0;
        for (long i = 0; i < (long)rows * cols; i++) s += v[i];   /* every value readable */
        (void)s;
        free(v);
    } else REQUIRE(strstr(tg_errmsg(), "poses_bounds.npy"));
    return 0;
}
#endif

#ifdef FUZZ_PLY
int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) {
    put("in.ply", d, n);
    Gaussians gs;
    if (ply_read(path("in.ply"), &gs) == 0) {
        REQUIRE(gs.n >= 0 && gs.n <= gs.cap);
        REQUIRE(gs.sh_degree >= 0 && gs.sh_degree <= 3);
        gs_free(&gs);
    } else REQUIRE(strstr(tg_errmsg(), "in.ply"));
    return 0;
}
#endif

#if defined(FUZZ_SCENE) || defined(FUZZ_CKPT)
static size_t framed(const uint8_t *d, size_t n, const char magic[8], uint8_t **out) {
    if (n == 0) { *out = NULL; return 0; }
    if (d[0] & 1) { *out = malloc(n); memcpy(*out, d + 1, n - 1); return n - 1; }
    uint32_t ver = 1;
    d++; n--;
    if (n >= 4) { memcpy(&ver, d, 4); d += 4; n -= 4; }
    size_t m = 24 + n;
    uint8_t *b = malloc(m);
    uint64_t len = n;
    memcpy(b, magic, 8); memcpy(b + 8, &ver, 4); memcpy(b + 12, &len, 8);
    if (n) memcpy(b + 20, d, n);
    uint32_t crc = tg_crc32(0, b, m - 4);
    memcpy(b + m - 4, &crc, 4);
    *out = b;
    return m;
}
/* the input, framed as above, written to name; returns its path */
static const char *put_framed(const char *name, const char magic[8], const uint8_t *d, size_t n) {
    uint8_t *b;
    size_t m = framed(d, n, magic, &b);
    put(name, b, m);
    free(b);
    return path(name);
}
#endif

#ifdef FUZZ_SCENE
int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) {
    Scene s;
    if (scene_read(put_framed("in.scene", "TGSSCEN1", d, n), &s) == 0) {
        REQUIRE(s.n_images >= 0 && s.n_points >= 0);
        for (int i = 0; i < s.n_images; i++) {
            REQUIRE(s.img[i].w > 0 && s.img[i].h > 0 && s.img[i].split >= 0 && s.img[i].split <= SPLIT_UNUSED);
            REQUIRE(memchr(s.img[i].name, 0, sizeof s.img[i].name) && memchr(s.img[i].path, 0, sizeof s.img[i].path));
        }
        scene_free(&s);
    } else REQUIRE(strstr(tg_errmsg(), "in.scene"));
    return 0;
}
#endif

#ifdef FUZZ_CKPT
int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) {
    Gaussians gs;
    static CkptMeta meta;
    if (ckpt_read(put_framed("in.ckpt", "TGSCKPT1", d, n), &gs, &meta) == 0) {
        REQUIRE(gs.n >= 0 && gs.n <= gs.cap);
        REQUIRE(gs.sh_degree >= 0 && gs.sh_degree <= 3);
        REQUIRE(meta.n_stack >= 0 && meta.n_stack <= 4096);
        REQUIRE(memchr(meta.opts, 0, sizeof meta.opts) && memchr(meta.scene_id, 0, sizeof meta.scene_id));
        gs_free(&gs);
        ckpt_meta_free_gnn(&meta);
    } else REQUIRE(strstr(tg_errmsg(), "in.ckpt"));
    return 0;
}
#endif

#ifdef FUZZ_STANDALONE
/* the regression runner make test uses (no clang needed): each argument is an input file
 * or a folder of them, fed to the harness once */
#include <dirent.h>
static int run_file(const char *p) {
    uint8_t *d; size_t n;
    if (tg_read_file(p, &d, &n) < 0) { fprintf(stderr, "%s\n", tg_errmsg()); return 1; }
    LLVMFuzzerTestOneInput(d, n);
    free(d);
    return 0;
}
int main(int argc, char **argv) {
    LLVMFuzzerInitialize(&argc, &argv);
    int files = 0, bad = 0;
    for (int i = 1; i < argc; i++) {
        DIR *dd = opendir(argv[i]);
        if (!dd) { bad += run_file(argv[i]); files++; continue; }
        struct dirent *e;
        while ((e = readdir(dd))) {
            if (e->d_name[0] == '.') continue;
            char p[4096];
            snprintf(p, sizeof p, "%s/%s", argv[i], e->d_name);
            bad += run_file(p); files++;
        }
        closedir(dd);
    }
    printf("%d inputs, %d unreadable\n", files, bad);
    return bad != 0;
}
#endif
