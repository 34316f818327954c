/* ply.c - 3DGS PLY export and import (see ply.h). */
#include "ply.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static int n_rest(int deg) { return 3 * ((deg + 1) * (deg + 1) - 1); }

int ply_write(const char *path, const Gaussians *gs) {
    int deg = gs->sh_max, nr = n_rest(deg);
    tg_buf b = {0};
    char hdr[8192];
    int k = snprintf(hdr, sizeof hdr, "ply\nformat binary_little_endian 1.0\nelement vertex %d\n"
                     "property float x\nproperty float y\nproperty float z\n"
                     "property float nx\nproperty float ny\nproperty float nz\n"
                     "property float f_dc_0\nproperty float f_dc_1\nproperty float f_dc_2\n", gs->n);
    for (int i = 0; i < nr; i++) k += snprintf(hdr + k, sizeof hdr - k, "property float f_rest_%d\n", i);
    k += snprintf(hdr + k, sizeof hdr - k, "property float opacity\nproperty float scale_0\nproperty float scale_1\n"
                  "property float scale_2\nproperty float rot_0\nproperty float rot_1\nproperty float rot_2\n"
                  "property float rot_3\nend_header\n");
    tg_buf_put(&b, hdr, (size_t)k);
    int nk = nr / 3;
    for (int i = 0; i < gs->n; i++) {
        const float *sh = gs->p[P_SH] + (size_t)SH_STRIDE * i;
        tg_buf_f32s(&b, gs->p[P_MEAN] + 3 * i, 3);
        for (int j = 0; j < 3; j++) tg_buf_f32(&b, 0.0f);
        for (int c = 0; c < 3; c++) tg_buf_f32(&b, sh[c]);
        for (int c = 0; c < 3; c++)
            for (int j = 1; j <= nk; j++) tg_buf_f32(&b, sh[j * 3 + c]);
        tg_buf_f32(&b, gs->p[P_OPAC][i]);
        tg_buf_f32s(&b, gs->p[P_SCALE] + 3 * i, 3);
        tg_buf_f32s(&b, gs->p[P_ROT] + 4 * i, 4);
    }
    int rc = b.fail ? tg_err("'%s': out of memory", path) : tg_write_atomic(path, b.p, b.n);
    tg_buf_free(&b);
    return rc;
}

typedef struct { char name[64]; int size; int is_double, is_float; int off; } Prop;

static int type_size(const char *t, int *isd, int *isf) {
    *isd = *isf = 0;
    if (!strcmp(t, "float") || !strcmp(t, "float32")) { *isf = 1; return 4; }
    if (!strcmp(t, "double") || !strcmp(t, "float64")) { *isd = 1; return 8; }
    if (!strcmp(t, "uchar") || !strcmp(t, "char") || !strcmp(t, "uint8") || !strcmp(t, "int8")) return 1;
    if (!strcmp(t, "ushort") || !strcmp(t, "short") || !strcmp(t, "uint16") || !strcmp(t, "int16")) return 2;
    if (!strcmp(t, "uint") || !strcmp(t, "int") || !strcmp(t, "uint32") || !strcmp(t, "int32")) return 4;
    return -1;
}

int ply_read(const char *path, Gaussians *gs) {
    uint8_t *d; size_t n;
    memset(gs, 0, sizeof *gs);
    if (tg_read_file(path, &d, &n) < 0) return -1;
    if (n < 4 || memcmp(d, "ply\n", 4) != 0) { free(d); return tg_err("'%s': not a PLY file", path); }
    const char *end = NULL;
    for (size_t i = 0; i + 11 <= n && i < 1 << 20; i++)
        if (!memcmp(d + i, "end_header\n", 11)) { end = (const char *)d + i + 11; break; }
    if (!end) { free(d); return tg_err("'%s': PLY header has no end_header", path); }
    size_t hlen = (size_t)(end - (const char *)d);
    char *hdr = malloc(hlen + 1);
    if (!hdr) { free(d); return tg_err("out of memory"); }
    memcpy(hdr, d, hlen); hdr[hlen] = 0;
    Prop props[256];
    int np = 0, stride = 0, in_vertex = 0, binle = 0, rc = 0;
    long nv = -1;
    for (char *line = strtok(hdr, "\n"); line; line = strtok(NULL, "\n")) {
        char a[64], b[64], c[64];
        int k = sscanf(line, "%63s %63s %63s", a, b, c);
        if (k >= 2 && !strcmp(a, "format")) binle = !strcmp(b, "binary_little_endian");
        else if (k >= 3 && !strcmp(a, "element")) {
            in_vertex = !strcmp(b, "vertex");
            if (in_vertex) nv = strtol(c, NULL, 10);
            else if (nv >= 0) break;   /* elements after vertex are not read */
            else { rc = tg_err("'%s': element '%s' before vertex is not supported", path, b); break; }
        } else if (k >= 3 && !strcmp(a, "property") && in_vertex) {
            if (!strcmp(b, "list")) { rc = tg_err("'%s': list properties in vertex are not supported", path); break; }
            if (np == 256) { rc = tg_err("'%s': too many properties", path); break; }
            Prop *p = &props[np++];
            p->size = type_size(b, &p->is_double, &p->is_float);
            if (p->size < 0) { rc = tg_err("'%s': unknown property type '%s'", path, b); break; }
            snprintf(p->name, sizeof p->name, "%s", c);
            p->off = stride;
            stride += p->size;
        }
    }
    free(hdr);
    if (!rc && !binle) rc = tg_err("'%s': only binary_little_endian PLY is supported", path);
    if (!rc && (nv < 0 || nv > 100000000)) rc = tg_err("'%s': bad vertex count", path);
    if (!rc && (size_t)nv * stride > n - hlen) rc = tg_err("'%s': truncated (%ld vertices of %d bytes need %zu, have %zu)", path, nv, stride, (size_t)nv * stride, n - hlen);
    /* map names */
    int idx[3 + 3 + 45 + 1 + 3 + 4];
    const char *want[] = {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"};
    int nwant = 14, nrest = 0;
    for (int w = 0; !rc && w < nwant; w++) {
        idx[w] = -1;
        for (int p = 0; p < np; p++) if (!strcmp(props[p].name, want[w])) idx[w] = p;
        if (idx[w] < 0) rc = tg_err("'%s': missing property '%s'", path, want[w]);
        else if (!props[idx[w]].is_float && !props[idx[w]].is_double) rc = tg_err("'%s': property '%s' must be float or double", path, want[w]);
    }
    int rest[45];
    for (int r = 0; !rc && r < 45; r++) {
        char name[32];
        snprintf(name, sizeof name, "f_rest_%d", r);
        rest[r] = -1;
        for (int p = 0; p < np; p++) if (!strcmp(props[p].name, name)) rest[r] = p;
        if (rest[r] >= 0) nrest = r + 1;
    }
    int deg = -1;
    for (int dg = 0; dg <= 3; dg++) if (n_rest(dg) == nrest) deg = dg;
    if (!rc && deg < 0) rc = tg_err("'%s': %d f_rest properties is not an SH degree (0, 9, 24 or 45)", path, nrest);
    for (int r = 0; !rc && r < nrest; r++) if (rest[r] < 0) rc = tg_err("'%s': missing property 'f_rest_%d'", path, r);
    if (!rc && gs_reserve(gs, nv > 0 ? (int)nv : 1) < 0) rc = -1;
    if (rc) { free(d); gs_free(gs); return -1; }
    gs->n = (int)nv; gs->sh_max = deg; gs->sh_degree = deg;
    const uint8_t *base = d + hlen;
    int nk = nrest / 3;
    for (long i = 0; i < nv; i++) {
        const uint8_t *v = base + (size_t)i * stride;
#define GET(p) (props[p].is_double ? (float)({ double x_; memcpy(&x_, v + props[p].off, 8); x_; }) \
                                   : ({ float x_; memcpy(&x_, v + props[p].off, 4); x_; }))
        for (int k = 0; k < 3; k++) gs->p[P_MEAN][3 * i + k] = GET(idx[k]);
        float *sh = gs->p[P_SH] + (size_t)SH_STRIDE * i;
        memset(sh, 0, SH_STRIDE * sizeof(float));
        for (int c = 0; c < 3; c++) sh[c] = GET(idx[3 + c]);
        for (int c = 0; c < 3; c++)
            for (int j = 1; j <= nk; j++) sh[j * 3 + c] = GET(rest[c * nk + j - 1]);
        gs->p[P_OPAC][i] = GET(idx[6]);
        for (int k = 0; k < 3; k++) gs->p[P_SCALE][3 * i + k] = GET(idx[7 + k]);
        for (int k = 0; k < 4; k++) gs->p[P_ROT][4 * i + k] = GET(idx[10 + k]);
#undef GET
    }
    free(d);
    for (size_t i = 0; i < (size_t)gs->n; i++) {
        int bad = !isfinite(gs->p[P_OPAC][i]);
        for (int k = 0; k < 3; k++) bad |= !isfinite(gs->p[P_MEAN][3 * i + k]) || !isfinite(gs->p[P_SCALE][3 * i + k]);
        if (bad) { gs_free(gs); return tg_err("'%s': vertex %zu has non-finite values", path, i); }
    }
    return 0;
}

typedef struct { double key; int i; } SplatOrder;
static int cmp_splat(const void *a, const void *b) {
    const SplatOrder *x = a, *y = b;
    if (x->key != y->key) return x->key > y->key ? -1 : 1;
    return (x->i > y->i) - (x->i < y->i);
}
static uint8_t u8_clamp(double v) { v = floor(v + 0.5); return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v); }

int splat_write(const char *path, const Gaussians *gs) {
    SplatOrder *ord = malloc(sizeof *ord * ((size_t)gs->n + 1));
    tg_buf b = {0};
    if (!ord) return tg_err("out of memory");
    for (int i = 0; i < gs->n; i++) {
        const float *ls = gs->p[P_SCALE] + 3 * (size_t)i;
        double op = 1 / (1 + exp(-(double)gs->p[P_OPAC][i]));
        ord[i] = (SplatOrder){exp((double)ls[0] + ls[1] + ls[2]) * op, i};
    }
    qsort(ord, (size_t)gs->n, sizeof *ord, cmp_splat);
    const double C0 = 0.28209479177387814;
    for (int k = 0; k < gs->n; k++) {
        int i = ord[k].i;
        for (int a = 0; a < 3; a++) tg_buf_f32(&b, gs->p[P_MEAN][3 * (size_t)i + a]);
        for (int a = 0; a < 3; a++) tg_buf_f32(&b, expf(gs->p[P_SCALE][3 * (size_t)i + a]));
        uint8_t c[8];
        const float *sh = gs->p[P_SH] + (size_t)SH_STRIDE * i;
        for (int a = 0; a < 3; a++) c[a] = u8_clamp((0.5 + C0 * sh[a]) * 255);
        c[3] = u8_clamp(255 / (1 + exp(-(double)gs->p[P_OPAC][i])));
        const float *q = gs->p[P_ROT] + 4 * (size_t)i;
        double nq = sqrt((double)q[0] * q[0] + (double)q[1] * q[1] + (double)q[2] * q[2] + (double)q[3] * q[3]);
        for (int a = 0; a < 4; a++) c[4 + a] = nq > 0 ? u8_clamp(q[a] / nq * 128 + 128) : (a == 0 ? 255 : 128);
        tg_buf_put(&b, c, 8);
    }
    free(ord);
    int rc = b.fail ? tg_err("'%s': out of memory", path) : tg_write_atomic(path, b.p, b.n);
    tg_buf_free(&b);
    return rc;
}
