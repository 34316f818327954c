/* gnn-refine - one appearance-propagation pass of the GNN (README: GNN; lib/priors/appear.h) on a
 * checkpoint: scene + checkpoint in, checkpoint out (with the GNN's weights and Adam state),
 * a JSON report on stdout. The same library call as train's schedule (--gnn-every), so
 * train --iters N ; gnn-refine ; train --resume  ==  train with a refinement at N. */
#include "cli.h"
#include "appear.h"
#include "train.h"
#include <omp.h>

static void help(void) {
    printf("usage: gnn-refine --scene SCENE --ckpt IN --out OUT [--threads T] [--gnn-OPTION VALUE ...]\n"
           "Trains the GNN on the checkpoint's Gaussians (training-view visibility from SCENE) and\n"
           "blends its appearance predictions into them, with the gnn_* options stored in the\n"
           "checkpoint, overridden by the flags given (which are then stored in OUT):\n");
    cli_opts_help("gnn_", (const char *const[]){"gnn_every", "gnn_from", NULL}, 18);
}

int main(int argc, char **argv) {
    cli_tool = "gnn-refine";
    CliStage a;
    cli_stage_args(argc, argv, "--gnn-", help, &a);
    TrainOpts o;
    Scene s;
    Gaussians gs = {0};
    CkptMeta *meta = calloc(1, sizeof *meta);
    if (!meta) { fprintf(stderr, "gnn-refine: out of memory\n"); return 1; }
    if (stage_open(a.scene, a.ckpt, a.override, &s, &gs, meta, &o) < 0) cli_fail();
    GnnReport rep;
    int threads = a.threads > 0 ? a.threads : omp_get_max_threads();
    if (gnn_refine(&gs, &s, &meta->gnn, &o.gnn, gnn_seed(&o, (int)meta->iter), threads, &rep) < 0) cli_fail();
    if (ckpt_write(a.out, &gs, meta) < 0) cli_fail();
    char js[2048];
    if (gnn_report_json(&rep, js, sizeof js) < 0) cli_fail();
    printf("{\"checkpoint\": \"%s\", \"iter\": %u, \"report\": %s}\n", a.out, meta->iter, js);
    stage_close(&s, &gs, meta);
    free(meta);
    return 0;
}
