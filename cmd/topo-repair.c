/* topo-repair - one topology cycle (prune small components, detect a hole, bridge or fill
 * it) on a checkpoint: scene + checkpoint in, checkpoint out, a JSON report on stdout.
 * The same library call as train's in-loop schedule (--topo-every), so
 * train --iters N ; topo-repair ; train --resume  ==  train with a cycle at N. */
#include "cli.h"
#include "topo.h"

static void help(void) {
    printf("usage: topo-repair --scene SCENE --ckpt IN --out OUT [--threads T] [--topo-OPTION VALUE ...]\n"
           "Runs one topology cycle (README: topology) with the topo_* options stored in the\n"
           "checkpoint, overridden by the flags given (which are then stored in OUT):\n");
    for (int i = 0; i < train_noptdefs; i++) {
        if (strncmp(train_optdefs[i].name, "topo_", 5) || !strcmp(train_optdefs[i].name, "topo_every") ||
            !strcmp(train_optdefs[i].name, "topo_from")) continue;
        char flag[64];
        snprintf(flag, sizeof flag, "%s", train_optdefs[i].name);
        for (char *c = flag; *c; c++) if (*c == '_') *c = '-';
        printf("  --%-18s %s (default %g)\n", flag, train_optdefs[i].help, train_optdefs[i].def);
    }
}

int main(int argc, char **argv) {
    cli_tool = "topo-repair";
    const char *scene_path = NULL, *in = NULL, *out = NULL;
    int threads = 0;
    char override[4096] = "";
    size_t olen = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(); return 0; }
        else if (!strcmp(a, "--scene")) scene_path = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--ckpt")) in = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--out")) out = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--threads")) threads = (int)cli_int(argc, argv, &i);
        else if (!strncmp(a, "--topo-", 7)) {
            char name[64];
            snprintf(name, sizeof name, "%s", a + 2);
            for (char *c = name; *c; c++) if (*c == '-') *c = '_';
            const char *v = cli_arg(argc, argv, &i);
            TrainOpts tmp;
            train_opts_default(&tmp);
            int rc = train_opts_set(&tmp, name, v);
            if (rc == -1) cli_usage_fail("unknown option '%s'", a);
            if (rc == -2) cli_usage_fail("bad value for '%s'", a);
            int w = snprintf(override + olen, sizeof override - olen, "%s=%s\n", name, v);
            if (w > 0 && (size_t)w < sizeof override - olen) olen += (size_t)w;
        } else cli_usage_fail("unexpected argument '%s'", a);
    }
    if (!scene_path || !in || !out) cli_usage_fail("%s", "--scene, --ckpt and --out are required");
    Scene s;
    Gaussians gs = {0};
    CkptMeta *meta = calloc(1, sizeof *meta);
    if (!meta) { fprintf(stderr, "topo-repair: out of memory\n"); return 1; }
    char id[9];
    if (scene_read(scene_path, &s) < 0 || scene_id(scene_path, id) < 0) cli_fail();
    if (ckpt_read(in, &gs, meta) < 0) cli_fail();
    if (meta->scene_id[0] && strcmp(meta->scene_id, id)) {
        fprintf(stderr, "topo-repair: '%s' was trained on another scene (id %s, '%s' is %s)\n", in, meta->scene_id, scene_path, id);
        return 1;
    }
    TrainOpts o;
    train_opts_default(&o);
    if (train_opts_parse_text(&o, meta->opts) < 0 || train_opts_parse_text(&o, override) < 0) {
        fprintf(stderr, "topo-repair: '%s': %s\n", in, tg_errmsg());
        return 1;
    }
    if (olen && train_opts_format(&o, meta->opts, sizeof meta->opts) < 0) cli_fail();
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
    free(meta);
    return 0;
}
