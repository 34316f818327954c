#!/usr/bin/env bash
# Real-data runs of the foundation issue: vanilla 3DGS on LLFF fern and flower (504x378),
# 9 and 3 training views, 10k iterations, --init colmap (and --init random at 3 views).
# Two chains run side by side (one per scene, THREADS_PER_RUN threads each); SPECS picks
# the runs (views:init[:variant], space separated). A run whose JSON exists is skipped.
# Variants (the third field) change the density control, named in the run's method:
#   nosize  --prune-screen 0: no size pruning after the first opacity reset, the setting of
#           the sparse-view codebases' 3DGS baselines (FSGS train.py: size_threshold = None)
#   fsgs    the whole 3DGS baseline setting of FSGS's code (arguments/__init__.py): the position
#           schedule ends at ITERS (not 30k), densification runs to ITERS with gradient
#           threshold 5e-4 (not 2e-4), and no size pruning, as nosize
set -euo pipefail
DATA=${DATA:-../shared/data}
ITERS=${ITERS:-10000}
TPR=${THREADS_PER_RUN:-1}
out=results/llff
mkdir -p "$out" runs/llff
chain() {
    local scene=$1
    for spec in ${SPECS:-9:colmap 3:colmap 3:random}; do
        IFS=: read -r views init variant <<< "$spec"
        local method=3dgs flags=()
        case "${variant:-}" in
            "") ;;
            nosize) method=3dgs-nosize; flags=(--prune-screen 0) ;;
            fsgs) method=3dgs-fsgs
                  flags=(--lr-pos-steps "$ITERS" --densify-until "$ITERS" --densify-grad 0.0005 --prune-screen 0) ;;
            *) echo "llff.sh: unknown variant '$variant' in '$spec'" >&2; return 2 ;;
        esac
        local name="${method//-/_}_${scene}_${views}v_${init}"
        [ -f "$out/$name.json" ] && continue
        bash pipelines/run_one.sh "$method" "$DATA/llff/$scene" "$views" "$init" "$ITERS" 0 "$TPR" "runs/llff/$name" "$out/$name.json" "${flags[@]}"
    done
}
for s in ${SCENES:-fern flower}; do
    [ -d "$DATA/llff/$s" ] || { echo "skip $s: no $DATA/llff/$s"; continue; }
    chain "$s" &
done
wait
/usr/bin/python3 pipelines/table.py "$out"
