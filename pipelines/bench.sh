#!/usr/bin/env bash
# make bench: ms per training iteration (stages separately) at 504x378 on fern with ~100k
# and ~300k Gaussians, at 1 and 2 threads; Gaussian-pixel evaluations per second; peak RSS.
# The Gaussian set is a trained fern model, resampled to the target count (bench TARGET_N).
# Writes OUT/bench.jsonl, OUT/build.txt and the table OUT/table.md (OUT/README.md is the
# benchmarks' narrative, written by hand).
set -euo pipefail
DATA=${DATA:-../shared/data}
REPS=${REPS:-7}
out=${OUT:-results/bench}
BENCH=${BENCH_BIN:-build/tests/bench}
FLAGS=${BENCH_FLAGS:-build/flags.txt}
mkdir -p "$out" runs/bench
if [ ! -d "$DATA/llff/fern" ]; then echo "bench: needs $DATA/llff/fern"; exit 1; fi
# a trained fern model: BENCH_SCENE + BENCH_CKPT when given (results/bench names the one
# it used), else the 9-view run of `make llff` when present, else trained here
scene=runs/bench/fern9.scene
ckpt=runs/bench/fern9.ckpt
if [ -n "${BENCH_CKPT:-}" ]; then
    scene=${BENCH_SCENE:?BENCH_CKPT needs BENCH_SCENE}; ckpt=$BENCH_CKPT
elif [ -f runs/llff/3dgs_fern_9v_colmap/model.ckpt ]; then
    scene=runs/llff/3dgs_fern_9v_colmap/scene.bin; ckpt=runs/llff/3dgs_fern_9v_colmap/model.ckpt
fi
echo "bench: model $ckpt ($(wc -c < "$ckpt" 2>/dev/null || echo missing) bytes), scene $scene"
[ -f "$scene" ] || bin/colmap-import --llff "$DATA/llff/fern" --downsample 8 --views 9 --init colmap --out "$scene" --work runs/bench/work > /dev/null
if [ ! -f "$ckpt" ]; then
    echo "bench: training a fern model (2000 iterations) to benchmark on"
    bin/train --scene "$scene" --out "$ckpt" --iters 2000 --quiet > /dev/null
fi
: > "$out/bench.jsonl"
echo "$(head -c 300 "$FLAGS")" > "$out/build.txt"
for n in 100000 300000; do
    for t in 1 2; do
        BENCH_FMA=1 "$BENCH" "$scene" "$ckpt" "$t" "$REPS" "$n" | tee -a "$out/bench.jsonl"
    done
done
/usr/bin/python3 - "$out" <<'PY'
import json, sys, platform, subprocess
out = sys.argv[1]
rows = [json.loads(l) for l in open(f"{out}/bench.jsonl")]
cpu = subprocess.run("lscpu | grep 'Model name' | cut -d: -f2", shell=True, capture_output=True, text=True).stdout.strip()
L = ["# Training-iteration benchmark (fern, 504x378)", "",
     f"CPU: {cpu}; build: {open(out + '/build.txt').read().strip()}; medians over the repeats of one run; all numbers from `make bench`.", "",
     "| Gaussians | threads | project | bin+sort | blend fwd | loss | blend bwd | project bwd | Adam | project bwd + Adam, fused | **iteration** | densification step | lane evals/iter | evals/s (fwd) | peak RSS MB |",
     "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
na = lambda r, k: f"{r[k]:.1f}" if k in r else "-"   # binaries older than the fused step lack these
for r in rows:
    L.append(f"| {r['n_gaussians']} | {r['threads']} | {r['ms_project']:.1f} | {r['ms_bin_sort']:.1f} | {r['ms_blend_fwd']:.1f} | "
             f"{r['ms_loss']:.1f} | {r['ms_blend_bwd']:.1f} | {r['ms_project_bwd']:.1f} | {r['ms_adam']:.1f} | {na(r, 'ms_project_bwd_adam')} | **{r['ms_iter']:.1f}** | "
             f"{na(r, 'ms_iter_unfused')} | {r['pixel_evals_per_iter']/1e6:.1f} M | {r['gauss_pixel_evals_per_s']/1e9:.2f} G | {r['peak_rss_mb']:.0f} |")
L += ["", "iteration = project + bin + blend fwd + loss + blend bwd + the fused project bwd + Adam (train's plain step); "
      "densification step = the same with project bwd and Adam apart (train fuses them except at densification and opacity-reset "
      "steps and with other gradient terms; a binary from before the fused step reports its separate stages)."]
by = {(r['n_gaussians'], r['threads']): r for r in rows}
L += ["", "Speed-up from 1 to 2 threads (iteration): " + ", ".join(
    f"{n}: {by[(n,1)]['ms_iter']/by[(n,2)]['ms_iter']:.2f}x" for n in sorted({r['n_gaussians'] for r in rows}) if (n,1) in by and (n,2) in by)]
open(f"{out}/table.md", "w").write("\n".join(L) + "\n")
print("\n".join(L))
PY
