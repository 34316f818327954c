/* colmap-import - LLFF folder, COLMAP model or a folder of photos -> the project's scene file. */
#include "cli.h"
#include "import.h"
#include "sfm.h"

static void help(void) {
    printf("usage: colmap-import (--llff DIR | --colmap DIR | --sfm DIR) --out SCENE [--work DIR]\n"
           "                     [--views N] [--downsample F] [--init colmap|random|sparse|flow|none]\n"
           "                     [--init-points N] [--seed S] [--threads T] [--colmap-exe PATH]\n"
           "                     [--flow-near K] [--flow-pick sens|near] [--flow-epi PX] [--flow-preset P]\n"
           "                     [--flow-fb PX] [--flow-consist M] [--flow-consist-rel R] [--flow-consist-px PX]\n"
           "                     [--flow-thin random|confidence|voxel] [--depth-ref SCENE]\n"
           "                     [--flow-texture T] [--flow-sens-max R] [--flow-fill 0|1|2]\n"
           "                     [--flow-method dis|deepflow|tvl1|rlof|sgbm|sweep] [--stereo-max-disp D]\n"
           "                     [--stereo-speckle on|off] [--sweep-ncc T]\n"
           "LLFF: DIR/poses_bounds.npy + DIR/images_F/ (or DIR/images/, resized with OpenImageIO).\n"
           "COLMAP: DIR/sparse/0 (bin or txt) + DIR/images/; distorted cameras are undistorted\n"
           "with 'colmap image_undistorter'.\n"
           "--sfm: DIR/images/ alone; COLMAP reconstructs it on the CPU (feature_extractor, a matcher,\n"
           "mapper, the largest model, image_undistorter), kept in WORK/sfm and reused when the same\n"
           "command runs again (other options or photos on that folder are refused). Options:\n"
           "  --camera-model M    SIMPLE_RADIAL (default), OPENCV, PINHOLE, ... one camera shared by\n"
           "                      all photos unless --camera-per-image\n"
           "  --max-image-size N  SIFT on photos scaled to at most N pixels a side (default 3200)\n"
           "  --matcher M         auto (default: exhaustive up to %d photos, sequential above),\n"
           "                      exhaustive, sequential (ordered video frames; --overlap K, default\n"
           "                      10). No vocabulary-tree matching: its file cannot be had offline.\n"
           "  --min-registered F  fail when fewer than this share of the photos register (0.5)\n"
           "Photos COLMAP cannot register are listed and left out of the scene; the split below\n"
           "runs over the registered ones. Default --init for --sfm: sparse (the model's points).\n"
           "Split: images sorted by name, test = index %% 8 == 0, train = rint(linspace(0, rest-1, N))\n"
           "over the rest; --views 0 = all non-test views.\n"
           "--init colmap: COLMAP triangulation of the training views with their known poses;\n"
           "random: uniform points in 1.3x the bounding box of the sparse points; sparse: the\n"
           "model's points3D; flow: NexusGS-style dense points from DIS optical flow between each\n"
           "training view and its K nearest (default 2), endpoints snapped onto the epipolar line\n"
           "and kept within PX pixels of it (default 1), back-projected with their colours;\n"
           "where several neighbours give a pixel a depth, --flow-pick sens (default, NexusGS)\n"
           "keeps the one a flow error moves least (most often the widest baseline's), --flow-pick\n"
           "near the nearest neighbour's;\n"
           "--init-points N keeps a seeded random N of them (default: random 10000, flow all).\n"
           "--flow-method: the dense flow: dis (default), or OpenCV contrib's deepflow, tvl1 (dual\n"
           "TV-L1) or rlof (dense robust local flow), each at OpenCV's defaults; or sgbm: semi-global\n"
           "stereo on each pair rectified with its known poses (left-right checked), disparities\n"
           "0..D (--stereo-max-disp, default a quarter of the width); --stereo-speckle off keeps\n"
           "the small regions OpenCV's speckle filter removes (on: regions of up to 100 pixels);\n"
           "or sweep: plane-sweep stereo over the known poses (no rectification, so forward\n"
           "baselines work too): D + 1 fronto-parallel planes from infinity to where the pixel that\n"
           "moves most has moved D pixels, 7x7 zero-mean NCC, the best plane refined by a parabola,\n"
           "kept where its NCC is at least T (--sweep-ncc, default 0.5).\n"
           "--flow-preset: DIS 0 ultrafast, 1 fast, 2 medium, 3 medium at full resolution (default).\n"
           "--flow-texture T: no depth where the grey levels of the pixel's 5x5 window have a standard\n"
           "deviation below T (of 255): textureless regions, where a flow only guesses (default 0 = off).\n"
           "--flow-sens-max R: drop a pair's estimate whose depth moves by more than R of itself when\n"
           "its endpoint slides one pixel along the epipolar line (a tiny baseline; default 0 = off).\n"
           "--flow-fb PX: also drop matches whose backward flow does not return within PX pixels\n"
           "(forward-backward check; not in NexusGS; default 0 = off).\n"
           "--flow-consist M: multi-view geometric consistency as COLMAP's fusion: a depth is kept\n"
           "only when, reprojected into the other training views, at least M of them hold a depth\n"
           "within relative R of it (--flow-consist-rel, default 0.01) whose back-projection lands\n"
           "within PX pixels of the pixel (--flow-consist-px, default 1); the point is the mean of\n"
           "the agreeing estimates. Default 0 = off (not in NexusGS).\n"
           "--flow-thin: which --init-points N are kept: random (default, NexusGS), confidence (most\n"
           "agreeing views, then the depth least sensitive to a flow error), voxel (one point per\n"
           "cell of the coarsest grid with >= N occupied cells, the cell's most confident).\n"
           "--flow-fill 1: the training pixels left without a depth (no match, or seen by one view)\n"
           "get one by push-pull filling of their view's inverse depths, a smooth blend of the\n"
           "depths around them; 2: of the farthest depths around them at each scale (a hole\n"
           "beside an occluding edge takes the surface behind). The fills are thinned at the\n"
           "matched points' rate, which keep their --init-points density (default 0 = off; not\n"
           "in NexusGS).\n"
           "--depth-ref SCENE: score the depth maps against SCENE's points (e.g. --init colmap\n"
           "--views 0 of the same source: COLMAP's triangulation of every non-test view); the JSON\n"
           "gets \"flow\": coverage of the reference points and their relative depth error.\n"
           "Prints the scene path and counts as JSON on stdout (with --sfm, the reconstruction's).\n",
           SFM_EXHAUSTIVE_MAX);
}

static void sfm_progress(void *ctx, const char *stage, double seconds, int reused) {
    (void)ctx;
    if (reused) fprintf(stderr, "colmap-import: sfm %-17s reused (%.1f s when it ran)\n", stage, seconds);
    else fprintf(stderr, "colmap-import: sfm %-17s %.1f s\n", stage, seconds);
}

int main(int argc, char **argv) {
    cli_tool = "colmap-import";
    ImportOpts o = {0};
    o.downsample = 1; o.init = NULL; o.init_points = -1; o.flow_preset = 3; o.colmap_exe = "colmap";
    const char *out = NULL, *work = NULL, *sfm_dir = NULL;
    SfmOpts so = {0};
    so.camera_model = "SIMPLE_RADIAL"; so.single_camera = 1; so.matcher = "auto"; so.overlap = 10; so.min_registered = 0.5;
    so.progress = sfm_progress;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(); return 0; }
        else if (!strcmp(a, "--llff")) o.llff = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--colmap")) o.colmap = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--sfm")) sfm_dir = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--camera-model")) so.camera_model = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--camera-per-image")) so.single_camera = 0;
        else if (!strcmp(a, "--max-image-size")) so.max_image_size = (int)cli_int(argc, argv, &i, 16, 16384);
        else if (!strcmp(a, "--matcher")) {
            cli_choice(argc, argv, &i, "auto|exhaustive|sequential");
            so.matcher = argv[i];
        }
        else if (!strcmp(a, "--overlap")) so.overlap = (int)cli_int(argc, argv, &i, 1, 1000);
        else if (!strcmp(a, "--min-registered")) so.min_registered = cli_num(argc, argv, &i, 0, 1);
        else if (!strcmp(a, "--out")) out = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--work")) work = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--views")) o.views = (int)cli_int(argc, argv, &i, 0, 100000);
        else if (!strcmp(a, "--downsample")) o.downsample = (int)cli_int(argc, argv, &i, 1, 64);
        else if (!strcmp(a, "--init")) o.init = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--init-points")) o.init_points = (int)cli_int(argc, argv, &i, 0, 100000000);
        else if (!strcmp(a, "--seed")) o.seed = (uint64_t)cli_int(argc, argv, &i, 0, 2147483647);
        else if (!strcmp(a, "--threads")) o.threads = (int)cli_int(argc, argv, &i, 1, CLI_MAX_THREADS);
        else if (!strcmp(a, "--flow-near")) o.flow_near = (int)cli_int(argc, argv, &i, 1, 64);
        else if (!strcmp(a, "--flow-pick")) o.flow_pick_near = cli_choice(argc, argv, &i, "sens|near");
        else if (!strcmp(a, "--flow-epi")) o.flow_epi_px = cli_num(argc, argv, &i, 0, 1e4);
        else if (!strcmp(a, "--flow-preset")) o.flow_preset = (int)cli_int(argc, argv, &i, 0, 3);
        else if (!strcmp(a, "--stereo-max-disp")) o.stereo_max_disp = (int)cli_int(argc, argv, &i, 16, 1024);
        else if (!strcmp(a, "--sweep-ncc")) o.sweep_ncc = cli_num(argc, argv, &i, 0.01, 1);
        else if (!strcmp(a, "--stereo-speckle")) o.stereo_speckle_off = cli_choice(argc, argv, &i, "on|off");
        else if (!strcmp(a, "--flow-fb")) o.flow_fb_px = cli_num(argc, argv, &i, 0, 1e4);
        else if (!strcmp(a, "--flow-texture")) o.flow_texture = cli_num(argc, argv, &i, 0, 255);
        else if (!strcmp(a, "--flow-sens-max")) o.flow_sens_max = cli_num(argc, argv, &i, 0, 1e6);
        else if (!strcmp(a, "--flow-consist")) o.flow_consist = (int)cli_int(argc, argv, &i, 0, 255);
        else if (!strcmp(a, "--flow-consist-rel")) o.flow_consist_rel = cli_num(argc, argv, &i, 1e-6, 1);
        else if (!strcmp(a, "--flow-consist-px")) o.flow_consist_px = cli_num(argc, argv, &i, 1e-3, 1e3);
        else if (!strcmp(a, "--flow-thin"))   /* the words in FLOW_THIN_*'s order (flow.h) */
            o.flow_thin = cli_choice(argc, argv, &i, "random|confidence|voxel");
        else if (!strcmp(a, "--flow-fill")) o.flow_fill = (int)cli_int(argc, argv, &i, 0, 2);
        else if (!strcmp(a, "--depth-ref")) o.depth_ref = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--flow-method"))   /* the words in FLOW_DIS..FLOW_SWEEP's order (flow.h) */
            o.flow_method = cli_choice(argc, argv, &i, "dis|deepflow|tvl1|rlof|sgbm|sweep");
        else if (!strcmp(a, "--colmap-exe")) o.colmap_exe = cli_arg(argc, argv, &i);
        else cli_usage_fail("unexpected argument '%s'", a);
    }
    if (!out) cli_usage_fail("%s", "--out is required");
    if (!!o.llff + !!o.colmap + !!sfm_dir != 1) cli_usage_fail("%s", "give one of --llff DIR, --colmap DIR or --sfm DIR");
    if (colmap_model_from_name(so.camera_model) < 0 && strcmp(so.camera_model, "SIMPLE_RADIAL_FISHEYE") &&
        strcmp(so.camera_model, "RADIAL_FISHEYE") && strcmp(so.camera_model, "OPENCV_FISHEYE") &&
        strcmp(so.camera_model, "FULL_OPENCV"))
        cli_usage_fail("unknown --camera-model '%s' (SIMPLE_RADIAL, OPENCV, PINHOLE, ...)", so.camera_model);
    if (!o.init) o.init = sfm_dir ? "sparse" : "colmap";
    char wbuf[4096];
    if (!work) { snprintf(wbuf, sizeof wbuf, "%s.work", out); work = wbuf; }
    o.work = work;
    Scene s;
    FlowInitStats fst = {0};
    o.flow_stats = &fst;
    double t0 = tg_now();
    SfmReport sr = {0};
    if (sfm_dir) {
        so.dir = sfm_dir; so.work = work; so.threads = o.threads; so.colmap_exe = o.colmap_exe;
        if (sfm_reconstruct(&so, &sr) < 0) { sfm_report_free(&sr); cli_fail(); }
        for (int k = 0; k < sr.n_unregistered; k++)
            fprintf(stderr, "colmap-import: sfm: '%s' was not registered; it is left out of the scene\n", sr.unregistered[k]);
        o.colmap = sr.model_dir;
    }
    if (import_scene(&o, &s) < 0) { sfm_report_free(&sr); cli_fail(); }
    if (scene_write(out, &s) < 0) { sfm_report_free(&sr); cli_fail(); }
    printf("{\"scene\": \"%s\", \"images\": %d, \"train\": %d, \"test\": %d, \"points\": %d, \"init\": \"%s\", "
           "\"width\": %d, \"height\": %d, \"seconds\": %.2f",
           out, s.n_images, scene_count(&s, SPLIT_TRAIN), scene_count(&s, SPLIT_TEST), s.n_points, o.init,
           s.n_images ? s.img[0].w : 0, s.n_images ? s.img[0].h : 0, tg_now() - t0);
    if (!strcmp(o.init, "flow")) {
        printf(", \"flow\": {\"pixels\": %ld, \"with_depth\": %ld, \"pair_estimates\": %ld, \"pair_kept\": %ld, "
               "\"consist_checked\": %ld, \"consist_kept\": %ld, \"consist_points\": %ld, \"consist_mean_agree\": %.4f, "
               "\"voxel\": %.6g, \"texture_rejected\": %ld, \"sens_rejected\": %ld, \"filled\": %ld, \"seconds\": %.2f", fst.pixels, fst.kept,
               fst.pair_pixels, fst.pair_kept, fst.consist_checked, fst.consist_kept, fst.consist_points, fst.consist_agree,
               fst.voxel, fst.texture_rejected, fst.pair_sens_rejected, fst.filled, fst.total_s);
        if (o.depth_ref)
            printf(", \"ref\": {\"samples\": %ld, \"covered\": %ld, \"coverage\": %.4f, \"median_rel_err\": %.5f, "
                   "\"p90_rel_err\": %.5f, \"within_1pct\": %.4f, \"within_5pct\": %.4f}", fst.ref_samples, fst.ref_covered,
                   (double)fst.ref_covered / (fst.ref_samples ? fst.ref_samples : 1), fst.ref_med, fst.ref_p90, fst.ref_in1, fst.ref_in5);
        printf("}");
    }
    if (sfm_dir) {
        char esc[8192], esc2[8192];
        printf(", \"sfm\": {\"photos\": %d, \"registered\": %d, \"models\": %d, \"points\": %d, "
               "\"mean_reprojection_error_px\": %.4f, \"matcher\": \"%s\", \"model\": \"%s\", \"log\": \"%s\", \"seconds\": {",
               sr.images, sr.registered, sr.models, sr.points, sr.mean_reproj_px, sr.matcher,
               tg_json_esc(sr.model_dir, esc, sizeof esc), tg_json_esc(sr.log, esc2, sizeof esc2));
        for (int k = 0; k < SFM_NSTAGES; k++) printf("%s\"%s\": %.2f", k ? ", " : "", sfm_stage_names[k], sr.seconds[k]);
        printf("}, \"reused\": [");
        int first = 1;
        for (int k = 0; k < SFM_NSTAGES; k++) if (sr.reused[k]) { printf("%s\"%s\"", first ? "" : ", ", sfm_stage_names[k]); first = 0; }
        printf("], \"unregistered\": [");
        for (int k = 0; k < sr.n_unregistered; k++) printf("%s\"%s\"", k ? ", " : "", tg_json_esc(sr.unregistered[k], esc, sizeof esc));
        printf("]}");
    }
    printf("}\n");
    sfm_report_free(&sr);
    scene_free(&s);
    return 0;
}
