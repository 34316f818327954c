/* export-ply - checkpoint -> standard 3DGS PLY, or (--import) a reference-layout PLY ->
 * checkpoint, so models from any 3DGS trainer can be scored by eval-metrics. */
#include "cli.h"
#include "ply.h"

static void help(void) {
    printf("usage: export-ply [--format ply|splat] CKPT OUT\n"
           "       export-ply --import IN.ply OUT.ckpt\n"
           "Writes the reference 3DGS PLY layout (binary little-endian; opacity as logit, log\n"
           "scales, f_rest channel-major). --import reads any such PLY (SH degree 0..3).\n"
           "--format splat writes the 32-byte-per-Gaussian .splat layout of web viewers\n"
           "(most important first; SH beyond the DC colour is dropped).\n");
}

int main(int argc, char **argv) {
    cli_tool = "export-ply";
    int import = 0, splat = 0;
    const char *pos[2];
    int npos = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) { help(); return 0; }
        else if (!strcmp(argv[i], "--import")) import = 1;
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
        free(meta);
        if ((splat ? splat_write(pos[1], &gs) : ply_write(pos[1], &gs)) < 0) cli_fail();
    }
    printf("{\"out\": \"%s\", \"n_gaussians\": %d, \"sh_degree\": %d}\n", pos[1], gs.n, gs.sh_max);
    gs_free(&gs);
    return 0;
}
