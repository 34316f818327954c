/* train - reference 3DGS training on the CPU: scene file in, checkpoint out. */
#include "cli.h"
#include "train.h"
#include <signal.h>
#include <errno.h>
#include <sys/stat.h>

static volatile int stop_flag = 0;
static void on_signal(int sig) { (void)sig; stop_flag = 1; }

static void help(void) {
    printf("usage: train --scene SCENE --out CKPT [--resume CKPT] [--iters N] [--save-every K]\n"
           "             [--seed S] [--threads T] [--quiet] [--snapshots DIR] [--events FILE] [--preset 3dgs|nexusgs] [--blend-lanes 8|16]\n"
           "             [--OPTION VALUE ...]\n"
           "Trains 3D Gaussians on the training views of SCENE (from colmap-import) and writes\n"
           "a checkpoint. SIGINT/SIGTERM save a checkpoint and exit. --resume continues a\n"
           "checkpoint with the options stored in it (flags given here override them); with\n"
           "--preset too, the preset and flags must give the stored options (the command line\n"
           "that made the checkpoint, plus --resume, continues it).\n"
           "--preset nexusgs: NexusGS's training settings (README); with --iters N its densification\n"
           "window and position schedule follow N, as NexusGS's scripts pass them.\n"
           "--snapshots DIR keeps a checkpoint per --save-every K (DIR/iter_NNNNNN.ckpt) and appends\n"
           "\"iter,seconds\" (training time so far, saving excluded) to DIR/times.csv.\n"
           "--events FILE: a JSON line per prior event (each topology cycle's report, the Gaussians of a\n"
           "cycle still alive when its grace ends and at the end, each GNN refinement's report, the\n"
           "Gaussians its survival score kept from pruning, the final opacities); a resumed run keeps\n"
           "the lines up to its checkpoint's iteration and appends.\n"
           "--blend-lanes 16: the 16-lane AVX-512 blend where the CPU has one (a few %% faster; the\n"
           "last bits differ from the default, which gives the same bits on every x86-64-v3 CPU).\n"
           "Progress goes to stderr; stdout gets one JSON line at the end.\nOptions:\n");
    cli_opts_help("", NULL, 20);
}

int main(int argc, char **argv) {
    cli_tool = "train";
    const char *scene = NULL, *out = NULL, *resume = NULL, *snaps = NULL, *preset = NULL, *events = NULL;
    int save_every = 0, threads = 0, quiet = 0, lanes = 0;
    TrainOpts o;
    train_opts_default(&o);
    int follow = 0;
    for (int i = 1; i + 1 < argc; i++)     /* the preset first, whatever its position: flags override it */
        if (!strcmp(argv[i], "--preset") && train_opts_preset(&o, argv[i + 1], &follow) < 0)
            cli_usage_fail("unknown preset '%s' (3dgs, nexusgs)", argv[i + 1]);
    char override[4096] = "";
    size_t olen = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(); return 0; }
        else if (!strcmp(a, "--scene")) scene = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--out")) out = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--resume")) resume = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--save-every")) save_every = (int)cli_int(argc, argv, &i, 0, 100000000);
        else if (!strcmp(a, "--threads")) threads = (int)cli_int(argc, argv, &i, 1, CLI_MAX_THREADS);
        else if (!strcmp(a, "--quiet")) quiet = 1;
        else if (!strcmp(a, "--blend-lanes")) {
            lanes = (int)cli_int(argc, argv, &i, 8, 16);
            if (lanes != 8 && lanes != 16) cli_usage_fail("--blend-lanes is 8 or 16, not %s", argv[i]);
        }
        else if (!strcmp(a, "--snapshots")) snaps = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--events")) events = cli_arg(argc, argv, &i);
        else if (!strcmp(a, "--preset")) preset = cli_arg(argc, argv, &i);
        else if (!strncmp(a, "--", 2)) cli_opt_override(argc, argv, &i, &o, override, sizeof override, &olen);
        else cli_usage_fail("unexpected argument '%s'", a);
    }
    if (!scene || !out) cli_usage_fail("%s", "--scene and --out are required");
    if (follow) {   /* NexusGS passes --densify_until_iter and --position_lr_max_steps = --iterations */
        if (!strstr(override, "densify_until=")) o.opt.densify_until = o.opt.iters;
        if (!strstr(override, "lr_pos_steps=")) o.opt.lr_pos_steps = o.opt.iters;
    }
    Trainer *t = calloc(1, sizeof *t);
    if (!t) { fprintf(stderr, "train: out of memory\n"); return 1; }
    int rc = resume ? trainer_resume(t, scene, resume, override, threads) : trainer_init(t, scene, &o, threads);
    if (rc == 0) {   /* the test hooks (train.h), from the environment */
        const char *e = getenv("TASGS_INJECT");
        TrainHooks h = {0, 0, getenv("TASGS_NOFUSE") != NULL};
        if (e) {
            h.inject = !strncmp(e, "grad:", 5) ? INJECT_GRAD : !strncmp(e, "param:", 6) ? INJECT_PARAM
                     : !strncmp(e, "loss:", 5) ? INJECT_LOSS : INJECT_NONE;
            h.inject_iter = h.inject ? atoi(strchr(e, ':') + 1) : 0;
        }
        trainer_set_hooks(t, &h);
    }
    if (rc < 0) cli_fail();
    /* --resume with --preset: the same command line that made the checkpoint resumes it; the
     * preset and the flags must give the options the checkpoint holds (with this run's flags) */
    const char *diff = resume && preset ? train_opts_diff(&o, &t->o) : NULL;
    if (diff) {
        fprintf(stderr, "train: --preset %s with these flags does not give the options '%s' was trained with "
                        "(%s differs); resume without --preset to keep the checkpoint's options\n", preset, resume, diff);
        trainer_free(t);
        free(t);
        return 2;
    }
    if (t->o.opt.lambda_co > 0) {   /* the co-regularization's partner model (OUT.co) */
        Trainer *p = calloc(1, sizeof *p);
        if (!p || trainer_co_open(t, p, scene, resume, override, threads) < 0) { free(p); cli_fail(); }
        p->rc.blend_lanes = p->rcp.blend_lanes = t->rcp.blend_lanes = lanes;
    }
    t->verbose = !quiet;
    t->rc.blend_lanes = lanes;
    if (snaps) {
        if (save_every <= 0) cli_usage_fail("%s", "--snapshots needs --save-every K");
        if (mkdir(snaps, 0755) != 0 && errno != EEXIST) { fprintf(stderr, "train: cannot create '%s': %s\n", snaps, strerror(errno)); return 1; }
        t->snap_dir = snaps;
    }
    if (events && trainer_events_open(t, events) < 0) cli_fail();
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    if (!quiet)
        fprintf(stderr, "train: %d Gaussians, %d training views, extent %.4f, %d threads, from iteration %d to %d\n",
                t->gs.n, t->n_train, t->extent, t->threads, t->iter, t->o.opt.iters);
    double t0 = tg_now();
    int start = t->iter;
    rc = trainer_run(t, out, save_every, &stop_flag);
    double secs = tg_now() - t0;
    if (rc < 0) cli_fail();
    int done = t->iter - start;
    printf("{\"checkpoint\": \"%s\", \"iter\": %d, \"n_gaussians\": %d, \"train_seconds\": %.3f, "
           "\"ms_per_iter\": %.3f, \"ms_forward\": %.3f, \"ms_loss\": %.3f, \"ms_backward\": %.3f, \"ms_densify\": %.3f, "
           "\"ms_adam\": %.3f, \"adam_fused_steps\": %ld, \"last_loss\": %.6f, \"last_train_psnr\": %.4f, \"interrupted\": %s",
           out, t->iter, t->gs.n, secs, done ? 1e3 * secs / done : 0, done ? 1e3 * t->t_forward / done : 0,
           done ? 1e3 * t->t_loss / done : 0, done ? 1e3 * t->t_backward / done : 0, done ? 1e3 * t->t_densify / done : 0,
           done ? 1e3 * t->t_adam / done : 0, t->fused_steps, t->last_loss, t->last_psnr, rc == 1 ? "true" : "false");
    printf(", \"blend_lanes\": %d", render_blend_lanes(&t->rc));
    /* the schedule trained, from the options in force (a resumed run's: the checkpoint's) */
    const TrainOpts *to = &t->o;
    printf(", \"schedule\": {\"iters\": %d, \"densify_until\": %d, \"lr_pos_steps\": %d, \"topo_every\": %d, "
           "\"topo_from\": %d, \"topo_bridge_n\": %d, \"sem_lambda\": %g, \"sem_from\": %d, \"gnn_every\": %d, "
           "\"gnn_from\": %d, \"gnn_steps\": %d, \"opacity_decay\": %g, \"dropout\": %g, \"budget\": %d, "
           "\"coarse_until\": %d, \"coarse_factor\": %d}",
           to->opt.iters, to->opt.densify_until, to->opt.lr_pos_steps, to->topo.every, to->topo.from, to->topo.bridge_n,
           to->srb.lambda, sem_start(to), to->gnn.every, gnn_start(to), to->gnn.steps, to->opt.opacity_decay,
           to->opt.dropout, to->opt.budget, to->opt.coarse_until, to->opt.coarse_factor);
    if (t->nonfinite_grads) printf(", \"nonfinite_gradient_zeroed\": %ld", t->nonfinite_grads);
    if (t->nonfinite_params) printf(", \"nonfinite_gaussians_removed\": %ld", t->nonfinite_params);
    if (t->skipped_steps) printf(", \"steps_skipped\": %ld", t->skipped_steps);
    char js[2048];   /* the topology cycles of this process, summed */
    if (t->topo_cycles && topo_report_json(&t->topo, js, sizeof js) == 0)
        printf(", \"topo_cycles\": %d, \"topo_seconds\": %.3f, \"topo\": %s", t->topo_cycles, t->t_topo, js);
    if (t->gnn_refines && gnn_report_json(&t->gnn_last, js, sizeof js) == 0)
        printf(", \"gnn_refines\": %d, \"gnn_seconds\": %.3f, \"gnn_last\": %s", t->gnn_refines, t->t_gnn, js);
    if (t->budget_steps)
        printf(", \"budget\": %d, \"budget_steps\": %d, \"budget_pruned\": %ld, \"budget_seconds\": %.3f", t->o.opt.budget,
               t->budget_steps, t->budget_pruned, t->t_budget);
    if (t->srb) {
        printf(", \"sem\": {\"labels\": \"%s\", \"from\": %d, \"steps\": %ld, \"seconds\": %.3f, \"classes_present\": %d, \"rare\": [",
               t->o.srb.labels, sem_start(&t->o), t->srb_steps, t->t_srb, t->sem_classes_present);
        for (int c = 0, k = 0; c < t->srb->n_classes; c++) if (t->srb->rare[c]) printf("%s%d", k++ ? ", " : "", c);
        printf("], \"rare_share\": %.5f, \"boundary_share\": %.5f}", t->srb_rare_share, t->srb_boundary_share);
    }
    if (t->o.opt.lambda_depth > 0)
        printf(", \"depth\": {\"lambda\": %g, \"until\": %d, \"coverage\": %.5f, \"steps\": %ld, \"seconds\": %.3f}",
               t->o.opt.lambda_depth, t->o.opt.depth_until, t->depth_coverage, t->depth_steps, t->t_depth);
    if (t->o.opt.lambda_needle > 0)
        printf(", \"needle\": {\"lambda\": %g, \"ratio\": %g, \"paying_at_end\": %ld}", t->o.opt.lambda_needle, t->o.opt.needle_ratio,
               t->needle_paying);
    if (t->o.opt.lambda_ray > 0)
        printf(", \"ray\": {\"lambda\": %g, \"ratio\": %g, \"paying_at_end\": %ld}", t->o.opt.lambda_ray, t->o.opt.ray_ratio,
               t->ray_paying);
    if (t->o.opt.lambda_mv > 0)
        printf(", \"mv\": {\"lambda\": %g, \"tau\": %g, \"steps\": %ld, \"seconds\": %.3f}", t->o.opt.lambda_mv, t->o.opt.mv_tau,
               t->mv_steps, t->t_mv);
    printf(", \"background\": {\"random\": %d, \"transmittance_last100\": %.6g}", t->o.opt.random_bg,
           t->trans_tail_n ? t->trans_tail / t->trans_tail_n : 0);
    if (t->o.opt.lambda_spread > 0)
        printf(", \"spread\": {\"lambda\": %g, \"steps\": %ld, \"seconds\": %.3f, \"last100_mean\": %.6g}", t->o.opt.lambda_spread,
               t->spread_steps, t->t_spread, t->spread_tail_n ? t->spread_tail / t->spread_tail_n : 0);
    if (t->o.opt.lambda_warp > 0)
        printf(", \"warp\": {\"lambda\": %g, \"disp\": %g, \"until\": %d, \"median_depth\": %.5g, \"steps\": %ld, \"seconds\": %.3f}",
               t->o.opt.lambda_warp, t->o.opt.warp_disp, t->o.opt.warp_until, t->zmed, t->warp_steps, t->t_warp);
    if (t->o.opt.coarse_until > 0)
        printf(", \"coarse\": {\"until\": %d, \"factor\": %d, \"steps\": %ld, \"seconds\": %.3f}",
               t->o.opt.coarse_until, t->o.opt.coarse_factor, t->coarse_steps, t->t_coarse);
    if (t->partner) {
        char pp[4096];
        co_partner_path(out, pp);
        const Trainer *p = t->partner;
        printf(", \"co\": {\"lambda\": %g, \"from\": %d, \"factor\": %d, \"steps\": %ld, \"skipped\": %ld, \"seconds\": %.3f, "
               "\"last100_mean\": %.6g, \"partner\": {\"checkpoint\": \"%s\", \"seed\": %d, \"n_gaussians\": %d, \"steps\": %ld, \"skipped\": %ld, "
               "\"seconds\": %.3f, \"seconds_steps\": %.3f, \"last100_mean\": %.6g}}",
               t->o.opt.lambda_co, t->o.opt.co_from, t->o.opt.co_factor, t->co_steps, t->co_skipped, t->t_co,
               t->co_tail_n ? t->co_tail / t->co_tail_n : 0, pp, p->o.opt.seed, p->gs.n, p->co_steps, p->co_skipped, p->t_co,
               p->t_forward + p->t_loss + p->t_backward + p->t_densify + p->t_adam, p->co_tail_n ? p->co_tail / p->co_tail_n : 0);
    }
    if (t->score_kept) printf(", \"kept_by_score\": %ld", t->score_kept);
    OpacityStats os = trainer_opacity_stats(t);
    printf(", \"opacity\": {\"n\": %d, \"near0\": %.5f, \"near1\": %.5f}", os.n, os.near0, os.near1);
    printf("}\n");
    trainer_free(t);
    free(t);
    return rc == 1 ? 130 : 0;
}
