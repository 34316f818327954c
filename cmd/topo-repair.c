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
    CliStage a;
    cli_stage_args(argc, argv, "--topo-", help, &a);
    TrainOpts o;
    Scene s;
    Gaussians gs = {0};
    CkptMeta *meta = calloc(1, sizeof *meta);
    if (!meta) { fprintf(stderr, "topo-repair: out of memory\n"); return 1; }
    if (stage_open(a.scene, a.ckpt, a.override, &s, &gs, meta, &o) < 0) cli_fail();
    TopoReport rep;
    double t0 = tg_now();
    if (topo_cycle(&gs, &s, &o.topo, (int)meta->iter, a.threads, &rep) < 0) cli_fail();
    double secs = tg_now() - t0;
    if (ckpt_write(a.out, &gs, meta) < 0) cli_fail();
    char js[2048];
    if (topo_report_json(&rep, js, sizeof js) < 0) cli_fail();
    printf("{\"checkpoint\": \"%s\", \"iter\": %u, \"seconds\": %.3f, \"report\": %s}\n", a.out, meta->iter, secs, js);
    stage_close(&s, &gs, meta);
    free(meta);
    return 0;
}
