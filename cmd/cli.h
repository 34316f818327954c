/* cli.h - the few helpers every command main shares (header-only, commands only). */
#ifndef TG_CLI_H
#define TG_CLI_H
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "core.h"
#include "opts.h"

static const char *cli_tool = "tool";
#define CLI_MAX_THREADS 1024   /* --threads of every tool lies in [1, CLI_MAX_THREADS] */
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
/* the value of a numeric option, which must lie in [lo, hi]: anything else is a usage error
 * naming the option, its range and the value given */
static void cli_range_fail(const char *name, double lo, double hi, const char *v, const char *kind) {
    fprintf(stderr, "%s: option '%s' needs %s in [%.10g, %.10g], not '%s'\n(try '%s --help')\n", cli_tool, name, kind, lo, hi,
            v, cli_tool);
    exit(2);
}
static inline long cli_int(int argc, char **argv, int *i, long lo, long hi) {
    const char *name = argv[*i], *v = cli_arg(argc, argv, i);
    char *e;
    errno = 0;
    long x = strtol(v, &e, 10);
    if (e == v || *e || errno || x < lo || x > hi) cli_range_fail(name, (double)lo, (double)hi, v, "an integer");
    return x;
}
static inline double cli_num(int argc, char **argv, int *i, double lo, double hi) {
    const char *name = argv[*i], *v = cli_arg(argc, argv, i);
    char *e;
    double x = strtod(v, &e);
    if (e == v || *e || !(x >= lo && x <= hi)) cli_range_fail(name, lo, hi, v, "a number");
    return x;
}
/* the value of an option that names one of a few words (choices: "a|b|c"): the index of the
 * word given; any other word is a usage error listing them ("--x is a, b or c, not 'd'") */
static inline int cli_choice(int argc, char **argv, int *i, const char *choices) {
    const char *name = argv[*i], *v = cli_arg(argc, argv, i);
    int k = 0, n = 1;
    for (const char *c = choices;; k++) {
        size_t len = strcspn(c, "|");
        if (strlen(v) == len && !strncmp(c, v, len)) return k;
        if (!c[len]) break;
        c += len + 1;
    }
    for (const char *c = choices; *c; c++) n += *c == '|';
    fprintf(stderr, "%s: %s is ", cli_tool, name);
    k = 0;
    for (const char *c = choices;; k++) {
        size_t len = strcspn(c, "|");
        fprintf(stderr, "%s%.*s", k == 0 ? "" : k == n - 1 ? " or " : ", ", (int)len, c);
        if (!c[len]) break;
        c += len + 1;
    }
    fprintf(stderr, ", not '%s'\n(try '%s --help')\n", v, cli_tool);
    exit(2);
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
        else printf("  --%-*s %s (default %g, in [%.10g, %.10g])\n", width, flag, d->help, d->def, d->min, d->max);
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
    const OptDef *d = train_optdef(name);
    if (rc == -2 && d->type == 's') cli_usage_fail("bad value for '%s'", a);
    if (rc == -2 || rc == -3) cli_range_fail(a, d->min, d->max, v, d->type == 'i' ? "an integer" : "a number");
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
        else if (!strcmp(s, "--threads")) a->threads = (int)cli_int(argc, argv, &i, 1, CLI_MAX_THREADS);
        else if (!strncmp(s, flags, strlen(flags))) cli_opt_override(argc, argv, &i, &check, a->override, sizeof a->override, &olen);
        else cli_usage_fail("unexpected argument '%s'", s);
    }
    if (!a->scene || !a->ckpt || !a->out) cli_usage_fail("%s", "--scene, --ckpt and --out are required");
}
#endif
