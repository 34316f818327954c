/* export-ply - checkpoint -> standard 3DGS PLY, or (--import) a reference-layout PLY ->
 * checkpoint, so models from any 3DGS trainer can be scored by eval-metrics. */
#include "cli.h"
#include "ckpt.h"
#include "ply.h"
#include "scene.h"

/* the reference trainer's cameras.json (id, img_name, width, height, position = camera
 * centre, rotation = camera-to-world rows, fy, fx), plus cx, cy and the split, which viewers
 * use to open at a scene's camera */
static int cameras_json(const char *scene_path, const char *out) {
    Scene s;
    if (scene_read(scene_path, &s) < 0) return -1;
    tg_buf b = {0};
    char line[3072], name[600];
    tg_buf_put(&b, "[\n", 2);
    for (int i = 0; i < s.n_images; i++) {
        const SceneImage *m = &s.img[i];
        const double *R = m->R, *t = m->t;
        double c[3];
        for (int k = 0; k < 3; k++) c[k] = -(R[k] * t[0] + R[3 + k] * t[1] + R[6 + k] * t[2]);   /* -R^T t */
        int n = snprintf(line, sizeof line,
            " {\"id\": %d, \"img_name\": \"%s\", \"width\": %d, \"height\": %d, \"position\": [%.17g, %.17g, %.17g], "
            "\"rotation\": [[%.17g, %.17g, %.17g], [%.17g, %.17g, %.17g], [%.17g, %.17g, %.17g]], "
            "\"fy\": %.17g, \"fx\": %.17g, \"cx\": %.17g, \"cy\": %.17g, \"split\": \"%s\"}%s\n",
            i, tg_json_esc(m->name, name, sizeof name), m->w, m->h, c[0], c[1], c[2], R[0], R[3], R[6], R[1], R[4], R[7], R[2], R[5], R[8],
            m->fy, m->fx, m->cx, m->cy, m->split == SPLIT_TRAIN ? "train" : m->split == SPLIT_TEST ? "test" : "unused",
            i + 1 < s.n_images ? "," : "");
        tg_buf_put(&b, line, (size_t)n);
    }
    tg_buf_put(&b, "]\n", 2);
    int rc = b.fail ? tg_err("'%s': out of memory", out) : tg_write_atomic(out, b.p, b.n);
    tg_buf_free(&b);
    scene_free(&s);
    return rc;
}

static void help(void) {
    printf("usage: export-ply [--format ply|splat] CKPT OUT\n"
           "       export-ply --import IN.ply OUT.ckpt\n"
           "       export-ply --cameras SCENE OUT.json\n"
           "Writes the reference 3DGS PLY layout (binary little-endian; opacity as logit, log\n"
           "scales, f_rest channel-major). --import reads any such PLY (SH degree 0..3).\n"
           "--format splat writes the 32-byte-per-Gaussian .splat layout of web viewers\n"
           "(most important first; SH beyond the DC colour is dropped).\n"
           "--cameras writes a scene's cameras as the reference trainer's cameras.json (with\n"
           "cx, cy and the split added), for viewers.\n");
}

int main(int argc, char **argv) {
    cli_tool = "export-ply";
    int import = 0, splat = 0, cameras = 0;
    const char *pos[2];
    int npos = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) { help(); return 0; }
        else if (!strcmp(argv[i], "--import")) import = 1;
        else if (!strcmp(argv[i], "--cameras")) cameras = 1;
        else if (!strcmp(argv[i], "--format") && i + 1 < argc) {
            const char *f = argv[++i];
            if (!strcmp(f, "splat")) splat = 1;
            else if (strcmp(f, "ply")) cli_usage_fail("unknown --format '%s' (ply, splat)", f);
        }
        else if (argv[i][0] == '-' && argv[i][1]) cli_usage_fail("unknown option '%s'", argv[i]);
        else if (npos < 2) pos[npos++] = argv[i];
        else cli_usage_fail("unexpected argument '%s'", argv[i]);
    }
    if (npos != 2) cli_usage_fail("%s", "need an input and an output path");
    if (cameras) {
        if (cameras_json(pos[0], pos[1]) < 0) cli_fail();
        printf("{\"out\": \"%s\"}\n", pos[1]);
        return 0;
    }
    Gaussians gs;
    if (import) {
        if (ply_read(pos[0], &gs) < 0) cli_fail();
        CkptMeta *meta = calloc(1, sizeof *meta);
        if (!meta) { fprintf(stderr, "export-ply: out of memory\n"); return 1; }
        if (ckpt_write(pos[1], &gs, meta) < 0) cli_fail();
        free(meta);
    } else {
        CkptMeta *meta = malloc(sizeof *meta);
        if (!meta) { fprintf(stderr, "export-ply: out of memory\n"); return 1; }
        if (ckpt_read(pos[0], &gs, meta) < 0) cli_fail();
        ckpt_meta_free_gnn(meta);
        free(meta);
        if ((splat ? splat_write(pos[1], &gs) : ply_write(pos[1], &gs)) < 0) cli_fail();
    }
    printf("{\"out\": \"%s\", \"n_gaussians\": %d, \"sh_degree\": %d}\n", pos[1], gs.n, gs.sh_max);
    gs_free(&gs);
    return 0;
}
