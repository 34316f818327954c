/* topo-repair - one topology cycle (prune small components, detect a hole, bridge or fill
 * it) on a checkpoint: scene + checkpoint in, checkpoint out, a JSON report on stdout.
 * The same library call as train's in-loop schedule (--topo-every), so
 * train --iters N ; topo-repair ; train --resume  ==  train with a cycle at N. */
#include "cli.h"
#include "topo.h"
#include "train.h"

static void help(void) {
    printf("usage: topo-repair --scene SCENE --ckpt IN --out OUT [--threads T] [--topo-OPTION VALUE ...]\n"
           "Runs one topology cycle (README: topology) with the topo_* options stored in the\n"
           "checkpoint, overridden by the flags given (which are then stored in OUT):\n");
    cli_opts_help("topo_", (const char *const[]){"topo_every", "topo_from", NULL}, 18);
}

int main(int argc, char **argv) {
    cli_tool = "topo-repair";
    const char *scene_path = NULL, *in = NULL, *out = NULL;
    int threads = 0;
    char override[4096] = "";
    size_t olen = 0;
    TrainOpts tmp, o;   /* tmp: checks the flags; o: the checkpoint's options with them */
    train_opts_default(&tmp);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(); return 0; }
        else if (!strcmp(a, "--scene")) scene_path = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--ckpt")) in = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--out")) out = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--threads")) threads = (int)cli_int(argc, argv, &i);
        else if (!strncmp(a, "--topo-", 7)) cli_opt_override(argc, argv, &i, &tmp, override, sizeof override, &olen);
        else cli_usage_fail("unexpected argument '%s'", a);
    }
    if (!scene_path || !in || !out) cli_usage_fail("%s", "--scene, --ckpt and --out are required");
    Scene s;
    Gaussians gs = {0};
    CkptMeta *meta = calloc(1, sizeof *meta);
    if (!meta) { fprintf(stderr, "topo-repair: out of memory\n"); return 1; }
    if (stage_open(scene_path, in, override, &s, &gs, meta, &o) < 0) cli_fail();
    TopoReport rep;
    double t0 = tg_now();
    if (topo_cycle(&gs, &s, &o, (int)meta->iter, threads, &rep) < 0) cli_fail();
    double secs = tg_now() - t0;
    if (ckpt_write(out, &gs, meta) < 0) cli_fail();
    char js[2048];
    if (topo_report_json(&rep, js, sizeof js) < 0) cli_fail();
    printf("{\"checkpoint\": \"%s\", \"iter\": %u, \"seconds\": %.3f, \"report\": %s}\n", out, meta->iter, secs, js);
    gs_free(&gs);
    scene_free(&s);
    ckpt_meta_free_gnn(meta);
    free(meta);
    return 0;
}
