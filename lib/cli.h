/* cli.h - the few helpers every command main shares (header-only, commands only). */
#ifndef TG_CLI_H
#define TG_CLI_H
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "core.h"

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
#endif
