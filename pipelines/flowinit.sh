#!/usr/bin/env bash
# make flowinit: the NexusGS base (LLFF fern and flower, 3 views, SCHEDULE=short) from four
# flow inits: DIS preset 2 (OpenCV's medium preset, whose finest level is half resolution)
# or 3 (the same down to full resolution, the default since it measured better here), each
# with and without the forward-backward check (--flow-fb 1). Each variant is pipelines/table2.mk with its own
# IMPORT_nexusgs and run folder; preset 3's folder is Table 2's (runs/table2-short), so those
# runs are made once. results/flowinit/table.md compares them (VARIANTS="p2 p3" picks some).
set -euo pipefail
DATA=${DATA:-../shared/data} BIN=${BIN:-bin} THREADS=${THREADS:-1} JOBS=${JOBS:-2}
base="--init flow --init-points 200000"
all=("p2=runs/table2-short-p2=$base --flow-preset 2"
     "p2fb1=runs/fb1-short=$base --flow-preset 2 --flow-fb 1"
     "p3=runs/table2-short=$base --flow-preset 3"
     "p3fb1=runs/p3fb1-short=$base --flow-preset 3 --flow-fb 1")
variants=()
for v in "${all[@]}"; do [[ " ${VARIANTS:-p2 p2fb1 p3 p3fb1} " == *" ${v%%=*} "* ]] && variants+=("$v"); done
for v in "${variants[@]}"; do
    IFS== read -r name out flags <<< "$v"
    make -j"$JOBS" -f pipelines/table2.mk DATA="$DATA" BIN="$BIN" THREADS="$THREADS" VIEWS=3 METHODS=nexusgs \
        SCHEDULE=short OUT="$out" IMPORT_nexusgs="$flags" SCENES="fern flower" table2-runs
    # the init itself, untrained: the test views rendered from the initial Gaussians (iteration 0)
    for scene in fern flower; do
        d=$out/${scene}_3v_nexusgs_s0
        [ -f "$d/init_metrics.json" ] && continue
        "$BIN/train" --scene "$d/scene.bin" --out "$d/init.ckpt" --iters 0 --preset nexusgs --threads "$THREADS" --quiet > /dev/null
        "$BIN/eval-metrics" --scene "$d/scene.bin" --ckpt "$d/init.ckpt" --threads "$THREADS" --out "$d/init_metrics.json.tmp" > /dev/null
        mv "$d/init_metrics.json.tmp" "$d/init_metrics.json"; rm -f "$d/init.ckpt"
    done
done
/usr/bin/python3 pipelines/flowinit_table.py results/flowinit "${variants[@]}"
