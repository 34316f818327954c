/* colmap.c - COLMAP sparse model readers and writers, binary and text. */
#define _GNU_SOURCE
#include "colmap.h"
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const struct { const char *name; int np; } models[] = {
    {"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4}, {"SIMPLE_RADIAL", 4}, {"RADIAL", 5}, {"OPENCV", 8},
};
int colmap_model_nparams(int m) { return m >= 0 && m < 5 ? models[m].np : -1; }
const char *colmap_model_name(int m) { return m >= 0 && m < 5 ? models[m].name : "UNSUPPORTED"; }
int colmap_model_from_name(const char *name) {
    for (int i = 0; i < 5; i++) if (!strcmp(name, models[i].name)) return i;
    return -1;
}

void colmap_free(ColmapModel *m) {
    for (int i = 0; i < m->n_images; i++) free(m->images[i].obs);
    for (int i = 0; i < m->n_points; i++) free(m->points[i].track);
    free(m->cameras); free(m->images); free(m->points);
    memset(m, 0, sizeof *m);
}

const ColmapCamera *colmap_camera(const ColmapModel *m, uint32_t id) {
    for (int i = 0; i < m->n_cameras; i++) if (m->cameras[i].id == id) return &m->cameras[i];
    return NULL;
}

static void join(char *out, size_t cap, const char *dir, const char *file) {
    snprintf(out, cap, "%s/%s", dir, file);
}
static int exists(const char *p) { struct stat st; return stat(p, &st) == 0; }

/* ---- binary */
static int read_cameras_bin(const char *path, ColmapModel *m) {
    uint8_t *d; size_t n;
    if (tg_read_file(path, &d, &n) < 0) return -1;
    tg_rd r = {d, n, 0, 0};
    uint64_t nc = tg_rd_u64(&r);
    if (r.fail || nc > n / 24) { free(d); return tg_err("'%s': corrupt camera count", path); }
    m->cameras = calloc(nc ? nc : 1, sizeof *m->cameras);
    if (!m->cameras) { free(d); return tg_err("out of memory"); }
    for (uint64_t i = 0; i < nc; i++) {
        ColmapCamera *c = &m->cameras[i];
        c->id = tg_rd_u32(&r);
        c->model = tg_rd_i32(&r);
        c->w = tg_rd_u64(&r); c->h = tg_rd_u64(&r);
        int np = colmap_model_nparams(c->model);
        if (r.fail) break;
        if (np < 0) { free(d); return tg_err("'%s': camera %u has unsupported model id %d (supported: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV)", path, c->id, c->model); }
        for (int k = 0; k < np; k++) c->params[k] = tg_rd_f64(&r);
        m->n_cameras = (int)i + 1;
    }
    int fail = r.fail || r.off != n;
    free(d);
    return fail ? tg_err("'%s': truncated or malformed cameras file", path) : 0;
}

static int read_images_bin(const char *path, ColmapModel *m) {
    uint8_t *d; size_t n;
    if (tg_read_file(path, &d, &n) < 0) return -1;
    tg_rd r = {d, n, 0, 0};
    uint64_t ni = tg_rd_u64(&r);
    if (r.fail || ni > n / 64) { free(d); return tg_err("'%s': corrupt image count", path); }
    m->images = calloc(ni ? ni : 1, sizeof *m->images);
    if (!m->images) { free(d); return tg_err("out of memory"); }
    for (uint64_t i = 0; i < ni && !r.fail; i++) {
        ColmapImage *im = &m->images[i];
        m->n_images = (int)i + 1;
        im->id = tg_rd_u32(&r);
        for (int k = 0; k < 4; k++) im->q[k] = tg_rd_f64(&r);
        for (int k = 0; k < 3; k++) im->t[k] = tg_rd_f64(&r);
        im->camera_id = tg_rd_u32(&r);
        size_t k = 0;
        for (;;) {
            char ch = (char)tg_rd_u8(&r);
            if (r.fail) break;
            if (ch == 0) break;
            if (k + 1 >= sizeof im->name) { r.fail = 1; break; }
            im->name[k++] = ch;
        }
        im->name[k] = 0;
        uint64_t no = tg_rd_u64(&r);
        if (r.fail || no > (n - r.off) / 24) { r.fail = 1; break; }
        im->n_obs = no;
        im->obs = malloc((no ? no : 1) * sizeof *im->obs);
        if (!im->obs) { free(d); return tg_err("out of memory"); }
        for (uint64_t j = 0; j < no; j++) {
            im->obs[j].x = tg_rd_f64(&r); im->obs[j].y = tg_rd_f64(&r);
            im->obs[j].point3d = tg_rd_i64(&r);
        }
    }
    int fail = r.fail || r.off != n;
    free(d);
    return fail ? tg_err("'%s': truncated or malformed images file", path) : 0;
}

static int read_points_bin(const char *path, ColmapModel *m) {
    uint8_t *d; size_t n;
    if (tg_read_file(path, &d, &n) < 0) return -1;
    tg_rd r = {d, n, 0, 0};
    uint64_t np = tg_rd_u64(&r);
    if (r.fail || np > n / 43) { free(d); return tg_err("'%s': corrupt point count", path); }
    m->points = calloc(np ? np : 1, sizeof *m->points);
    if (!m->points) { free(d); return tg_err("out of memory"); }
    for (uint64_t i = 0; i < np && !r.fail; i++) {
        ColmapPoint *p = &m->points[i];
        m->n_points = (int)i + 1;
        p->id = tg_rd_u64(&r);
        for (int k = 0; k < 3; k++) p->xyz[k] = tg_rd_f64(&r);
        for (int k = 0; k < 3; k++) p->rgb[k] = tg_rd_u8(&r);
        p->error = tg_rd_f64(&r);
        uint64_t tl = tg_rd_u64(&r);
        if (r.fail || tl > (n - r.off) / 8) { r.fail = 1; break; }
        p->track_len = tl;
        p->track = malloc((tl ? tl : 1) * sizeof *p->track);
        if (!p->track) { free(d); return tg_err("out of memory"); }
        for (uint64_t j = 0; j < tl; j++) { p->track[j].image_id = tg_rd_u32(&r); p->track[j].point2d = tg_rd_u32(&r); }
    }
    int fail = r.fail || r.off != n;
    free(d);
    return fail ? tg_err("'%s': truncated or malformed points3D file", path) : 0;
}

static int check_model(const char *dir, ColmapModel *m) {
    for (int i = 0; i < m->n_images; i++) {
        ColmapImage *im = &m->images[i];
        if (!colmap_camera(m, im->camera_id)) return tg_err("'%s': image '%s' refers to missing camera %u", dir, im->name, im->camera_id);
        double qn = 0;
        for (int k = 0; k < 4; k++) { qn += im->q[k] * im->q[k]; if (!isfinite(im->q[k])) qn = NAN; }
        for (int k = 0; k < 3; k++) if (!isfinite(im->t[k])) qn = NAN;
        if (!(qn > 1e-12) || !isfinite(qn)) return tg_err("'%s': image '%s' has an invalid pose", dir, im->name);
        if (!im->name[0]) return tg_err("'%s': image %u has no name", dir, im->id);
    }
    for (int i = 0; i < m->n_cameras; i++) {
        ColmapCamera *c = &m->cameras[i];
        if (c->w == 0 || c->h == 0 || c->w > 100000 || c->h > 100000 || !(c->params[0] > 0) || !isfinite(c->params[0]))
            return tg_err("'%s': camera %u has an invalid size or focal length", dir, c->id);
    }
    for (int i = 0; i < m->n_points; i++)
        for (int k = 0; k < 3; k++)
            if (!isfinite(m->points[i].xyz[k])) return tg_err("'%s': point %llu is not finite", dir, (unsigned long long)m->points[i].id);
    return 0;
}

int colmap_read_bin(const char *dir, ColmapModel *m) {
    char p[4096];
    memset(m, 0, sizeof *m);
    join(p, sizeof p, dir, "cameras.bin");
    if (read_cameras_bin(p, m) < 0) goto fail;
    join(p, sizeof p, dir, "images.bin");
    if (read_images_bin(p, m) < 0) goto fail;
    join(p, sizeof p, dir, "points3D.bin");
    if (read_points_bin(p, m) < 0) goto fail;
    if (check_model(dir, m) < 0) goto fail;
    return 0;
fail:
    colmap_free(m);
    return -1;
}

/* ---- text */
typedef struct { char *buf; size_t cap; FILE *f; const char *path; int line; } Lines;
/* next non-comment, non-empty line, or NULL at end */
static char *next_line(Lines *L) {
    for (;;) {
        ssize_t k = getline(&L->buf, &L->cap, L->f);
        if (k < 0) return NULL;
        L->line++;
        char *s = L->buf;
        while (*s == ' ' || *s == '\t') s++;
        if (*s == '#' || *s == '\n' || *s == '\r' || *s == 0) continue;
        return s;
    }
}
static int open_lines(Lines *L, const char *path) {
    memset(L, 0, sizeof *L);
    L->path = path;
    L->f = fopen(path, "r");
    return L->f ? 0 : tg_err("cannot open '%s': %s", path, strerror(errno));
}
static void close_lines(Lines *L) { if (L->f) fclose(L->f); free(L->buf); }

static int read_cameras_txt(const char *path, ColmapModel *m) {
    Lines L;
    if (open_lines(&L, path) < 0) return -1;
    int cap = 0, rc = 0;
    char *s;
    while ((s = next_line(&L))) {
        if (m->n_cameras == cap) {
            cap = cap ? cap * 2 : 16;
            void *q = realloc(m->cameras, cap * sizeof *m->cameras);
            if (!q) { rc = tg_err("out of memory"); break; }
            m->cameras = q;
        }
        ColmapCamera *c = &m->cameras[m->n_cameras];
        memset(c, 0, sizeof *c);
        char model[64];
        int off = 0;
        unsigned long long w, h;
        if (sscanf(s, "%u %63s %llu %llu%n", &c->id, model, &w, &h, &off) != 4) { rc = tg_err("'%s' line %d: malformed camera", path, L.line); break; }
        c->w = w; c->h = h;
        c->model = colmap_model_from_name(model);
        if (c->model < 0) { rc = tg_err("'%s' line %d: unsupported camera model '%s'", path, L.line, model); break; }
        char *p = s + off;
        for (int k = 0; k < colmap_model_nparams(c->model); k++) {
            char *e;
            c->params[k] = strtod(p, &e);
            if (e == p) { rc = tg_err("'%s' line %d: camera needs %d parameters", path, L.line, colmap_model_nparams(c->model)); break; }
            p = e;
        }
        if (rc) break;
        m->n_cameras++;
    }
    close_lines(&L);
    return rc;
}

static int read_images_txt(const char *path, ColmapModel *m) {
    Lines L;
    if (open_lines(&L, path) < 0) return -1;
    int cap = 0, rc = 0;
    char *s;
    while ((s = next_line(&L))) {
        if (m->n_images == cap) {
            cap = cap ? cap * 2 : 64;
            void *q = realloc(m->images, cap * sizeof *m->images);
            if (!q) { rc = tg_err("out of memory"); break; }
            m->images = q;
        }
        ColmapImage *im = &m->images[m->n_images];
        memset(im, 0, sizeof *im);
        if (sscanf(s, "%u %lf %lf %lf %lf %lf %lf %lf %u %255s", &im->id, &im->q[0], &im->q[1], &im->q[2], &im->q[3],
                   &im->t[0], &im->t[1], &im->t[2], &im->camera_id, im->name) != 10) {
            rc = tg_err("'%s' line %d: malformed image line", path, L.line);
            break;
        }
        m->n_images++;
        /* the observation line follows (it may be empty, so read it raw) */
        ssize_t k = getline(&L.buf, &L.cap, L.f);
        L.line++;
        if (k < 0) break;
        size_t ocap = 0;
        char *p = L.buf;
        for (;;) {
            char *e1, *e2, *e3;
            double x = strtod(p, &e1);
            if (e1 == p) break;
            double y = strtod(e1, &e2);
            long long id = strtoll(e2, &e3, 10);
            if (e2 == e1 || e3 == e2) { rc = tg_err("'%s' line %d: malformed observation list", path, L.line); break; }
            if (im->n_obs == ocap) {
                ocap = ocap ? ocap * 2 : 256;
                void *q = realloc(im->obs, ocap * sizeof *im->obs);
                if (!q) { rc = tg_err("out of memory"); break; }
                im->obs = q;
            }
            im->obs[im->n_obs++] = (ColmapObs){x, y, id};
            p = e3;
        }
        if (rc) break;
    }
    close_lines(&L);
    return rc;
}

static int read_points_txt(const char *path, ColmapModel *m) {
    Lines L;
    if (open_lines(&L, path) < 0) return -1;
    int cap = 0, rc = 0;
    char *s;
    while ((s = next_line(&L))) {
        if (m->n_points == cap) {
            cap = cap ? cap * 2 : 1024;
            void *q = realloc(m->points, cap * sizeof *m->points);
            if (!q) { rc = tg_err("out of memory"); break; }
            m->points = q;
        }
        ColmapPoint *p = &m->points[m->n_points];
        memset(p, 0, sizeof *p);
        unsigned long long id;
        int r, g, b, off = 0;
        if (sscanf(s, "%llu %lf %lf %lf %d %d %d %lf%n", &id, &p->xyz[0], &p->xyz[1], &p->xyz[2], &r, &g, &b, &p->error, &off) != 8 ||
            r < 0 || r > 255 || g < 0 || g > 255 || b < 0 || b > 255) {
            rc = tg_err("'%s' line %d: malformed point", path, L.line);
            break;
        }
        p->id = id; p->rgb[0] = (uint8_t)r; p->rgb[1] = (uint8_t)g; p->rgb[2] = (uint8_t)b;
        m->n_points++;
        char *q = s + off;
        size_t tcap = 0;
        for (;;) {
            char *e1, *e2;
            unsigned long a = strtoul(q, &e1, 10);
            if (e1 == q) break;
            unsigned long c = strtoul(e1, &e2, 10);
            if (e2 == e1) { rc = tg_err("'%s' line %d: malformed track", path, L.line); break; }
            if (p->track_len == tcap) {
                tcap = tcap ? tcap * 2 : 8;
                void *t = realloc(p->track, tcap * sizeof *p->track);
                if (!t) { rc = tg_err("out of memory"); break; }
                p->track = t;
            }
            p->track[p->track_len++] = (ColmapTrackEl){(uint32_t)a, (uint32_t)c};
            q = e2;
        }
        if (rc) break;
    }
    close_lines(&L);
    return rc;
}

int colmap_read_txt(const char *dir, ColmapModel *m) {
    char p[4096];
    memset(m, 0, sizeof *m);
    join(p, sizeof p, dir, "cameras.txt");
    if (read_cameras_txt(p, m) < 0) goto fail;
    join(p, sizeof p, dir, "images.txt");
    if (read_images_txt(p, m) < 0) goto fail;
    join(p, sizeof p, dir, "points3D.txt");
    if (read_points_txt(p, m) < 0) goto fail;
    if (check_model(dir, m) < 0) goto fail;
    return 0;
fail:
    colmap_free(m);
    return -1;
}

int colmap_read(const char *dir, ColmapModel *m) {
    char p[4096];
    join(p, sizeof p, dir, "cameras.bin");
    if (exists(p)) return colmap_read_bin(dir, m);
    join(p, sizeof p, dir, "cameras.txt");
    if (exists(p)) return colmap_read_txt(dir, m);
    memset(m, 0, sizeof *m);
    return tg_err("'%s': no COLMAP model (cameras.bin or cameras.txt)", dir);
}

int colmap_write_bin(const char *dir, const ColmapModel *m) {
    char p[4096];
    tg_buf b = {0};
    tg_buf_u64(&b, m->n_cameras);
    for (int i = 0; i < m->n_cameras; i++) {
        const ColmapCamera *c = &m->cameras[i];
        tg_buf_u32(&b, c->id); tg_buf_u32(&b, (uint32_t)c->model); tg_buf_u64(&b, c->w); tg_buf_u64(&b, c->h);
        for (int k = 0; k < colmap_model_nparams(c->model); k++) tg_buf_f64(&b, c->params[k]);
    }
    join(p, sizeof p, dir, "cameras.bin");
    int rc = b.fail ? tg_err("out of memory") : tg_write_atomic(p, b.p, b.n);
    tg_buf_free(&b);
    if (rc) return rc;
    tg_buf_u64(&b, m->n_images);
    for (int i = 0; i < m->n_images; i++) {
        const ColmapImage *im = &m->images[i];
        tg_buf_u32(&b, im->id);
        for (int k = 0; k < 4; k++) tg_buf_f64(&b, im->q[k]);
        for (int k = 0; k < 3; k++) tg_buf_f64(&b, im->t[k]);
        tg_buf_u32(&b, im->camera_id);
        tg_buf_put(&b, im->name, strlen(im->name) + 1);
        tg_buf_u64(&b, im->n_obs);
        for (uint64_t j = 0; j < im->n_obs; j++) {
            tg_buf_f64(&b, im->obs[j].x); tg_buf_f64(&b, im->obs[j].y); tg_buf_u64(&b, (uint64_t)im->obs[j].point3d);
        }
    }
    join(p, sizeof p, dir, "images.bin");
    rc = b.fail ? tg_err("out of memory") : tg_write_atomic(p, b.p, b.n);
    tg_buf_free(&b);
    if (rc) return rc;
    tg_buf_u64(&b, m->n_points);
    for (int i = 0; i < m->n_points; i++) {
        const ColmapPoint *pt = &m->points[i];
        tg_buf_u64(&b, pt->id);
        for (int k = 0; k < 3; k++) tg_buf_f64(&b, pt->xyz[k]);
        tg_buf_put(&b, pt->rgb, 3);
        tg_buf_f64(&b, pt->error);
        tg_buf_u64(&b, pt->track_len);
        for (uint64_t j = 0; j < pt->track_len; j++) { tg_buf_u32(&b, pt->track[j].image_id); tg_buf_u32(&b, pt->track[j].point2d); }
    }
    join(p, sizeof p, dir, "points3D.bin");
    rc = b.fail ? tg_err("out of memory") : tg_write_atomic(p, b.p, b.n);
    tg_buf_free(&b);
    return rc;
}

/* text with %.17g: doubles survive the round trip exactly */
static int write_text(const char *path, char *s, size_t n) {
    int rc = tg_write_atomic(path, s, n);
    free(s);
    return rc;
}
int colmap_write_txt(const char *dir, const ColmapModel *m) {
    char p[4096], *s;
    size_t n;
    FILE *f = open_memstream(&s, &n);
    if (!f) return tg_err("out of memory");
    fprintf(f, "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n");
    for (int i = 0; i < m->n_cameras; i++) {
        const ColmapCamera *c = &m->cameras[i];
        fprintf(f, "%u %s %llu %llu", c->id, colmap_model_name(c->model), (unsigned long long)c->w, (unsigned long long)c->h);
        for (int k = 0; k < colmap_model_nparams(c->model); k++) fprintf(f, " %.17g", c->params[k]);
        fputc('\n', f);
    }
    fclose(f);
    join(p, sizeof p, dir, "cameras.txt");
    if (write_text(p, s, n) < 0) return -1;
    f = open_memstream(&s, &n);
    if (!f) return tg_err("out of memory");
    fprintf(f, "# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n");
    for (int i = 0; i < m->n_images; i++) {
        const ColmapImage *im = &m->images[i];
        fprintf(f, "%u %.17g %.17g %.17g %.17g %.17g %.17g %.17g %u %s\n", im->id, im->q[0], im->q[1], im->q[2], im->q[3],
                im->t[0], im->t[1], im->t[2], im->camera_id, im->name);
        for (uint64_t j = 0; j < im->n_obs; j++)
            fprintf(f, "%s%.17g %.17g %lld", j ? " " : "", im->obs[j].x, im->obs[j].y, (long long)im->obs[j].point3d);
        fputc('\n', f);
    }
    fclose(f);
    join(p, sizeof p, dir, "images.txt");
    if (write_text(p, s, n) < 0) return -1;
    f = open_memstream(&s, &n);
    if (!f) return tg_err("out of memory");
    fprintf(f, "# 3D point list with one line of data per point:\n#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n");
    for (int i = 0; i < m->n_points; i++) {
        const ColmapPoint *pt = &m->points[i];
        fprintf(f, "%llu %.17g %.17g %.17g %d %d %d %.17g", (unsigned long long)pt->id, pt->xyz[0], pt->xyz[1], pt->xyz[2],
                pt->rgb[0], pt->rgb[1], pt->rgb[2], pt->error);
        for (uint64_t j = 0; j < pt->track_len; j++) fprintf(f, " %u %u", pt->track[j].image_id, pt->track[j].point2d);
        fputc('\n', f);
    }
    fclose(f);
    join(p, sizeof p, dir, "points3D.txt");
    return write_text(p, s, n);
}
