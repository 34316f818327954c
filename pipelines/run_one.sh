#!/usr/bin/env bash
# One run: colmap-import -> train -> eval-metrics -> export-ply, recorded as one JSON file.
# usage: run_one.sh METHOD SCENE_DIR VIEWS INIT ITERS SEED THREADS RUNDIR RESULT_JSON [extra train flags]
# IMPORT_FLAGS (env): extra colmap-import flags, e.g. "--init-points 200000"
set -euo pipefail
method=$1 scene_dir=$2 views=$3 init=$4 iters=$5 seed=$6 threads=$7 rundir=$8 result=$9
shift 9
extra=("$@")
bin=${BIN:-bin}
scene=$(basename "$scene_dir")
mkdir -p "$rundir"
log="$rundir/log.txt"
import_cmd=("$bin/colmap-import" --llff "$scene_dir" --downsample 8 --views "$views" --init "$init"
            --seed "$seed" --threads "$threads" --out "$rundir/scene.bin" --work "$rundir/work" ${IMPORT_FLAGS:-})
train_cmd=("$bin/train" --scene "$rundir/scene.bin" --out "$rundir/model.ckpt" --iters "$iters" --seed "$seed"
           --threads "$threads" --save-every 1000 "${extra[@]}")
eval_cmd=("$bin/eval-metrics" --scene "$rundir/scene.bin" --ckpt "$rundir/model.ckpt" --renders "$rundir/renders"
          --threads "$threads" --out "$rundir/metrics.json")
ply_cmd=("$bin/export-ply" "$rundir/model.ckpt" "$rundir/model.ply")
# a run that continues a checkpoint appends its commands to those that made the checkpoint
if [ -f "$rundir/model.ckpt" ] && [ -f "$rundir/commands.txt" ]; then
    echo "# continued from the checkpoint above:" >> "$rundir/commands.txt"
else
    printf '%q ' "${import_cmd[@]}" > "$rundir/commands.txt"; echo >> "$rundir/commands.txt"
fi
printf '%q ' "${train_cmd[@]}" >> "$rundir/commands.txt"; echo >> "$rundir/commands.txt"
printf '%q ' "${eval_cmd[@]}" >> "$rundir/commands.txt"; echo >> "$rundir/commands.txt"
printf '%q ' "${ply_cmd[@]}" >> "$rundir/commands.txt"; echo >> "$rundir/commands.txt"
[ -f "$rundir/scene.bin" ] || "${import_cmd[@]}" > "$rundir/import.json" 2>> "$log"
resume=()
[ -f "$rundir/model.ckpt" ] && resume=(--resume "$rundir/model.ckpt")
"${train_cmd[@]}" "${resume[@]}" > "$rundir/train.json" 2>> "$log"
"${eval_cmd[@]}" > /dev/null 2>> "$log"
"${ply_cmd[@]}" > /dev/null 2>> "$log"
/usr/bin/python3 - "$method" "$scene" "$views" "$init" "$iters" "$seed" "$threads" "$rundir" "$result" "${extra[@]}" <<'PY'
import json, sys, subprocess
method, scene, views, init, iters, seed, threads, rundir, result = sys.argv[1:10]
m = json.load(open(f"{rundir}/metrics.json"))
t = json.load(open(f"{rundir}/train.json"))
imp = json.load(open(f"{rundir}/import.json"))
cmds = [c for c in open(f"{rundir}/commands.txt").read().strip().split("\n") if c]
import os
binrev = os.path.join(os.environ.get("BIN", "bin"), "REV")
if os.path.exists(binrev):
    rev = open(binrev).read().strip()
else:
    rev = subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True).stdout.strip() or "unknown"
out = {"method": method, "scene": scene, "views": int(views), "init": init, "iters": int(iters), "seed": int(seed),
       "threads": int(threads), "psnr": m["psnr"], "ssim": m["ssim"], "lpips": m.get("lpips"), "n_gaussians": m["n_gaussians"],
       "init_points": imp["points"], "import_seconds": imp["seconds"], "train_flags": sys.argv[10:], "train_seconds": t["train_seconds"], "ms_per_iter": t["ms_per_iter"],
       "render_ms": m["render_ms"], "model_bytes": m["model_bytes"], "per_view": m["per_view"],
       "git": rev, "commands": cmds}
if "topo" in t:
    out["topo_cycles"], out["topo_seconds"], out["topo"] = t["topo_cycles"], t["topo_seconds"], t["topo"]
json.dump(out, open(result, "w"), indent=1)
print(f"{method} {scene} {views}v {init}: PSNR {m['psnr']:.2f} SSIM {m['ssim']:.3f} N {m['n_gaussians']} {t['train_seconds']:.0f}s")
PY
