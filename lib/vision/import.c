/* import.c - LLFF and COLMAP scenes into the project's scene file (see import.h).
 *
 * LLFF poses_bounds.npy rows are [R | t | hwf] camera-to-world with columns in LLFF's
 * (down, right, back) axis order; OpenCV/COLMAP wants (right, down, forward), so the
 * camera axes become x = col1, y = col0, z = -col2, and world-to-camera is the inverse. */
#define _GNU_SOURCE
#include "import.h"
#include "flow.h"
#include "image.h"
#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

/* ---- .npy */
int npy_read_f64(const char *path, double **out, int *rows, int *cols) {
    uint8_t *d; size_t n;
    if (tg_read_file(path, &d, &n) < 0) return -1;
    if (n < 10 || memcmp(d, "\x93NUMPY", 6) != 0) { free(d); return tg_err("'%s': not a .npy file (bad magic)", path); }
    int major = d[6];
    size_t hl, ho;
    if (major == 1) { hl = d[8] | d[9] << 8; ho = 10; }
    else if (major == 2 || major == 3) {
        if (n < 12) { free(d); return tg_err("'%s': truncated .npy header", path); }
        hl = d[8] | d[9] << 8 | (size_t)d[10] << 16 | (size_t)d[11] << 24; ho = 12;
    } else { free(d); return tg_err("'%s': unsupported .npy version %d", path, major); }
    if (ho + hl > n || hl > 65536) { free(d); return tg_err("'%s': truncated .npy header", path); }
    char hdr[65537];
    memcpy(hdr, d + ho, hl); hdr[hl] = 0;
    int f8 = strstr(hdr, "'<f8'") != NULL, f4 = strstr(hdr, "'<f4'") != NULL;
    if (!f8 && !f4) { free(d); return tg_err("'%s': unsupported dtype (need little-endian float64 or float32)", path); }
    if (strstr(hdr, "'fortran_order': True")) { free(d); return tg_err("'%s': Fortran-order arrays are not supported", path); }
    char *sh = strstr(hdr, "'shape':");
    long r = 0, c = 0;
    if (!sh || sscanf(sh, "'shape': (%ld, %ld)", &r, &c) != 2 || r <= 0 || c <= 0 || r > 10000000 || c > 10000) {
        free(d); return tg_err("'%s': need a 2-D array shape", path);
    }
    size_t es = f8 ? 8 : 4, need = (size_t)r * c * es;
    if (n - ho - hl != need) { free(d); return tg_err("'%s': data size %zu does not match shape (%ld, %ld)", path, n - ho - hl, r, c); }
    double *a = malloc((size_t)r * c * sizeof(double));
    if (!a) { free(d); return tg_err("out of memory"); }
    tg_rd rd = {d + ho + hl, need, 0, 0};
    for (size_t i = 0; i < (size_t)r * c; i++) a[i] = f8 ? tg_rd_f64(&rd) : tg_rd_f32(&rd);
    free(d);
    *out = a; *rows = (int)r; *cols = (int)c;
    return 0;
}

/* ---- helpers */
int is_dir(const char *p) { struct stat st; return stat(p, &st) == 0 && S_ISDIR(st.st_mode); }
int is_file(const char *p) { struct stat st; return stat(p, &st) == 0 && S_ISREG(st.st_mode); }
int mkdirs(const char *p) {
    char b[4096];
    snprintf(b, sizeof b, "%s", p);
    for (char *s = b + 1; *s; s++)
        if (*s == '/') { *s = 0; if (mkdir(b, 0755) != 0 && errno != EEXIST) return tg_err("cannot create '%s': %s", b, strerror(errno)); *s = '/'; }
    if (mkdir(b, 0755) != 0 && errno != EEXIST) return tg_err("cannot create '%s': %s", b, strerror(errno));
    return 0;
}
static int is_image_name(const char *n) {
    const char *e = strrchr(n, '.');
    if (!e || n[0] == '.') return 0;
    char x[8] = {0};
    for (int i = 0; i < 6 && e[i + 1]; i++) x[i] = (char)tolower((unsigned char)e[i + 1]);
    return !strcmp(x, "png") || !strcmp(x, "jpg") || !strcmp(x, "jpeg") || !strcmp(x, "exr") || !strcmp(x, "tif") || !strcmp(x, "tiff");
}
static int cmp_str(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }
int list_images(const char *dir, char ***names) {
    DIR *d = opendir(dir);
    if (!d) return tg_err("cannot open '%s': %s", dir, strerror(errno));
    int n = 0, cap = 0;
    char **v = NULL;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (!is_image_name(e->d_name)) continue;
        char **q = n == cap ? realloc(v, (cap = cap ? cap * 2 : 64) * sizeof *v) : v;
        char *name = q ? strdup(e->d_name) : NULL;
        if (!name) {
            for (int i = 0; i < n; i++) free(v[i]);
            free(q ? q : v);
            closedir(d);
            return tg_err("out of memory listing '%s'", dir);
        }
        v = q;
        v[n++] = name;
    }
    closedir(d);
    if (n > 1) qsort(v, n, sizeof *v, cmp_str);   /* v is NULL when there is none */
    *names = v;
    return n;
}

int run_logged(const char *log, char *const argv[]) {
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) return tg_err("cannot fork: %s", strerror(errno));
    if (pid == 0) {
        int fd = open(log, O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (fd >= 0) { dup2(fd, 1); dup2(fd, 2); close(fd); }
        setenv("GLOG_logtostderr", "1", 1);   /* COLMAP's glog: into our log, not /tmp */
        int nul = open("/dev/null", O_RDONLY);
        if (nul >= 0) { dup2(nul, 0); close(nul); }
        execvp(argv[0], argv);
        dprintf(2, "cannot run '%s': %s\n", argv[0], strerror(errno));   /* the child: into the stage's log */
        _exit(127);
    }
    int st;
    while (waitpid(pid, &st, 0) < 0) if (errno != EINTR) return tg_err("waitpid: %s", strerror(errno));
    if (WIFEXITED(st)) return WEXITSTATUS(st);
    return 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
}

/* resize every image of the scene by 1/factor into outdir. Every source is decoded (so a
 * damaged frame is refused here); an existing output of the right size is not rewritten. */
static int resize_images(Scene *s, const char *outdir, int factor, int threads) {
    if (mkdirs(outdir) < 0) return -1;
    int err = 0;
    char errmsg[1024] = "";
#pragma omp parallel for schedule(dynamic) num_threads(threads)
    for (int i = 0; i < s->n_images; i++) {
        SceneImage *m = &s->img[i];
        int w = (m->w + factor / 2) / factor, h = (m->h + factor / 2) / factor;
        char dst[2048];
        snprintf(dst, sizeof dst, "%s/%s", outdir, m->name);
        char *dot = strrchr(dst, '.');
        if (dot && (!strcasecmp(dot, ".jpg") || !strcasecmp(dot, ".jpeg"))) strcpy(dot, ".png");
        int ow, oh;
        int have = is_file(dst) && image_size(dst, &ow, &oh) == 0 && ow == w && oh == h;
        if (have ? image_check(m->path, &ow, &oh) < 0 : image_resize_file(m->path, dst, w, h) < 0) {
#pragma omp critical
            { if (!err) snprintf(errmsg, sizeof errmsg, "%s", tg_errmsg()); err = 1; }
            continue;
        }
        double sx = (double)w / m->w, sy = (double)h / m->h;
        m->fx *= sx; m->fy *= sy; m->cx *= sx; m->cy *= sy;
        m->w = w; m->h = h;
        snprintf(m->path, sizeof m->path, "%s", dst);
    }
    return err ? tg_err("%s", errmsg) : 0;
}

static void abspath(const char *p, char *out, size_t cap) {
    char *r = realpath(p, NULL);
    snprintf(out, cap, "%s", r ? r : p);
    free(r);
}

/* ---- LLFF */
static int import_llff(const ImportOpts *o, Scene *s) {
    char p[4096], imgdir[4096];
    snprintf(p, sizeof p, "%s/poses_bounds.npy", o->llff);
    double *pb; int rows, cols;
    if (npy_read_f64(p, &pb, &rows, &cols) < 0) return -1;
    if (cols != 17) { free(pb); return tg_err("'%s': expected shape (N, 17), got (%d, %d)", p, rows, cols); }
    int resize = 0;
    if (o->downsample > 1) snprintf(imgdir, sizeof imgdir, "%s/images_%d", o->llff, o->downsample);
    else snprintf(imgdir, sizeof imgdir, "%s/images", o->llff);
    if (!is_dir(imgdir)) {
        if (o->downsample <= 1) { free(pb); return tg_err("'%s': no images folder", imgdir); }
        snprintf(imgdir, sizeof imgdir, "%s/images", o->llff);
        if (!is_dir(imgdir)) { free(pb); return tg_err("'%s': neither images_%d/ nor images/ exists", o->llff, o->downsample); }
        resize = 1;
    }
    char **names = NULL;
    int n = list_images(imgdir, &names);
    if (n < 0) { free(pb); return -1; }
    if (n != rows) {
        for (int i = 0; i < n; i++) free(names[i]);
        free(names); free(pb);
        return tg_err("'%s' has %d images but '%s/poses_bounds.npy' has %d poses", imgdir, n, o->llff, rows);
    }
    s->img = calloc(n ? n : 1, sizeof *s->img);
    if (!s->img) { free(pb); return tg_err("out of memory"); }
    s->n_images = n;
    int rc = 0;
    for (int i = 0; i < n && !rc; i++) {
        SceneImage *m = &s->img[i];
        const double *r = pb + 17 * i;   /* 3x5 row-major, then near, far */
        snprintf(m->name, sizeof m->name, "%s", names[i]);
        char full[4096];
        snprintf(full, sizeof full, "%s/%s", imgdir, names[i]);
        abspath(full, m->path, sizeof m->path);
        int w, h;   /* a full decode unless resize_images decodes it below */
        if ((resize ? image_size(m->path, &w, &h) : image_check(m->path, &w, &h)) < 0) { rc = -1; break; }
        double H = r[4], W = r[9], f = r[14];
        int bad = !(H > 0 && W > 0 && f > 0);
        for (int k = 0; k < 15; k++) bad |= !isfinite(r[k]);
        if (bad) { rc = tg_err("'%s/poses_bounds.npy': pose %d is not finite or has a bad hwf", o->llff, i); break; }
        double scale = (double)w / W;   /* actual width over the full width of hwf */
        if (fabs((double)h / H - scale) > 0.01 * scale) { rc = tg_err("'%s': size %dx%d does not match hwf %gx%g", m->path, w, h, W, H); break; }
        m->w = w; m->h = h;
        m->fx = m->fy = f * scale;
        m->cx = w / 2.0; m->cy = h / 2.0;
        /* c2w in OpenCV axes: columns x = LLFF col 1, y = col 0, z = -col 2 */
        double c2w[3][3], C[3];
        for (int a = 0; a < 3; a++) {
            c2w[a][0] = r[5 * a + 1]; c2w[a][1] = r[5 * a + 0]; c2w[a][2] = -r[5 * a + 2];
            C[a] = r[5 * a + 3];
        }
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) m->R[3 * a + b] = c2w[b][a];
        for (int a = 0; a < 3; a++) m->t[a] = -(m->R[3 * a] * C[0] + m->R[3 * a + 1] * C[1] + m->R[3 * a + 2] * C[2]);
    }
    for (int i = 0; i < n; i++) free(names[i]);
    free(names); free(pb);
    if (rc) return rc;
    if (resize) {
        snprintf(p, sizeof p, "%s/images_%d", o->work, o->downsample);
        if (resize_images(s, p, o->downsample, o->threads) < 0) return -1;
    }
    snprintf(s->source, sizeof s->source, "llff:%s", o->llff);
    return 0;
}

/* ---- COLMAP */
static int scene_from_model(Scene *s, const ColmapModel *m, const char *imgdir) {
    s->img = calloc(m->n_images ? m->n_images : 1, sizeof *s->img);
    if (!s->img) return tg_err("out of memory");
    s->n_images = m->n_images;
    for (int i = 0; i < m->n_images; i++) {
        const ColmapImage *im = &m->images[i];
        const ColmapCamera *c = colmap_camera(m, im->camera_id);
        SceneImage *o = &s->img[i];
        snprintf(o->name, sizeof o->name, "%s", im->name);
        char full[4096];
        snprintf(full, sizeof full, "%s/%s", imgdir, im->name);
        abspath(full, o->path, sizeof o->path);
        o->w = (int)c->w; o->h = (int)c->h;
        if (c->model == CM_SIMPLE_PINHOLE) { o->fx = o->fy = c->params[0]; o->cx = c->params[1]; o->cy = c->params[2]; }
        else if (c->model == CM_PINHOLE) { o->fx = c->params[0]; o->fy = c->params[1]; o->cx = c->params[2]; o->cy = c->params[3]; }
        else return tg_err("camera %u of '%s' is distorted (%s): undistort first", c->id, im->name, colmap_model_name(c->model));
        quat_to_R(im->q, o->R);
        for (int k = 0; k < 3; k++) o->t[k] = im->t[k];
    }
    s->n_points = m->n_points;
    s->xyz = malloc((size_t)12 * m->n_points + 1);
    s->rgb = malloc((size_t)3 * m->n_points + 1);
    if (!s->xyz || !s->rgb) return tg_err("out of memory");
    for (int i = 0; i < m->n_points; i++)
        for (int k = 0; k < 3; k++) { s->xyz[3 * i + k] = (float)m->points[i].xyz[k]; s->rgb[3 * i + k] = m->points[i].rgb[k]; }
    return 0;
}

static int import_colmap(const ImportOpts *o, Scene *s) {
    char sparse[4096], imgdir[4096], p[4096];
    snprintf(sparse, sizeof sparse, "%s/sparse/0", o->colmap);
    if (!is_dir(sparse)) snprintf(sparse, sizeof sparse, "%s/sparse", o->colmap);
    snprintf(imgdir, sizeof imgdir, "%s/images", o->colmap);
    ColmapModel m;
    if (colmap_read(sparse, &m) < 0) return -1;
    int distorted = 0;
    for (int i = 0; i < m.n_cameras; i++) distorted |= m.cameras[i].model != CM_PINHOLE && m.cameras[i].model != CM_SIMPLE_PINHOLE;
    int pre = 0;
    if (distorted) {
        /* COLMAP's own undistortion: images and a PINHOLE model in work/undistorted, from
         * sources decoded here first (the undistorter writes whole images from damaged ones) */
        for (int i = 0; i < m.n_images; i++) {
            int w, h;
            snprintf(p, sizeof p, "%s/%s", imgdir, m.images[i].name);
            if (image_check(p, &w, &h) < 0) { colmap_free(&m); return -1; }
        }
        colmap_free(&m);
        char out[4096], log[4096];
        snprintf(out, sizeof out, "%s/undistorted", o->work);
        snprintf(log, sizeof log, "%s/colmap.log", o->work);
        snprintf(p, sizeof p, "%s/sparse/cameras.bin", out);
        if (!is_file(p)) {
            if (mkdirs(out) < 0) return -1;
            char *argv[] = {(char *)o->colmap_exe, "image_undistorter", "--image_path", imgdir, "--input_path", sparse,
                            "--output_path", out, "--output_type", "COLMAP", NULL};
            int rc = run_logged(log, argv);
            if (rc != 0) return tg_err("colmap image_undistorter failed (exit %d), see '%s'", rc, log);
        }
        snprintf(sparse, sizeof sparse, "%s/sparse", out);
        snprintf(imgdir, sizeof imgdir, "%s/images", out);
        if (colmap_read(sparse, &m) < 0) return -1;
    } else if (o->downsample > 1) {
        snprintf(p, sizeof p, "%s/images_%d", o->colmap, o->downsample);
        if (is_dir(p)) { snprintf(imgdir, sizeof imgdir, "%s", p); pre = 1; }
    }
    int rc = scene_from_model(s, &m, imgdir);
    colmap_free(&m);
    if (rc < 0) return -1;
    if (pre) {
        /* pre-downsampled folder: scale intrinsics by the actual size of each image */
        for (int i = 0; i < s->n_images; i++) {
            SceneImage *im = &s->img[i];
            int w, h;
            if (image_check(im->path, &w, &h) < 0) return -1;
            double sx = (double)w / im->w, sy = (double)h / im->h;
            im->fx *= sx; im->fy *= sy; im->cx *= sx; im->cy *= sy; im->w = w; im->h = h;
        }
    } else if (o->downsample > 1) {
        snprintf(p, sizeof p, "%s/images_%d", o->work, o->downsample);
        if (resize_images(s, p, o->downsample, o->threads) < 0) return -1;
    }
    int decoded = pre || distorted || o->downsample > 1;   /* every source decoded above */
    for (int i = 0; i < s->n_images; i++) {
        int w, h;
        if ((decoded ? image_size(s->img[i].path, &w, &h) : image_check(s->img[i].path, &w, &h)) < 0) return -1;
        if (w != s->img[i].w || h != s->img[i].h)
            return tg_err("'%s' is %dx%d but its camera says %dx%d", s->img[i].path, w, h, s->img[i].w, s->img[i].h);
    }
    snprintf(s->source, sizeof s->source, "colmap:%s", o->colmap);
    return 0;
}

/* ---- COLMAP triangulation of the training views with known poses */
int triangulate_train_views(const ImportOpts *o, Scene *s) {
    char dir[4096], imgs[4096], in[4096], out[4096], db[4096], list[4096], log[4096], p[4096];
    snprintf(dir, sizeof dir, "%s/triangulate", o->work);
    snprintf(imgs, sizeof imgs, "%s/images", dir);
    snprintf(in, sizeof in, "%s/known", dir);
    snprintf(out, sizeof out, "%s/triangulated", dir);
    snprintf(db, sizeof db, "%s/database.db", dir);
    snprintf(list, sizeof list, "%s/image_list.txt", dir);
    snprintf(log, sizeof log, "%s/colmap.log", dir);
    if (mkdirs(imgs) < 0 || mkdirs(in) < 0 || mkdirs(out) < 0) return -1;
    unlink(db);
    /* images: symlinks named as in the scene; ids 1..n in sorted-name order */
    ColmapModel m = {0};
    m.cameras = calloc(s->n_images, sizeof *m.cameras);
    m.images = calloc(s->n_images, sizeof *m.images);
    FILE *lf = fopen(list, "w");
    if (!m.cameras || !m.images || !lf) { if (lf) fclose(lf); colmap_free(&m); return tg_err("cannot write '%s'", list); }
    for (int i = 0; i < s->n_images; i++) {
        const SceneImage *im = &s->img[i];
        if (im->split != SPLIT_TRAIN) continue;
        snprintf(p, sizeof p, "%s/%s", imgs, im->name);
        unlink(p);
        /* the link lives in another folder: a relative image path must become absolute */
        char *target = realpath(im->path, NULL);
        int ok = target && symlink(target, p) == 0;
        free(target);
        if (!ok) { fclose(lf); colmap_free(&m); return tg_err("cannot link '%s' to '%s': %s", p, im->path, strerror(errno)); }
        fprintf(lf, "%s\n", im->name);
        int k = m.n_images++;
        m.n_cameras++;
        m.cameras[k] = (ColmapCamera){(uint32_t)k + 1, CM_PINHOLE, (uint64_t)im->w, (uint64_t)im->h, {im->fx, im->fy, im->cx, im->cy}};
        ColmapImage *ci = &m.images[k];
        ci->id = ci->camera_id = (uint32_t)k + 1;
        R_to_quat(im->R, ci->q);
        for (int a = 0; a < 3; a++) ci->t[a] = im->t[a];
        snprintf(ci->name, sizeof ci->name, "%s", im->name);
    }
    fclose(lf);
    int rc = m.n_images < 2 ? tg_err("COLMAP triangulation needs at least 2 training views, have %d", m.n_images)
                            : colmap_write_txt(in, &m);
    colmap_free(&m);
    if (rc < 0) return -1;
    char th[32];
    snprintf(th, sizeof th, "%d", o->threads > 0 ? o->threads : -1);
    /* one feature_extractor call per image, in sorted order: the database then numbers the
     * images 1..n exactly as images.txt does (a single multi-threaded call does not) */
    for (int i = 0; i < s->n_images; i++) {
        if (s->img[i].split != SPLIT_TRAIN) continue;
        lf = fopen(list, "w");
        if (!lf) return tg_err("cannot write '%s'", list);
        fprintf(lf, "%s\n", s->img[i].name);
        fclose(lf);
        char *fe[] = {(char *)o->colmap_exe, "feature_extractor", "--database_path", db, "--image_path", imgs,
                      "--image_list_path", list, "--ImageReader.camera_model", "PINHOLE", "--ImageReader.single_camera", "0",
                      "--SiftExtraction.use_gpu", "0", "--SiftExtraction.num_threads", th, NULL};
        if ((rc = run_logged(log, fe)) != 0) return tg_err("colmap feature_extractor failed on '%s' (exit %d), see '%s'", s->img[i].name, rc, log);
    }
    char *em[] = {(char *)o->colmap_exe, "exhaustive_matcher", "--database_path", db, "--SiftMatching.use_gpu", "0",
                  "--SiftMatching.num_threads", th, NULL};
    if ((rc = run_logged(log, em)) != 0) return tg_err("colmap exhaustive_matcher failed (exit %d), see '%s'", rc, log);
    char *pt[] = {(char *)o->colmap_exe, "point_triangulator", "--database_path", db, "--image_path", imgs,
                  "--input_path", in, "--output_path", out, "--Mapper.ba_refine_focal_length", "0",
                  "--Mapper.ba_refine_principal_point", "0", "--Mapper.ba_refine_extra_params", "0", NULL};
    if ((rc = run_logged(log, pt)) != 0) return tg_err("colmap point_triangulator failed (exit %d), see '%s'", rc, log);
    ColmapModel t;
    if (colmap_read(out, &t) < 0) return -1;
    free(s->xyz); free(s->rgb);
    s->n_points = t.n_points;
    s->xyz = malloc((size_t)12 * t.n_points + 1);
    s->rgb = malloc((size_t)3 * t.n_points + 1);
    if (!s->xyz || !s->rgb) { colmap_free(&t); return tg_err("out of memory"); }
    for (int i = 0; i < t.n_points; i++)
        for (int k = 0; k < 3; k++) { s->xyz[3 * i + k] = (float)t.points[i].xyz[k]; s->rgb[3 * i + k] = t.points[i].rgb[k]; }
    colmap_free(&t);
    if (s->n_points == 0) return tg_err("COLMAP triangulated no points from the %d training views (see '%s')", scene_count(s, SPLIT_TRAIN), log);
    return 0;
}

static int init_random(const ImportOpts *o, Scene *s) {
    if (s->n_points == 0) return tg_err("random init needs sparse points for the bounding box");
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int i = 0; i < s->n_points; i++)
        for (int k = 0; k < 3; k++) {
            float v = s->xyz[3 * i + k];
            lo[k] = v < lo[k] ? v : lo[k]; hi[k] = v > hi[k] ? v : hi[k];
        }
    int n = o->init_points > 0 ? o->init_points : 10000;
    float *xyz = malloc((size_t)12 * n);
    uint8_t *rgb = malloc((size_t)3 * n);
    if (!xyz || !rgb) { free(xyz); free(rgb); return tg_err("out of memory"); }
    tg_rng r;
    tg_rng_seed(&r, o->seed);
    for (int i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) {
            float c = 0.5f * (lo[k] + hi[k]), h = 0.5f * (hi[k] - lo[k]) * 1.3f;
            xyz[3 * i + k] = c + (2 * tg_rng_uniform(&r) - 1) * h;
            rgb[3 * i + k] = (uint8_t)(tg_rng_u32(&r) >> 24);
        }
    free(s->xyz); free(s->rgb);
    s->xyz = xyz; s->rgb = rgb; s->n_points = n;
    return 0;
}

int import_scene(const ImportOpts *o, Scene *s) {
    memset(s, 0, sizeof *s);
    if (!!o->llff == !!o->colmap) return tg_err("give exactly one of an LLFF or a COLMAP folder");
    if (mkdirs(o->work) < 0) return -1;
    int rc = o->llff ? import_llff(o, s) : import_colmap(o, s);
    const char *src = o->llff ? o->llff : o->colmap;
    if (rc == 0 && scene_apply_split(s, o->views) < 0) rc = tg_err("'%s': %s", src, tg_errmsg());
    if (rc == 0 && scene_count(s, SPLIT_TRAIN) < 2)   /* the extent, densification and every prior need two */
        rc = tg_err("'%s': %d image(s) give %d training view(s); training needs at least 2", src, s->n_images, scene_count(s, SPLIT_TRAIN));
    if (rc == 0) {
        if (!strcmp(o->init, "colmap")) rc = triangulate_train_views(o, s);
        else if (!strcmp(o->init, "random")) {
            if (s->n_points == 0) rc = triangulate_train_views(o, s);
            if (rc == 0) rc = init_random(o, s);
        } else if (!strcmp(o->init, "sparse")) {
            if (s->n_points == 0) rc = tg_err("--init sparse: the input has no sparse points (LLFF has none; use colmap or random)");
        } else if (!strcmp(o->init, "flow")) {
            FlowInitOpts fo = {.near_n = o->flow_near > 0 ? o->flow_near : 2, .pick_near = o->flow_pick_near, .epi_px = o->flow_epi_px > 0 ? o->flow_epi_px : 1.0,
                               .method = o->flow_method, .preset = o->flow_preset, .max_disp = o->stereo_max_disp, .sweep_ncc = o->sweep_ncc, .speckle_off = o->stereo_speckle_off, .fb_px = o->flow_fb_px,
                               .texture = o->flow_texture, .sens_max = o->flow_sens_max, .consist_min = o->flow_consist,
                               .consist_rel = o->flow_consist_rel > 0 ? o->flow_consist_rel : 0.01,
                               .consist_px = o->flow_consist_px > 0 ? o->flow_consist_px : 1.0, .target = o->init_points,
                               .thin = o->flow_thin, .fill = o->flow_fill, .seed = o->seed, .threads = o->threads};
            FlowInitStats st;
            Scene ref = {0};
            if (o->depth_ref) {
                rc = scene_read(o->depth_ref, &ref);
                if (rc == 0 && ref.n_points == 0) rc = tg_err("--depth-ref '%s' has no points", o->depth_ref);
                fo.ref_xyz = ref.xyz; fo.ref_n = ref.n_points;
            }
            if (rc == 0) rc = flow_init(s, &fo, &st);
            scene_free(&ref);
            if (rc == 0) {
                char fb[160] = "", mv[200] = "", rf[200] = "";
                if (fo.fb_px > 0) snprintf(fb, sizeof fb, ", forward-backward check at %.2f px removed %ld of them, %.1f%%", fo.fb_px,
                                           st.pair_fb_rejected, 100.0 * st.pair_fb_rejected / (st.pair_kept + st.pair_fb_rejected + 1e-300));
                if (fo.consist_min > 0)
                    snprintf(mv, sizeof mv, "; %ld of them (%.1f%%) agree with >= %d other view(s) (%.2f, %.1f px; %.2f on average), "
                             "fused into %ld points", st.consist_kept, 100.0 * st.consist_kept / (st.consist_checked + 1e-300),
                             fo.consist_min, fo.consist_rel, fo.consist_px, st.consist_agree, st.consist_points);
                if (fo.ref_n > 0)
                    snprintf(rf, sizeof rf, "; reference depths: %ld seen, %.1f%% with a depth, median error %.4f, p90 %.4f, within 1%% %.1f%%",
                             st.ref_samples, 100.0 * st.ref_covered / (st.ref_samples + 1e-300), st.ref_med, st.ref_p90, 100 * st.ref_in1);
                tg_log(TG_LOG_INFO, "flow init: %ld of %ld training-view pixels have a depth (%.1f%%; epipolar filter kept %.1f%% "
                       "of %ld pair estimates%s)%s%s, %ld points, flow %.1f s, total %.1f s\n", st.kept, st.pixels,
                       100.0 * st.kept / st.pixels, 100.0 * (st.pair_kept + st.pair_fb_rejected + st.pair_sens_rejected) / st.pair_pixels, st.pair_pixels,
                       fb, mv, rf, st.points, st.flow_s, st.total_s);
                size_t l = strlen(s->source);
                snprintf(s->source + l, sizeof s->source - l, "; init flow: near %d, epi %.2f px, fb %.2f px, DIS preset %d, "
                         "pixels %ld, kept %ld, pair kept %ld/%ld, points %ld, init %.2f s", fo.near_n, fo.epi_px, fo.fb_px,
                         fo.preset, st.pixels, st.kept, st.pair_kept, st.pair_pixels, st.points, st.total_s);
                l = strlen(s->source);
                static const char *const methods[] = {"dis", "deepflow", "tvl1", "rlof", "sgbm", "sweep"};
                _Static_assert(sizeof methods / sizeof *methods == FLOW_SWEEP + 1, "a name per FLOW_* method");
                if (fo.method != FLOW_DIS)
                    snprintf(s->source + l, sizeof s->source - l, "; flow method %s", methods[fo.method]);
                l = strlen(s->source);
                if (fo.method == FLOW_SWEEP)
                    snprintf(s->source + l, sizeof s->source - l, " (NCC >= %.2f)", fo.sweep_ncc > 0 ? fo.sweep_ncc : FLOW_SWEEP_NCC);
                l = strlen(s->source);
                if (fo.consist_min > 0 || fo.thin != FLOW_THIN_RANDOM)
                    snprintf(s->source + l, sizeof s->source - l, "; consistency %d views (%.3f, %.2f px) kept %ld, thin %s",
                             fo.consist_min, fo.consist_rel, fo.consist_px, st.consist_kept,
                             fo.thin == FLOW_THIN_VOXEL ? "voxel" : fo.thin == FLOW_THIN_CONFIDENCE ? "confidence" : "random");
                l = strlen(s->source);
                if (fo.fill) snprintf(s->source + l, sizeof s->source - l, "; %ld holes filled%s", st.filled, fo.fill == 2 ? " (far)" : "");
                if (o->flow_stats) *o->flow_stats = st;
            }
        } else if (!strcmp(o->init, "none")) {
            s->n_points = 0;
        } else rc = tg_err("unknown --init '%s' (colmap, random, sparse, flow, none)", o->init);
    }
    if (rc) scene_free(s);
    return rc;
}
