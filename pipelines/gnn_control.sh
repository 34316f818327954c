#!/usr/bin/env bash
# make gnn-control: the appearance GNN in the case it is built for (the paper-tables issue's
# diagnosis of an inert prior). A synthetic scene (synth-scene: a textured sphere on a
# striped ground, 24 cameras on a ring) is split so that the 3 training cameras sit on a
# 60-degree arc and the test cameras look from 90, 180 and 270 degrees away
# (pipelines/gnn_control.py layout). The init is the scene's 600 sparse points from the
# whole surface, with their true colours ("true") or grey ("grey": what a Gaussian no
# training view sees then carries). Each seed trains once (train's defaults, ITERS
# iterations), then gnn-refine runs on that checkpoint in the paper's mode 0 and the
# project's mode 1, with the tasgs row's settings (ratio 0.25, k 8, 25 steps); every
# checkpoint is scored on the test views and the validation frames.
#   SEEDS (0 1 2) ITERS (3000) THREADS (1) OUT (runs/gnn-control) RES (results/gnn-control)
set -euo pipefail
BIN=${BIN:-bin}; SEEDS=${SEEDS:-0 1 2}; ITERS=${ITERS:-3000}; THREADS=${THREADS:-1}
OUT=${OUT:-runs/gnn-control}; RES=${RES:-results/gnn-control}
PY=/usr/bin/python3
mkdir -p "$OUT" "$RES"
[ -f "$OUT/ring/sparse/0/points3D.txt" ] || "$BIN/synth-scene" --out "$OUT/ring" --views 24 --seed 0 > /dev/null
for init in true grey; do
    d=$OUT/$init
    if [ ! -f "$d.scene" ]; then
        $PY pipelines/gnn_control.py layout "$OUT/ring" "$d" $([ $init = grey ] && echo --grey)
        "$BIN/colmap-import" --colmap "$d" --views 3 --init sparse --threads "$THREADS" --out "$d.scene" > /dev/null
    fi
done
score() {  # score INIT ARM SEED CKPT [GNN-REPORT-JSON]
    local init=$1 arm=$2 seed=$3 ck=$4 rep=${5:-}
    "$BIN/eval-metrics" --scene "$OUT/$init.scene" --ckpt "$ck" --threads "$THREADS" --out "$ck.test.json" > /dev/null
    "$BIN/eval-metrics" --scene "$OUT/$init.scene" --ckpt "$ck" --split val --threads "$THREADS" --out "$ck.val.json" > /dev/null
    $PY - "$init" "$arm" "$seed" "$ck" "$rep" >> "$OUT/records.jsonl" <<'EOF'
import json, sys
init, arm, seed, ck, rep = sys.argv[1:6]
t, v = json.load(open(ck + '.test.json')), json.load(open(ck + '.val.json'))
back = [x['psnr'] for x in t['per_view'] if x['name'] == 'p000.png']   # camera 12, 180 degrees
r = {'init': init, 'arm': arm, 'seed': int(seed), 'test_psnr': t['psnr'], 'back_psnr': back[0],
     'val_psnr': v['psnr'], 'test_views': [[x['name'], x['psnr']] for x in t['per_view']],
     'n_gaussians': t['n_gaussians']}
if rep:
    g = json.loads(open(rep).read().strip().splitlines()[-1])['report']
    r.update(invisible_fraction=g['invisible_fraction'], mean_change=g['mean_change_invisible'],
             p95_change=g['p95_change_invisible'], mean_change_visible=g['mean_change_visible'],
             p95_change_visible=g['p95_change_visible'], gnn_seconds=g['seconds'])
print(json.dumps(r))
EOF
}
: > "$OUT/records.jsonl"
for seed in $SEEDS; do
    for init in true grey; do
        ck=$OUT/${init}_s$seed.ckpt
        [ -f "$ck" ] || "$BIN/train" --scene "$OUT/$init.scene" --out "$ck" --iters "$ITERS" --seed "$seed" \
            --threads "$THREADS" --quiet > /dev/null
        score $init none $seed "$ck"
        for mode in 0 1; do
            g=$OUT/${init}_s${seed}_gnn$mode.ckpt
            [ -f "$g" ] || "$BIN/gnn-refine" --scene "$OUT/$init.scene" --ckpt "$ck" --out "$g" --threads "$THREADS" \
                --gnn-mode $mode --gnn-ratio 0.25 --gnn-k 8 --gnn-steps 25 > "$g.report.json"
            score $init "mode $mode" $seed "$g" "$g.report.json"
        done
    done
done
cp "$OUT/records.jsonl" "$RES/records.jsonl"
$PY pipelines/gnn_control.py table "$RES" "$RES/records.jsonl"
