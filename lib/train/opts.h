/* opts.h - train's options: the optimizer's (optim.h) and each prior's (topo.h, srb.h,
 * appear.h) in one struct, with one table of names, defaults and ranges that the command
 * line, the presets and the checkpoint's options text all go through. */
#ifndef TG_OPTS_H
#define TG_OPTS_H
#include "optim.h"
#include "topo.h"
#include "srb.h"
#include "appear.h"

typedef struct {
    OptimOpts opt;              /* the 3DGS optimizer, density control, budget, prior-free regularizers */
    TopoOpts topo;              /* the topology cycle; topo.every 0 = off */
    SrbOpts srb;                /* the SRB loss; srb.lambda 0 = off */
    GnnOpts gnn;                /* the appearance GNN; gnn.every 0 = off */
} TrainOpts;

/* One option: name (flag is --name with '_' -> '-'), type ('i' int, 'd' double, 's' string of
 * at most 511 bytes, default empty), offset in TrainOpts, default, the closed range [min, max]
 * a number must lie in (unused for strings), help, and late: 1 for an option newer than the
 * checkpoint format, which the options text holds only when it is not at its default (a run
 * that leaves it alone writes the checkpoint an older binary wrote; one without it reads
 * the default). */
typedef struct { const char *name; char type; size_t off; double def, min, max; const char *help; int late; } OptDef;

extern const OptDef train_optdefs[];
extern const int train_noptdefs;
void train_opts_default(TrainOpts *o);
/* named option sets: "3dgs" (the reference defaults), "nexusgs" (see README); -1 unknown.
 * *follow_iters is set when the preset ties densify_until and lr_pos_steps to iters. */
int train_opts_preset(TrainOpts *o, const char *name, int *follow_iters);
/* "name=value\n" lines */
int train_opts_format(const TrainOpts *o, char *buf, size_t cap);
int train_opts_parse_text(TrainOpts *o, const char *text);
/* the name of the first option whose value differs between a and b, or NULL when none does */
const char *train_opts_diff(const TrainOpts *a, const TrainOpts *b);
/* sets one option from its name and value string; -1 unknown, -2 not a number of its type,
 * -3 outside [min, max] (o is left unchanged on every failure) */
int train_opts_set(TrainOpts *o, const char *name, const char *value);
/* the table row of an option, or NULL */
const OptDef *train_optdef(const char *name);

/* the first iteration with the SRB loss: srb.from, or 2/3 of iters when it is < 0 */
int sem_start(const TrainOpts *o);
/* the first iteration of the GNN window: gnn.from, or iters - iters / 100 when it is < 0 */
int gnn_start(const TrainOpts *o);
/* is a GNN refinement due at the end of iteration it (it < iters) */
int gnn_due(const TrainOpts *o, int it);
/* the refinement's seed at iteration it */
uint64_t gnn_seed(const TrainOpts *o, int it);
#endif
