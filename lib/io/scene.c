/* scene.c - scene file, the sparse-view split, cameras and the scene extent. */
#include "scene.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char SCENE_MAGIC[8] = {'T', 'G', 'S', 'S', 'C', 'E', 'N', '1'};
#define SCENE_VERSION 1


int scene_write(const char *path, const Scene *s) {
    tg_buf b = {0};
    tg_buf_str(&b, s->source);
    tg_buf_u32(&b, s->n_images);
    for (int i = 0; i < s->n_images; i++) {
        const SceneImage *m = &s->img[i];
        tg_buf_str(&b, m->name);
        tg_buf_str(&b, m->path);
        tg_buf_u32(&b, m->w); tg_buf_u32(&b, m->h);
        tg_buf_f64(&b, m->fx); tg_buf_f64(&b, m->fy); tg_buf_f64(&b, m->cx); tg_buf_f64(&b, m->cy);
        for (int k = 0; k < 9; k++) tg_buf_f64(&b, m->R[k]);
        for (int k = 0; k < 3; k++) tg_buf_f64(&b, m->t[k]);
        tg_buf_u8(&b, (uint8_t)m->split);
    }
    tg_buf_u32(&b, s->n_points);
    tg_buf_f32s(&b, s->xyz, (size_t)3 * s->n_points);
    tg_buf_put(&b, s->rgb, (size_t)3 * s->n_points);
    int rc = tg_write_framed(path, SCENE_MAGIC, SCENE_VERSION, &b);
    tg_buf_free(&b);
    return rc;
}

int scene_read(const char *path, Scene *s) {
    uint8_t *data;
    tg_rd r;
    memset(s, 0, sizeof *s);
    if (tg_read_framed(path, SCENE_MAGIC, SCENE_VERSION, &data, &r, NULL) < 0) return -1;
    if (tg_rd_str(&r, s->source, sizeof s->source) < 0) goto trunc;
    uint32_t n = tg_rd_u32(&r);
    if (r.fail) goto trunc;
    if (n > 1000000 || (size_t)n * 100 > r.n) { free(data); return tg_err("'%s': corrupt scene (%u images)", path, n); }
    s->img = calloc(n ? n : 1, sizeof *s->img);
    if (!s->img) { free(data); return tg_err("out of memory"); }
    s->n_images = (int)n;
    for (uint32_t i = 0; i < n; i++) {
        SceneImage *m = &s->img[i];
        if (tg_rd_str(&r, m->name, sizeof m->name) < 0 || tg_rd_str(&r, m->path, sizeof m->path) < 0) goto trunc;
        m->w = (int)tg_rd_u32(&r); m->h = (int)tg_rd_u32(&r);
        m->fx = tg_rd_f64(&r); m->fy = tg_rd_f64(&r); m->cx = tg_rd_f64(&r); m->cy = tg_rd_f64(&r);
        for (int k = 0; k < 9; k++) m->R[k] = tg_rd_f64(&r);
        for (int k = 0; k < 3; k++) m->t[k] = tg_rd_f64(&r);
        m->split = tg_rd_u8(&r);
        if (r.fail) goto trunc;
        int bad = m->w <= 0 || m->h <= 0 || m->w > 65536 || m->h > 65536 || m->split > 2 ||
                  !(m->fx > 0) || !(m->fy > 0) || !isfinite(m->cx) || !isfinite(m->cy);
        for (int k = 0; k < 9; k++) bad |= !isfinite(m->R[k]);
        for (int k = 0; k < 3; k++) bad |= !isfinite(m->t[k]);
        if (bad) {
            tg_err("'%s': image %u ('%s') has an invalid camera", path, i, m->name);   /* before m is freed */
            scene_free(s); free(data);
            return -1;
        }
    }
    uint32_t np = tg_rd_u32(&r);
    if (r.fail || (size_t)np * 15 != r.n - r.off) goto trunc;
    s->n_points = (int)np;
    s->xyz = malloc((size_t)np * 12 + 1);
    s->rgb = malloc((size_t)np * 3 + 1);
    if (!s->xyz || !s->rgb) { scene_free(s); free(data); return tg_err("out of memory"); }
    tg_rd_f32s(&r, s->xyz, (size_t)3 * np);
    tg_rd_get(&r, s->rgb, (size_t)3 * np);
    if (r.fail) goto trunc;
    for (size_t i = 0; i < (size_t)3 * np; i++)
        if (!isfinite(s->xyz[i])) { scene_free(s); free(data); return tg_err("'%s': point %zu is not finite", path, i / 3); }
    free(data);
    return 0;
trunc:
    scene_free(s);
    free(data);
    return tg_err("'%s': truncated scene payload", path);
}

void scene_free(Scene *s) {
    free(s->img); free(s->xyz); free(s->rgb);
    memset(s, 0, sizeof *s);
}

int scene_id(const char *path, char out[9]) {
    uint8_t *p; size_t n;
    if (tg_read_file(path, &p, &n) < 0) return -1;
    /* the CRC of everything before the stored checksum (the CRC of a whole framed file,
     * checksum included, is CRC-32's constant residue 0x2144df1c) */
    snprintf(out, 9, "%08x", tg_crc32(0, p, n >= 4 ? n - 4 : n));
    free(p);
    return 0;
}

int split_views(int n, int views, int *split) {
    if (n <= 0) return tg_err("no images");
    int nrest = 0;
    for (int i = 0; i < n; i++) {
        split[i] = i % 8 == 0 ? SPLIT_TEST : SPLIT_UNUSED;
        nrest += i % 8 != 0;
    }
    if (views < 0 || views > nrest) return tg_err("%d training views requested, %d non-test images available", views, nrest);
    int *rest = malloc(sizeof(int) * (nrest ? nrest : 1));
    if (!rest) return tg_err("out of memory");
    for (int i = 0, k = 0; i < n; i++) if (i % 8) rest[k++] = i;
    if (views == 0) {
        for (int k = 0; k < nrest; k++) split[rest[k]] = SPLIT_TRAIN;
    } else {
        /* np.linspace(0, nrest-1, views): start + k*step, last sample exactly the end */
        double step = views > 1 ? (double)(nrest - 1) / (views - 1) : 0;
        for (int k = 0; k < views; k++) {
            double v = k == views - 1 && views > 1 ? nrest - 1 : k * step;
            int idx = (int)rint(v);            /* round half to even, as np.round */
            split[rest[idx]] = SPLIT_TRAIN;
        }
    }
    free(rest);
    return 0;
}

static int cmp_name(const void *a, const void *b) {
    return strcmp(((const SceneImage *)a)->name, ((const SceneImage *)b)->name);
}
int scene_apply_split(Scene *s, int views) {
    qsort(s->img, s->n_images, sizeof *s->img, cmp_name);
    for (int i = 1; i < s->n_images; i++)
        if (!strcmp(s->img[i].name, s->img[i - 1].name)) return tg_err("duplicate image name '%s'", s->img[i].name);
    int *sp = malloc(sizeof(int) * (s->n_images ? s->n_images : 1));
    if (!sp) return tg_err("out of memory");
    int rc = split_views(s->n_images, views, sp);
    for (int i = 0; rc == 0 && i < s->n_images; i++) s->img[i].split = sp[i];
    free(sp);
    return rc;
}

Cam scene_cam(const SceneImage *im) {
    Cam c;
    c.w = im->w; c.h = im->h;
    c.fx = (real)im->fx; c.fy = (real)im->fy; c.cx = (real)im->cx; c.cy = (real)im->cy;
    for (int k = 0; k < 9; k++) c.R[k] = (real)im->R[k];
    for (int k = 0; k < 3; k++) c.t[k] = (real)im->t[k];
    cam_finish(&c);
    return c;
}

SceneImage scene_cam_between(const SceneImage *a, const SceneImage *b, double t) {
    SceneImage c = *a;
    double qa[4], qb[4], q[4], R[9];
    R_to_quat(a->R, qa);
    R_to_quat(b->R, qb);
    double dot = qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3];
    if (dot < 0) { for (int k = 0; k < 4; k++) qb[k] = -qb[k]; dot = -dot; }
    double wa = 1 - t, wb = t;
    if (dot < 0.9995) {
        double th = acos(dot), s = sin(th);
        wa = sin((1 - t) * th) / s; wb = sin(t * th) / s;
    }
    double nn = 0;
    for (int k = 0; k < 4; k++) { q[k] = wa * qa[k] + wb * qb[k]; nn += q[k] * q[k]; }
    for (int k = 0; k < 4; k++) q[k] /= sqrt(nn);
    quat_to_R(q, R);
    double ca[3], cb[3], C[3];
    for (int k = 0; k < 3; k++) {
        ca[k] = -(a->R[k] * a->t[0] + a->R[3 + k] * a->t[1] + a->R[6 + k] * a->t[2]);
        cb[k] = -(b->R[k] * b->t[0] + b->R[3 + k] * b->t[1] + b->R[6 + k] * b->t[2]);
        C[k] = (1 - t) * ca[k] + t * cb[k];
    }
    memcpy(c.R, R, sizeof R);
    for (int i = 0; i < 3; i++) c.t[i] = -(R[3 * i] * C[0] + R[3 * i + 1] * C[1] + R[3 * i + 2] * C[2]);
    return c;
}

static void cam_centre(const SceneImage *m, double c[3]) {
    for (int i = 0; i < 3; i++) c[i] = -(m->R[i] * m->t[0] + m->R[3 + i] * m->t[1] + m->R[6 + i] * m->t[2]);
}
double scene_extent(const Scene *s) {
    double mean[3] = {0, 0, 0};
    int n = 0;
    for (int i = 0; i < s->n_images; i++) {
        if (s->img[i].split != SPLIT_TRAIN) continue;
        double c[3];
        cam_centre(&s->img[i], c);
        for (int k = 0; k < 3; k++) mean[k] += c[k];
        n++;
    }
    if (!n) return 1;
    for (int k = 0; k < 3; k++) mean[k] /= n;
    double m = 0;
    for (int i = 0; i < s->n_images; i++) {
        if (s->img[i].split != SPLIT_TRAIN) continue;
        double c[3];
        cam_centre(&s->img[i], c);
        double d = sqrt((c[0] - mean[0]) * (c[0] - mean[0]) + (c[1] - mean[1]) * (c[1] - mean[1]) + (c[2] - mean[2]) * (c[2] - mean[2]));
        if (d > m) m = d;
    }
    return 1.1 * m;
}

int scene_count(const Scene *s, int split) {
    int n = 0;
    for (int i = 0; i < s->n_images; i++) n += s->img[i].split == split;
    return n;
}
