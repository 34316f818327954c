/* seg-labels - semantic label maps for every image of a scene (training and test views, at
 * the scene's working resolution): DIR/<stem>.png (16-bit) and DIR/labels.json with the
 * per-class pixel counts. Either a frozen network through OpenCV DNN (--model) or the
 * model-free graph method (--method graph). `train --labels DIR` reads them. */
#include "cli.h"
#include "seg.h"
#include "srb.h"
#include "image.h"
#include <sys/stat.h>
#include <errno.h>
#include <unistd.h>
#include <stdarg.h>
#include <math.h>

static void help(void) {
    printf("usage: seg-labels --scene SCENE --out DIR (--model FILE [network flags] | --method graph [graph flags])\n"
           "Writes DIR/<image stem>.png (one 16-bit channel: the class) for every image of SCENE\n"
           "and DIR/labels.json (class count, background class, per-image and total pixel counts).\n"
           "network (OpenCV DNN: any file cv::dnn::readNet loads; defaults fit ENet Cityscapes):\n"
           "  --model FILE          network weights (.net .onnx .pb .caffemodel ...)\n"
           "  --config FILE         its configuration file, where the format has one\n"
           "  --input-size WxH      network input size (default 1024x512)\n"
           "  --scale S             input = (pixel - mean) x S, pixel in 0..255 (default 1/255)\n"
           "  --mean R,G,B          (default 0,0,0)\n"
           "  --channel-order rgb|bgr  the plane order the network takes (default rgb)\n"
           "  --background C        the background class, excluded from the rare set (default 0; -1: none)\n"
           "  --class-names a,b,... names recorded in labels.json\n"
           "graph (OpenCV ximgproc graph segmentation + scene-wide k-means of segment colours):\n"
           "  --classes C           colour classes shared by all images (default 8); no background\n"
           "  --sigma S --k K --min-size M   segmentation parameters (default 0.5, 300, 100)\n"
           "  --seed S              k-means++ seed (default 0)\n"
           "  --threads T\n");
}

static uint8_t *load_rgb8(const SceneImage *im) {
    int w, h;
    float *px = image_read_rgb(im->path, &w, &h);
    if (!px) return NULL;
    if (w != im->w || h != im->h) { free(px); tg_err("'%s' is %dx%d but the scene says %dx%d", im->path, w, h, im->w, im->h); return NULL; }
    uint8_t *out = malloc((size_t)3 * w * h);
    if (out)
        for (size_t i = 0; i < (size_t)3 * w * h; i++) {
            float v = px[i] * 255.0f + 0.5f;
            out[i] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
        }
    else tg_err("out of memory");
    free(px);
    return out;
}

static void json_printf(tg_buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void json_printf(tg_buf *b, const char *fmt, ...) {
    char tmp[512];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n > 0) tg_buf_put(b, tmp, (size_t)n < sizeof tmp ? (size_t)n : sizeof tmp - 1);
}

int main(int argc, char **argv) {
    cli_tool = "seg-labels";
    const char *scene_path = NULL, *dir = NULL, *model = NULL, *config = NULL, *method = NULL, *names = NULL;
    SegNetOpts no = {1024, 512, 1.0 / 255, {0, 0, 0}, 0};
    SegGraphOpts go = {8, 0.5, 300, 100, 0, 0};
    int background = 0, threads = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(); return 0; }
        else if (!strcmp(a, "--scene")) scene_path = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--out")) dir = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--model")) model = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--config")) config = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--method")) method = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--input-size")) {
            const char *v = cli_arg(argc, argv, &i);
            char end;
            if (sscanf(v, "%dx%d%c", &no.in_w, &no.in_h, &end) != 2 || no.in_w < 1 || no.in_h < 1 || no.in_w > 16384 ||
                no.in_h > 16384)
                cli_usage_fail("--input-size wants WxH with each side in [1, 16384], got '%s'", v);
        } else if (!strcmp(a, "--scale")) no.scale = cli_num(argc, argv, &i, 1e-6, 1e6);
        else if (!strcmp(a, "--mean")) {
            const char *v = cli_arg(argc, argv, &i);
            char end;
            if (sscanf(v, "%lf,%lf,%lf%c", &no.mean[0], &no.mean[1], &no.mean[2], &end) != 3 ||
                !(fabs(no.mean[0]) <= 255 && fabs(no.mean[1]) <= 255 && fabs(no.mean[2]) <= 255))
                cli_usage_fail("--mean wants R,G,B, each in [-255, 255], got '%s'", v);
        } else if (!strcmp(a, "--channel-order")) no.bgr = cli_choice(argc, argv, &i, "rgb|bgr");
        else if (!strcmp(a, "--background")) background = (int)cli_int(argc, argv, &i, -1, 65534);
        else if (!strcmp(a, "--class-names")) names = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--classes")) go.n_classes = (int)cli_int(argc, argv, &i, 1, 65535);
        else if (!strcmp(a, "--sigma")) go.sigma = cli_num(argc, argv, &i, 0, 1e3);
        else if (!strcmp(a, "--k")) go.k = cli_num(argc, argv, &i, 0, 1e9);
        else if (!strcmp(a, "--min-size")) go.min_size = (int)cli_int(argc, argv, &i, 0, 100000000);
        else if (!strcmp(a, "--seed")) go.seed = (uint64_t)cli_int(argc, argv, &i, 0, 2147483647);
        else if (!strcmp(a, "--threads")) threads = (int)cli_int(argc, argv, &i, 1, CLI_MAX_THREADS);
        else cli_usage_fail("unexpected argument '%s'", a);
    }
    if (!scene_path || !dir) cli_usage_fail("%s", "--scene and --out are required");
    if (!model == !method) cli_usage_fail("%s", "give one of --model FILE and --method graph");
    if (method && strcmp(method, "graph")) cli_usage_fail("unknown --method '%s' (graph)", method);
    if (method) background = SRB_NO_BACKGROUND;
    go.threads = threads > 0 ? threads : 1;
    Scene s;
    if (scene_read(scene_path, &s) < 0) cli_fail();
    SegNet *net = NULL;
    if (model && !(net = seg_net_open(model, config))) cli_fail();
    int n = s.n_images, n_classes = method ? go.n_classes : 0;
    uint8_t **rgb = calloc(n, sizeof *rgb);
    uint16_t **lab = calloc(n, sizeof *lab);
    int *w = calloc(n, sizeof(int)), *h = calloc(n, sizeof(int));
    if (!rgb || !lab || !w || !h) { fprintf(stderr, "seg-labels: out of memory\n"); return 1; }
    double t0 = tg_now();
    for (int i = 0; i < n; i++) {
        w[i] = s.img[i].w; h[i] = s.img[i].h;
        if (!(rgb[i] = load_rgb8(&s.img[i])) || !(lab[i] = malloc(sizeof(uint16_t) * (size_t)w[i] * h[i]))) cli_fail();
        if (net) {
            int c;
            if (seg_net_run(net, &no, rgb[i], w[i], h[i], lab[i], &c) < 0) cli_fail();
            if (n_classes && c != n_classes) { fprintf(stderr, "seg-labels: the network gave %d classes, then %d\n", n_classes, c); return 1; }
            n_classes = c;
            free(rgb[i]); rgb[i] = NULL;
        }
    }
    int nseg = 0;
    if (method && (nseg = seg_graph_classes(n, rgb, w, h, &go, lab)) < 0) cli_fail();
    if (background >= n_classes) { fprintf(stderr, "seg-labels: --background %d but only %d classes\n", background, n_classes); return 1; }
    double secs = tg_now() - t0;
    if (mkdir(dir, 0777) < 0 && errno != EEXIST) { fprintf(stderr, "seg-labels: cannot create '%s'\n", dir); return 1; }
    char jpath[1200];   /* labels.json goes last: until then the folder has none (a stale one is removed) */
    snprintf(jpath, sizeof jpath, "%s/labels.json", dir);
    unlink(jpath);
    uint64_t *tot = calloc(n_classes, sizeof(uint64_t)), *cnt = calloc(n_classes, sizeof(uint64_t));
    tg_buf b = {0};
    json_printf(&b, "{\"n_classes\": %d, \"background\": ", n_classes);
    if (background == SRB_NO_BACKGROUND) json_printf(&b, "null"); else json_printf(&b, "%d", background);
    json_printf(&b, ", \"method\": \"%s\", \"model\": ", method ? "graph" : "dnn");
    if (model) tg_buf_json_str(&b, model); else json_printf(&b, "null");
    if (net) json_printf(&b, ", \"input_size\": [%d, %d], \"scale\": %.9g, \"mean\": [%g, %g, %g], \"channel_order\": \"%s\"",
                         no.in_w, no.in_h, no.scale, no.mean[0], no.mean[1], no.mean[2], no.bgr ? "bgr" : "rgb");
    else json_printf(&b, ", \"sigma\": %g, \"k\": %g, \"min_size\": %d, \"seed\": %llu, \"segments\": %d", go.sigma, go.k,
                     go.min_size, (unsigned long long)go.seed, nseg);
    json_printf(&b, ", \"class_names\": ");
    if (names) tg_buf_json_str(&b, names); else json_printf(&b, "null");
    json_printf(&b, ", \"seconds\": %.3f, \"images\": [", secs);
    for (int i = 0; i < n; i++) {
        char path[1400];
        labels_path(dir, s.img[i].name, path, sizeof path);
        if (image_write(path, w[i], h[i], 1, 16, lab[i]) < 0) cli_fail();
        memset(cnt, 0, sizeof(uint64_t) * n_classes);
        labels_count(lab[i], (size_t)w[i] * h[i], n_classes, cnt, NULL);
        json_printf(&b, "%s\n  {\"name\": ", i ? "," : "");
        tg_buf_json_str(&b, s.img[i].name);
        json_printf(&b, ", \"split\": \"%s\", \"counts\": [", s.img[i].split == SPLIT_TRAIN ? "train" : s.img[i].split == SPLIT_TEST ? "test" : "unused");
        for (int c = 0; c < n_classes; c++) { json_printf(&b, "%s%llu", c ? ", " : "", (unsigned long long)cnt[c]); tot[c] += cnt[c]; }
        json_printf(&b, "]}");
        free(lab[i]); free(rgb[i]);
    }
    json_printf(&b, "],\n \"totals\": [");
    int present = 0;
    for (int c = 0; c < n_classes; c++) { json_printf(&b, "%s%llu", c ? ", " : "", (unsigned long long)tot[c]); present += tot[c] > 0; }
    json_printf(&b, "]}\n");
    if (b.fail || tg_write_atomic(jpath, b.p, b.n) < 0) cli_fail();
    printf("{\"labels\": \"%s\", \"images\": %d, \"n_classes\": %d, \"classes_present\": %d, \"seconds\": %.3f}\n", dir, n,
           n_classes, present, secs);
    tg_buf_free(&b);
    seg_net_close(net);
    scene_free(&s);
    free(rgb); free(lab); free(w); free(h); free(tot); free(cnt);
    return 0;
}
