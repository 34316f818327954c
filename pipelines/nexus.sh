#!/usr/bin/env bash
# Ablation rows 1-2 of the NexusGS-base issue on LLFF fern and flower, 3 views, 504x378:
# "NexusGS base (flow init)" and "+ L_opacity". The "3DGS (colmap init)" row is the
# foundation run (pipelines/llff.sh). One chain per scene, side by side, THREADS_PER_RUN
# threads each; a run whose JSON exists is skipped.
#   ITERS (5000)         iterations; NexusGS's scripts use 30000 (README: why fewer here)
#   INIT_POINTS (200000) the flow cloud is thinned to this many points (0: keep all)
#   LAMBDA_OPACITY (0.1) weight of the opacity entropy loss in the "+ L_opacity" row
set -euo pipefail
DATA=${DATA:-../shared/data}
ITERS=${ITERS:-5000}
TPR=${THREADS_PER_RUN:-1}
NPTS=${INIT_POINTS:-200000}
LOP=${LAMBDA_OPACITY:-0.1}
out=results/llff
mkdir -p "$out" runs/llff
export IMPORT_FLAGS="--init-points $NPTS"
chain() {
    local scene=$1 base="nexusgs_${1}_3v_flow" op="nexusgs+opacity_${1}_3v_flow"
    [ -f "$out/$base.json" ] || bash pipelines/run_one.sh nexusgs "$DATA/llff/$scene" 3 flow "$ITERS" 0 "$TPR" \
        "runs/llff/$base" "$out/$base.json" --preset nexusgs
    [ -f "$out/$op.json" ] || bash pipelines/run_one.sh nexusgs+opacity "$DATA/llff/$scene" 3 flow "$ITERS" 0 "$TPR" \
        "runs/llff/$op" "$out/$op.json" --preset nexusgs --lambda-opacity "$LOP"
}
for s in ${SCENES:-fern flower}; do
    [ -d "$DATA/llff/$s" ] || { echo "skip $s: no $DATA/llff/$s"; continue; }
    chain "$s" &
done
wait
/usr/bin/python3 pipelines/table.py "$out"
