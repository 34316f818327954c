#!/usr/bin/env bash
# make flowinit: the flow-init variants of `colmap-import --init flow` compared before any
# training (issue: a base that reaches the learned-prior methods), on LLFF scenes at 3 views:
#   (a) the untrained init rendered at the validation frames (neither test nor training
#       views: ghost layers show there), PSNR/SSIM by eval-metrics --split val;
#   (b) the depth maps against a reference: COLMAP's triangulation of every non-test view with
#       the known poses (colmap-import --init colmap --views 0), projected into each training
#       view: the share of reference points whose pixel has a depth (coverage) and the median
#       and p90 relative depth error there;
#   (c) the trained PSNR, from the run records of the quality.mk rows whose import is the
#       variant (flowinit_table.py: ROWS and BEST_ROWS).
# Each variant's scene and records are in OUT/<scene>/<variant>/, made once (delete a folder to
# redo it); results/flowinit/table.md is written from them. VARIANTS="nexus mv1" picks some;
# LIST=1 prints them (name=flags) and stops.
set -euo pipefail
DATA=${DATA:-../shared/data} BIN=${BIN:-bin} THREADS=${THREADS:-1}
OUT=${OUT:-${RUNS:-runs}/flowinit} RES=${RES:-results/flowinit} VIEWS=${VIEWS:-3}
SCENES=${SCENES:-fern flower}
base="--init flow --init-points 200000"
all=()   # name=flags, from the list runs.mk's best-<name> rows read too
while read -r name flags; do
    [[ -z $name || $name == \#* ]] || all+=("$name=$base${flags:+ $flags}")
done < "$(dirname "$0")/init_variants.txt"
variants=()
for v in "${all[@]}"; do [[ " ${VARIANTS:-${all[*]%%=*}} " == *" ${v%%=*} "* ]] && variants+=("$v"); done
if [ -n "${LIST:-}" ]; then printf '%s\n' "${variants[@]}"; exit 0; fi   # LIST=1: the variants chosen, name=flags
for scene in $SCENES; do
    if [ -f "$DATA/llff/$scene/poses_bounds.npy" ]; then src="--llff $DATA/llff/$scene --downsample 8"
    else src="--colmap $DATA/llff-colmap/$scene --downsample 2"; fi   # COLMAP layout, ~1000x750: 1/2
    ref=$OUT/$scene/ref.bin
    if [ ! -f "$ref" ]; then
        mkdir -p "$OUT/$scene"
        "$BIN/colmap-import" $src --views 0 --init colmap --threads "$THREADS" --work "$OUT/$scene/ref.work" \
            --out "$ref" > "$OUT/$scene/ref.json" 2> "$OUT/$scene/ref.log"
    fi
    for v in "${variants[@]}"; do
        name=${v%%=*} flags=${v#*=} d=$OUT/$scene/${v%%=*}
        [ -f "$d/init_val.json" ] && continue
        mkdir -p "$d"
        "$BIN/colmap-import" $src --views "$VIEWS" $flags --seed 0 --threads "$THREADS" --depth-ref "$ref" \
            --work "$d/work" --out "$d/scene.bin" > "$d/import.json" 2> "$d/log.txt"
        "$BIN/train" --scene "$d/scene.bin" --out "$d/init.ckpt" --iters 0 --preset nexusgs --threads "$THREADS" --quiet > /dev/null
        "$BIN/eval-metrics" --scene "$d/scene.bin" --ckpt "$d/init.ckpt" --split val --threads "$THREADS" --out "$d/init_val.json.tmp" > /dev/null
        echo "$flags" > "$d/flags.txt"
        mv "$d/init_val.json.tmp" "$d/init_val.json"; rm -f "$d/init.ckpt"
        echo "flowinit: $scene $name: $(tail -1 "$d/log.txt" | cut -c1-160)" >&2
    done
done
/usr/bin/python3 pipelines/flowinit_table.py "$RES" "$OUT" "${QUALITY:-results/quality/runs}" "$SCENES" "${variants[@]%%=*}"
