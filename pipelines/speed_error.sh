#!/usr/bin/env bash
# make speed-error: PSNR against wall-clock time, iterations and Gaussian count (with model
# bytes) for 3DGS and TAS-GS on LLFF fern at 3 views. One training run per method (1 thread
# each, the two side by side) keeps a checkpoint every STEP iterations (train --snapshots,
# which leaves the run bit-identical to one without); each snapshot is scored by
# eval-metrics on the test views. Writes results/speed-error/{curves.csv, *.png}.
#   ITERS (1500) STEP (250) SCENE (fern) OUT (runs/speed-error)
set -euo pipefail
DATA=${DATA:-../shared/data}; MODELS=${MODELS:-../shared/models}; BIN=${BIN:-bin}
ITERS=${ITERS:-1500}; STEP=${STEP:-250}; SCENE=${SCENE:-fern}
OUT=${OUT:-runs/speed-error}; RES=${RES:-results/speed-error}
mkdir -p "$OUT" "$RES"
ENET=$MODELS/enet-cityscapes/enet-cityscapes-cpu.net
run() {  # run METHOD IMPORT-FLAGS -- TRAIN-FLAGS
    local m=$1; shift; local imp=(); while [ "$1" != "--" ]; do imp+=("$1"); shift; done; shift
    local d=$OUT/$m
    mkdir -p "$d"
    [ -f "$d/scene.bin" ] || "$BIN/colmap-import" --llff "$DATA/llff/$SCENE" --downsample 8 --views 3 "${imp[@]}" --seed 0 --threads 1 \
        --work "$d/work" --out "$d/scene.bin" > "$d/import.json" 2> "$d/log.txt"
    local extra=()
    if [ "$m" = tasgs ]; then
        if [ -f "$ENET" ]; then seg=(--model "$ENET"); else seg=(--method graph); fi
        [ -f "$d/labels/labels.json" ] || "$BIN/seg-labels" --scene "$d/scene.bin" --out "$d/labels" "${seg[@]}" --threads 1 > /dev/null 2>> "$d/log.txt"
        extra=(--labels "$d/labels")
    fi
    rm -rf "$d/snap"
    "$BIN/train" --scene "$d/scene.bin" --out "$d/model.ckpt" --iters "$ITERS" --seed 0 --threads 1 --save-every "$STEP" \
        --snapshots "$d/snap" "$@" "${extra[@]}" --quiet > "$d/train.json" 2>> "$d/log.txt"
    : > "$d/curve.csv"
    while IFS=, read -r it secs; do
        "$BIN/eval-metrics" --scene "$d/scene.bin" --ckpt "$d/snap/iter_$(printf %06d "$it").ckpt" --threads 1 --repeat 1 > "$d/eval_$it.json"
        /usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(f\"$m,$it,$secs,{j['psnr']:.4f},{j['ssim']:.5f},{j['n_gaussians']},{j['model_bytes']}\")" \
            "$d/eval_$it.json" >> "$d/curve.csv"
    done < "$d/snap/times.csv"
}
run 3dgs --init colmap -- &
run tasgs --init flow --init-points 200000 -- --preset nexusgs --lambda-opacity 0.01 --topo-every 500 --topo-from 1000 \
    --gnn-every 100 --gnn-steps 25 --lambda-sem 1 &
wait
{ echo "method,iter,train_seconds,psnr,ssim,n_gaussians,model_bytes"; cat "$OUT"/3dgs/curve.csv "$OUT"/tasgs/curve.csv; } > "$RES/curves.csv"
for m in 3dgs tasgs; do grep "^$m," "$RES/curves.csv" | tr , ' ' > "$OUT/$m.dat"; done
plot() {  # plot FILE XCOL XLABEL
    gnuplot <<GP
set terminal pngcairo size 720,480 noenhanced
set output "$RES/$1"
set grid
set key bottom right
set xlabel "$3"
set ylabel "test PSNR (dB), $SCENE, 3 views"
plot "$OUT/3dgs.dat" using $2:4 with linespoints title "3DGS (COLMAP init)", \
     "$OUT/tasgs.dat" using $2:4 with linespoints title "TAS-GS (flow init + priors)"
GP
}
plot psnr_vs_time.png 3 "training wall-clock seconds (1 core)"
plot psnr_vs_iters.png 2 "iterations"
plot psnr_vs_gaussians.png 6 "Gaussians"
cat "$RES/curves.csv"
