/* ckpt.c - the training checkpoint: the Gaussians with their optimizer state, the loop's
 * state and the appearance GNN's (ckpt.h). */
#include "ckpt.h"
#include "gnn.h"
#include <stdlib.h>
#include <string.h>

/* checkpoint
 * payload: u32 n, u32 sh_degree, u32 sh_max, u32 iter, u32 rng[4], u64 adam_step[5],
 *          u32 n_stack, i32 stack[n_stack], u32 len + opts text, u32 len + scene id,
 *          then per group: params, m, v (f32 [n,dim]); accum, denom, max_radii (f32 [n]);
 *          protect_until (i32 [n]) */
static const char CKPT_MAGIC[8] = {'T', 'G', 'S', 'C', 'K', 'P', 'T', '1'};
#define CKPT_VERSION 2   /* 2: survival scores and the GNN section */


int ckpt_write(const char *path, const Gaussians *gs, const CkptMeta *meta) {
    tg_buf b = {0};
    tg_buf_u32(&b, gs->n); tg_buf_u32(&b, gs->sh_degree); tg_buf_u32(&b, gs->sh_max);
    tg_buf_u32(&b, meta->iter);
    for (int i = 0; i < 4; i++) tg_buf_u32(&b, meta->rng.s[i]);
    for (int g = 0; g < P_GROUPS; g++) tg_buf_u64(&b, gs->adam_step[g]);
    tg_buf_u32(&b, meta->n_stack);
    for (int i = 0; i < meta->n_stack; i++) tg_buf_u32(&b, (uint32_t)meta->stack[i]);
    tg_buf_str(&b, meta->opts);
    tg_buf_str(&b, meta->scene_id);
    for (int g = 0; g < P_GROUPS; g++) {
        size_t m = (size_t)gs->n * gs_dim[g];
        tg_buf_f32s(&b, gs->p[g], m);
        tg_buf_f32s(&b, gs->m[g], m);
        tg_buf_f32s(&b, gs->v[g], m);
    }
    tg_buf_f32s(&b, gs->accum, gs->n);
    tg_buf_f32s(&b, gs->denom, gs->n);
    tg_buf_f32s(&b, gs->max_radii, gs->n);
    for (int i = 0; i < gs->n; i++) tg_buf_u32(&b, (uint32_t)gs->protect_until[i]);
    tg_buf_f32s(&b, gs->score, gs->n);
    const Gnn *q = meta->gnn;
    tg_buf_u32(&b, q ? 1 : 0);
    if (q) {
        const GnnShape *s = &q->s;
        uint32_t dims[8] = {s->d_in, s->d_edge, s->hidden, s->d_out, s->heads[0], s->heads[1], s->heads[2], 0};
        for (int i = 0; i < 8; i++) tg_buf_u32(&b, dims[i]);
        tg_buf_u64(&b, q->step);
        for (int k = 0; k < 3; k++) {   /* parameters, Adam m, Adam v (float slabs) */
            const real *v = k == 0 ? q->param : k == 1 ? q->m : q->v;
            tg_buf_f32s(&b, v, s->n_params);
        }
    }
    int rc = tg_write_framed(path, CKPT_MAGIC, CKPT_VERSION, &b);
    tg_buf_free(&b);
    return rc;
}

int ckpt_read(const char *path, Gaussians *gs, CkptMeta *meta) {
    uint8_t *data;
    tg_rd r;
    uint32_t version;
    if (tg_read_framed(path, CKPT_MAGIC, CKPT_VERSION, &data, &r, &version) < 0) return -1;
    memset(meta, 0, sizeof *meta);
    memset(gs, 0, sizeof *gs);
    uint32_t n = tg_rd_u32(&r), deg = tg_rd_u32(&r), dmax = tg_rd_u32(&r);
    meta->iter = tg_rd_u32(&r);
    for (int i = 0; i < 4; i++) meta->rng.s[i] = tg_rd_u32(&r);
    for (int g = 0; g < P_GROUPS; g++) gs->adam_step[g] = tg_rd_u64(&r);
    uint32_t ns = tg_rd_u32(&r);
    if (r.fail) goto trunc;
    if (ns > 4096 || deg > 3 || dmax > 3 || deg > dmax || n > 100000000u ||
        (size_t)n * 4 * 70 > r.n) {
        free(data);
        return tg_err("'%s': corrupt checkpoint header (n=%u, sh=%u/%u, stack=%u)", path, n, deg, dmax, ns);
    }
    meta->n_stack = (int)ns;
    for (uint32_t i = 0; i < ns; i++) meta->stack[i] = (int32_t)tg_rd_u32(&r);
    if (tg_rd_str(&r, meta->opts, sizeof meta->opts) < 0 || tg_rd_str(&r, meta->scene_id, sizeof meta->scene_id) < 0) goto trunc;
    if (gs_reserve(gs, n > 0 ? (int)n : 1) < 0) { free(data); return -1; }
    gs->n = (int)n; gs->sh_degree = (int)deg; gs->sh_max = (int)dmax;
    for (int g = 0; g < P_GROUPS; g++) {
        size_t m = (size_t)n * gs_dim[g];
        tg_rd_f32s(&r, gs->p[g], m);
        tg_rd_f32s(&r, gs->m[g], m);
        tg_rd_f32s(&r, gs->v[g], m);
    }
    tg_rd_f32s(&r, gs->accum, n);
    tg_rd_f32s(&r, gs->denom, n);
    tg_rd_f32s(&r, gs->max_radii, n);
    for (uint32_t i = 0; i < n; i++) gs->protect_until[i] = (int32_t)tg_rd_u32(&r);
    if (version >= 2) {
        tg_rd_f32s(&r, gs->score, n);
        uint32_t has = tg_rd_u32(&r);
        if (!r.fail && has) {
            uint32_t d[8];
            for (int i = 0; i < 8; i++) d[i] = tg_rd_u32(&r);
            if (r.fail) { gs_free(gs); goto trunc; }
            if (d[0] < 1 || d[0] > 4096 || d[1] > 4096 || d[2] < 1 || d[2] > 1024 || d[3] < 1 || d[3] > 4096 ||
                d[4] < 1 || d[5] < 1 || d[6] < 1 || d[4] > 64 || d[5] > 64 || d[6] > 64) {
                gs_free(gs); free(data);
                return tg_err("'%s': corrupt GNN section (dimensions %u %u %u %u, heads %u %u %u)", path, d[0], d[1], d[2], d[3], d[4], d[5], d[6]);
            }
            GnnShape s;
            gnn_shape(&s, (int)d[0], (int)d[1], (int)d[2], (int[]){(int)d[4], (int)d[5], (int)d[6]}, (int)d[3]);
            if (r.n - r.off < 8 + 12 * s.n_params) { gs_free(gs); goto trunc; }   /* before allocating for it */
            Gnn *q = calloc(1, sizeof *q);
            if (!q || gnn_init(q, &s, 0) < 0) { free(q); gs_free(gs); free(data); return tg_err("'%s': %s", path, tg_errmsg()); }
            q->step = tg_rd_u64(&r);
            tg_rd_f32s(&r, q->param, s.n_params);
            tg_rd_f32s(&r, q->m, s.n_params);
            tg_rd_f32s(&r, q->v, s.n_params);
            meta->gnn = q;
        }
    } else
        for (uint32_t i = 0; i < n; i++) gs->score[i] = -1;
    if (r.fail) { ckpt_meta_free_gnn(meta); gs_free(gs); goto trunc; }
    if (r.off != r.n) { ckpt_meta_free_gnn(meta); gs_free(gs); free(data); return tg_err("'%s': %zu trailing bytes after the checkpoint payload", path, r.n - r.off); }
    free(data);
    return 0;
trunc:
    free(data);
    return tg_err("'%s': truncated checkpoint payload", path);
}

void ckpt_meta_free_gnn(CkptMeta *meta) {
    if (meta->gnn) { gnn_free(meta->gnn); free(meta->gnn); meta->gnn = NULL; }
}
