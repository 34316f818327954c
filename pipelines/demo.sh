#!/usr/bin/env bash
# make demo: the embedded default job on a scene the project generates itself.
# synth-scene -> colmap-import -> train -> eval-metrics -> export-ply
set -euo pipefail
THREADS=${THREADS:-2}
ITERS=${ITERS:-2500}   # below the first opacity reset (3000), which leaves every opacity at 0.01
out=${OUT:-runs/demo}
mkdir -p "$out"
echo "demo: writing a synthetic scene (24 views, 160x120) to $out/synth"
bin/synth-scene --out "$out/synth" > "$out/synth.json"
bin/colmap-import --colmap "$out/synth" --init sparse --views 0 --out "$out/scene.bin" | tee "$out/import.json"
echo "demo: training $ITERS iterations on $THREADS threads"
bin/train --scene "$out/scene.bin" --out "$out/model.ckpt" --iters "$ITERS" --threads "$THREADS" | tee "$out/train.json"
bin/eval-metrics --scene "$out/scene.bin" --ckpt "$out/model.ckpt" --renders "$out/renders" --exr --threads "$THREADS" --out "$out/metrics.json" > /dev/null
bin/export-ply "$out/model.ckpt" "$out/model.ply" > /dev/null
/usr/bin/python3 -c "
import json; m = json.load(open('$out/metrics.json'))
print(f\"demo: test PSNR {m['psnr']:.2f} dB, SSIM {m['ssim']:.3f}, {m['n_gaussians']} Gaussians, {m['fps']:.1f} FPS\")"
echo "demo: renders  $out/renders/ (PNG, and EXR with R G B A Z)"
echo "demo: metrics  $out/metrics.json"
echo "demo: model    $out/model.ply (standard 3DGS PLY) and $out/model.ckpt"
