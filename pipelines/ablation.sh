#!/usr/bin/env bash
# The paper's ablation rows on LLFF fern and flower, 3 views, 504x378, one JSON per run in
# results/llff/ (results/llff/table.md collects them):
#   base      nexusgs               NexusGS base: --init flow, --preset nexusgs
#   opacity   nexusgs+opacity       + the opacity entropy loss (--lambda-opacity)
#   topo      nexusgs+opacity+topo  + the topology cycle every 1000 iterations from 2000
# The "3DGS (colmap init)" row is the foundation's run (pipelines/llff.sh).
# The topo row shares its first 2000 iterations with the opacity row: the opacity run is
# trained to 2000 (checkpoint kept), then continued to ITERS; the topo run starts from that
# checkpoint with `topo-repair` (the cycle at 2000) and continues with the in-loop cycles.
# That equals one straight run with the cycles (tests: resume == uninterrupted,
# train + topo-repair + resume == the in-loop cycle), and saves 2000 iterations per scene.
# One chain per scene, side by side, THREADS_PER_RUN threads per run; a run whose JSON
# exists is skipped.
#   ROWS ("base opacity topo")  which rows
#   ITERS (5000)         iterations; NexusGS's scripts use 30000 (results/llff/README.md: why fewer)
#   INIT_POINTS (200000) the flow cloud is thinned to this many points (0: keep all)
#   LAMBDA_OPACITY (0.01) weight of the opacity entropy loss
set -euo pipefail
DATA=${DATA:-../shared/data}
ITERS=${ITERS:-5000}
TPR=${THREADS_PER_RUN:-1}
NPTS=${INIT_POINTS:-200000}
LOP=${LAMBDA_OPACITY:-0.01}
BIN=${BIN:-bin}
RUN_ONE=${RUN_ONE:-pipelines/run_one.sh}
TOPO=(--topo-every 1000 --topo-from 2000)
out=results/llff
mkdir -p "$out" runs/llff
export IMPORT_FLAGS="--init-points $NPTS" BIN
run() {  # run METHOD SCENE ITERS RESULT train-flags...
    local method=$1 scene=$2 iters=$3 result=$4
    shift 4
    bash "$RUN_ONE" "$method" "$DATA/llff/$scene" 3 flow "$iters" 0 "$TPR" "runs/llff/${method}_${scene}_3v_flow" "$result" \
        --preset nexusgs "$@"
}
chain() {
    local scene=$1 rows=" ${ROWS:-base opacity topo} "
    local op="runs/llff/nexusgs+opacity_${scene}_3v_flow" tp="runs/llff/nexusgs+opacity+topo_${scene}_3v_flow"
    local sched=(--densify-until "$ITERS" --lr-pos-steps "$ITERS")   # the schedule of the full run, from the start
    [[ $rows == *" base "* ]] && { [ -f "$out/nexusgs_${scene}_3v_flow.json" ] || run nexusgs "$scene" "$ITERS" "$out/nexusgs_${scene}_3v_flow.json"; }
    if [[ $rows == *" opacity "* || $rows == *" topo "* ]] && [ ! -f "$op/model_2000.ckpt" ]; then
        run nexusgs+opacity "$scene" 2000 "$op/leg2000.json" --lambda-opacity "$LOP" "${sched[@]}"
        cp "$op/model.ckpt" "$op/model_2000.ckpt"
    fi
    if [[ $rows == *" opacity "* ]] && [ ! -f "$out/nexusgs+opacity_${scene}_3v_flow.json" ]; then
        run nexusgs+opacity "$scene" "$ITERS" "$out/nexusgs+opacity_${scene}_3v_flow.json" --lambda-opacity "$LOP" "${sched[@]}" &
    fi
    if [[ $rows == *" topo "* ]] && [ ! -f "$out/nexusgs+opacity+topo_${scene}_3v_flow.json" ]; then
        (
            mkdir -p "$tp"
            if [ ! -f "$tp/model.ckpt" ]; then
                cp "$op/scene.bin" "$op/import.json" "$tp/"
                head -n 2 "$op/commands.txt" > "$tp/commands.txt"
                echo "$BIN/topo-repair --scene $tp/scene.bin --ckpt $op/model_2000.ckpt --out $tp/model.ckpt --threads $TPR" >> "$tp/commands.txt"
                "$BIN/topo-repair" --scene "$tp/scene.bin" --ckpt "$op/model_2000.ckpt" --out "$tp/model.ckpt" --threads "$TPR" > "$tp/topo2000.json"
            fi
            run nexusgs+opacity+topo "$scene" "$ITERS" "$out/nexusgs+opacity+topo_${scene}_3v_flow.json" \
                --lambda-opacity "$LOP" "${sched[@]}" "${TOPO[@]}"
        ) &
    fi
    wait
}
for s in ${SCENES:-fern flower}; do
    [ -d "$DATA/llff/$s" ] || { echo "skip $s: no $DATA/llff/$s"; continue; }
    chain "$s" &
done
wait
/usr/bin/python3 pipelines/table.py "$out"
