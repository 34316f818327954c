#!/usr/bin/env bash
# Real-data runs of the foundation issue: vanilla 3DGS on LLFF fern and flower (504x378),
# 9 and 3 training views, 10k iterations, --init colmap (and --init random at 3 views).
# Two chains run side by side (one per scene, THREADS_PER_RUN threads each); SPECS picks
# the runs (views:init, space separated). A run whose JSON exists is skipped.
set -euo pipefail
DATA=${DATA:-../shared/data}
ITERS=${ITERS:-10000}
TPR=${THREADS_PER_RUN:-1}
out=results/llff
mkdir -p "$out" runs/llff
chain() {
    local scene=$1
    for spec in ${SPECS:-9:colmap 3:colmap 3:random}; do
        IFS=: read -r v i <<< "$spec"
        set -- "$v" "$i"
        local views=$1 init=$2 name="3dgs_${scene}_${1}v_${2}"
        [ -f "$out/$name.json" ] && continue
        bash pipelines/run_one.sh 3dgs "$DATA/llff/$scene" "$views" "$init" "$ITERS" 0 "$TPR" "runs/llff/$name" "$out/$name.json"
    done
}
for s in ${SCENES:-fern flower}; do
    [ -d "$DATA/llff/$s" ] || { echo "skip $s: no $DATA/llff/$s"; continue; }
    chain "$s" &
done
wait
/usr/bin/python3 pipelines/table.py "$out"
