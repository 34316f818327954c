#!/usr/bin/env bash
# The paper's ablation rows on LLFF fern and flower, 3 views, 504x378, one JSON per run in
# results/llff/ (results/llff/table.md collects them):
#   nexusgs                   NexusGS base: --init flow, --preset nexusgs
#   nexusgs+opacity           + the opacity entropy loss (--lambda-opacity)
#   nexusgs+opacity+topo      + the topology cycle every 1000 iterations from 2000
# The "3DGS (colmap init)" row is the foundation's run (pipelines/llff.sh). One chain per
# scene, side by side, THREADS_PER_RUN threads each; a run whose JSON exists is skipped.
#   ROWS ("base opacity topo")  which rows
#   ITERS (5000)         iterations; NexusGS's scripts use 30000 (results/llff/README.md: why fewer)
#   INIT_POINTS (200000) the flow cloud is thinned to this many points (0: keep all)
#   LAMBDA_OPACITY (0.1) weight of the opacity entropy loss
set -euo pipefail
DATA=${DATA:-../shared/data}
ITERS=${ITERS:-5000}
TPR=${THREADS_PER_RUN:-1}
NPTS=${INIT_POINTS:-200000}
LOP=${LAMBDA_OPACITY:-0.1}
RUN_ONE=${RUN_ONE:-pipelines/run_one.sh}
out=results/llff
mkdir -p "$out" runs/llff
export IMPORT_FLAGS="--init-points $NPTS"
row() {  # row METHOD SCENE train-flags...
    local method=$1 scene=$2 name="${1}_${2}_3v_flow"
    shift 2
    [ -f "$out/$name.json" ] || bash "$RUN_ONE" "$method" "$DATA/llff/$scene" 3 flow "$ITERS" 0 "$TPR" \
        "runs/llff/$name" "$out/$name.json" --preset nexusgs "$@"
}
chain() {
    local scene=$1
    for r in ${ROWS:-base opacity topo}; do
        case $r in
            base) row nexusgs "$scene" ;;
            opacity) row nexusgs+opacity "$scene" --lambda-opacity "$LOP" ;;
            topo) row nexusgs+opacity+topo "$scene" --lambda-opacity "$LOP" --topo-every 1000 --topo-from 2000 ;;
            *) echo "unknown row '$r'" >&2; return 1 ;;
        esac
    done
}
for s in ${SCENES:-fern flower}; do
    [ -d "$DATA/llff/$s" ] || { echo "skip $s: no $DATA/llff/$s"; continue; }
    chain "$s" &
done
wait
/usr/bin/python3 pipelines/table.py "$out"
