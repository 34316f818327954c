/* unit - library unit tests, one subcommand each (tests/run.sh drives them):
 *   split                       print the sparse-view split for the 8 LLFF sizes x 3/6/9
 *   colmap [MODEL_DIR]          bin/txt writers and readers round-trip exactly (random model,
 *                               and a real model when given)
 *   files DIR                   scene and checkpoint round-trip; every truncation and a bit
 *                               flip are rejected with a message naming the file
 *   ply DIR                     PLY header layout is the reference's; PLY round trip exact
 *   scenediff A B               two scene files describe the same cameras
 *   flowcmp FLOW_SCENE COLMAP_SCENE  the flow init's points lie near COLMAP's triangulated ones
 *   presets                     train presets and their opacity-reset schedules
 *   reproj SCENE TRI_DIR        points triangulated by --init colmap reproject onto their
 *                               2-D observations in the training views
 *   labels SCENE DIR            seg-labels wrote a label map of the right size for every image
 *                               of the scene, with labels inside labels.json's class count
 *   images DIR                  valid but unusual images (grey, grey + alpha, RGBA, 16-bit,
 *                               an EXIF orientation tag, CMYK JPEG) read as image.h states;
 *                               leaves noise.png and noise.jpg in DIR to be damaged
 *   imgconv SRC DST             SRC re-encoded as DST's extension says (8-bit)
 *   metrics                     8-bit quantization and masked PSNR on known values
 * Each prints "ok ..." or "FAIL ..." lines; exit 1 on any failure. */
#include "colmap.h"
#include "ckpt.h"
#include "image.h"
#include "import.h"
#include "loss.h"
#include "metrics.h"
#include "opts.h"
#include "ply.h"
#include "scene.h"
#include "seg.h"
#include "srb.h"
#include <jpeglib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static int fails = 0;
#define CHECK(cond, ...) do { if (cond) { printf("ok   "); } else { printf("FAIL "); fails++; } printf(__VA_ARGS__); printf("\n"); } while (0)

static int test_split(void) {
    int sizes[] = {20, 34, 42, 62, 26, 25, 41, 55}, views[] = {3, 6, 9};
    for (int a = 0; a < 8; a++)
        for (int b = 0; b < 3; b++) {
            int sp[64];
            if (split_views(sizes[a], views[b], sp) < 0) { printf("FAIL split %d %d: %s\n", sizes[a], views[b], tg_errmsg()); fails++; continue; }
            printf("%d %d:", sizes[a], views[b]);
            for (int i = 0; i < sizes[a]; i++) if (sp[i] == SPLIT_TRAIN) printf(" %d", i);
            printf(" | test:");
            for (int i = 0; i < sizes[a]; i++) if (sp[i] == SPLIT_TEST) printf(" %d", i);
            printf("\n");
        }
    return 0;
}

static int model_equal(const ColmapModel *a, const ColmapModel *b) {
    if (a->n_cameras != b->n_cameras || a->n_images != b->n_images || a->n_points != b->n_points) return 0;
    for (int i = 0; i < a->n_cameras; i++) {
        const ColmapCamera *x = &a->cameras[i], *y = &b->cameras[i];
        if (x->id != y->id || x->model != y->model || x->w != y->w || x->h != y->h) return 0;
        for (int k = 0; k < colmap_model_nparams(x->model); k++) if (x->params[k] != y->params[k]) return 0;
    }
    for (int i = 0; i < a->n_images; i++) {
        const ColmapImage *x = &a->images[i], *y = &b->images[i];
        if (x->id != y->id || x->camera_id != y->camera_id || strcmp(x->name, y->name) || x->n_obs != y->n_obs) return 0;
        for (int k = 0; k < 4; k++) if (x->q[k] != y->q[k]) return 0;
        for (int k = 0; k < 3; k++) if (x->t[k] != y->t[k]) return 0;
        for (uint64_t k = 0; k < x->n_obs; k++)
            if (x->obs[k].x != y->obs[k].x || x->obs[k].y != y->obs[k].y || x->obs[k].point3d != y->obs[k].point3d) return 0;
    }
    for (int i = 0; i < a->n_points; i++) {
        const ColmapPoint *x = &a->points[i], *y = &b->points[i];
        if (x->id != y->id || x->error != y->error || x->track_len != y->track_len || memcmp(x->rgb, y->rgb, 3)) return 0;
        for (int k = 0; k < 3; k++) if (x->xyz[k] != y->xyz[k]) return 0;
        for (uint64_t k = 0; k < x->track_len; k++)
            if (x->track[k].image_id != y->track[k].image_id || x->track[k].point2d != y->track[k].point2d) return 0;
    }
    return 1;
}

static void roundtrip(const char *tag, const ColmapModel *m, const char *dir) {
    ColmapModel b, t;
    int ok = colmap_write_bin(dir, m) == 0 && colmap_read_bin(dir, &b) == 0;
    CHECK(ok && model_equal(m, &b), "colmap %s: binary write/read round trip exact", tag);
    ok = ok && colmap_write_txt(dir, &b) == 0 && colmap_read_txt(dir, &t) == 0;
    CHECK(ok && model_equal(m, &t), "colmap %s: text write/read round trip exact", tag);
    if (ok) { colmap_free(&b); colmap_free(&t); }
}

/* a random model: n cameras of models 0..4 in turn, n images with 3i observations, np points */
static void random_model(ColmapModel *m, int n, int np) {
    tg_rng r;
    tg_rng_seed(&r, 3);
    *m = (ColmapModel){0};
    m->n_cameras = n; m->n_images = n; m->n_points = np;
    m->cameras = calloc(n, sizeof *m->cameras); m->images = calloc(n, sizeof *m->images); m->points = calloc(np, sizeof *m->points);
    for (int i = 0; i < n; i++) {
        ColmapCamera *c = &m->cameras[i];
        c->id = (uint32_t)(i + 1); c->model = i % 5; c->w = 640 + i; c->h = 480 - i;
        for (int k = 0; k < colmap_model_nparams(c->model); k++) c->params[k] = 100 * tg_rng_uniform(&r) + 1e-3 / 3;
        ColmapImage *im = &m->images[i];
        im->id = (uint32_t)(10 + i); im->camera_id = c->id;
        for (int k = 0; k < 4; k++) im->q[k] = tg_rng_normal(&r);
        for (int k = 0; k < 3; k++) im->t[k] = tg_rng_normal(&r) / 7;
        snprintf(im->name, sizeof im->name, "dir/img_%02d.JPG", i);
        im->n_obs = (uint64_t)i * 3;
        im->obs = calloc(i * 3 + 1, sizeof *im->obs);
        for (int k = 0; k < i * 3; k++) im->obs[k] = (ColmapObs){tg_rng_uniform(&r) * 640, tg_rng_uniform(&r) * 480, k % 2 ? -1 : k};
    }
    for (int i = 0; i < np; i++) {
        ColmapPoint *p = &m->points[i];
        p->id = (uint64_t)i * 7 + 1;
        for (int k = 0; k < 3; k++) { p->xyz[k] = tg_rng_normal(&r) * 1e3 / 3; p->rgb[k] = (uint8_t)(tg_rng_u32(&r) >> 24); }
        p->error = tg_rng_uniform(&r);
        p->track_len = (uint64_t)i % 4;
        p->track = calloc(4, sizeof *p->track);
        for (uint64_t k = 0; k < p->track_len; k++) p->track[k] = (ColmapTrackEl){10 + (uint32_t)k, (uint32_t)(k * 2)};
    }
}
/* the fuzzers' seed models (tests/fuzz/corpus): a small random model in DIR/bin and DIR/txt */
static int colmap_seed(const char *dir) {
    ColmapModel m;
    random_model(&m, 5, 6);
    char b[4096], t[4096];
    snprintf(b, sizeof b, "%s/bin", dir); snprintf(t, sizeof t, "%s/txt", dir);
    mkdir(b, 0755); mkdir(t, 0755);
    int rc = colmap_write_bin(b, &m) || colmap_write_txt(t, &m);
    if (rc) { fprintf(stderr, "%s\n", tg_errmsg()); fails++; }
    colmap_free(&m);
    return 0;
}
static int test_colmap(const char *real, const char *tmp) {
    ColmapModel m;
    random_model(&m, 5, 40);
    roundtrip("random model (all 5 camera models)", &m, tmp);
    /* every truncation of every binary file (each record boundary among them) is rejected,
     * naming that file */
    colmap_write_bin(tmp, &m);
    static const char *files[3] = {"cameras.bin", "images.bin", "points3D.bin"};
    for (int f = 0; f < 3; f++) {
        char p[4096];
        snprintf(p, sizeof p, "%s/%s", tmp, files[f]);
        uint8_t *d; size_t n;
        if (tg_read_file(p, &d, &n) < 0) { fails++; continue; }
        int all = 1, named = 1;
        for (size_t cut = 0; cut < n; cut++) {
            tg_write_atomic(p, d, cut);
            ColmapModel x;
            if (colmap_read_bin(tmp, &x) == 0) { all = 0; colmap_free(&x); }
            else if (!strstr(tg_errmsg(), files[f])) named = 0;
        }
        tg_write_atomic(p, d, n);
        free(d);
        CHECK(all && named, "colmap %s: all %zu truncations rejected, each message names the file", files[f], n);
    }
    colmap_free(&m);
    if (real) {
        ColmapModel rm;
        int ok = colmap_read(real, &rm) == 0;
        CHECK(ok, "colmap: reads real model '%s' (%d cameras, %d images, %d points)", real, ok ? rm.n_cameras : 0, ok ? rm.n_images : 0, ok ? rm.n_points : 0);
        if (ok) { roundtrip("real model", &rm, tmp); colmap_free(&rm); }
    }
    return 0;
}

/* truncations at every byte boundary of the header region and at a stride, plus a bit flip */
static void corrupt_checks(const char *tag, const char *path, const char *dir, int (*reader)(const char *)) {
    uint8_t *d; size_t n;
    if (tg_read_file(path, &d, &n) < 0) { printf("FAIL %s: %s\n", tag, tg_errmsg()); fails++; return; }
    char bad[4096];
    snprintf(bad, sizeof bad, "%s/corrupt.bin", dir);
    int all = 1, named = 1, tried = 0;
    for (size_t cut = 0; cut < n; cut += cut < 256 ? 1 : n / 97 + 1) {
        tg_write_atomic(bad, d, cut);
        tried++;
        if (reader(bad) == 0) all = 0;
        else if (!strstr(tg_errmsg(), bad)) named = 0;
    }
    CHECK(all && named, "%s: %d truncations rejected, each message names the file", tag, tried);
    d[n / 2] ^= 0x10;
    tg_write_atomic(bad, d, n);
    int rej = reader(bad) != 0 && strstr(tg_errmsg(), "checksum");
    CHECK(rej, "%s: a flipped bit is rejected (checksum): %s", tag, tg_errmsg());
    memcpy(d, "XXXXXXXX", 8);
    tg_write_atomic(bad, d, n);
    CHECK(reader(bad) != 0 && strstr(tg_errmsg(), "magic"), "%s: wrong magic rejected: %s", tag, tg_errmsg());
    free(d);
    unlink(bad);
}
static int read_scene_only(const char *p) { Scene s; int rc = scene_read(p, &s); if (!rc) scene_free(&s); return rc; }
static int read_ckpt_only(const char *p) {
    Gaussians g; CkptMeta *m = malloc(sizeof *m);
    int rc = ckpt_read(p, &g, m);
    if (!rc) gs_free(&g);
    free(m);
    return rc;
}

static void make_gaussians(Gaussians *gs, int n) {
    memset(gs, 0, sizeof *gs);
    gs_reserve(gs, n);
    gs->n = n; gs->sh_max = 3; gs->sh_degree = 2;
    tg_rng r; tg_rng_seed(&r, 9);
    for (int g = 0; g < P_GROUPS; g++)
        for (size_t i = 0; i < (size_t)n * gs_dim[g]; i++) { gs->p[g][i] = tg_rng_normal(&r); gs->m[g][i] = tg_rng_normal(&r); gs->v[g][i] = tg_rng_uniform(&r); }
    for (int i = 0; i < n; i++) { gs->accum[i] = tg_rng_uniform(&r); gs->denom[i] = (float)i; gs->max_radii[i] = (float)(i % 7); gs->protect_until[i] = i % 3; }
    for (int g = 0; g < P_GROUPS; g++) gs->adam_step[g] = 100 + g;
}
static int gs_equal(const Gaussians *a, const Gaussians *b, int moments) {
    if (a->n != b->n || a->sh_max != b->sh_max) return 0;
    for (int g = 0; g < P_GROUPS; g++) {
        size_t k = (size_t)a->n * gs_dim[g] * sizeof(float);
        if (memcmp(a->p[g], b->p[g], k)) return 0;
        if (moments && (memcmp(a->m[g], b->m[g], k) || memcmp(a->v[g], b->v[g], k) || a->adam_step[g] != b->adam_step[g])) return 0;
    }
    return 1;
}

static int test_files(const char *dir) {
    char p[4096];
    Scene s = {0};
    s.n_images = 3;
    s.img = calloc(3, sizeof *s.img);
    for (int i = 0; i < 3; i++) {
        SceneImage *m = &s.img[i];
        snprintf(m->name, sizeof m->name, "im%d.png", i);
        snprintf(m->path, sizeof m->path, "/data/im%d.png", i);
        m->w = 64; m->h = 48; m->fx = 50.5; m->fy = 51.25; m->cx = 32.1; m->cy = 23.9;
        m->R[0] = m->R[4] = m->R[8] = 1; m->t[2] = i; m->split = i % 3;
    }
    s.n_points = 5;
    s.xyz = calloc(15, sizeof(float)); s.rgb = calloc(15, 1);
    for (int i = 0; i < 15; i++) { s.xyz[i] = i * 0.5f; s.rgb[i] = (uint8_t)(i * 17); }
    snprintf(s.source, sizeof s.source, "unit");
    snprintf(p, sizeof p, "%s/scene.bin", dir);
    Scene t;
    int ok = scene_write(p, &s) == 0 && scene_read(p, &t) == 0;
    ok = ok && t.n_images == 3 && t.n_points == 5 && !memcmp(t.xyz, s.xyz, 60) && !memcmp(t.rgb, s.rgb, 15) &&
         !strcmp(t.img[2].path, "/data/im2.png") && t.img[1].fx == 50.5 && t.img[2].split == 2;
    CHECK(ok, "scene: write/read round trip");
    corrupt_checks("scene", p, dir, read_scene_only);
    scene_free(&s); if (ok) scene_free(&t);

    Gaussians gs, g2;
    make_gaussians(&gs, 257);
    CkptMeta *m = calloc(1, sizeof *m), *m2 = calloc(1, sizeof *m2);
    m->iter = 1234; m->n_stack = 2; m->stack[0] = 1; m->stack[1] = 0;
    tg_rng_seed(&m->rng, 5);
    snprintf(m->opts, sizeof m->opts, "iters=10\n");
    snprintf(m->scene_id, sizeof m->scene_id, "deadbeef");
    snprintf(p, sizeof p, "%s/model.ckpt", dir);
    ok = ckpt_write(p, &gs, m) == 0 && ckpt_read(p, &g2, m2) == 0;
    ok = ok && gs_equal(&gs, &g2, 1) && m2->iter == 1234 && m2->n_stack == 2 && m2->stack[0] == 1 &&
         !memcmp(&m->rng, &m2->rng, sizeof m->rng) && !strcmp(m2->opts, "iters=10\n") && g2.sh_degree == 2 &&
         !memcmp(gs.protect_until, g2.protect_until, 257 * 4) && !memcmp(gs.accum, g2.accum, 257 * 4);
    CHECK(ok, "checkpoint: write/read round trip (parameters, Adam, statistics, RNG, stack, options)");
    corrupt_checks("checkpoint", p, dir, read_ckpt_only);
    char tmpname[4200];
    snprintf(tmpname, sizeof tmpname, "%s.tmp.%d", p, (int)getpid());
    CHECK(access(tmpname, F_OK) != 0, "checkpoint: no temporary file left behind");
    gs_free(&gs); if (ok) gs_free(&g2);
    free(m); free(m2);
    return 0;
}

static int test_ply(const char *dir) {
    char p[4096];
    Gaussians gs, g2;
    make_gaussians(&gs, 100);
    snprintf(p, sizeof p, "%s/model.ply", dir);
    int ok = ply_write(p, &gs) == 0;
    uint8_t *d; size_t n;
    ok = ok && tg_read_file(p, &d, &n) == 0;
    /* the reference writes exactly this header (construct_list_of_attributes) */
    char want[8192];
    int k = snprintf(want, sizeof want, "ply\nformat binary_little_endian 1.0\nelement vertex 100\n");
    const char *names[] = {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"};
    for (int i = 0; i < 9; i++) k += snprintf(want + k, sizeof want - k, "property float %s\n", names[i]);
    for (int i = 0; i < 45; i++) k += snprintf(want + k, sizeof want - k, "property float f_rest_%d\n", i);
    k += snprintf(want + k, sizeof want - k, "property float opacity\n");
    for (int i = 0; i < 3; i++) k += snprintf(want + k, sizeof want - k, "property float scale_%d\n", i);
    for (int i = 0; i < 4; i++) k += snprintf(want + k, sizeof want - k, "property float rot_%d\n", i);
    k += snprintf(want + k, sizeof want - k, "end_header\n");
    CHECK(ok && n == (size_t)k + 100 * 62 * 4 && !memcmp(d, want, k), "ply: header is the reference layout, 62 floats per vertex");
    /* channel-major f_rest: vertex 0, f_rest_15 = coefficient 1 of channel 1 */
    if (ok) {
        float v; memcpy(&v, d + k + (9 + 15) * 4, 4);
        CHECK(v == gs.p[P_SH][1 * 3 + 1], "ply: f_rest is channel-major (f_rest_15 = SH coefficient 1, green)");
        free(d);
    }
    ok = ok && ply_read(p, &g2) == 0;
    CHECK(ok && gs_equal(&gs, &g2, 0), "ply: checkpoint -> PLY -> Gaussians is bit-exact");
    /* .splat: 32 bytes each, most important (volume x opacity) first, fields decode back */
    snprintf(p, sizeof p, "%s/model.splat", dir);
    int sok = splat_write(p, &gs) == 0 && tg_read_file(p, &d, &n) == 0 && n == 32 * (size_t)gs.n;
    double worst = 0, prev = INFINITY;
    int ordered = 1;
    for (int r = 0; sok && r < gs.n; r++) {
        const uint8_t *e = d + 32 * (size_t)r;
        float pos[3], sc[3];
        memcpy(pos, e, 12); memcpy(sc, e + 12, 12);
        int best = -1;   /* the Gaussian this record is: match its position exactly */
        for (int i = 0; i < gs.n && best < 0; i++)
            if (!memcmp(pos, gs.p[P_MEAN] + 3 * i, 12)) best = i;
        if (best < 0) { sok = 0; break; }
        double op = 1 / (1 + exp(-(double)gs.p[P_OPAC][best]));
        double key = (double)sc[0] * sc[1] * sc[2] * op;
        if (key > prev * (1 + 1e-6)) ordered = 0;
        prev = key;
        for (int a = 0; a < 3; a++) worst = fmax(worst, fabs(sc[a] - expf(gs.p[P_SCALE][3 * best + a])) / sc[a]);
        double col = (0.5 + 0.28209479177387814 * gs.p[P_SH][48 * best]) * 255;
        col = col < 0 ? 0 : col > 255 ? 255 : col;
        if (fabs(e[24] - col) > 0.5 + 1e-9 || fabs(e[27] - 255 * op) > 0.5 + 1e-9) sok = 0;
    }
    if (n) free(d);
    CHECK(sok && ordered && worst < 1e-6, ".splat: 32 bytes per Gaussian, ordered by volume x opacity, positions exact, scales linear, colour/alpha within 0.5/255");
    gs_free(&gs); if (ok) gs_free(&g2);
    return 0;
}

static int test_reproj(const char *scene_path, const char *tri) {
    Scene s;
    ColmapModel m;
    if (scene_read(scene_path, &s) < 0 || colmap_read(tri, &m) < 0) { printf("FAIL reproj: %s\n", tg_errmsg()); fails++; return 0; }
    double *errs = malloc(sizeof(double) * 1000000);
    size_t ne = 0;
    int infront = 1;
    for (int i = 0; i < m.n_images; i++) {
        const ColmapImage *im = &m.images[i];
        const SceneImage *si = NULL;
        for (int k = 0; k < s.n_images; k++) if (!strcmp(s.img[k].name, im->name)) si = &s.img[k];
        if (!si || si->split != SPLIT_TRAIN) { printf("FAIL reproj: '%s' is not a training view of the scene\n", im->name); fails++; continue; }
        for (uint64_t j = 0; j < im->n_obs; j++) {
            int64_t pid = im->obs[j].point3d;
            if (pid < 0) continue;
            const ColmapPoint *pt = NULL;
            for (int k = 0; k < m.n_points; k++) if ((int64_t)m.points[k].id == pid) { pt = &m.points[k]; break; }
            if (!pt) continue;
            /* project with the scene's own camera (not COLMAP's) */
            double t[3];
            for (int a = 0; a < 3; a++) t[a] = si->R[3 * a] * pt->xyz[0] + si->R[3 * a + 1] * pt->xyz[1] + si->R[3 * a + 2] * pt->xyz[2] + si->t[a];
            if (t[2] <= 0) infront = 0;
            double u = si->fx * t[0] / t[2] + si->cx, v = si->fy * t[1] / t[2] + si->cy;
            if (ne < 1000000) errs[ne++] = hypot(u - im->obs[j].x, v - im->obs[j].y);
        }
    }
    double med = 0, p90 = 0;
    if (ne) {
        for (size_t a = 1; a < ne; a++) { double x = errs[a]; size_t b = a; while (b > 0 && errs[b - 1] > x) { errs[b] = errs[b - 1]; b--; } errs[b] = x; }
        med = errs[ne / 2]; p90 = errs[ne * 9 / 10];
    }
    CHECK(ne > 0 && infront && med < 1.0 && p90 < 2.0,
          "reproj: %d points, %zu observations in front of their cameras, reprojection error median %.3f px, 90%% %.3f px",
          m.n_points, ne, med, p90);
    free(errs);
    colmap_free(&m);
    scene_free(&s);
    return 0;
}

static int test_scenediff(const char *pa, const char *pb) {
    Scene a, b;
    if (scene_read(pa, &a) < 0 || scene_read(pb, &b) < 0) { printf("FAIL scenediff: %s\n", tg_errmsg()); fails++; return 0; }
    double worst = 0;
    int same = a.n_images == b.n_images;
    for (int i = 0; same && i < a.n_images; i++) {
        const SceneImage *x = &a.img[i], *y = &b.img[i];
        same &= !strcmp(x->name, y->name) && x->w == y->w && x->h == y->h && x->split == y->split;
        double d[4] = {x->fx - y->fx, x->fy - y->fy, x->cx - y->cx, x->cy - y->cy};
        for (int k = 0; k < 4; k++) worst = fmax(worst, fabs(d[k]));
        for (int k = 0; k < 9; k++) worst = fmax(worst, fabs(x->R[k] - y->R[k]));
        for (int k = 0; k < 3; k++) worst = fmax(worst, fabs(x->t[k] - y->t[k]));
    }
    CHECK(same && worst < 1e-9, "scenediff: %d images, names/sizes/splits equal, worst pose/intrinsics difference %.2e", a.n_images, worst);
    scene_free(&a); scene_free(&b);
    return 0;
}
/* the flow cloud of a scene against COLMAP's triangulated points of the same views: the
 * distance from each COLMAP point to its nearest flow point, relative to its depth in the
 * first training view */
static int test_flowcmp(const char *pflow, const char *pcol) {
    Scene f, c;
    if (scene_read(pflow, &f) < 0 || scene_read(pcol, &c) < 0) { printf("FAIL flowcmp: %s\n", tg_errmsg()); fails++; return 0; }
    const SceneImage *v = NULL;
    for (int k = 0; k < c.n_images && !v; k++) if (c.img[k].split == SPLIT_TRAIN) v = &c.img[k];
    double *rel = malloc(sizeof(double) * (c.n_points + 1));
    int m = 0;
    for (int i = 0; v && i < c.n_points; i++) {
        const float *p = c.xyz + 3 * i;
        double z = v->R[6] * p[0] + v->R[7] * p[1] + v->R[8] * p[2] + v->t[2], best = INFINITY;
        if (z <= 0) continue;
        for (int j = 0; j < f.n_points; j++) {
            const float *q = f.xyz + 3 * j;
            double d = (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]);
            if (d < best) best = d;
        }
        rel[m++] = sqrt(best) / z;
    }
    for (int a = 1; a < m; a++) { double x = rel[a]; int b = a; while (b > 0 && rel[b - 1] > x) { rel[b] = rel[b - 1]; b--; } rel[b] = x; }
    double med = m ? rel[m / 2] : 1, p90 = m ? rel[m * 9 / 10] : 1;
    CHECK(m >= 20 && med < 0.01, "flowcmp: %d flow points; %d COLMAP points, distance to the nearest flow point / depth: median %.4f, 90%% %.4f",
          f.n_points, m, med, p90);
    free(rel); scene_free(&f); scene_free(&c);
    return 0;
}

/* presets and the opacity-reset schedules */
static int test_presets(void) {
    TrainOpts a, b;
    int fa, fb;
    int ok = train_opts_preset(&a, "3dgs", &fa) == 0 && train_opts_preset(&b, "nexusgs", &fb) == 0 && !fa && fb;
    TrainOpts d;
    train_opts_default(&d);
    CHECK(ok && !memcmp(&a, &d, sizeof a), "preset 3dgs = the defaults");
    CHECK(ok && b.opt.split_n == 4 && b.opt.split_keep_centre && b.opt.densify_grad == 0.0005 && b.opt.sh_interval == 500 &&
          b.opt.lr_scaling == 0.03 && b.opt.prune_screen == 0 && b.opt.opacity_reset_value == 0.05 && b.opt.iters == 30000,
          "preset nexusgs: split 4 (centre kept), grad 5e-4, SH every 500, scaling lr 0.03, no size pruning, reset to 0.05");
    int r3[8], rn[8], k3 = 0, kn = 0;
    for (int it = 1; it <= 12000; it++) {
        if (opacity_reset_due(&a.opt, it) && k3 < 8) r3[k3++] = it;
        if (opacity_reset_due(&b.opt, it) && kn < 8) rn[kn++] = it;
    }
    CHECK(k3 == 4 && r3[0] == 3000 && r3[1] == 6000 && r3[3] == 12000, "3dgs resets opacity at 3000, 6000, 9000, 12000 (%d found)", k3);
    CHECK(kn == 4 && rn[0] == 2001 && rn[1] == 5001 && rn[2] == 8001 && rn[3] == 11001, "nexusgs resets opacity at 2001, 5001, 8001, 11001 (%d found)", kn);
    CHECK(train_opts_preset(&a, "bogus", &fa) == -1, "an unknown preset is refused");
    return 0;
}

static int test_labels(const char *scene_path, const char *dir) {
    Scene s;
    LabelInfo li;
    if (scene_read(scene_path, &s) < 0 || labels_info_read(dir, &li) < 0) { printf("FAIL %s\n", tg_errmsg()); fails++; return 1; }
    int ok = 0, present_min = 1 << 30, present_max = 0;
    uint64_t *cnt = calloc(li.n_classes, sizeof(uint64_t));
    for (int i = 0; i < s.n_images; i++) {
        uint16_t *lab = labels_load(dir, &s.img[i], &li);
        if (!lab) { printf("FAIL %s\n", tg_errmsg()); fails++; continue; }
        memset(cnt, 0, sizeof(uint64_t) * li.n_classes);
        labels_count(lab, (size_t)s.img[i].w * s.img[i].h, li.n_classes, cnt, NULL);
        int p = 0;
        for (int c = 0; c < li.n_classes; c++) p += cnt[c] > 0;
        if (p < present_min) present_min = p;
        if (p > present_max) present_max = p;
        free(lab);
        ok++;
    }
    if (ok == s.n_images)
        printf("ok   label maps for all %d images at %dx%d, %d classes (background %d), %d-%d present per image\n", ok,
               s.img[0].w, s.img[0].h, li.n_classes, li.background, present_min, present_max);
    free(cnt);
    scene_free(&s);
    return 0;
}

/* every parameter and Adam moment of a checkpoint is finite */
static int ckpt_finite(const char *path) {
    Gaussians g; CkptMeta *m = malloc(sizeof *m);
    if (ckpt_read(path, &g, m) < 0) { printf("FAIL %s\n", tg_errmsg()); fails++; free(m); return 0; }
    long bad = 0;
    for (int k = 0; k < P_GROUPS; k++)
        for (size_t i = 0; i < (size_t)g.n * gs_dim[k]; i++) bad += !isfinite(g.p[k][i]) + !isfinite(g.m[k][i]) + !isfinite(g.v[k][i]);
    CHECK(bad == 0, "checkpoint '%s': %d Gaussians, %ld non-finite values", path, g.n, bad);
    gs_free(&g); ckpt_meta_free_gnn(m); free(m);
    return 0;
}

/* the banded multi-image blur of the training loss against the plain two-pass ssim_blur of
 * each product image: bit-equal, at sizes that leave partial bands, with 1 and 2 threads,
 * also with a context allocated wider and taller than the image (the trainer's case) */
static int test_loss(void) {
    const int sizes[][2] = {{37, 29}, {64, 33}, {11, 70}, {5, 4}};
    for (int si = 0; si < 4; si++)
        for (int th = 1; th <= 2; th++) {
            int w = sizes[si][0], h = sizes[si][1];
            size_t n = (size_t)3 * w * h;
            LossCtx l;
            if (loss_init(&l, w + 7, h + 5, th) < 0) { CHECK(0, "loss_init: %s", tg_errmsg()); return 1; }
            l.w = w; l.h = h;
            real *x = tg_alloc(n * sizeof(real)), *y = tg_alloc(n * sizeof(real)), *p = tg_alloc(n * sizeof(real));
            real *ref = tg_alloc(n * sizeof(real)), *o[3];
            for (int f = 0; f < 3; f++) o[f] = tg_alloc(n * sizeof(real));
            tg_rng r; tg_rng_seed(&r, 7 + si);
            for (size_t i = 0; i < n; i++) { x[i] = (real)tg_rng_uniform(&r); y[i] = (real)tg_rng_uniform(&r); }
            const real *a[3] = {x, x, x}, *b[3] = {NULL, x, y};
            ssim_blur_fields(&l, 3, a, b, o);
            int same = 1;
            for (int f = 0; f < 3; f++) {
                for (size_t i = 0; i < n; i++) p[i] = b[f] ? x[i] * b[f][i] : x[i];
                ssim_blur(&l, p, ref, 3);
                same &= !memcmp(ref, o[f], n * sizeof(real));
            }
            CHECK(same, "loss: banded 3-image blur == ssim_blur of x, x^2, xy bit for bit (%dx%d, %d thread%s)", w, h, th, th > 1 ? "s" : "");
            tg_free(x); tg_free(y); tg_free(p); tg_free(ref);
            for (int f = 0; f < 3; f++) tg_free(o[f]);
            loss_free(&l);
        }
    return 0;
}

/* ---- images */
/* a w x h JPEG through libjpeg: CMYK (four channels, as stored) or RGB, with an EXIF block
 * holding one Orientation tag when orient > 0 */
static int write_jpeg(const char *path, int w, int h, int cmyk, int orient, const unsigned char *px) {
    FILE *f = fopen(path, "wb");
    if (!f) return -1;
    struct jpeg_compress_struct c;
    struct jpeg_error_mgr e;
    c.err = jpeg_std_error(&e);
    jpeg_create_compress(&c);
    jpeg_stdio_dest(&c, f);
    c.image_width = w; c.image_height = h;
    c.input_components = cmyk ? 4 : 3;
    c.in_color_space = cmyk ? JCS_CMYK : JCS_RGB;
    jpeg_set_defaults(&c);
    if (cmyk) jpeg_set_colorspace(&c, JCS_CMYK);
    jpeg_set_quality(&c, 100, TRUE);
    jpeg_start_compress(&c, TRUE);
    if (orient > 0) {
        /* "Exif\0\0", little-endian TIFF header, IFD0 with one SHORT tag 0x0112 */
        unsigned char exif[] = {'E', 'x', 'i', 'f', 0, 0, 'I', 'I', 42, 0, 8, 0, 0, 0, 1, 0,
                                0x12, 0x01, 3, 0, 1, 0, 0, 0, (unsigned char)orient, 0, 0, 0, 0, 0, 0, 0};
        jpeg_write_marker(&c, JPEG_APP0 + 1, exif, sizeof exif);
    }
    for (int y = 0; y < h; y++) {
        JSAMPROW row = (JSAMPROW)(px + (size_t)y * w * c.input_components);
        jpeg_write_scanlines(&c, &row, 1);
    }
    jpeg_finish_compress(&c);
    jpeg_destroy_compress(&c);
    return fclose(f) == 0 ? 0 : -1;
}

/* reads path with image_read_rgb and compares every pixel with want (w x h x 3) within tol */
static void expect_rgb(const char *what, const char *path, int w, int h, const float *want, float tol) {
    int iw, ih;
    float *got = image_read_rgb(path, &iw, &ih);
    if (!got) { printf("FAIL %s: %s\n", what, tg_errmsg()); fails++; return; }
    double worst = 0;
    if (iw == w && ih == h)
        for (int i = 0; i < 3 * w * h; i++) worst = fmax(worst, fabs(got[i] - want[i]));
    if (iw != w || ih != h || !(worst <= tol)) {
        printf("FAIL %s: %dx%d (want %dx%d), worst difference %.3g (tolerance %.3g)\n", what, iw, ih, w, h, worst, tol);
        fails++;
    } else printf("ok   %s: %dx%d, worst difference %.2g\n", what, w, h, worst);
    free(got);
}

static void test_images(const char *dir) {
    enum { W = 8, H = 4, N = W * H };
    char p[4096];
    unsigned char g8[N], ga8[2 * N], rgba8[4 * N], rgb8[3 * N], cmyk[4 * N];
    uint16_t rgb16[3 * N];
    float want[3 * N];
    for (int i = 0; i < N; i++) {
        g8[i] = (unsigned char)(7 * i + 3);
        ga8[2 * i] = g8[i]; ga8[2 * i + 1] = (unsigned char)(255 - 5 * i);
        for (int c = 0; c < 3; c++) {
            rgb8[3 * i + c] = (unsigned char)(30 * c + 6 * i);
            rgba8[4 * i + c] = rgb8[3 * i + c];
            rgb16[3 * i + c] = (uint16_t)(1000 * c + 2011 * i + 1);
        }
        rgba8[4 * i + 3] = (unsigned char)(8 * i);   /* alpha 0 at pixel 0: not composited */
    }
    for (int i = 0; i < N; i++) for (int c = 0; c < 3; c++) want[3 * i + c] = g8[i] / 255.0f;
    snprintf(p, sizeof p, "%s/grey.png", dir);
    if (image_write(p, W, H, 1, 8, g8) == 0) expect_rgb("one-channel grey PNG: three equal channels", p, W, H, want, 1e-7f);
    snprintf(p, sizeof p, "%s/grey_alpha.png", dir);
    if (image_write(p, W, H, 2, 8, ga8) == 0) expect_rgb("grey + alpha PNG: three equal channels, alpha dropped (not multiplied in)", p, W, H, want, 1e-7f);
    for (int i = 0; i < 3 * N; i++) want[i] = rgb8[i] / 255.0f;
    snprintf(p, sizeof p, "%s/rgba.png", dir);
    if (image_write(p, W, H, 4, 8, rgba8) == 0) expect_rgb("RGBA PNG: RGB as stored, alpha dropped (not multiplied in)", p, W, H, want, 1e-7f);
    for (int i = 0; i < 3 * N; i++) want[i] = rgb16[i] / 65535.0f;
    snprintf(p, sizeof p, "%s/rgb16.png", dir);
    if (image_write(p, W, H, 3, 16, rgb16) == 0) expect_rgb("16-bit PNG: scaled to [0,1] by 65535", p, W, H, want, 1e-7f);
    /* EXIF Orientation 6 (rotate 90 degrees to display): the stored 8x4 pixels, not 4x8 */
    for (int i = 0; i < 3 * N; i++) want[i] = rgb8[i] / 255.0f;
    snprintf(p, sizeof p, "%s/exif6.jpg", dir);
    if (write_jpeg(p, W, H, 0, 6, rgb8) == 0) expect_rgb("JPEG with EXIF orientation 6: not applied (the stored 8x4, as COLMAP reads it)", p, W, H, want, 6 / 255.0f);
    else { printf("FAIL cannot write %s\n", p); fails++; }
    /* CMYK: libjpeg stores the four values as given; the reader takes them as Adobe's
     * inverted CMYK (what Photoshop writes): R = C K, G = M K, B = Y K in [0,1] */
    for (int i = 0; i < N; i++) {
        cmyk[4 * i] = 200; cmyk[4 * i + 1] = 120; cmyk[4 * i + 2] = 40; cmyk[4 * i + 3] = 160;
        for (int c = 0; c < 3; c++) want[3 * i + c] = cmyk[4 * i + c] / 255.0f * (cmyk[4 * i + 3] / 255.0f);
    }
    snprintf(p, sizeof p, "%s/cmyk.jpg", dir);
    if (write_jpeg(p, W, H, 1, 0, cmyk) == 0) expect_rgb("CMYK JPEG: converted to RGB as Adobe CMYK (R = C K)", p, W, H, want, 3 / 255.0f);
    else { printf("FAIL cannot write %s\n", p); fails++; }
    /* noise images, large enough that a cut lands inside the compressed data */
    enum { NW = 96, NH = 72 };
    unsigned char *nz = malloc(3 * NW * NH);
    if (!nz) { fails++; return; }
    uint64_t r = 88172645463325252ULL;
    for (int i = 0; i < 3 * NW * NH; i++) { r ^= r << 13; r ^= r >> 7; r ^= r << 17; nz[i] = (unsigned char)(r >> 24); }
    snprintf(p, sizeof p, "%s/noise.png", dir);
    if (image_write(p, NW, NH, 3, 8, nz) < 0) { printf("FAIL %s\n", tg_errmsg()); fails++; }
    snprintf(p, sizeof p, "%s/noise.jpg", dir);
    if (write_jpeg(p, NW, NH, 0, 0, nz) < 0) { printf("FAIL cannot write %s\n", p); fails++; }
    free(nz);
}

static void imgconv(const char *src, const char *dst) {
    int w, h;
    float *px = image_read_rgb(src, &w, &h);
    unsigned char *b = px ? malloc((size_t)3 * w * h) : NULL;
    if (!b) { printf("FAIL %s\n", tg_errmsg()); free(px); fails++; return; }
    for (size_t i = 0; i < (size_t)3 * w * h; i++) b[i] = (unsigned char)lrintf(fminf(fmaxf(px[i], 0), 1) * 255);
    if (image_write(dst, w, h, 3, 8, b) < 0) { printf("FAIL %s\n", tg_errmsg()); fails++; }
    free(px); free(b);
}

/* ---- metrics */
static void test_metrics(void) {
    enum { NP = 4 };
    /* planar [3, 4]: the quantization rule at its edges: clamp(255 x + 0.5), truncated */
    float img[3 * NP] = {-1, 0, 0.5f / 255, 1.499f / 255, 0.5f, 1, 2, 254.5f / 255, 0, 0, 0, 0};
    uint8_t q[3 * NP];
    float qf[3 * NP];
    quantize8(img, NP, q, qf);
    uint8_t wq[3 * NP] = {0};   /* interleaved [p][c]; channel 2 is all 0 */
    const uint8_t plane0[NP] = {0, 0, 1, 1}, plane1[NP] = {128, 255, 255, 255};
    for (int p = 0; p < NP; p++) { wq[3 * p] = plane0[p]; wq[3 * p + 1] = plane1[p]; }
    CHECK(!memcmp(q, wq, sizeof q) && qf[4] == 128 / 255.0f, "quantize8: clamp(255 x + 0.5) truncated, interleaved bytes and planar /255");
    float a[3 * NP] = {0}, b[3 * NP] = {0};
    CHECK(psnr_masked(a, b, NP, NULL, NULL) == 100, "psnr: identical images score 100 dB");
    b[0] = 0.1f;   /* one channel of pixel 0 off by 0.1: mse = 0.01 / 12 */
    double v = psnr_masked(a, b, NP, NULL, NULL), want_v = -10 * log10(0.1 * 0.1 / 12);
    CHECK(fabs(v - want_v) < 1e-4, "psnr: one channel off by 0.1 over 4 pixels: %.4f dB (want %.4f)", v, want_v);
    uint8_t m[NP] = {1, 0, 0, 0}, none[NP] = {0};
    size_t n;
    v = psnr_masked(a, b, NP, m, &n);
    want_v = -10 * log10(0.1 * 0.1 / 3);
    CHECK(n == 1 && fabs(v - want_v) < 1e-4, "psnr over a mask of 1 pixel: %.4f dB (want %.4f), %zu pixel", v, want_v, n);
    CHECK(psnr_masked(a, b, NP, none, &n) == 0 && n == 0, "psnr over an empty mask: 0 dB, 0 pixels");
}

int main(int argc, char **argv) {
    if (argc < 2) { fprintf(stderr, "usage: unit split|colmap|files|ply|reproj ...\n"); return 2; }
    if (!strcmp(argv[1], "split")) test_split();
    else if (!strcmp(argv[1], "colmap") && argc >= 3) test_colmap(argc > 3 ? argv[3] : NULL, argv[2]);
    else if (!strcmp(argv[1], "files") && argc == 3) test_files(argv[2]);
    else if (!strcmp(argv[1], "ply") && argc == 3) test_ply(argv[2]);
    else if (!strcmp(argv[1], "reproj") && argc == 4) test_reproj(argv[2], argv[3]);
    else if (!strcmp(argv[1], "scenediff") && argc == 4) test_scenediff(argv[2], argv[3]);
    else if (!strcmp(argv[1], "flowcmp") && argc == 4) test_flowcmp(argv[2], argv[3]);
    else if (!strcmp(argv[1], "presets")) test_presets();
    else if (!strcmp(argv[1], "loss")) test_loss();
    else if (!strcmp(argv[1], "colmap-seed") && argc == 3) colmap_seed(argv[2]);
    else if (!strcmp(argv[1], "ckpt-finite") && argc == 3) ckpt_finite(argv[2]);
    else if (!strcmp(argv[1], "labels") && argc == 4) test_labels(argv[2], argv[3]);
    else if (!strcmp(argv[1], "images") && argc == 3) test_images(argv[2]);
    else if (!strcmp(argv[1], "imgconv") && argc == 4) imgconv(argv[2], argv[3]);
    else if (!strcmp(argv[1], "metrics")) test_metrics();
    else { fprintf(stderr, "unit: bad arguments\n"); return 2; }
    return fails ? 1 : 0;
}
