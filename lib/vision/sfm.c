/* sfm.c - COLMAP's reconstruction from photos alone, on the CPU (sfm.h).
 *
 * WORK/sfm holds: options.txt (the options and the photo list that made it), database.db,
 * sparse/N (the mapper's models), undistorted/ (the largest model, undistorted: images/ and
 * sparse/), colmap.log, and one stage_NAME.done per finished stage with its seconds. A
 * stage runs when its marker is missing; every later stage then runs again too. */
#include "sfm.h"
#include "colmap.h"
#include "core.h"
#include "image.h"
#include "import.h"
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

const char *const sfm_stage_names[SFM_NSTAGES] = {"feature_extractor", "matcher", "mapper", "image_undistorter"};

void sfm_report_free(SfmReport *r) {
    for (int i = 0; i < r->n_unregistered; i++) free(r->unregistered[i]);
    free(r->unregistered);
    r->unregistered = NULL;
    r->n_unregistered = 0;
}

static void marker_path(const char *sfm, int stage, char *p, size_t cap) {
    snprintf(p, cap, "%s/stage_%s.done", sfm, sfm_stage_names[stage]);
}

/* seconds stored in a stage's marker, or -1 when the stage has not finished */
static double stage_done(const char *sfm, int stage) {
    char p[4096];
    marker_path(sfm, stage, p, sizeof p);
    FILE *f = fopen(p, "r");
    if (!f) return -1;
    double s = -1;
    if (fscanf(f, "%lf", &s) != 1) s = -1;
    fclose(f);
    return s;
}

static int mark_done(const char *sfm, int stage, double seconds) {
    char p[4096], b[64];
    marker_path(sfm, stage, p, sizeof p);
    int n = snprintf(b, sizeof b, "%.3f\n", seconds);
    return tg_write_atomic(p, b, (size_t)n);
}

/* the text that identifies a reconstruction: every option that changes it, then the photos
 * with their sizes in bytes */
static int options_text(const SfmOpts *o, const char *matcher, char **names, int n, const char *imgdir, char **out) {
    size_t cap = 1024 + (size_t)n * 300, k = 0;
    char *t = malloc(cap);
    if (!t) return tg_err("out of memory");
    k += (size_t)snprintf(t + k, cap - k, "tasgs sfm 1\ncamera_model=%s\nsingle_camera=%d\nmax_image_size=%d\nmatcher=%s\n",
                          o->camera_model, o->single_camera, o->max_image_size, matcher);
    if (!strcmp(matcher, "sequential")) k += (size_t)snprintf(t + k, cap - k, "overlap=%d\n", o->overlap);
    for (int i = 0; i < n; i++) {
        char p[4096];
        snprintf(p, sizeof p, "%s/%s", imgdir, names[i]);
        FILE *f = fopen(p, "rb");
        long len = -1;
        if (f) { if (fseek(f, 0, SEEK_END) == 0) len = ftell(f); fclose(f); }
        k += (size_t)snprintf(t + k, cap - k, "image=%s %ld\n", names[i], len);
    }
    *out = t;
    return 0;
}

static int run_stage(const char *log, char *const argv[]) {
    int rc = run_logged(log, argv);
    if (rc != 0) return tg_err("colmap %s failed (exit %d), see '%s'", argv[1], rc, log);
    return 0;
}

int sfm_reconstruct(const SfmOpts *o, SfmReport *r) {
    memset(r, 0, sizeof *r);
    char sfm[4096], imgdir[4096], db[4096], sparse[4096], und[4096], p[4096];
    snprintf(sfm, sizeof sfm, "%s/sfm", o->work);
    snprintf(imgdir, sizeof imgdir, "%s/images", o->dir);
    snprintf(db, sizeof db, "%s/database.db", sfm);
    snprintf(sparse, sizeof sparse, "%s/sparse", sfm);
    snprintf(und, sizeof und, "%s/undistorted", sfm);
    snprintf(r->log, sizeof r->log, "%s/colmap.log", sfm);
    if (!is_dir(imgdir)) return tg_err("'%s': no images/ folder (--sfm DIR needs DIR/images)", o->dir);
    char **names = NULL;
    int n = list_images(imgdir, &names);
    if (n < 0) return -1;
    int rc = 0;
    char *opt = NULL;
    if (n < 2) { rc = tg_err("'%s' holds %d image(s); a reconstruction needs at least 2", imgdir, n); goto done; }
    r->images = n;
    /* every photo decoded first: COLMAP reads a truncated JPEG without complaint */
    for (int i = 0; i < n && !rc; i++) {
        int w, h;
        snprintf(p, sizeof p, "%s/%s", imgdir, names[i]);
        if (image_check(p, &w, &h) < 0) rc = -1;
    }
    if (rc) goto done;
    const char *matcher = o->matcher;
    if (!strcmp(matcher, "auto")) matcher = n <= SFM_EXHAUSTIVE_MAX ? "exhaustive" : "sequential";
    if (strcmp(matcher, "exhaustive") && strcmp(matcher, "sequential")) {
        rc = tg_err("unknown matcher '%s' (auto, exhaustive, sequential)", o->matcher);
        goto done;
    }
    snprintf(r->matcher, sizeof r->matcher, "%s", matcher);
    if ((rc = options_text(o, matcher, names, n, imgdir, &opt)) < 0) goto done;
    if ((rc = mkdirs(sfm)) < 0) goto done;
    /* the same folder with other options or photos: refused, never silently redone */
    snprintf(p, sizeof p, "%s/options.txt", sfm);
    uint8_t *old = NULL; size_t oldn = 0;
    if (is_file(p)) {
        if ((rc = tg_read_file(p, &old, &oldn)) < 0) goto done;
        int same = oldn == strlen(opt) && !memcmp(old, opt, oldn);
        free(old);
        if (!same) {
            rc = tg_err("'%s' holds a reconstruction made with other options or photos (see '%s'); give another --work or "
                        "remove it", sfm, p);
            goto done;
        }
    } else {
        for (int s = 0; s < SFM_NSTAGES; s++) { char m[4096]; marker_path(sfm, s, m, sizeof m); unlink(m); }
        if ((rc = tg_write_atomic(p, opt, strlen(opt))) < 0) goto done;
    }
    char th[32], mis[32], ov[32];
    snprintf(th, sizeof th, "%d", o->threads > 0 ? o->threads : -1);
    snprintf(mis, sizeof mis, "%d", o->max_image_size > 0 ? o->max_image_size : 3200);
    snprintf(ov, sizeof ov, "%d", o->overlap > 0 ? o->overlap : 10);
    int redo = 0;
    for (int s = 0; s < SFM_NSTAGES && !rc; s++) {
        double prev = redo ? -1 : stage_done(sfm, s);
        if (prev >= 0) {
            r->seconds[s] = prev; r->reused[s] = 1;
            if (o->progress) o->progress(o->ctx, sfm_stage_names[s], prev, 1);
            continue;
        }
        redo = 1;
        char m[4096];
        marker_path(sfm, s, m, sizeof m);
        unlink(m);
        double t0 = tg_now();
        if (s == SFM_FEATURES) {
            unlink(db);
            char *a[] = {(char *)o->colmap_exe, "feature_extractor", "--database_path", db, "--image_path", imgdir,
                         "--ImageReader.camera_model", (char *)o->camera_model, "--ImageReader.single_camera",
                         o->single_camera ? "1" : "0", "--SiftExtraction.use_gpu", "0", "--SiftExtraction.num_threads", th,
                         "--SiftExtraction.max_image_size", mis, NULL};
            rc = run_stage(r->log, a);
        } else if (s == SFM_MATCHER && !strcmp(matcher, "exhaustive")) {
            char *a[] = {(char *)o->colmap_exe, "exhaustive_matcher", "--database_path", db, "--SiftMatching.use_gpu", "0",
                         "--SiftMatching.num_threads", th, NULL};
            rc = run_stage(r->log, a);
        } else if (s == SFM_MATCHER) {
            char *a[] = {(char *)o->colmap_exe, "sequential_matcher", "--database_path", db, "--SiftMatching.use_gpu", "0",
                         "--SiftMatching.num_threads", th, "--SequentialMatching.overlap", ov,
                         "--SequentialMatching.loop_detection", "0", NULL};
            rc = run_stage(r->log, a);
        } else if (s == SFM_MAPPER) {
            char cmd[8192];
            snprintf(cmd, sizeof cmd, "%s", sparse);
            char *rm[] = {"rm", "-rf", cmd, NULL};
            if (run_logged(r->log, rm) != 0) { rc = tg_err("cannot remove '%s'", sparse); break; }
            if ((rc = mkdirs(sparse)) < 0) break;
            char *a[] = {(char *)o->colmap_exe, "mapper", "--database_path", db, "--image_path", imgdir, "--output_path", sparse,
                         "--Mapper.num_threads", th, NULL};
            rc = run_stage(r->log, a);
        } else {
            /* the largest model (most registered images; the lowest number on a tie) */
            int best = -1, best_n = 0;
            for (int k = 0; k < 1000; k++) {
                char md[4096];
                snprintf(md, sizeof md, "%s/%d", sparse, k);
                if (!is_dir(md)) break;
                ColmapModel cm;
                if (colmap_read(md, &cm) < 0) { rc = -1; break; }
                if (cm.n_images > best_n) { best = k; best_n = cm.n_images; }
                colmap_free(&cm);
            }
            if (rc) break;
            if (best < 0) {
                rc = tg_err("colmap mapper made no model from the %d photos of '%s' (see '%s')", n, imgdir, r->log);
                break;
            }
            char cmd[8192], md[4096];
            snprintf(cmd, sizeof cmd, "%s", und);
            char *rm[] = {"rm", "-rf", cmd, NULL};
            if (run_logged(r->log, rm) != 0) { rc = tg_err("cannot remove '%s'", und); break; }
            snprintf(md, sizeof md, "%s/%d", sparse, best);
            char *a[] = {(char *)o->colmap_exe, "image_undistorter", "--image_path", imgdir, "--input_path", md,
                         "--output_path", und, "--output_type", "COLMAP", NULL};
            rc = run_stage(r->log, a);
        }
        if (rc) break;
        r->seconds[s] = tg_now() - t0;
        if ((rc = mark_done(sfm, s, r->seconds[s])) < 0) break;
        if (o->progress) o->progress(o->ctx, sfm_stage_names[s], r->seconds[s], 0);
    }
    if (rc) goto done;
    /* what the chosen (undistorted) model holds */
    ColmapModel cm;
    snprintf(p, sizeof p, "%s/sparse", und);
    if ((rc = colmap_read(p, &cm)) < 0) goto done;
    for (int k = 0; k < 1000; k++) {
        snprintf(p, sizeof p, "%s/%d", sparse, k);
        if (!is_dir(p)) { r->models = k; break; }
    }
    r->registered = cm.n_images;
    r->points = cm.n_points;
    double es = 0, en = 0;
    for (int i = 0; i < cm.n_points; i++) { es += cm.points[i].error * cm.points[i].track_len; en += cm.points[i].track_len; }
    r->mean_reproj_px = en > 0 ? es / en : 0;
    r->unregistered = calloc(n, sizeof *r->unregistered);
    if (!r->unregistered) { colmap_free(&cm); rc = tg_err("out of memory"); goto done; }
    for (int i = 0; i < n; i++) {
        int found = 0;
        for (int j = 0; j < cm.n_images && !found; j++) found = !strcmp(cm.images[j].name, names[i]);
        if (!found) r->unregistered[r->n_unregistered++] = strdup(names[i]);
    }
    colmap_free(&cm);
    snprintf(r->model_dir, sizeof r->model_dir, "%s", und);
    if (r->registered < o->min_registered * n)
        rc = tg_err("COLMAP registered %d of %d photos (%d model(s)), fewer than the %.0f%% required; see '%s'", r->registered, n,
                    r->models, 100 * o->min_registered, r->log);
done:
    for (int i = 0; i < n; i++) free(names[i]);
    free(names);
    free(opt);
    return rc;
}
