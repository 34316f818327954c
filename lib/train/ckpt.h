/* ckpt.h - the training checkpoint: the Gaussians (gauss.h) with their Adam moments and
 * densification statistics, the loop's state (iteration, RNG, camera stack, options, the
 * scene's id) and the appearance GNN with its Adam state (gnn.h). Above the priors in the
 * layers because it carries the GNN. */
#ifndef TG_CKPT_H
#define TG_CKPT_H
#include "gauss.h"

/* ---- checkpoint: magic "TGSCKPT1", versioned, little-endian, CRC, atomic write */
typedef struct {
    uint32_t iter;              /* iterations completed */
    tg_rng rng;
    int n_stack;                /* remaining camera stack (reference's viewpoint_stack) */
    int32_t stack[4096];
    char opts[8192];            /* the run's options, "name=value\n" lines */
    char scene_id[64];          /* hex CRC of the scene file it was trained on */
    struct Gnn *gnn;            /* the appearance GNN with its Adam state, or NULL (version 2) */
} CkptMeta;

int ckpt_write(const char *path, const Gaussians *gs, const CkptMeta *meta);
int ckpt_read(const char *path, Gaussians *gs, CkptMeta *meta);   /* meta->gnn is allocated when present */
void ckpt_meta_free_gnn(CkptMeta *meta);
#endif
