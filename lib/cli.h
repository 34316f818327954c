/* cli.h - the few helpers every command main shares (header-only, commands only). */
#ifndef TG_CLI_H
#define TG_CLI_H
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "core.h"
#include "optim.h"

static const char *cli_tool = "tool";
static void cli_usage_fail(const char *fmt, const char *arg) {
    fprintf(stderr, "%s: ", cli_tool);
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\n(try '%s --help')\n", cli_tool);
    exit(2);
}
static void cli_fail(void) {
    fprintf(stderr, "%s: %s\n", cli_tool, tg_errmsg());
    exit(1);
}
/* value of an option that takes one */
static inline const char *cli_arg(int argc, char **argv, int *i) {
    if (*i + 1 >= argc) cli_usage_fail("option '%s' needs a value", argv[*i]);
    return argv[++*i];
}
static inline long cli_int(int argc, char **argv, int *i) {
    const char *name = argv[*i], *v = cli_arg(argc, argv, i);
    char *e;
    long x = strtol(v, &e, 10);
    if (e == v || *e) cli_usage_fail("option needs an integer: '%s'", name);
    return x;
}
/* help lines for train's options named prefix... (every one for ""), except the names in skip
 * (NULL-terminated, may be NULL); flags are the names with '_' -> '-' */
static inline void cli_opts_help(const char *prefix, const char *const *skip, int width) {
    for (int i = 0; i < train_noptdefs; i++) {
        const OptDef *d = &train_optdefs[i];
        int skipped = strncmp(d->name, prefix, strlen(prefix)) != 0;
        for (const char *const *k = skip; k && *k && !skipped; k++) skipped = !strcmp(d->name, *k);
        if (skipped) continue;
        char flag[64];
        snprintf(flag, sizeof flag, "%s", d->name);
        for (char *c = flag; *c; c++) if (*c == '_') *c = '-';
        if (d->type == 's') printf("  --%-*s %s (default none)\n", width, flag, d->help);
        else printf("  --%-*s %s (default %g)\n", width, flag, d->help, d->def);
    }
}
/* argv[*i] is --OPTION and argv[*i + 1] its value, one of train's options: set on o (a bad
 * name or value is a usage error) and appended to override as "name=value\n" */
static inline void cli_opt_override(int argc, char **argv, int *i, TrainOpts *o, char *override, size_t cap, size_t *olen) {
    const char *a = argv[*i];
    char name[64];
    snprintf(name, sizeof name, "%s", a + 2);
    for (char *c = name; *c; c++) if (*c == '-') *c = '_';
    const char *v = cli_arg(argc, argv, i);
    int rc = train_opts_set(o, name, v);
    if (rc == -1) cli_usage_fail("unknown option '%s'", a);
    if (rc == -2) cli_usage_fail("bad value for '%s'", a);
    int w = snprintf(override + *olen, cap - *olen, "%s=%s\n", name, v);
    if (w > 0 && (size_t)w < cap - *olen) *olen += (size_t)w;
}
/* the arguments of a checkpoint stage (topo-repair, gnn-refine): --scene --ckpt --out
 * --threads, and train's options whose flags start with `flags` (e.g. "--topo-"),
 * collected into override as "name=value\n" lines for stage_open */
typedef struct {
    const char *scene, *ckpt, *out;
    int threads;
    char override[4096];
} CliStage;
static inline void cli_stage_args(int argc, char **argv, const char *flags, void (*help)(void), CliStage *a) {
    memset(a, 0, sizeof *a);
    size_t olen = 0;
    TrainOpts check;   /* checks the flags; stage_open applies them to the checkpoint's options */
    train_opts_default(&check);
    for (int i = 1; i < argc; i++) {
        const char *s = argv[i];
        if (!strcmp(s, "--help") || !strcmp(s, "-h")) { help(); exit(0); }
        else if (!strcmp(s, "--scene")) a->scene = cli_arg(argc, argv, &i);
        else if (!strcmp(s, "--ckpt")) a->ckpt = cli_arg(argc, argv, &i);
        else if (!strcmp(s, "--out")) a->out = cli_arg(argc, argv, &i);
        else if (!strcmp(s, "--threads")) a->threads = (int)cli_int(argc, argv, &i);
        else if (!strncmp(s, flags, strlen(flags))) cli_opt_override(argc, argv, &i, &check, a->override, sizeof a->override, &olen);
        else cli_usage_fail("unexpected argument '%s'", s);
    }
    if (!a->scene || !a->ckpt || !a->out) cli_usage_fail("%s", "--scene, --ckpt and --out are required");
}
#endif
