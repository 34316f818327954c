/* topo.c - one topology repair cycle (see topo.h). */
#include "topo.h"
#include "graph.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* the search for c*: the render scratch, and the best candidate so far */
typedef struct {
    RenderCtx *rc;
    GaussIn gin;
    const Scene *s;
    const int *tr;              /* the training views' image indices, in order */
    const SceneImage *i0;       /* the intrinsics every candidate takes */
    const TopoOpts *o;
    real *img, *depth, *alpha;  /* [np]: this candidate's render */
    size_t np;
    int best_holes;             /* -1 before the first candidate */
    SceneImage best;
    real *best_alpha, *best_depth;
} HoleSearch;

/* renders the camera at t on training pair pr (scene_cam_between) and keeps it as c* when it has
 * the most pixels of alpha < tau_alpha so far, and at most max_holes */
static int hole_candidate(HoleSearch *h, int pr, double t, size_t max_holes, TopoReport *rep) {
    SceneImage ci = scene_cam_between(&h->s->img[h->tr[pr]], &h->s->img[h->tr[pr + 1]], t);
    ci.w = h->i0->w; ci.h = h->i0->h; ci.fx = h->i0->fx; ci.fy = h->i0->fy; ci.cx = h->i0->cx; ci.cy = h->i0->cy;
    Cam cam = scene_cam(&ci);
    const real bg[3] = {0, 0, 0};
    RenderOut out = {h->img, h->depth, h->alpha, NULL, NULL};
    if (render_forward(h->rc, &h->gin, &cam, bg, &out) < 0) return -1;
    int holes = 0;
    for (size_t p = 0; p < h->np; p++) holes += h->alpha[p] < h->o->tau_alpha;
    if (holes > h->best_holes && (size_t)holes <= max_holes) {
        h->best_holes = holes; h->best = ci; rep->cam_pair = pr; rep->cam_t = t;
        memcpy(h->best_alpha, h->alpha, sizeof(real) * h->np); memcpy(h->best_depth, h->depth, sizeof(real) * h->np);
    }
    return 0;
}

/* rotation quaternion (w,x,y,z) whose third axis is n */
static void quat_from_normal(const double n[3], float q[4]) {
    double a[3] = {1, 0, 0};
    if (fabs(n[0]) > 0.9) { a[0] = 0; a[1] = 1; }
    double t1[3] = {a[1] * n[2] - a[2] * n[1], a[2] * n[0] - a[0] * n[2], a[0] * n[1] - a[1] * n[0]};
    double l = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    for (int k = 0; k < 3; k++) t1[k] /= l;
    double t2[3] = {n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]};
    double R[9] = {t1[0], t2[0], n[0], t1[1], t2[1], n[1], t1[2], t2[2], n[2]}, qd[4];
    R_to_quat(R, qd);
    for (int k = 0; k < 4; k++) q[k] = (float)qd[k];
}

static float sigmoidf_(float x) { return 1 / (1 + expf(-x)); }
static float logitf_(float p) { return logf(p / (1 - p)); }

typedef struct { int src; float mean[3]; int geom; float scale[3]; float rot[4]; } NewG;

static int push(NewG **v, int *n, int *cap, NewG g) {
    if (*n == *cap) {
        int nc = *cap ? 2 * *cap : 64;
        NewG *q = realloc(*v, sizeof(NewG) * (size_t)nc);
        if (!q) return tg_err("out of memory");
        *v = q; *cap = nc;
    }
    (*v)[(*n)++] = g;
    return 0;
}

static double dist2(const float *a, const float *b) {
    double x = (double)a[0] - b[0], y = (double)a[1] - b[1], z = (double)a[2] - b[2];
    return x * x + y * y + z * z;
}

int topo_cycle(Gaussians *gs, const Scene *s, const TopoOpts *o, int iter, int threads, TopoReport *rep) {
    memset(rep, 0, sizeof *rep);
    int n = gs->n, rc = 0;
    rep->n_before = rep->n_after = n;
    rep->cam_pair = -1;
    if (n == 0) return 0;
    double t0 = tg_now();
    Graph g;
    if (graph_build(n, gs->p[P_MEAN], gs->p[P_SCALE], gs->p[P_ROT], o->K, o->k, threads, &g) < 0) return -1;
    double t1 = tg_now();
    int *label = malloc(sizeof(int) * (size_t)n), *csize = malloc(sizeof(int) * (size_t)n);
    uint8_t *keep = malloc((size_t)n + 1);
    int *bset = NULL, *hit = NULL, *ccount = NULL;
    float *bpts = NULL, *bxyz = NULL, *bpix = NULL, *hpix = NULL;
    int nhp = 0, nbp = 0;          /* hole-side and covered rim pixels of c* */
    NewG *add = NULL;
    int nadd = 0, addcap = 0, nb = 0;
    RenderCtx rc_ = {0};
    real *img = NULL, *alpha = NULL, *depth = NULL, *best_alpha = NULL, *best_depth = NULL;
    if (!label || !csize || !keep) { rc = tg_err("out of memory"); goto done; }
    int nc = graph_components(&g, label, csize);
    if (nc < 0) { rc = -1; goto done; }
    rep->components = nc;
    for (int c = 0; c < nc; c++) if (csize[c] < o->smin) rep->pruned_components++;
    for (int i = 0; i < n; i++) {
        keep[i] = !(csize[label[i]] < o->smin) || gs->protect_until[i] > iter;
        if (!keep[i]) rep->pruned_gaussians++;
    }
    double t2 = tg_now();

    /* hole detection: the interpolated camera with the most low-alpha pixels */
    int ntr = 0, *tr = malloc(sizeof(int) * ((size_t)s->n_images + 1));
    if (!tr) { rc = tg_err("out of memory"); goto done; }
    for (int i = 0; i < s->n_images; i++) if (s->img[i].split == SPLIT_TRAIN) tr[ntr++] = i;
    SceneImage best = {0};
    int best_holes = -1;
    if (ntr >= 2 && o->cams > 0) {
        render_ctx_init(&rc_, threads);
        const SceneImage *i0 = &s->img[tr[0]];
        size_t np = (size_t)i0->w * i0->h;
        img = malloc(sizeof(real) * 3 * np); alpha = malloc(sizeof(real) * np); depth = malloc(sizeof(real) * np);
        best_alpha = malloc(sizeof(real) * np); best_depth = malloc(sizeof(real) * np);
        if (!img || !alpha || !depth || !best_alpha || !best_depth) { free(tr); rc = tg_err("out of memory"); goto done; }
        HoleSearch h = {.rc = &rc_, .gin = gs_view(gs), .s = s, .tr = tr, .i0 = i0, .o = o, .img = img, .depth = depth,
                        .alpha = alpha, .np = np, .best_holes = -1, .best_alpha = best_alpha, .best_depth = best_depth};
        /* the paper's: cams interpolated per consecutive pair; then (extrap > 0) cams before
         * the first training camera and cams after the last, each only when at least half of
         * its pixels are covered (one that looks past the scene has nothing to repair; ties
         * keep the earlier) */
        int hrc = 0;
        for (int pr = 0; pr + 1 < ntr && hrc == 0; pr++)
            for (int k = 1; k <= o->cams && hrc == 0; k++) hrc = hole_candidate(&h, pr, (double)k / (o->cams + 1), np, rep);
        for (int k = 1; o->extrap > 0 && k <= o->cams && hrc == 0; k++) {
            double e = o->extrap * k / o->cams;
            hrc = hole_candidate(&h, 0, -e, np / 2, rep);
            if (hrc == 0) hrc = hole_candidate(&h, ntr - 2, 1 + e, np / 2, rep);
        }
        if (hrc < 0) { free(tr); rc = -1; goto done; }
        best_holes = h.best_holes;
        best = h.best;
    }
    free(tr);
    rep->hole_pixels = best_holes > 0 ? best_holes : 0;
    if (best_holes > 0) {
        int W = best.w, H = best.h;
        /* one pass over c*: a pixel with a pixel of the other kind in its 5x5 window is on
         * the rim. Covered rim pixels (the hole mask's 5x5 dilation minus the mask) are the
         * boundary: unprojected into bpts, their pixel coordinates in bpix (same order, so
         * bpix[i] is the pixel of hit[i]); hole-side rim pixels go to hpix (fill targets). */
        bpts = malloc(sizeof(float) * 3 * (size_t)W * H);
        bpix = malloc(sizeof(float) * 3 * (size_t)W * H);
        hpix = malloc(sizeof(float) * 3 * (size_t)W * H);
        if (!bpts || !bpix || !hpix) { rc = tg_err("out of memory"); goto done; }
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                size_t p = (size_t)y * W + x;
                int hole = best_alpha[p] < o->tau_alpha, other = 0;
                for (int dy = -2; dy <= 2 && !other; dy++)
                    for (int dx = -2; dx <= 2; dx++) {
                        int xx = x + dx, yy = y + dy;
                        if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
                        if ((best_alpha[(size_t)yy * W + xx] < o->tau_alpha) != hole) { other = 1; break; }
                    }
                if (!other) continue;
                float *px = hole ? hpix + 3 * (size_t)nhp++ : bpix + 3 * (size_t)nbp;
                px[0] = (float)x; px[1] = (float)y; px[2] = 0;
                if (hole) continue;
                double z = best_depth[p] / best_alpha[p];
                double c[3] = {((x + 0.5) - best.cx) / best.fx * z, ((y + 0.5) - best.cy) / best.fy * z, z};
                for (int k = 0; k < 3; k++) c[k] -= best.t[k];
                for (int k = 0; k < 3; k++) bpts[3 * (size_t)nbp + k] = (float)(best.R[k] * c[0] + best.R[3 + k] * c[1] + best.R[6 + k] * c[2]);
                nbp++;
            }
        rep->boundary_pixels = nbp;
        hit = malloc(sizeof(int) * ((size_t)nbp + 1));
        if (!hit) { rc = tg_err("out of memory"); goto done; }
        if (nbp && knn_query(gs->p[P_MEAN], n, bpts, nbp, 1, hit, NULL, threads) < 0) { rc = -1; goto done; }
        /* the boundary set: unique surviving Gaussians, ascending index */
        uint8_t *in = calloc((size_t)n, 1);
        if (!in) { rc = tg_err("out of memory"); goto done; }
        for (int a = 0; a < nbp; a++) if (hit[a] >= 0 && keep[hit[a]]) in[hit[a]] = 1;
        bset = malloc(sizeof(int) * ((size_t)n + 1));
        if (!bset) { free(in); rc = tg_err("out of memory"); goto done; }
        for (int i = 0; i < n; i++) if (in[i]) bset[nb++] = i;
        free(in);
    }
    rep->boundary_gaussians = nb;
    double t3 = tg_now();

    /* repairs */
    if (nb > 0) {
        ccount = calloc((size_t)nc, sizeof(int));
        if (!ccount) { rc = tg_err("out of memory"); goto done; }
        int c1 = -1, c2 = -1;
        for (int a = 0; a < nb; a++) ccount[label[bset[a]]]++;
        for (int c = 0; c < nc; c++) {
            if (!ccount[c]) continue;
            rep->boundary_components++;
            if (c1 < 0 || ccount[c] > ccount[c1]) { c2 = c1; c1 = c; }
            else if (c2 < 0 || ccount[c] > ccount[c2]) c2 = c;
        }
        const float *X = gs->p[P_MEAN];
        if (rep->boundary_components >= 2) {
            /* bridge: closest pair of boundary Gaussians across the two most frequent components */
            int ba = -1, bb = -1;
            double bd = INFINITY;
            for (int a = 0; a < nb; a++) {
                if (label[bset[a]] != c1) continue;
                for (int b = 0; b < nb; b++) {
                    if (label[bset[b]] != c2) continue;
                    double d = dist2(X + 3 * (size_t)bset[a], X + 3 * (size_t)bset[b]);
                    if (d < bd) { bd = d; ba = bset[a]; bb = bset[b]; }
                }
            }
            for (int b = 1; b <= o->bridge_n && ba >= 0; b++) {
                double t = (double)b / (o->bridge_n + 1);
                NewG ng = {t <= 0.5 ? ba : bb, {0}, 0, {0}, {0}};
                for (int k = 0; k < 3; k++) ng.mean[k] = (float)((1 - t) * X[3 * (size_t)ba + k] + t * X[3 * (size_t)bb + k]);
                if (push(&add, &nadd, &addcap, ng) < 0) { rc = -1; goto done; }
                rep->bridges++;
            }
        } else {
            /* fills: local tangent planes. For a strided subset of the hole-side rim pixels
             * of c*: the nearest covered rim pixel's Gaussian, its fill_k nearest boundary
             * Gaussians (centroid, mean distance d) and their graph neighbours (covariance:
             * the normal is the smallest-eigenvalue eigenvector) make a plane; the new
             * Gaussian sits where the hole pixel's ray meets that plane, so it lands in the
             * hole, on the surface around it. */
            int fk = o->fill_k < nb ? o->fill_k : nb;
            int stride = o->fill_max > 0 && nhp > o->fill_max ? (nhp + o->fill_max - 1) / o->fill_max : 1;
            int nsub = nhp > 0 ? (nhp + stride - 1) / stride : 0;
            bxyz = malloc(sizeof(float) * 3 * (size_t)nb);
            float *sub = malloc(sizeof(float) * 3 * ((size_t)nsub + 1)), *gq = malloc(sizeof(float) * 3 * ((size_t)nsub + 1));
            int *near2d = malloc(sizeof(int) * ((size_t)nsub + 1)), *nbr = malloc(sizeof(int) * ((size_t)nsub + 1) * (fk > 0 ? fk : 1));
            int *bpos = malloc(sizeof(int) * (size_t)n);
            if (!bxyz || !sub || !gq || !near2d || !nbr || !bpos) { free(sub); free(gq); free(near2d); free(nbr); free(bpos); rc = tg_err("out of memory"); goto done; }
            for (int i = 0; i < n; i++) bpos[i] = -1;
            for (int a = 0; a < nb; a++) { memcpy(bxyz + 3 * (size_t)a, X + 3 * (size_t)bset[a], 12); bpos[bset[a]] = a; }
            for (int a = 0; a < nsub; a++) memcpy(sub + 3 * (size_t)a, hpix + 3 * (size_t)a * stride, 12);
            int ok = nsub > 0 && fk > 0 && nbp > 0;
            if (ok && knn_query(bpix, nbp, sub, nsub, 1, near2d, NULL, threads) < 0) ok = -1;
            int m = 0;
            for (int a = 0; ok == 1 && a < nsub; a++) {
                int gi = near2d[a] >= 0 ? hit[near2d[a]] : -1;
                if (gi < 0 || bpos[gi] < 0) { near2d[a] = -1; continue; }
                near2d[a] = gi;
                memcpy(gq + 3 * (size_t)m++, X + 3 * (size_t)gi, 12);
            }
            if (ok == 1 && m > 0 && knn_query(bxyz, nb, gq, m, fk, nbr, NULL, threads) < 0) ok = -1;
            if (ok < 0) { free(sub); free(gq); free(near2d); free(nbr); free(bpos); rc = -1; goto done; }
            for (int a = 0, row = 0; ok == 1 && a < nsub; a++) {
                if (near2d[a] < 0) continue;
                const int *nn = nbr + (size_t)row++ * fk;
                double mu[3] = {0, 0, 0}, cov[9] = {0}, cm[3] = {0, 0, 0};
                int cnt = 0, mc = 0;
                for (int j = 0; j < fk; j++) {
                    if (nn[j] < 0) continue;
                    for (int k = 0; k < 3; k++) mu[k] += bxyz[3 * (size_t)nn[j] + k];
                    cnt++;
                    int gj = bset[nn[j]];
                    for (int e = -1; e < g.off[gj + 1] - g.off[gj]; e++) {
                        int qq = e < 0 ? gj : g.adj[g.off[gj] + e];
                        for (int k = 0; k < 3; k++) cm[k] += X[3 * (size_t)qq + k];
                        mc++;
                    }
                }
                if (!cnt) continue;
                for (int k = 0; k < 3; k++) { mu[k] /= cnt; cm[k] /= mc; }
                for (int j = 0; j < fk; j++) {
                    if (nn[j] < 0) continue;
                    int gj = bset[nn[j]];
                    for (int e = -1; e < g.off[gj + 1] - g.off[gj]; e++) {
                        int qq = e < 0 ? gj : g.adj[g.off[gj] + e];
                        double d[3] = {X[3 * (size_t)qq] - cm[0], X[3 * (size_t)qq + 1] - cm[1], X[3 * (size_t)qq + 2] - cm[2]};
                        for (int r = 0; r < 3; r++) for (int c = 0; c < 3; c++) cov[3 * r + c] += d[r] * d[c];
                    }
                }
                double w[3], V[9], nrm[3];
                sym3_eigen(cov, w, V);
                for (int k = 0; k < 3; k++) nrm[k] = V[3 * k];
                double ln = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
                if (!(ln > 0.5) || !isfinite(ln)) continue;          /* no plane: no fill */
                for (int k = 0; k < 3; k++) nrm[k] /= ln;
                double dbar = 0;
                for (int j = 0; j < fk; j++)
                    if (nn[j] >= 0) {
                        const float *x = bxyz + 3 * (size_t)nn[j];
                        dbar += sqrt((x[0] - mu[0]) * (x[0] - mu[0]) + (x[1] - mu[1]) * (x[1] - mu[1]) + (x[2] - mu[2]) * (x[2] - mu[2])) / cnt;
                    }
                int src = near2d[a];
                if (!(dbar > 0) || !isfinite(dbar)) {    /* coincident neighbours: the source's own size */
                    const float *ls = gs->p[P_SCALE] + 3 * (size_t)src;
                    dbar = 2 * exp(fmax(ls[0], fmax(ls[1], ls[2])));
                    if (!(dbar > 0) || !isfinite(dbar)) continue;
                }
                /* the hole pixel's ray (world): centre + l dir; meet the plane (mu, nrm) */
                const float *hp = sub + 3 * (size_t)a;
                double rc_[3] = {(hp[0] + 0.5 - best.cx) / best.fx, (hp[1] + 0.5 - best.cy) / best.fy, 1}, dir[3], C[3];
                for (int k = 0; k < 3; k++) {
                    dir[k] = best.R[k] * rc_[0] + best.R[3 + k] * rc_[1] + best.R[6 + k] * rc_[2];
                    C[k] = -(best.R[k] * best.t[0] + best.R[3 + k] * best.t[1] + best.R[6 + k] * best.t[2]);
                }
                double den = dir[0] * nrm[0] + dir[1] * nrm[1] + dir[2] * nrm[2];
                double num = (mu[0] - C[0]) * nrm[0] + (mu[1] - C[1]) * nrm[1] + (mu[2] - C[2]) * nrm[2];
                if (fabs(den) < 1e-6) continue;
                double l = num / den, P[3];
                if (!(l > 0) || !isfinite(l)) continue;
                for (int k = 0; k < 3; k++) P[k] = C[k] + l * dir[k];
                double off = sqrt((P[0] - mu[0]) * (P[0] - mu[0]) + (P[1] - mu[1]) * (P[1] - mu[1]) + (P[2] - mu[2]) * (P[2] - mu[2]));
                if (off > 4 * dbar) continue;                  /* too far from the patch it extends */
                NewG ng = {src, {(float)P[0], (float)P[1], (float)P[2]}, 1,
                           {(float)log(0.5 * dbar), (float)log(0.5 * dbar), (float)log(0.1 * dbar)}, {0}};
                quat_from_normal(nrm, ng.rot);
                if (push(&add, &nadd, &addcap, ng) < 0) { free(sub); free(gq); free(near2d); free(nbr); free(bpos); rc = -1; goto done; }
                rep->fills++;
            }
            free(sub); free(gq); free(near2d); free(nbr); free(bpos);
        }
    }
    /* apply atomically: inserts (copies of their sources), then the prune mask */
    if (gs_reserve(gs, n + nadd) < 0) { rc = -1; goto done; }
    uint8_t *keep2 = realloc(keep, (size_t)n + nadd + 1);
    if (!keep2) { rc = tg_err("out of memory"); goto done; }
    keep = keep2;
    for (int a = 0; a < nadd; a++) {
        const NewG *ng = &add[a];
        int d = gs_append_copy(gs, ng->src);
        if (d < 0) { rc = -1; goto done; }
        memcpy(gs->p[P_MEAN] + 3 * (size_t)d, ng->mean, 12);
        if (ng->geom) { memcpy(gs->p[P_SCALE] + 3 * (size_t)d, ng->scale, 12); memcpy(gs->p[P_ROT] + 4 * (size_t)d, ng->rot, 16); }
        float op = (float)o->eta * sigmoidf_(gs->p[P_OPAC][ng->src]);
        op = op < 1e-6f ? 1e-6f : op > 0.999f ? 0.999f : op;
        gs->p[P_OPAC][d] = logitf_(op);
        gs->protect_until[d] = iter + o->grace;
        keep[d] = 1;
    }
    gs_compact(gs, keep);
    rep->n_after = gs->n;
    double t4 = tg_now();
    rep->t_graph = t1 - t0; rep->t_components = t2 - t1; rep->t_holes = t3 - t2; rep->t_repair = t4 - t3;
done:
    graph_free(&g);
    free(label); free(csize); free(keep); free(bset); free(hit); free(ccount); free(bpts); free(bxyz); free(bpix); free(hpix); free(add);
    free(img); free(alpha); free(depth); free(best_alpha); free(best_depth);
    render_ctx_free(&rc_);
    return rc;
}

void topo_report_add(TopoReport *a, const TopoReport *b) {
    if (a->n_before == 0 && a->components == 0) a->n_before = b->n_before;
    a->n_after = b->n_after;
    a->components += b->components; a->pruned_components += b->pruned_components;
    a->pruned_gaussians += b->pruned_gaussians; a->hole_pixels += b->hole_pixels;
    a->boundary_pixels += b->boundary_pixels; a->boundary_gaussians += b->boundary_gaussians;
    a->boundary_components += b->boundary_components; a->bridges += b->bridges; a->fills += b->fills;
    a->cam_pair = b->cam_pair; a->cam_t = b->cam_t;
    a->t_graph += b->t_graph; a->t_components += b->t_components; a->t_holes += b->t_holes; a->t_repair += b->t_repair;
}

int topo_report_json(const TopoReport *r, char *buf, size_t cap) {
    int w = snprintf(buf, cap,
                     "{\"n_before\": %d, \"n_after\": %d, \"components\": %d, \"pruned_components\": %d, "
                     "\"pruned_gaussians\": %d, \"hole_pixels\": %d, \"boundary_pixels\": %d, \"boundary_gaussians\": %d, "
                     "\"boundary_components\": %d, \"bridges\": %d, \"fills\": %d, \"cam_pair\": %d, \"cam_t\": %.4f, "
                     "\"s_graph\": %.3f, \"s_components\": %.3f, \"s_holes\": %.3f, \"s_repair\": %.3f}",
                     r->n_before, r->n_after, r->components, r->pruned_components, r->pruned_gaussians, r->hole_pixels,
                     r->boundary_pixels, r->boundary_gaussians, r->boundary_components, r->bridges, r->fills, r->cam_pair,
                     r->cam_t, r->t_graph, r->t_components, r->t_holes, r->t_repair);
    return (w < 0 || (size_t)w >= cap) ? tg_err("report too long") : 0;
}
