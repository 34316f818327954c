/* colmap-import - LLFF folder or COLMAP model -> the project's scene file. */
#include "cli.h"
#include "import.h"

static void help(void) {
    printf("usage: colmap-import (--llff DIR | --colmap DIR) --out SCENE [--work DIR]\n"
           "                     [--views N] [--downsample F] [--init colmap|random|sparse|flow|none]\n"
           "                     [--init-points N] [--seed S] [--threads T] [--colmap-exe PATH]\n"
           "                     [--flow-near K] [--flow-epi PX] [--flow-preset P] [--flow-fb PX]\n"
           "LLFF: DIR/poses_bounds.npy + DIR/images_F/ (or DIR/images/, resized with OpenImageIO).\n"
           "COLMAP: DIR/sparse/0 (bin or txt) + DIR/images/; distorted cameras are undistorted\n"
           "with 'colmap image_undistorter'.\n"
           "Split: images sorted by name, test = index %% 8 == 0, train = rint(linspace(0, rest-1, N))\n"
           "over the rest; --views 0 = all non-test views.\n"
           "--init colmap: COLMAP triangulation of the training views with their known poses;\n"
           "random: uniform points in 1.3x the bounding box of the sparse points; sparse: the\n"
           "model's points3D; flow: NexusGS-style dense points from DIS optical flow between each\n"
           "training view and its K nearest (default 2), endpoints snapped onto the epipolar line\n"
           "and kept within PX pixels of it (default 1), back-projected with their colours;\n"
           "--init-points N keeps a seeded random N of them (default: random 10000, flow all).\n"
           "--flow-preset: DIS 0 ultrafast, 1 fast, 2 medium, 3 medium at full resolution (default).\n"
           "--flow-fb PX: also drop matches whose backward flow does not return within PX pixels\n"
           "(forward-backward check; not in NexusGS; default 0 = off).\n"
           "Prints the scene path and counts as JSON on stdout.\n");
}

int main(int argc, char **argv) {
    cli_tool = "colmap-import";
    ImportOpts o = {0};
    o.downsample = 1; o.init = "colmap"; o.init_points = -1; o.flow_preset = 3; o.colmap_exe = "colmap";
    const char *out = NULL, *work = NULL;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(); return 0; }
        else if (!strcmp(a, "--llff")) o.llff = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--colmap")) o.colmap = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--out")) out = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--work")) work = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--views")) o.views = (int)cli_int(argc, argv, &i);
        else if (!strcmp(a, "--downsample")) o.downsample = (int)cli_int(argc, argv, &i);
        else if (!strcmp(a, "--init")) o.init = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--init-points")) o.init_points = (int)cli_int(argc, argv, &i);
        else if (!strcmp(a, "--seed")) o.seed = (uint64_t)cli_int(argc, argv, &i);
        else if (!strcmp(a, "--threads")) o.threads = (int)cli_int(argc, argv, &i);
        else if (!strcmp(a, "--flow-near")) o.flow_near = (int)cli_int(argc, argv, &i);
        else if (!strcmp(a, "--flow-epi")) o.flow_epi_px = atof(cli_arg(argc, argv, &i));
        else if (!strcmp(a, "--flow-preset")) o.flow_preset = (int)cli_int(argc, argv, &i);
        else if (!strcmp(a, "--flow-fb")) o.flow_fb_px = atof(cli_arg(argc, argv, &i));
        else if (!strcmp(a, "--colmap-exe")) o.colmap_exe = cli_arg(argc, argv, &i);
        else cli_usage_fail("unexpected argument '%s'", a);
    }
    if (!out) cli_usage_fail("%s", "--out is required");
    if (!o.llff == !o.colmap) cli_usage_fail("%s", "give one of --llff DIR or --colmap DIR");
    if (o.flow_preset < 0 || o.flow_preset > 3) cli_usage_fail("%s", "--flow-preset must be 0..3");
    if (!(o.flow_fb_px >= 0 && o.flow_fb_px < 1e6)) cli_usage_fail("%s", "--flow-fb must be >= 0");
    if (o.downsample < 1 || o.downsample > 64) cli_usage_fail("%s", "--downsample must be 1..64");
    char wbuf[4096];
    if (!work) { snprintf(wbuf, sizeof wbuf, "%s.work", out); work = wbuf; }
    o.work = work;
    Scene s;
    double t0 = tg_now();
    if (import_scene(&o, &s) < 0) cli_fail();
    if (scene_write(out, &s) < 0) cli_fail();
    printf("{\"scene\": \"%s\", \"images\": %d, \"train\": %d, \"test\": %d, \"points\": %d, \"init\": \"%s\", "
           "\"width\": %d, \"height\": %d, \"seconds\": %.2f}\n",
           out, s.n_images, scene_count(&s, SPLIT_TRAIN), scene_count(&s, SPLIT_TEST), s.n_points, o.init,
           s.n_images ? s.img[0].w : 0, s.n_images ? s.img[0].h : 0, tg_now() - t0);
    scene_free(&s);
    return 0;
}
