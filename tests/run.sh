#!/usr/bin/env bash
# The test suite (make test). Unit and CLI tests; tests that need ../shared say so and
# skip when it is absent. Ends with one "N passed, M failed" line.
#   tests/run.sh [PATTERN]   every section, or those whose title matches PATTERN (see the end)
set -u
DATA=${DATA:-../shared/data}
THREADS=${THREADS:-2}
B=${BUILD:-build}; BIN=${BIN:-bin}   # test-asan runs the same suite on build-asan, bin-asan
T=$(mktemp -d /tmp/tasgs-test.XXXXXX)
trap 'rm -rf "$T"' EXIT
pass=0 fail=0 skip=0
ok()   { echo "ok   $*"; pass=$((pass + 1)); }
bad()  { echo "FAIL $*"; fail=$((fail + 1)); }
skip() { echo "skip $*"; skip=$((skip + 1)); }
json_num() { grep -o "\"$2\": [0-9]*" "$1" | grep -o '[0-9]*$' || echo 0; }   # json_num FILE KEY: an integer field
# kill9_midrun FILE CMD...: runs CMD in the background and kills it with SIGKILL at a random
# moment after FILE (its first save) appears; a fast machine may finish CMD first, so then
# again (3 tries, the later ones without the random wait). Succeeds when the kill landed.
kill9_midrun() {
    local f=$1 try i kp rc; shift
    for try in 1 2 3; do
        rm -f "$f" "$f".* "$(dirname "$f")"/*.tmp.*
        "$@" > /dev/null 2>&1 &
        kp=$!
        for i in $(seq 1 6000); do [ -f "$f" ] && break; sleep 0.01; done
        [ $try = 1 ] && sleep 0.$((RANDOM % 3 + 1))
        kill -9 $kp 2> /dev/null; wait $kp 2> /dev/null; rc=$?
        rm -f "$(dirname "$f")"/*.tmp.*   # a write cut short leaves only its temporary file
        [ $rc = 137 ] && return 0
        echo "     (try $try: the run finished before the kill)"
    done
    return 1
}
run()  { local name=$1; shift; if "$@" > "$T/out.txt" 2>&1; then ok "$name"; else bad "$name"; sed 's/^/     /' "$T/out.txt" | tail -20; fi; }
PY=/usr/bin/python3
# section "TITLE": prints the previous section's wall time, then the title
sec_t0=$(date +%s.%N) sec_name=
section() {
    local now; now=$(date +%s.%N)
    [ -n "$sec_name" ] && awk -v a="$now" -v b="$sec_t0" -v n="$sec_name" 'BEGIN { printf "   (%.1f s: %s)\n", a - b, n }'
    sec_t0=$now sec_name=$1
    echo "== $1"
}
# expect_fail NAME MENTION OUT CMD...: CMD must exit non-zero, name MENTION on stderr and leave OUT absent
expect_fail() {  # name file-to-mention output-that-must-not-exist cmd...
    local name=$1 mention=$2 out=$3; shift 3
    rm -f "$out"
    "$@" > "$T/o.txt" 2> "$T/e.txt"; local rc=$?
    if [ $rc -ne 0 ] && grep -qF -- "$mention" "$T/e.txt" && [ ! -e "$out" ]; then ok "$name: exit $rc, '$(head -c 120 "$T/e.txt" | tr '\n' ' ')'"
    else bad "$name (rc $rc, stderr: $(cat "$T/e.txt"))"; fi
}
# hm NAME: a copy of the synthetic COLMAP scene in $T/h/NAME to damage
hm() { rm -rf "$T/h/$1"; mkdir -p "$T/h/$1/sparse/0"; cp -r "$T/synth/images" "$T/h/$1/"; cp "$T"/synth/sparse/0/*.txt "$T/h/$1/sparse/0/"; }
first_data() { awk -v f="$2" '!done && !/^#/ && NF { $2 = f; done = 1 } 1' "$1" > "$1.new" && mv "$1.new" "$1"; }
keep_images() { awk -v n="$2" '/^#/ { print; next } { k++ } k <= 2 * n' "$1" > "$1.new" && mv "$1.new" "$1"; }
# half SRC DST: the first half of SRC; flip SRC DST: SRC with its middle byte changed
half() { local n; n=$(stat -c %s "$1"); head -c $((n / 2)) "$1" > "$2"; }
flip() { cp "$1" "$2"; printf '\x5a' | dd of="$2" bs=1 seek=$(( $(stat -c %s "$1") / 2 )) conv=notrunc 2> /dev/null; }

SEC_TITLES[0]="code structure: lib/ in layers, no upward include"
sec_0() {
section "code structure: lib/ in layers, no upward include"
run "tests/layers.sh: every include of lib/ names its own layer or a lower one" bash tests/layers.sh; sed 's/^/     /' "$T/out.txt"
rm -rf "$T/lt" && cp -r lib "$T/lt" && sed -i '0,/#include "gauss.h"/s//#include "gauss.h"\n#include "gnn.h"/' "$T/lt/io/gauss.c" && \
    printf '#include "cli.h"\n' >> "$T/lt/core/core.c"
if ! bash tests/layers.sh "$T/lt" > "$T/lt.txt" 2>&1 && grep -q 'io/gauss.c (io) includes "gnn.h" of a higher layer (priors)' "$T/lt.txt" &&
   grep -q 'includes "cli.h", which is in no layer' "$T/lt.txt"; then
    ok "tests/layers.sh fails on an upward include (io -> priors) and on one outside lib/ (cmd/cli.h)"
else bad "tests/layers.sh negative control: $(cat "$T/lt.txt")"; fi

}
SEC_TITLES[1]="gradient checks (double precision, central differences)"
sec_1() {
section "gradient checks (double precision, central differences)"
run "gradcheck" $B/tests/gradcheck; sed 's/^/     /' "$T/out.txt"

}
SEC_TITLES[2]="PyTorch reference rasterizer"
sec_2() {
section "PyTorch reference rasterizer"
if $PY -c "import torch" 2>/dev/null; then
    run "torch reference: image and all parameter gradients" $PY tests/torch_ref.py $B/tests/raster_dump
    sed 's/^/     /' "$T/out.txt"
else skip "torch reference (python3-torch missing)"; fi

}
SEC_TITLES[3]="GNN (GATv2 + head): backward vs central differences, C vs PyTorch"
sec_3() {
section "GNN (GATv2 + head): backward vs central differences, C vs PyTorch"
run "gnncheck (double precision, every input, every parameter block)" $B/tests/gnncheck; sed 's/^/     /' "$T/out.txt"
if $PY -c "import torch" 2>/dev/null; then
    mkdir -p "$T/gnn"
    run "GNN C (float) == PyTorch (float64) on random graphs of 50-200 nodes" $PY tests/gnn_ref.py $B/tests/gnn_dump "$T/gnn"; sed 's/^/     /' "$T/out.txt"
else skip "GNN vs torch (python3-torch missing)"; fi

}
SEC_TITLES[4]="LPIPS (C) against PyTorch: random backbone (seed 0), the real LPIPS v0.1 linear layers"
sec_4() {
section "LPIPS (C) against PyTorch: random backbone (seed 0), the real LPIPS v0.1 linear layers"
LIN=${MODELS:-../shared/models}/lpips/v0.1
if $PY -c "import torch, torchvision" 2>/dev/null && [ -f "$LIN/alex.pth" ]; then
    mkdir -p "$T/lp"
    run "LPIPS alex + vgg, C == torch within 1e-4" $PY tests/lpips_ref.py $B/tests/lpips_dump "$LIN" "$T/lp"; sed 's/^/     /' "$T/out.txt"
else skip "LPIPS vs torch (needs python3-torchvision and ../shared/models/lpips)"; fi

}
SEC_TITLES[5]="library unit tests"
sec_5() {
section "library unit tests"
$B/tests/unit split > "$T/split_c.txt" && $PY tests/split_ref.py > "$T/split_py.txt"
if cmp -s "$T/split_c.txt" "$T/split_py.txt"; then ok "split: 8 LLFF sizes x 3/6/9 views match numpy's round-half-to-even"; else bad "split differs from numpy"; diff "$T/split_c.txt" "$T/split_py.txt" | head; fi
grep -q "^34 9: 1 5 9 12 17 21 25 28 33 |" "$T/split_c.txt" && ok "split: flower (34 images) at 9 views: linspace hits 14.5, rounded to 14 (image 17, not 18)" || bad "split: flower 9-view ties"
for t in files ply; do
    mkdir -p "$T/$t"
    if $B/tests/unit $t "$T/$t" > "$T/u.txt" 2>&1; then ok "unit $t"; else bad "unit $t"; fi; sed 's/^/     /' "$T/u.txt"
done
mkdir -p "$T/cm"
real=""; [ -d "$DATA/colmap/beer/sparse/0" ] && real="$DATA/colmap/beer/sparse/0" || skip "colmap round trip of the real 'beer' model (needs ../shared)"
if $B/tests/unit colmap "$T/cm" $real > "$T/u.txt" 2>&1; then ok "unit colmap"; else bad "unit colmap"; fi; sed 's/^/     /' "$T/u.txt"

}
SEC_TITLES[6]="parser regression inputs: the fuzzers' seeds and every crash they found (tests/fuzz/)"
sec_6() {
section "parser regression inputs: the fuzzers' seeds and every crash they found (tests/fuzz/)"
for t in colmap_bin colmap_txt npy ply scene ckpt; do
    ins="tests/fuzz/corpus/$t"; [ -n "$(ls tests/fuzz/crashes/$t 2>/dev/null)" ] && ins="$ins tests/fuzz/crashes/$t"
    run "fuzz replay $t: $(ls $ins | grep -vc :) inputs, no crash, no invariant broken" $B/tests/fuzz_$t $ins
done

}
SEC_TITLES[7]="flow init (two textured planes with known depth, 3 cameras) and train presets"
sec_7() {
section "flow init (two textured planes with known depth, 3 cameras) and train presets"
run "flowcheck" $B/tests/flowcheck; sed 's/^/     /' "$T/out.txt"
run "unit presets" $B/tests/unit presets; sed 's/^/     /' "$T/out.txt"
run "unit loss: the banded SSIM blur" $B/tests/unit loss; sed 's/^/     /' "$T/out.txt"
run "unit metrics: 8-bit quantization and PSNR" $B/tests/unit metrics; sed 's/^/     /' "$T/out.txt"

}
SEC_TITLES[8]="topology: Gaussian graph and repair cycle (synthetic scenes with known answers)"
sec_8() {
section "topology: Gaussian graph and repair cycle (synthetic scenes with known answers)"
run "topocheck" $B/tests/topocheck; sed 's/^/     /' "$T/out.txt"

}
SEC_TITLES[9]="synthetic scene end to end (synth-scene -> colmap-import -> train -> eval-metrics -> export-ply)"
sec_9() {
section "synthetic scene end to end (synth-scene -> colmap-import -> train -> eval-metrics -> export-ply)"
$BIN/synth-scene --out "$T/synth" --views 16 --width 96 --height 72 --gaussians 3000 > /dev/null
run "colmap-import --colmap --init sparse" $BIN/colmap-import --colmap "$T/synth" --init sparse --views 0 --out "$T/s.scene"
run "train 600 iterations" $BIN/train --scene "$T/s.scene" --out "$T/a.ckpt" --iters 600 --threads "$THREADS" --seed 3 --densify-from 100 --quiet
run "eval-metrics with EXR" $BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/a.ckpt" --renders "$T/r" --exr --out "$T/m.json"
psnr=$($PY -c "import json;print(json.load(open('$T/m.json'))['psnr'])" 2>/dev/null || echo 0)
$PY -c "import sys; sys.exit(0 if $psnr > 17 else 1)" && ok "synthetic test views reach $psnr dB after 600 iterations (> 17; the sparse init alone scores ~15)" || bad "synthetic PSNR $psnr <= 17"
ls "$T"/r/*.png > /dev/null 2>&1 && ok "8-bit PNG renders written" || bad "no PNG renders"
grep -q '"lpips": null, "lpips_note": "no LPIPS weights' "$T/m.json" && ok "no LPIPS weights: \"lpips\": null with the reason" || bad "lpips without weights: $(head -c 300 "$T/m.json")"
if [ -f "$T/lp/alex.lpips" ]; then
    $BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/a.ckpt" --lpips alex --lpips-weights "$T/lp/alex.lpips" --out "$T/ml.json" > /dev/null 2>&1
    grep -q '"lpips": 0\.[0-9]*, "lpips_net": "alex"' "$T/ml.json" && ok "eval-metrics --lpips alex scores every view" || bad "eval-metrics --lpips: $(head -c 300 "$T/ml.json")"
    head -c 1000 "$T/lp/alex.lpips" > "$T/trunc.lpips"
fi
$PY - "$T" <<'PY' && ok "EXR has channels A B G R Z with finite values" || bad "EXR channels"
import sys, glob, struct
f = sorted(glob.glob(sys.argv[1] + "/r/*.exr"))[0]
d = open(f, "rb").read()
assert d[:4] == b"\x76\x2f\x31\x01"
i = d.index(b"channels\x00chlist\x00") + len(b"channels\x00chlist\x00") + 4
names = []
while d[i] != 0:
    j = d.index(b"\x00", i); names.append(d[i:j].decode()); i = j + 1 + 16
assert names == ["A", "B", "G", "R", "Z"], names
PY
# make bench-ab's script: a binary against itself on the synthetic model, 2 rounds of one repeat
if bash pipelines/bench_ab.sh $B/tests/bench $B/tests/bench "$T/s.scene" "$T/a.ckpt" 1 0 2 1 > "$T/ab.txt" 2>&1 &&
   [ "$(grep -cE '^\| [a-z_]+ \| [0-9.]+ \| [0-9.]+ \| [0-9]+\.[0-9]{3} \| [0-9.]+-[0-9.]+ \|$' "$T/ab.txt")" = 7 ]; then
    ok "bench_ab.sh: seven stage rows of paired ratios"
else bad "bench_ab.sh"; sed 's/^/     /' "$T/ab.txt" | head; fi
bash pipelines/bench_ab.sh $B/tests/bench $B/tests/bench "$T/none.scene" "$T/a.ckpt" > "$T/ab.txt" 2>&1
[ $? -ne 0 ] && grep -q "none.scene: no such file" "$T/ab.txt" && ok "bench_ab.sh: a missing scene is named, exit non-zero" || bad "bench_ab.sh missing scene: $(head -c 200 "$T/ab.txt")"
# make bench-ir's script: a binary against itself counts the same instructions in every stage
if ldd $B/tests/bench 2> /dev/null | grep -qE 'lib(a|t|ub)san'; then
    bash pipelines/bench_ir.sh $B/tests/bench $B/tests/bench "$T/s.scene" "$T/a.ckpt" 0 > "$T/ir.txt" 2>&1
    [ $? -ne 0 ] && grep -q "built with a sanitizer" "$T/ir.txt" && ok "bench_ir.sh: a sanitizer build is refused, named (valgrind cannot run it)" || bad "bench_ir.sh on a sanitizer build: $(head -c 200 "$T/ir.txt")"
elif command -v valgrind > /dev/null; then
    if bash pipelines/bench_ir.sh $B/tests/bench $B/tests/bench "$T/s.scene" "$T/a.ckpt" 0 > "$T/ir.txt" 2>&1 &&
       [ "$(grep -cE '^\| [a-z_0-9 ()]+ \| [1-9][0-9,]* \| [1-9][0-9,]* \| 1\.0000 \|$' "$T/ir.txt")" = 8 ]; then
        ok "bench_ir.sh: eight stage rows, each B/A 1.0000 for a binary against itself"
    else bad "bench_ir.sh"; sed 's/^/     /' "$T/ir.txt" | head -14; fi
else skip "bench_ir.sh: no valgrind"; fi
bash pipelines/bench_ir.sh $B/tests/bench $B/tests/bench "$T/s.scene" "$T/none.ckpt" > "$T/ir.txt" 2>&1
[ $? -ne 0 ] && grep -q "none.ckpt: no such file" "$T/ir.txt" && ok "bench_ir.sh: a missing checkpoint is named, exit non-zero" || bad "bench_ir.sh missing checkpoint: $(head -c 200 "$T/ir.txt")"

run "colmap-import --init flow, train --preset nexusgs --lambda-opacity 0.1 (runs)" bash -c \
    "$BIN/colmap-import --colmap '$T/synth' --init flow --views 4 --out '$T/f.scene' && $BIN/train --scene '$T/f.scene' --out '$T/f.ckpt' --preset nexusgs --iters 120 --lambda-opacity 0.1 --threads $THREADS --quiet"
# the flow init's multi-view consistency and thinning, scored against the sparse scene's points
for thin in voxel confidence; do
    if $BIN/colmap-import --colmap "$T/synth" --init flow --views 4 --flow-consist 1 --flow-thin $thin --init-points 1000 \
         --depth-ref "$T/s.scene" --out "$T/fc.scene" > "$T/fc.json" 2> "$T/e.txt" &&
       $PY - "$T/fc.json" $thin <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); f = d["flow"]; r = f["ref"]
assert 0 < f["consist_points"] < f["consist_kept"] < f["consist_checked"] == f["with_depth"], d
assert d["points"] == 1000 < f["consist_points"], d
assert r["samples"] > 1000 and 0 < r["covered"] <= r["samples"] and r["median_rel_err"] >= 0, r
assert (f["voxel"] > 0) == (sys.argv[2] == "voxel"), f
PY
    then ok "colmap-import --flow-consist 1 --flow-thin $thin: $(grep -o 'agree with.*points;' "$T/e.txt") $(grep -o 'reference depths:[^,]*, [^,]*' "$T/e.txt")"
    else bad "colmap-import --flow-consist 1 --flow-thin $thin: $(cat "$T/fc.json" "$T/e.txt")"; fi
done
# the other dense flows of --init flow: each gives depths that pass the epipolar filter
for m in deepflow tvl1 rlof; do
    if $BIN/colmap-import --colmap "$T/synth" --init flow --views 4 --flow-method $m --out "$T/fm.scene" > "$T/fm.json" 2> "$T/e.txt" &&
       [ "$(json_num "$T/fm.json" points)" -gt 1000 ] && grep -q "flow method $m" "$T/fm.scene"; then
        ok "colmap-import --flow-method $m: $(grep -o '[0-9]* of [0-9]* training-view pixels have a depth' "$T/e.txt")"
    else bad "colmap-import --flow-method $m: $(cat "$T/fm.json" "$T/e.txt")"; fi
done
# the plane sweep on this ring's wide baselines (training cameras 90 degrees apart, and a
# pair 135 degrees apart that no plane of the range fits: no depth from it): the import
# goes through, with the depths the 7x7 NCC finds on the nearer pairs
if $BIN/colmap-import --colmap "$T/synth" --init flow --views 4 --flow-method sweep --out "$T/fm.scene" > "$T/fm.json" 2> "$T/e.txt" &&
   [ "$(json_num "$T/fm.json" points)" -gt 200 ] && grep -q "flow method sweep (NCC >= 0.50)" "$T/fm.scene"; then
    ok "colmap-import --flow-method sweep, wide baselines: $(grep -o '[0-9]* of [0-9]* training-view pixels have a depth' "$T/e.txt")"
else bad "colmap-import --flow-method sweep, wide baselines: $(cat "$T/fm.json" "$T/e.txt")"; fi
# --flow-fill 1: every training pixel without a match gets a filled depth, thinned at the
# matched points' rate: with --init-points at half the matched count, about half of each
$BIN/colmap-import --colmap "$T/synth" --init flow --views 4 --out "$T/ff0.scene" > "$T/ff0.json" 2> /dev/null
fk=$($PY -c "import json;print(json.load(open('$T/ff0.json'))['flow']['with_depth'] // 2)" 2>/dev/null || echo 0)
if $BIN/colmap-import --colmap "$T/synth" --init flow --views 4 --init-points "$fk" --flow-fill 1 --out "$T/ff.scene" > "$T/ff.json" 2> "$T/e.txt" &&
   $PY - "$T/ff.json" "$fk" <<'PY' && grep -q "holes filled" "$T/ff.scene"
import json, sys
d = json.load(open(sys.argv[1])); f = d["flow"]; k = int(sys.argv[2])
assert f["filled"] > 0 and f["with_depth"] + f["filled"] == f["pixels"], f
want = round(k * (f["with_depth"] + f["filled"]) / f["with_depth"])
assert d["points"] == want, (d["points"], want)
PY
then ok "colmap-import --flow-fill 1: $(json_num "$T/ff.json" filled) holes filled, $(json_num "$T/ff.json" points) points kept for --init-points $fk"
else bad "colmap-import --flow-fill 1: $(cat "$T/ff.json" "$T/e.txt")"; fi

# make's resume path: the command line that made a checkpoint, plus --resume, continues it
# (a --preset given on resume must give the stored options; another preset is refused)
pcmd=($BIN/train --scene "$T/f.scene" --out "$T/fr.ckpt" --preset nexusgs --iters 120 --lambda-opacity 0.1 --threads $THREADS --quiet)
"${pcmd[@]}" --iters 60 --densify-until 120 --lr-pos-steps 120 > /dev/null 2>&1
"${pcmd[@]}" --resume "$T/fr.ckpt" > /dev/null 2> "$T/fr.err"
cmp -s "$T/f.ckpt" "$T/fr.ckpt" && ok "--preset nexusgs: stop at 60 + the same command with --resume == 120 straight (bit-identical)" || \
    { bad "--preset nexusgs resume differs or failed"; tail -3 "$T/fr.err"; }
if $BIN/train --scene "$T/f.scene" --out "$T/fx.ckpt" --resume "$T/fr.ckpt" --preset 3dgs --iters 200 --quiet > /dev/null 2> "$T/fx.err"; then
    bad "--resume with another preset was accepted"
else grep -q "does not give the options" "$T/fx.err" && [ ! -e "$T/fx.ckpt" ] && ok "--resume with another preset is refused, naming the option ($(grep -o '([a-z_]* differs)' "$T/fx.err"))" || bad "wrong refusal: $(cat "$T/fx.err")"; fi

}
SEC_TITLES[10]="determinism, resume, checkpoint <-> PLY"
sec_10() {
section "determinism, resume, checkpoint <-> PLY"
$BIN/train --scene "$T/s.scene" --out "$T/b.ckpt" --iters 600 --threads "$THREADS" --seed 3 --densify-from 100 --quiet > /dev/null
cmp -s "$T/a.ckpt" "$T/b.ckpt" && ok "same seed + threads: bit-identical checkpoint" || bad "two identical runs differ"
# every stage sums in an order of its own (the backward's per-entry records, summed per
# Gaussian in tile order): the thread count does not change a bit either
for th in 1 3; do
    $BIN/train --scene "$T/s.scene" --out "$T/b$th.ckpt" --iters 600 --threads $th --seed 3 --densify-from 100 --quiet > /dev/null
done
cmp -s "$T/a.ckpt" "$T/b1.ckpt" && cmp -s "$T/a.ckpt" "$T/b3.ckpt" && ok "same seed, 1, $THREADS and 3 threads: bit-identical checkpoints" || bad "the thread count changes the checkpoint"
TASGS_NOFUSE=1 $BIN/train --scene "$T/s.scene" --out "$T/nf.ckpt" --iters 600 --threads "$THREADS" --seed 3 --densify-from 100 --quiet > /dev/null
cmp -s "$T/a.ckpt" "$T/nf.ckpt" && ok "Adam fused into the backward == render backward + adam_step (TASGS_NOFUSE): bit-identical checkpoint" || bad "the fused Adam step differs from the separate one"
# with the opacity entropy the fused sink adds its gradient per row, as train adds it before adam_step
ENT=(--scene "$T/s.scene" --iters 300 --threads "$THREADS" --seed 3 --densify-from 100 --lambda-opacity 0.05 --quiet)
$BIN/train "${ENT[@]}" --out "$T/ent0.ckpt" > "$T/ent0.json"
TASGS_NOFUSE=1 $BIN/train "${ENT[@]}" --out "$T/ent1.ckpt" > "$T/ent1.json"
fs=$(grep -o '"adam_fused_steps": [0-9]*' "$T/ent0.json" | grep -o '[0-9]*$'); fn=$(grep -o '"adam_fused_steps": [0-9]*' "$T/ent1.json" | grep -o '[0-9]*$')
cmp -s "$T/ent0.ckpt" "$T/ent1.ckpt" && [ "${fs:-0}" -gt 200 ] && [ "${fn:-1}" -eq 0 ] && ok "opacity entropy: the fused step ($fs of 300 fused) == the separate one: bit-identical checkpoint" || bad "opacity entropy: fused ($fs steps) and separate ($fn) differ"
$BIN/train --scene "$T/s.scene" --out "$T/c.ckpt" --iters 250 --threads "$THREADS" --seed 3 --densify-from 100 --quiet > /dev/null
$BIN/train --scene "$T/s.scene" --out "$T/c.ckpt" --resume "$T/c.ckpt" --iters 600 --threads "$THREADS" --quiet > /dev/null
cmp -s "$T/a.ckpt" "$T/c.ckpt" && ok "stop at 250 + --resume to 600 == 600 straight (bit-identical)" || bad "resume differs from an uninterrupted run"
# the prior-free regularizers: --dropout's mask is a hash of (seed, iteration, index), so
# the thread count and a resume change nothing; --opacity-decay acts after each step
DR=(--seed 3 --densify-from 100 --dropout 0.2 --dropout-steps 300 --opacity-decay 0.995 --quiet)
for th in 1 3; do $BIN/train --scene "$T/s.scene" --out "$T/dr$th.ckpt" --iters 400 --threads $th "${DR[@]}" > /dev/null; done
$BIN/train --scene "$T/s.scene" --out "$T/drh.ckpt" --iters 200 --threads "$THREADS" "${DR[@]}" > /dev/null
$BIN/train --scene "$T/s.scene" --out "$T/drh.ckpt" --resume "$T/drh.ckpt" --iters 400 --threads "$THREADS" --quiet > /dev/null
$BIN/train --scene "$T/s.scene" --out "$T/dr0.ckpt" --iters 400 --threads "$THREADS" --seed 3 --densify-from 100 --quiet > /dev/null
pd=$($BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/dr1.ckpt" --repeat 1 2> /dev/null | grep -o '"psnr": [0-9.]*' | head -1 | cut -d' ' -f2)
cmp -s "$T/dr1.ckpt" "$T/dr3.ckpt" && cmp -s "$T/dr1.ckpt" "$T/drh.ckpt" && ! cmp -s "$T/dr1.ckpt" "$T/dr0.ckpt" && awk -v a="$pd" 'BEGIN { exit !(a > 15) }' \
    && ok "--dropout 0.2 --opacity-decay 0.995: 1 and 3 threads and a resume at 200 give one checkpoint, not the plain run's (test PSNR $pd dB)" \
    || bad "--dropout/--opacity-decay: thread count or resume changes the checkpoint, or PSNR $pd"
# --decay-visible 1: one step of decay 0.5 leaves the Gaussians that the step's view does not
# project as they were (no gradient, so Adam moves them by 0), where the plain decay halves
# every opacity; and with dropout, 1 and 3 threads and a resume give one checkpoint
$BIN/train --scene "$T/s.scene" --out "$T/dv0.ckpt" --iters 0 --quiet > /dev/null
for v in 0 1; do $BIN/train --scene "$T/s.scene" --out "$T/dvs$v.ckpt" --iters 1 --seed 3 --opacity-decay 0.5 --decay-visible $v --quiet > /dev/null; done
for c in dv0 dvs0 dvs1; do $BIN/export-ply "$T/$c.ckpt" "$T/$c.ply" > /dev/null; done
dvn=$($PY - "$T/dv0.ply" "$T/dvs0.ply" "$T/dvs1.ply" <<'EOF'
import sys
import numpy as np
def opac(p):
    d = open(p, 'rb').read(); e = d.index(b'end_header\n') + 11
    props = [l.split()[2] for l in d[:e].decode().split('\n') if l.startswith('property float')]
    return np.frombuffer(d[e:], dtype=np.dtype([(q, '<f4') for q in props]))['opacity']
o0, oa, ov = (opac(p) for p in sys.argv[1:4])
print(len(o0), int((oa == o0).sum()), int((ov == o0).sum()))
EOF
)
read -r dvt dva dvv <<< "${dvn:-0 -1 -1}"
DV=(--seed 3 --densify-from 100 --dropout 0.2 --dropout-steps 300 --opacity-decay 0.995 --decay-visible 1 --quiet)
for th in 1 3; do $BIN/train --scene "$T/s.scene" --out "$T/dv$th.ckpt" --iters 400 --threads $th "${DV[@]}" > /dev/null; done
$BIN/train --scene "$T/s.scene" --out "$T/dvh.ckpt" --iters 200 --threads "$THREADS" "${DV[@]}" > /dev/null
$BIN/train --scene "$T/s.scene" --out "$T/dvh.ckpt" --resume "$T/dvh.ckpt" --iters 400 --threads "$THREADS" --quiet > /dev/null
[ "$dva" -eq 0 ] && [ "$dvv" -gt 0 ] && [ "$dvv" -lt "$dvt" ] && cmp -s "$T/dv1.ckpt" "$T/dv3.ckpt" && cmp -s "$T/dv1.ckpt" "$T/dvh.ckpt" && ! cmp -s "$T/dv1.ckpt" "$T/dr1.ckpt" \
    && ok "--decay-visible 1: $dvv of $dvt Gaussians outside the step's view keep their opacity (plain decay: $dva); 1 and 3 threads and a resume give one checkpoint" \
    || bad "--decay-visible: unchanged $dvv of $dvt (plain decay $dva), or thread count/resume changes the checkpoint"
# --decay-until 200: the decay acts in iterations 1-199 only, so the run's Gaussians are those
# of a decaying run stopped at 199 and resumed to 400 without the decay (the PLYs compared:
# the checkpoints' option texts differ), and not those of the run that decays throughout
$BIN/train --scene "$T/s.scene" --out "$T/du.ckpt" --iters 400 --threads "$THREADS" "${DR[@]}" --decay-until 200 > /dev/null
$BIN/train --scene "$T/s.scene" --out "$T/duh.ckpt" --iters 199 --threads "$THREADS" "${DR[@]}" > /dev/null
$BIN/train --scene "$T/s.scene" --out "$T/duh.ckpt" --resume "$T/duh.ckpt" --iters 400 --threads "$THREADS" --opacity-decay 1 --quiet > /dev/null
for c in du duh dr1; do $BIN/export-ply "$T/$c.ckpt" "$T/$c.ply" > /dev/null; done
cmp -s "$T/du.ply" "$T/duh.ply" && ! cmp -s "$T/du.ply" "$T/dr1.ply" \
    && ok "--decay-until 200: the decay stops after iteration 199 (== a decaying run to 199 resumed without it; != decay throughout)" \
    || bad "--decay-until: the run is not a decaying run to 199 resumed without the decay, or equals the run that decays throughout"
# --coarse-until: the first 300 iterations fit the training views at half size (box-filtered
# targets, cam_scaled); 1 and 3 threads and a resume inside the coarse iterations give one
# checkpoint, not the plain run's, and the test views still reach the plain run's bound
CZ=(--seed 3 --densify-from 100 --coarse-until 300 --quiet)
for th in 1 3; do $BIN/train --scene "$T/s.scene" --out "$T/cz$th.ckpt" --iters 600 --threads $th "${CZ[@]}" > "$T/cz$th.json"; done
$BIN/train --scene "$T/s.scene" --out "$T/czh.ckpt" --iters 200 --threads "$THREADS" "${CZ[@]}" > /dev/null
$BIN/train --scene "$T/s.scene" --out "$T/czh.ckpt" --resume "$T/czh.ckpt" --iters 600 --threads "$THREADS" --quiet > /dev/null
pc=$($BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/cz1.ckpt" 2> /dev/null | grep -o '"psnr": [0-9.]*' | head -1 | cut -d' ' -f2)
cmp -s "$T/cz1.ckpt" "$T/cz3.ckpt" && cmp -s "$T/cz1.ckpt" "$T/czh.ckpt" && ! cmp -s "$T/cz1.ckpt" "$T/a.ckpt" && awk -v a="${pc:-0}" 'BEGIN { exit !(a > 17) }' \
    && grep -q '"coarse_until": 300, "coarse_factor": 2' "$T/cz1.json" && grep -q '"coarse": {"until": 300, "factor": 2, "steps": 299,' "$T/cz1.json" \
    && ok "--coarse-until 300: 1 and 3 threads and a resume at 200 give one checkpoint, not the plain run's; test PSNR $pc dB (> 17)" \
    || bad "--coarse-until: thread count or resume changes the checkpoint, the schedule is not reported, or PSNR $pc <= 17"
$BIN/train --scene "$T/s.scene" --out "$T/czd.ckpt" --iters 10 --coarse-until 5 --lambda-depth 0.1 --quiet > "$T/czd.txt" 2>&1
[ $? -ne 0 ] && grep -q "coarse-until: not with --lambda-depth" "$T/czd.txt" && [ ! -f "$T/czd.ckpt" ] \
    && ok "--coarse-until with --lambda-depth is refused, named (its targets are full-size maps)" || bad "--coarse-until --lambda-depth: $(head -c 200 "$T/czd.txt")"
# --lambda-depth: the targets come from the scene's points (rebuilt on resume), the loss adds
# no random draw: 1 and 3 threads and a resume give one checkpoint, not the plain run's
DZ=(--seed 3 --densify-from 100 --lambda-depth 0.5 --quiet)
for th in 1 3; do $BIN/train --scene "$T/s.scene" --out "$T/dz$th.ckpt" --iters 400 --threads $th "${DZ[@]}" > "$T/dz$th.json"; done
$BIN/train --scene "$T/s.scene" --out "$T/dzh.ckpt" --iters 200 --threads "$THREADS" "${DZ[@]}" > /dev/null
$BIN/train --scene "$T/s.scene" --out "$T/dzh.ckpt" --resume "$T/dzh.ckpt" --iters 400 --threads "$THREADS" --quiet > "$T/dzh.json"
pz=$($BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/dz1.ckpt" --repeat 1 2> /dev/null | grep -o '"psnr": [0-9.]*' | head -1 | cut -d' ' -f2)
cz=$(grep -o '"coverage": [0-9.]*' "$T/dz1.json" | cut -d' ' -f2)
cmp -s "$T/dz1.ckpt" "$T/dz3.ckpt" && cmp -s "$T/dz1.ckpt" "$T/dzh.ckpt" && ! cmp -s "$T/dz1.ckpt" "$T/dr0.ckpt" && grep -q '"steps": 200' "$T/dzh.json" \
    && awk -v a="$pz" -v c="$cz" 'BEGIN { exit !(a > 15 && c > 0.001) }' \
    && ok "--lambda-depth 0.5: 1 and 3 threads and a resume at 200 give one checkpoint, not the plain run's (test PSNR $pz dB, targets at $cz of the training pixels)" \
    || bad "--lambda-depth: thread count or resume changes the checkpoint, PSNR $pz, coverage $cz"
# --lambda-mv: each pixel's minimum over the other views is taken in one pass by rows, summed
# in row order: 1 and 3 threads and a resume give one checkpoint, not the plain run's
# option_runs TAG FLAGS...: 300 iterations with FLAGS at 1 and 3 threads (TAG1, TAG3), 150 with
# them resumed to 300 without (TAGh), and the plain run (TAG0); each run's JSON beside it
option_runs() {
    local tag=$1; shift
    for th in 1 3; do $BIN/train --scene "$T/s.scene" --out "$T/$tag$th.ckpt" --iters 300 --threads $th "$@" > "$T/$tag$th.json"; done
    $BIN/train --scene "$T/s.scene" --out "$T/${tag}h.ckpt" --iters 150 --threads "$THREADS" "$@" > /dev/null
    $BIN/train --scene "$T/s.scene" --out "$T/${tag}h.ckpt" --resume "$T/${tag}h.ckpt" --iters 300 --threads "$THREADS" --quiet > "$T/${tag}h.json"
    $BIN/train --scene "$T/s.scene" --out "$T/${tag}0.ckpt" --iters 300 --threads "$THREADS" --seed 3 --densify-from 100 --quiet > /dev/null
}
option_runs mz --seed 3 --densify-from 100 --lambda-mv 0.5 --quiet
pm=$($BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/mz1.ckpt" --repeat 1 2> /dev/null | grep -o '"psnr": [0-9.]*' | head -1 | cut -d' ' -f2)
cmp -s "$T/mz1.ckpt" "$T/mz3.ckpt" && cmp -s "$T/mz1.ckpt" "$T/mzh.ckpt" && ! cmp -s "$T/mz1.ckpt" "$T/mz0.ckpt" && grep -q '"mv": {[^}]*"steps": 150' "$T/mzh.json" \
    && awk -v a="$pm" 'BEGIN { exit !(a > 15) }' \
    && ok "--lambda-mv 0.5: 1 and 3 threads and a resume at 150 give one checkpoint, not the plain run's (test PSNR $pm dB; $(grep -o '"mv": {[^}]*}' "$T/mz1.json"))" \
    || bad "--lambda-mv: thread count or resume changes the checkpoint, PSNR $pm: $(grep -o '"mv": {[^}]*}' "$T/mzh.json")"
# --lambda-needle: one checkpoint at 1 and 3 threads and across a resume; at weight 10 fewer
# Gaussians end over the free ratio than with the regularizer at a weight that does nothing
NZ=(--seed 3 --densify-from 100 --needle-ratio 3 --quiet)
option_runs nz "${NZ[@]}" --lambda-needle 10
$BIN/train --scene "$T/s.scene" --out "$T/nz0.ckpt" --iters 300 --threads "$THREADS" "${NZ[@]}" --lambda-needle 1e-12 > "$T/nz0.json"
n10=$(grep -o '"paying_at_end": [0-9]*' "$T/nz1.json" | cut -d' ' -f2); n0=$(grep -o '"paying_at_end": [0-9]*' "$T/nz0.json" | cut -d' ' -f2)
cmp -s "$T/nz1.ckpt" "$T/nz3.ckpt" && cmp -s "$T/nz1.ckpt" "$T/nzh.ckpt" && ! cmp -s "$T/nz1.ckpt" "$T/nz0.ckpt" \
    && awk -v a="${n10:-x}" -v b="${n0:-0}" 'BEGIN { exit !(a + 0 == a && b > 10 && a < b / 2) }' \
    && ok "--lambda-needle 10: 1 and 3 threads and a resume at 150 give one checkpoint; $n10 Gaussians end over ratio 3 against $n0 without its pull" \
    || bad "--lambda-needle: thread count or resume changes the checkpoint, or needles $n10 (weight 10) against $n0 (no pull)"
# --lambda-ray: one checkpoint at 1 and 3 threads and across a resume; at weight 10 fewer
# Gaussians of the last step's view end over the free ratio than at a weight that does nothing
RZ=(--seed 3 --densify-from 100 --ray-ratio 1.3 --quiet)
option_runs rz "${RZ[@]}" --lambda-ray 10
$BIN/train --scene "$T/s.scene" --out "$T/rz0.ckpt" --iters 300 --threads "$THREADS" "${RZ[@]}" --lambda-ray 1e-12 > "$T/rz0.json"
r10=$(grep -o '"ray": {[^}]*"paying_at_end": [0-9]*' "$T/rz1.json" | grep -o '[0-9]*$'); r0=$(grep -o '"ray": {[^}]*"paying_at_end": [0-9]*' "$T/rz0.json" | grep -o '[0-9]*$')
cmp -s "$T/rz1.ckpt" "$T/rz3.ckpt" && cmp -s "$T/rz1.ckpt" "$T/rzh.ckpt" && ! cmp -s "$T/rz1.ckpt" "$T/rz0.ckpt" \
    && awk -v a="${r10:-x}" -v b="${r0:-0}" 'BEGIN { exit !(a + 0 == a && b > 10 && a < b / 2) }' \
    && ok "--lambda-ray 10: 1 and 3 threads and a resume at 150 give one checkpoint; $r10 Gaussians of the last view end over ratio 1.3 along its rays against $r0 without its pull" \
    || bad "--lambda-ray: thread count or resume changes the checkpoint, or $r10 over the ratio (weight 10) against $r0 (no pull)"
# --random-bg: one checkpoint at 1 and 3 threads and across a resume; the synthetic scene's
# sky is black, which a black background fits with no Gaussian, so the renders end less
# transparent with the background drawn per step
BZ=(--seed 3 --densify-from 100 --quiet)
option_runs bz "${BZ[@]}" --random-bg 1
$BIN/train --scene "$T/s.scene" --out "$T/bz0.ckpt" --iters 300 --threads "$THREADS" "${BZ[@]}" > "$T/bz0.json"
b1=$(grep -o '"transmittance_last100": [0-9.e-]*' "$T/bz1.json" | cut -d' ' -f2); b0=$(grep -o '"transmittance_last100": [0-9.e-]*' "$T/bz0.json" | cut -d' ' -f2)
cmp -s "$T/bz1.ckpt" "$T/bz3.ckpt" && cmp -s "$T/bz1.ckpt" "$T/bzh.ckpt" && ! cmp -s "$T/bz1.ckpt" "$T/bz0.ckpt" \
    && awk -v a="${b1:-x}" -v b="${b0:-0}" 'BEGIN { exit !(a + 0 == a && b > 0.05 && a < b / 2) }' \
    && ok "--random-bg 1: 1 and 3 threads and a resume at 150 give one checkpoint; the renders' mean transmittance ends at $b1 against $b0 on black" \
    || bad "--random-bg: thread count or resume changes the checkpoint, or transmittance $b1 (random) against $b0 (black)"
# --lambda-spread: one checkpoint at 1 and 3 threads and across a resume; at weight 3 the
# depths blended along the training renders' rays end less spread (the mean of A cv^2 over the
# last 100 steps) than with the regularizer at a weight that does nothing
SP=(--seed 3 --densify-from 100 --quiet)
option_runs sz "${SP[@]}" --lambda-spread 3
$BIN/train --scene "$T/s.scene" --out "$T/sz0.ckpt" --iters 300 --threads "$THREADS" "${SP[@]}" --lambda-spread 1e-12 > "$T/sz0.json"
s3=$(grep -o '"last100_mean": [0-9.e-]*' "$T/sz1.json" | cut -d' ' -f2); s0=$(grep -o '"last100_mean": [0-9.e-]*' "$T/sz0.json" | cut -d' ' -f2)
cmp -s "$T/sz1.ckpt" "$T/sz3.ckpt" && cmp -s "$T/sz1.ckpt" "$T/szh.ckpt" && ! cmp -s "$T/sz1.ckpt" "$T/sz0.ckpt" && grep -q '"spread": {[^}]*"steps": 150' "$T/szh.json" \
    && awk -v a="${s3:-x}" -v b="${s0:-0}" 'BEGIN { exit !(a + 0 == a && b > 0 && a < 0.7 * b) }' \
    && ok "--lambda-spread 3: 1 and 3 threads and a resume at 150 give one checkpoint; the rays' depth spread (mean A cv^2, last 100 steps) $s3 against $s0 without its pull" \
    || bad "--lambda-spread: thread count or resume changes the checkpoint, or the spread $s3 (weight 3) against $s0 (no pull)"
# --lambda-warp: the virtual camera's shift is a hash of (seed, iteration), the two backwards
# add in one order: 1 and 3 threads and a resume give one checkpoint, not the plain run's
option_runs wz --seed 3 --densify-from 100 --lambda-warp 1 --warp-disp 3 --quiet
pw=$($BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/wz1.ckpt" --repeat 1 2> /dev/null | grep -o '"psnr": [0-9.]*' | head -1 | cut -d' ' -f2)
cmp -s "$T/wz1.ckpt" "$T/wz3.ckpt" && cmp -s "$T/wz1.ckpt" "$T/wzh.ckpt" && ! cmp -s "$T/wz1.ckpt" "$T/wz0.ckpt" && grep -q '"warp": {[^}]*"steps": 150' "$T/wzh.json" \
    && awk -v a="$pw" 'BEGIN { exit !(a > 15) }' \
    && ok "--lambda-warp 1: 1 and 3 threads and a resume at 150 give one checkpoint, not the plain run's (test PSNR $pw dB; $(grep -o '"warp": {[^}]*}' "$T/wz1.json"))" \
    || bad "--lambda-warp: thread count or resume changes the checkpoint, PSNR $pw: $(grep -o '"warp": {[^}]*}' "$T/wzh.json")"
# --budget: the init thinned to the budget before the first step (600 sparse points to 300);
# densification held to the budget, and with --budget-free 0.2 each significance step pruning
# to 1200 for it to grow into; one checkpoint at 1 and 3 threads and across a resume that
# lands on a significance step (300)
$BIN/train --scene "$T/s.scene" --out "$T/bi.ckpt" --iters 1 --budget 300 --quiet > "$T/bi.json"
[ "$(json_num "$T/bi.json" n_gaussians)" = 300 ] && [ "$(json_num "$T/bi.json" budget_pruned)" = 300 ] \
    && ok "--budget 300: the 600-point init thinned to its 300 most significant before the first step" || bad "--budget init thinning: $(cat "$T/bi.json")"
BU=(--seed 3 --densify-from 100 --budget 1500 --budget-every 100 --budget-free 0.2 --quiet)
for th in 1 3; do $BIN/train --scene "$T/s.scene" --out "$T/bu$th.ckpt" --iters 600 --threads $th "${BU[@]}" > "$T/bu$th.json"; done
$BIN/train --scene "$T/s.scene" --out "$T/buh.ckpt" --iters 300 --threads "$THREADS" "${BU[@]}" > /dev/null
$BIN/train --scene "$T/s.scene" --out "$T/buh.ckpt" --resume "$T/buh.ckpt" --iters 600 --threads "$THREADS" --quiet > /dev/null
pb=$($BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/bu1.ckpt" --repeat 1 2> /dev/null | grep -o '"psnr": [0-9.]*' | head -1 | cut -d' ' -f2)
nb=$(grep -o '"n_gaussians": [0-9]*' "$T/bu1.json" | cut -d' ' -f2); pr=$(grep -o '"budget_pruned": [0-9]*' "$T/bu1.json" | cut -d' ' -f2)
cmp -s "$T/bu1.ckpt" "$T/bu3.ckpt" && cmp -s "$T/bu1.ckpt" "$T/buh.ckpt" && [ "${nb:-99999}" -le 1500 ] && [ "${pr:-0}" -gt 0 ] && awk -v a="$pb" 'BEGIN { exit !(a > 17) }' \
    && ok "--budget 1500 --budget-free 0.2: $nb Gaussians at 600 (the unbudgeted run grows to thousands), $pr pruned by significance, test PSNR $pb dB; 1 and 3 threads and a resume at a significance step give one checkpoint" \
    || bad "--budget: $nb Gaussians, $pr pruned, PSNR $pb, or the thread count / resume changes the checkpoint"
# a run that ends on an opacity-reset iteration saves its model before the reset (as the
# reference does), and a --resume applies it: the same as the straight run
RF=(--threads "$THREADS" --seed 3 --densify-from 100 --opacity-reset 300 --quiet)
$BIN/train --scene "$T/s.scene" --out "$T/r3.ckpt" --iters 300 "${RF[@]}" > /dev/null && \
$BIN/train --scene "$T/s.scene" --out "$T/r6.ckpt" --iters 600 "${RF[@]}" > /dev/null && \
$BIN/train --scene "$T/s.scene" --out "$T/r3b.ckpt" --resume "$T/r3.ckpt" --iters 600 --threads "$THREADS" --quiet > /dev/null
p3=$($BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/r3.ckpt" --repeat 1 --threads "$THREADS" 2>/dev/null | grep -o '"psnr": [0-9.]*' | head -1 | cut -d' ' -f2)
p0=$($BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/c.ckpt" --repeat 1 --threads "$THREADS" 2>/dev/null | grep -o '"psnr": [0-9.]*' | head -1 | cut -d' ' -f2)
cmp -s "$T/r6.ckpt" "$T/r3b.ckpt" && awk -v a="$p3" 'BEGIN { exit !(a > 15) }' && \
    ok "a run ending on its opacity reset (300) keeps its opacities (test PSNR $p3 dB; 600 iterations: $p0), and --resume to 600 == 600 straight (bit-identical)" || \
    bad "opacity reset at the last iteration: PSNR $p3, resume equal: $(cmp -s "$T/r6.ckpt" "$T/r3b.ckpt" && echo yes || echo no)"
$BIN/train --scene "$T/s.scene" --out "$T/d.ckpt" --iters 600 --threads "$THREADS" --seed 4 --densify-from 100 --quiet > /dev/null
cmp -s "$T/a.ckpt" "$T/d.ckpt" && bad "different seeds give identical checkpoints" || ok "a different seed gives a different checkpoint"
run "export-ply" $BIN/export-ply "$T/a.ckpt" "$T/a.ply"
run "export-ply --import" $BIN/export-ply --import "$T/a.ply" "$T/e.ckpt"
$BIN/export-ply "$T/e.ckpt" "$T/e.ply" > /dev/null
cmp -s "$T/a.ply" "$T/e.ply" && ok "checkpoint -> PLY -> checkpoint -> PLY is byte-exact" || bad "PLY round trip differs"
$BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/e.ckpt" --out "$T/m2.json" > /dev/null 2>&1
p2=$($PY -c "import json;print(json.load(open('$T/m2.json'))['psnr'])" 2>/dev/null || echo -1)
[ "$p2" = "$psnr" ] && ok "an imported PLY scores the same PSNR ($p2)" || bad "imported PLY scores $p2, original $psnr"

}
SEC_TITLES[11]="crash safety: kill -9 during --save-every, SIGTERM"
sec_11() {
section "crash safety: kill -9 during --save-every, SIGTERM"
rm -f "$T/t.ckpt"
if ! kill9_midrun "$T/k.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/k.ckpt" --iters 600 --threads "$THREADS" --seed 3 --densify-from 100 --save-every 25 --quiet; then
    bad "kill -9 during --save-every: the run finished before the kill in 3 tries"
elif $BIN/train --scene "$T/s.scene" --resume "$T/k.ckpt" --out "$T/k.ckpt" --iters 600 --threads "$THREADS" > "$T/k.json" 2> "$T/k.err"; then
    cmp -s "$T/a.ckpt" "$T/k.ckpt" && ok "kill -9 at a random moment, --resume from the last checkpoint == uninterrupted run (bit-identical; resumed $(grep -o 'from iteration [0-9]*' "$T/k.err" | head -1))" || bad "resume after kill -9 differs"
else bad "the checkpoint left by kill -9 does not resume: $(cat "$T/k.json")"; fi
for sig in TERM INT; do
    rm -f "$T/t.ckpt"
    $BIN/train --scene "$T/s.scene" --out "$T/t.ckpt" --iters 100000 --threads "$THREADS" --seed 3 --densify-from 100 --save-every 10 --quiet > "$T/t.json" 2>&1 &
    tp=$!
    for i in $(seq 1 300); do [ -f "$T/t.ckpt" ] && break; sleep 0.1; done   # the handlers are in place once it saves
    kill -$sig $tp; wait $tp; trc=$?
    grep -q '"interrupted": true' "$T/t.json" && [ $trc -eq 130 ] && $BIN/export-ply "$T/t.ckpt" "$T/t.ply" > /dev/null 2>&1 && \
        ok "SIG$sig: train saves a checkpoint that loads, reports \"interrupted\": true, exits 130 (at iteration $(grep -o '"iter": [0-9]*' "$T/t.json" | cut -d' ' -f2))" || bad "SIG$sig handling (rc $trc): $(cat "$T/t.json")"
done

$BIN/train --scene "$T/s.scene" --out "$T/sn.ckpt" --iters 600 --threads "$THREADS" --seed 3 --densify-from 100 --save-every 200 --snapshots "$T/snap" --quiet > /dev/null 2>&1
[ "$(cut -d, -f1 "$T/snap/times.csv" 2>/dev/null | tr '\n' ' ')" = "200 400 600 " ] && cmp -s "$T/snap/iter_000600.ckpt" "$T/a.ckpt" && cmp -s "$T/sn.ckpt" "$T/a.ckpt" && \
    ok "train --snapshots: a checkpoint and a times.csv line per --save-every, the run bit-identical to one without" || bad "train --snapshots: $(cat "$T/snap/times.csv" 2>&1)"

}
SEC_TITLES[12]="numerical guards: NaN/Inf injected into gradients, parameters, the loss (TASGS_INJECT)"
sec_12() {
section "numerical guards: NaN/Inf injected into gradients, parameters, the loss (TASGS_INJECT)"
for inj in grad:50 param:50 loss:50; do
    TASGS_INJECT=$inj $BIN/train --scene "$T/s.scene" --out "$T/inj.ckpt" --iters 150 --threads "$THREADS" --seed 3 --densify-from 100 --quiet > "$T/inj.json" 2> "$T/inj.err"
    irc=$?
    warn=$(grep -m1 'warning' "$T/inj.err")
    if [ $irc -eq 0 ] && [ -n "$warn" ] && $B/tests/unit ckpt-finite "$T/inj.ckpt" > "$T/u.txt"; then
        ok "injected $inj: warned ('${warn#train: warning: }'), finished, checkpoint finite ($(grep -o '[0-9]* Gaussians' "$T/u.txt"))"
    else bad "injected $inj: rc $irc, '$warn', $(cat "$T/u.txt" 2>/dev/null)"; fi
done
# the gradient fault at a plain step goes through the fused Adam's own guard (optim.h)
TASGS_NOFUSE=1 TASGS_INJECT=grad:50 $BIN/train --scene "$T/s.scene" --out "$T/injn.ckpt" --iters 150 --threads "$THREADS" --seed 3 --densify-from 100 --quiet > /dev/null 2> "$T/injn.err"
TASGS_INJECT=grad:50 $BIN/train --scene "$T/s.scene" --out "$T/injf.ckpt" --iters 150 --threads "$THREADS" --seed 3 --densify-from 100 --quiet > /dev/null 2> "$T/injf.err"
cmp -s "$T/injn.ckpt" "$T/injf.ckpt" && [ "$(grep warning "$T/injn.err")" = "$(grep warning "$T/injf.err")" ] && \
    ok "injected grad:50: the fused step's guard == train's guard before adam_step (same warning, bit-identical checkpoint)" || \
    bad "injected grad:50: fused and separate guards differ: $(grep warning "$T/injf.err") / $(grep warning "$T/injn.err")"
run "hard cases: near plane, border and fov clamp, scales 1e-8/1e4, det -> 0, logits +-30, zero quaternions, 10^6 on a pixel, saturated colours; the graph's" $B/tests/hardcases
sed 's/^/     /' "$T/out.txt" | grep -v '^     ok'

TF=(--densify-from 100 --topo-every 200 --topo-from 200 --topo-smin 20 --threads "$THREADS" --seed 5 --quiet)
$BIN/train --scene "$T/s.scene" --out "$T/ta.ckpt" --iters 200 "${TF[@]}" > /dev/null && \
$BIN/topo-repair --scene "$T/s.scene" --ckpt "$T/ta.ckpt" --out "$T/tb.ckpt" --threads "$THREADS" > "$T/topo.json" && \
$BIN/train --scene "$T/s.scene" --resume "$T/tb.ckpt" --out "$T/tb.ckpt" --iters 300 --threads "$THREADS" --quiet > /dev/null && \
$BIN/train --scene "$T/s.scene" --out "$T/tc.ckpt" --iters 300 "${TF[@]}" > "$T/tc.json" && \
grep -q '"topo_cycles": 1' "$T/tc.json" && cmp -s "$T/tb.ckpt" "$T/tc.ckpt" && \
    ok "train 200 -> topo-repair -> train --resume 300 == train 300 with the in-loop cycle at 200 (bit-identical): $(head -c 300 "$T/topo.json")" || \
    bad "topo-repair composition differs from the in-loop cycle ($(cat "$T/topo.json"))"

}
SEC_TITLES[13]="semantics: seg-labels and the SRB loss"
sec_13() {
section "semantics: seg-labels and the SRB loss"
run "semcheck (rare set, boundary mask, weights by hand; SRB gradient vs central differences)" $B/tests/semcheck; sed 's/^/     /' "$T/out.txt"
run "seg-labels --method graph on the synthetic scene" $BIN/seg-labels --scene "$T/s.scene" --out "$T/lab" --method graph --classes 6 --threads "$THREADS"
run "unit labels: a map per image, at the image size" $B/tests/unit labels "$T/s.scene" "$T/lab"; sed 's/^/     /' "$T/out.txt"
$BIN/train --scene "$T/s.scene" --out "$T/sa.ckpt" --iters 300 --threads "$THREADS" --seed 3 --densify-from 100 --quiet > "$T/sa.json" 2>&1
$BIN/train --scene "$T/s.scene" --out "$T/sb.ckpt" --iters 300 --threads "$THREADS" --seed 3 --densify-from 100 --quiet \
    --lambda-sem 1 --labels "$T/lab" --sem-from 150 > "$T/sb.json" 2>&1
grep -q '"sem": {"labels": ".*", "from": 150, "steps": [0-9]*, "seconds": [0-9.]*, "classes_present": 6' "$T/sb.json" && ok "train --lambda-sem 1 --labels: $(grep -o '"sem": {.*}' "$T/sb.json")" || bad "train with SRB: $(cat "$T/sb.json")"
cmp -s "$T/sa.ckpt" "$T/sb.ckpt" && bad "the SRB loss changed nothing" || ok "the SRB loss changes the trajectory"
$BIN/train --scene "$T/s.scene" --out "$T/sc.ckpt" --iters 150 --threads "$THREADS" --seed 3 --densify-from 100 --quiet \
    --lambda-sem 1 --labels "$T/lab" --sem-from 150 > /dev/null 2>&1 && \
$BIN/train --scene "$T/s.scene" --resume "$T/sc.ckpt" --out "$T/sc.ckpt" --iters 300 --threads "$THREADS" --quiet > /dev/null 2>&1
cmp -s "$T/sb.ckpt" "$T/sc.ckpt" && ok "SRB run: stop at 150 + --resume (labels path from the checkpoint) == straight (bit-identical)" || bad "SRB resume differs"
$BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/sb.ckpt" --labels "$T/lab" --out "$T/sm.json" > /dev/null 2>&1
grep -q '"boundary_psnr": [0-9]' "$T/sm.json" && ok "eval-metrics --labels: $(grep -o '"boundary_psnr": [0-9.]*, "boundary_fraction": [0-9.]*' "$T/sm.json" | head -1)" || bad "eval-metrics --labels: $(head -c 400 "$T/sm.json")"

}
SEC_TITLES[14]="appearance GNN: propagation with a known answer, gnn-refine == the in-loop refinement; the prior events"
sec_14() {
section "appearance GNN: propagation with a known answer, gnn-refine == the in-loop refinement; the prior events"
run "gnnprop (plane with a colour ramp, invisible corrupted patch)" $B/tests/gnnprop ${GNNPROP_STEPS:-300} "$THREADS" ${GNNPROP_BAR:-0.5}; sed 's/^/     /' "$T/out.txt"
GF=(--gnn-every 1000 --gnn-from 200 --gnn-steps 20)
$BIN/train --scene "$T/s.scene" --out "$T/ga.ckpt" --iters 200 --threads "$THREADS" --seed 3 --densify-from 100 --quiet "${GF[@]}" > /dev/null && \
$BIN/gnn-refine --scene "$T/s.scene" --ckpt "$T/ga.ckpt" --out "$T/gb.ckpt" --threads "$THREADS" > "$T/gnn.json" && \
$BIN/train --scene "$T/s.scene" --resume "$T/gb.ckpt" --out "$T/gb.ckpt" --iters 300 --threads "$THREADS" --quiet > /dev/null && \
$BIN/train --scene "$T/s.scene" --out "$T/gc.ckpt" --iters 300 --threads "$THREADS" --seed 3 --densify-from 100 --quiet "${GF[@]}" > "$T/gc.json" && \
grep -q '"gnn_refines": 1' "$T/gc.json" && cmp -s "$T/gb.ckpt" "$T/gc.ckpt" && \
    ok "train 200 -> gnn-refine -> train --resume 300 == train 300 with the refinement at 200 (bit-identical; GNN weights and Adam state in the checkpoint): $(head -c 260 "$T/gnn.json")" || \
    bad "gnn-refine composition differs from the in-loop refinement ($(cat "$T/gnn.json"))"
# the refinement's backward sums its attention and edge-weight gradients per fixed block of
# nodes: 1 and 3 threads give the checkpoint of $THREADS
for th in 1 3; do $BIN/train --scene "$T/s.scene" --out "$T/gt$th.ckpt" --iters 300 --threads $th --seed 3 --densify-from 100 --quiet "${GF[@]}" > /dev/null; done
cmp -s "$T/gc.ckpt" "$T/gt1.ckpt" && cmp -s "$T/gc.ckpt" "$T/gt3.ckpt" && \
    ok "train with a GNN refinement at 200: 1, $THREADS and 3 threads give one checkpoint" || \
    bad "the thread count changes the checkpoint of a run with a GNN refinement"
# the prior events of a run (train --events): one line per cycle, grace end, refinement;
# stopped at 150 and resumed, the same lines as the straight run (times aside)
EF=(--densify-from 100 --topo-every 100 --topo-from 100 --topo-smin 20 --topo-grace 100 --gnn-every 50 --gnn-from 250
    --gnn-steps 2 --lambda-sem 1 --labels "$T/lab" --sem-from 150 --threads "$THREADS" --seed 5 --quiet)
untimed() { sed 's/"s_[a-z]*": [0-9.]*//g; s/"[a-z_]*seconds": [0-9.]*//g' "$1"; }
$BIN/train --scene "$T/s.scene" --out "$T/ea.ckpt" --iters 300 "${EF[@]}" --events "$T/ea.ev" > "$T/ea.json" && \
$BIN/train --scene "$T/s.scene" --out "$T/eb.ckpt" --iters 150 "${EF[@]}" --events "$T/eb.ev" > /dev/null && \
$BIN/train --scene "$T/s.scene" --resume "$T/eb.ckpt" --out "$T/eb.ckpt" --iters 300 --threads "$THREADS" --quiet --events "$T/eb.ev" > /dev/null
ev() { grep -c "\"event\": \"$1\"" "$T/ea.ev"; }
if cmp -s "$T/ea.ckpt" "$T/eb.ckpt" && [ "$(untimed "$T/ea.ev")" = "$(untimed "$T/eb.ev")" ] && [ "$(ev topo)" = 2 ] && \
   [ "$(ev topo_grace)" = 2 ] && [ "$(ev topo_end)" = 2 ] && [ "$(ev gnn)" = 1 ] && [ "$(ev opacity)" = 1 ] && \
   grep -q '"p95_change_invisible": [0-9]' "$T/ea.ev" && grep -q '"rare_share": 0\.[0-9]*, "boundary_share": 0\.[0-9]*[1-9]' "$T/ea.json" && \
   grep -q '"schedule": {"iters": 300, ' "$T/ea.json"; then
    ok "train --events: 2 cycles, 2 grace ends, 1 refinement, the end's tags and opacities; 150 + --resume 300 gives the same lines: $(grep topo_grace "$T/ea.ev" | head -1)"
else bad "train --events: $(head -c 600 "$T/ea.ev") / $(diff <(untimed "$T/ea.ev") <(untimed "$T/eb.ev") | head -c 400)"; fi
$BIN/gnn-refine --scene "$T/s.scene" --ckpt "$T/gb.ckpt" --out "$T/gd.ckpt" --threads "$THREADS" --gnn-steps 5 > /dev/null 2>&1 && \
$BIN/export-ply "$T/gd.ckpt" "$T/gd.ply" > /dev/null 2>&1 && ok "a refined checkpoint (GNN section, scores) refines again and exports" || bad "second refinement / export"

}
SEC_TITLES[15]="LLFF import conventions (LLFF folder and COLMAP model of the same cameras agree)"
sec_15() {
section "LLFF import conventions (LLFF folder and COLMAP model of the same cameras agree)"
$PY tests/llff_from_colmap.py "$T/synth" "$T/llff" && \
$BIN/colmap-import --llff "$T/llff" --init none --views 0 --out "$T/l.scene" > /dev/null && \
$BIN/colmap-import --colmap "$T/synth" --init none --views 0 --out "$T/c.scene" > /dev/null && \
$B/tests/unit scenediff "$T/l.scene" "$T/c.scene" > "$T/u.txt" 2>&1 && ok "LLFF poses/intrinsics == COLMAP poses/intrinsics" || { bad "LLFF vs COLMAP import"; cat "$T/u.txt"; }

}
SEC_TITLES[16]="the README's composed run, on the synthetic LLFF scene (the README cannot go stale)"
sec_16() {
section "the README's composed run, on the synthetic LLFF scene (the README cannot go stale)"
mkdir -p "$T/rd"
sed -n '/^## One run composed by hand/,/^## /p' README.md | grep '^    bin/' | sed -e 's/^    //' \
    -e "s|bin/|$BIN/|" -e "s|\.\./shared/data/llff/fern|$T/llff|" -e 's/--downsample 8/--downsample 1/' \
    -e 's/--iters 10000/--iters 60/' -e 's/--init-points 200000/--init-points 3000/' -e "s|fern3|$T/rd/fern3|g" > "$T/rd/cmds.sh"
if [ "$(wc -l < "$T/rd/cmds.sh")" = 4 ] && bash -e "$T/rd/cmds.sh" > "$T/rd/out.txt" 2>&1 && [ -s "$T/rd/fern3.ply" ] && [ -s "$T/rd/fern3_sheet.png" ]; then
    ok "README's composed run (import, train, eval-metrics, export-ply) runs as written"
else bad "README's composed run: $(cat "$T/rd/cmds.sh") $(tail -5 "$T/rd/out.txt")"; fi

}
SEC_TITLES[17]="bad input: every tool exits non-zero, names the file, writes nothing"
sec_17() {
section "bad input: every tool exits non-zero, names the file, writes nothing"
head -c 100 "$T/a.ckpt" > "$T/trunc.ckpt"; head -c 50 "$T/s.scene" > "$T/trunc.scene"
cp "$T/a.ckpt" "$T/flip.ckpt"; printf '\xff' | dd of="$T/flip.ckpt" bs=1 seek=5000 conv=notrunc 2>/dev/null
head -c 300 "$T/a.ply" > "$T/trunc.ply"
expect_fail "train: missing scene" "$T/none.scene" "$T/x.ckpt" $BIN/train --scene "$T/none.scene" --out "$T/x.ckpt"
expect_fail "train: truncated scene" "$T/trunc.scene" "$T/x.ckpt" $BIN/train --scene "$T/trunc.scene" --out "$T/x.ckpt"
expect_fail "train: truncated checkpoint" "$T/trunc.ckpt" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --resume "$T/trunc.ckpt" --out "$T/x.ckpt"
expect_fail "train: corrupt checkpoint" "$T/flip.ckpt" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --resume "$T/flip.ckpt" --out "$T/x.ckpt"
expect_fail "train: checkpoint of another scene" "another scene" "$T/x.ckpt" $BIN/train --scene "$T/l.scene" --resume "$T/a.ckpt" --out "$T/x.ckpt"
expect_fail "eval-metrics: missing checkpoint" "$T/none.ckpt" "$T/x.json" $BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/none.ckpt" --out "$T/x.json"
expect_fail "eval-metrics: corrupt checkpoint" "$T/flip.ckpt" "$T/x.json" $BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/flip.ckpt" --out "$T/x.json"
expect_fail "eval-metrics: truncated scene" "$T/trunc.scene" "$T/x.json" $BIN/eval-metrics --scene "$T/trunc.scene" --ckpt "$T/a.ckpt" --out "$T/x.json"
expect_fail "topo-repair: truncated checkpoint" "$T/trunc.ckpt" "$T/x.ckpt" $BIN/topo-repair --scene "$T/s.scene" --ckpt "$T/trunc.ckpt" --out "$T/x.ckpt"
expect_fail "topo-repair: checkpoint of another scene" "another scene" "$T/x.ckpt" $BIN/topo-repair --scene "$T/l.scene" --ckpt "$T/a.ckpt" --out "$T/x.ckpt"
expect_fail "gnn-refine: truncated checkpoint" "$T/trunc.ckpt" "$T/x.ckpt" $BIN/gnn-refine --scene "$T/s.scene" --ckpt "$T/trunc.ckpt" --out "$T/x.ckpt"
expect_fail "gnn-refine: checkpoint of another scene" "another scene" "$T/x.ckpt" $BIN/gnn-refine --scene "$T/l.scene" --ckpt "$T/a.ckpt" --out "$T/x.ckpt"
expect_fail "gnn-refine: bad --gnn-mode" "--gnn-mode" "$T/x.ckpt" $BIN/gnn-refine --scene "$T/s.scene" --ckpt "$T/a.ckpt" --out "$T/x.ckpt" --gnn-mode 3
[ -f "$T/trunc.lpips" ] && expect_fail "eval-metrics: truncated LPIPS weights" "$T/trunc.lpips" "$T/x.json" $BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/a.ckpt" --lpips-weights "$T/trunc.lpips" --out "$T/x.json"
expect_fail "export-ply: truncated checkpoint" "$T/trunc.ckpt" "$T/x.ply" $BIN/export-ply "$T/trunc.ckpt" "$T/x.ply"
expect_fail "export-ply --import: truncated PLY" "$T/trunc.ply" "$T/x.ckpt" $BIN/export-ply --import "$T/trunc.ply" "$T/x.ckpt"
expect_fail "export-ply --import: not a PLY" "$T/s.scene" "$T/x.ckpt" $BIN/export-ply --import "$T/s.scene" "$T/x.ckpt"
expect_fail "colmap-import: missing folder" "$T/nothing" "$T/x.scene" $BIN/colmap-import --colmap "$T/nothing" --out "$T/x.scene"
mkdir -p "$T/badllff/images"; cp "$T"/synth/images/view00[0-3].png "$T/badllff/images/"; head -c 90 "$T/llff/poses_bounds.npy" > "$T/badllff/poses_bounds.npy"
expect_fail "colmap-import: truncated poses_bounds.npy" "poses_bounds.npy" "$T/x.scene" $BIN/colmap-import --llff "$T/badllff" --init none --out "$T/x.scene"
hm badcm; sed -i '3s/PINHOLE/FISHEYE_X/' "$T/h/badcm/sparse/0/cameras.txt"
expect_fail "colmap-import: unknown camera model" "cameras.txt" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/badcm" --init none --out "$T/x.scene"
expect_fail "colmap-import: too many views" "training views" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --views 40 --init none --out "$T/x.scene"
expect_fail "train: --lambda-sem without --labels" "--labels" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --iters 10 --lambda-sem 1
expect_fail "train: labels folder without labels.json" "$T/none/labels.json" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --iters 10 --lambda-sem 1 --labels "$T/none"
mkdir -p "$T/lab2" && cp "$T"/lab/labels.json "$T/lab2/" && for f in "$T"/synth/images/*.png; do cp "$f" "$T/lab2/"; done
expect_fail "train: label maps that are RGB images" "one 8- or 16-bit channel" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --iters 10 --lambda-sem 1 --labels "$T/lab2"
head -c 3000 "$T/a.ckpt" > "$T/bad.net"
expect_fail "seg-labels: a model file OpenCV cannot read" "$T/bad.net" "$T/xl" $BIN/seg-labels --scene "$T/s.scene" --out "$T/xl" --model "$T/bad.net"
expect_fail "seg-labels: neither --model nor --method" "--method" "$T/xl" $BIN/seg-labels --scene "$T/s.scene" --out "$T/xl"

}
SEC_TITLES[18]="hostile inputs: each exits non-zero naming the file and the problem, no output left"
sec_18() {
section "hostile inputs: each exits non-zero naming the file and the problem, no output left"
$PY - "$T" <<'PY'
import sys, struct
T = sys.argv[1]
for src, dst in (("s.scene", "v99.scene"), ("a.ckpt", "v99.ckpt")):
    d = bytearray(open(f"{T}/{src}", "rb").read()); d[8:12] = struct.pack("<I", 99); open(f"{T}/{dst}", "wb").write(d)
PY
expect_fail "train: scene of an unknown version" "unsupported version 99" "$T/x.ckpt" $BIN/train --scene "$T/v99.scene" --out "$T/x.ckpt"
expect_fail "eval-metrics: checkpoint of an unknown version" "unsupported version 99" "$T/x.json" $BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/v99.ckpt" --out "$T/x.json"
expect_fail "export-ply: a scene file given as a checkpoint (wrong magic)" "bad magic" "$T/x.ply" $BIN/export-ply "$T/s.scene" "$T/x.ply"
hm nanpt; first_data "$T/h/nanpt/sparse/0/points3D.txt" nan
expect_fail "colmap-import: NaN in a 3D point" "point 1 is not finite" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/nanpt" --init sparse --views 3 --out "$T/x.scene"
hm infpose; first_data "$T/h/infpose/sparse/0/images.txt" inf
expect_fail "colmap-import: Inf in a pose" "invalid pose" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/infpose" --init none --views 3 --out "$T/x.scene"
$PY -c "
import numpy as np; a = np.load('$T/llff/poses_bounds.npy'); a[2, 3] = np.nan; np.save('$T/nanllff.npy', a)" && mkdir -p "$T/nanllff" && mv "$T/nanllff.npy" "$T/nanllff/poses_bounds.npy" && cp -r "$T/llff/images" "$T/nanllff/"
expect_fail "colmap-import: NaN in an LLFF pose" "poses_bounds.npy" "$T/x.scene" $BIN/colmap-import --llff "$T/nanllff" --init none --views 3 --out "$T/x.scene"
hm w0; sed -i 's/^1 PINHOLE [0-9]* /1 PINHOLE 0 /' "$T/h/w0/sparse/0/cameras.txt"
expect_fail "colmap-import: a camera 0 pixels wide" "invalid size" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/w0" --init none --views 3 --out "$T/x.scene"
hm wbig; sed -i 's/^1 PINHOLE [0-9]* /1 PINHOLE 1000000000 /' "$T/h/wbig/sparse/0/cameras.txt"
expect_fail "colmap-import: a camera 10^9 pixels wide" "invalid size" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/wbig" --init none --views 3 --out "$T/x.scene"
hm mism; sed -i 's/ PINHOLE 96 72 / PINHOLE 200 150 /' "$T/h/mism/sparse/0/cameras.txt"
expect_fail "colmap-import: images that do not match their cameras" "its camera says 200x150" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/mism" --init none --views 3 --out "$T/x.scene"
hm dup; sed -i 's/ view001.png$/ view000.png/' "$T/h/dup/sparse/0/images.txt"
expect_fail "colmap-import: duplicate image names" "duplicate image name 'view000.png'" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/dup" --init none --views 3 --out "$T/x.scene"
hm miss; rm "$T/h/miss/images/view003.png"
expect_fail "colmap-import: an image file missing" "view003.png" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/miss" --init none --views 3 --out "$T/x.scene"
hm one; keep_images "$T/h/one/sparse/0/images.txt" 1
expect_fail "colmap-import: 1 image, 0 training views" "0 training view(s)" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/one" --init sparse --views 0 --out "$T/x.scene"
hm two; keep_images "$T/h/two/sparse/0/images.txt" 2
expect_fail "colmap-import: 2 images, 1 training view" "1 training view(s)" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/two" --init sparse --views 0 --out "$T/x.scene"
$BIN/synth-scene --out "$T/synth_small" --views 16 --width 48 --height 36 --gaussians 500 > /dev/null && \
  $BIN/colmap-import --colmap "$T/synth_small" --init sparse --views 0 --out "$T/small.scene" > /dev/null && \
  $BIN/seg-labels --scene "$T/small.scene" --out "$T/lab_small" --method graph --classes 4 --threads "$THREADS" > /dev/null 2>&1
expect_fail "train: label maps of the wrong size" "48x36" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --iters 10 --lambda-sem 1 --labels "$T/lab_small"
expect_fail "eval-metrics --labels: label maps of the wrong size" "48x36" "$T/x.json" $BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/a.ckpt" --labels "$T/lab_small" --out "$T/x.json"

}
SEC_TITLES[19]="damaged and unusual images: every read decodes the whole image; any decoder error or warning fails, naming the file"
sec_19() {
section "damaged and unusual images: every read decodes the whole image; any decoder error or warning fails, naming the file"
mkdir -p "$T/img"
run "unit images: grey, grey + alpha, RGBA, 16-bit PNG, EXIF orientation, CMYK JPEG read as image.h states" $B/tests/unit images "$T/img"
sed 's/^/     /' "$T/out.txt"
# a COLMAP copy of the synthetic scene with every frame as JPEG (images.txt names them .jpg)
hm jpg; for f in "$T"/h/jpg/images/*.png; do $B/tests/unit imgconv "$f" "${f%.png}.jpg" > /dev/null && rm "$f"; done
sed -i 's/\.png$/.jpg/' "$T/h/jpg/sparse/0/images.txt"
hm tjpg; rm -r "$T/h/tjpg/images"; cp -r "$T/h/jpg/images" "$T/h/tjpg/"; cp "$T"/h/jpg/sparse/0/* "$T/h/tjpg/sparse/0/"
half "$T/h/jpg/images/view003.jpg" "$T/h/tjpg/images/view003.jpg"
for ds in 1 2; do
    rm -rf "$T/wj$ds"
    expect_fail "colmap-import --downsample $ds: a truncated JPEG" "view003.jpg': JPEG error: Premature end of JPEG file" "$T/x.scene" \
        $BIN/colmap-import --colmap "$T/h/tjpg" --init none --views 3 --downsample $ds --work "$T/wj$ds" --out "$T/x.scene"
done
[ ! -e "$T/wj2/images_2/view003.png" ] && ok "colmap-import --downsample 2: no resized copy of the truncated frame" || bad "images_2/view003.png written from a truncated JPEG"
hm tpng; half "$T/synth/images/view003.png" "$T/h/tpng/images/view003.png"
expect_fail "colmap-import: a truncated PNG" "view003.png': Read error: hit end of file" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/tpng" --init none --views 3 --out "$T/x.scene"
# a PNG whose IHDR checksum (bytes 29-32) is wrong, and one with a byte of its pixel data changed
hm sum; cp "$T/synth/images/view003.png" "$T/h/sum/images/view003.png"
printf '\x5a' | dd of="$T/h/sum/images/view003.png" bs=1 seek=29 conv=notrunc 2> /dev/null
expect_fail "colmap-import: a PNG with a bad CRC" "view003.png': PNG read error: IHDR: CRC error" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/sum" --init none --views 3 --out "$T/x.scene"
hm flip; flip "$T/synth/images/view003.png" "$T/h/flip/images/view003.png"
expect_fail "colmap-import: a PNG with a byte of its compressed pixels changed" "view003.png': " "$T/x.scene" $BIN/colmap-import --colmap "$T/h/flip" --init none --views 3 --out "$T/x.scene"
hm zero; : > "$T/h/zero/images/view003.png"
expect_fail "colmap-import: a zero-byte frame" "view003.png" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/zero" --init none --views 3 --out "$T/x.scene"
hm magic; { printf 'XPNG'; tail -c +5 "$T/synth/images/view003.png"; } > "$T/h/magic/images/view003.png"
expect_fail "colmap-import: a frame with the wrong magic" "view003.png" "$T/x.scene" $BIN/colmap-import --colmap "$T/h/magic" --init none --views 3 --out "$T/x.scene"
# the LLFF layout, read in place (images/) and resized (--downsample 2 with no images_2/)
rm -rf "$T/tllff"; mkdir -p "$T/tllff"; cp -r "$T/llff/images" "$T/llff/poses_bounds.npy" "$T/tllff/"
half "$T/llff/images/view003.png" "$T/tllff/images/view003.png"
for ds in 1 2; do
    expect_fail "colmap-import --llff --downsample $ds: a truncated PNG" "view003.png': Read error" "$T/x.scene" \
        $BIN/colmap-import --llff "$T/tllff" --init none --views 3 --downsample $ds --work "$T/wl$ds" --out "$T/x.scene"
done
# frames damaged after import: train (a training view), eval-metrics (a test view), seg-labels
if $BIN/colmap-import --colmap "$T/h/jpg" --init random --init-points 300 --views 3 --out "$T/j.scene" > /dev/null 2>&1 &&
   $BIN/train --scene "$T/j.scene" --iters 5 --quiet --out "$T/j.ckpt" > /dev/null 2>&1; then
    cp "$T/h/jpg/images/view001.jpg" "$T/good001.jpg"; half "$T/good001.jpg" "$T/h/jpg/images/view001.jpg"
    expect_fail "train: a training frame truncated after import" "view001.jpg': JPEG error: Premature end" "$T/x.ckpt" \
        $BIN/train --scene "$T/j.scene" --iters 5 --quiet --out "$T/x.ckpt"
    expect_fail "seg-labels: a frame truncated after import" "view001.jpg': JPEG error" "$T/xl/view001.png" \
        $BIN/seg-labels --scene "$T/j.scene" --out "$T/xl" --method graph --classes 4
    cp "$T/good001.jpg" "$T/h/jpg/images/view001.jpg"
    half "$T/synth/images/view000.png" "$T/x000.png"; $B/tests/unit imgconv "$T/synth/images/view000.png" "$T/good000.jpg" > /dev/null
    half "$T/good000.jpg" "$T/h/jpg/images/view000.jpg"
    expect_fail "eval-metrics: a test frame truncated after import" "view000.jpg': JPEG error: Premature end" "$T/x.json" \
        $BIN/eval-metrics --scene "$T/j.scene" --ckpt "$T/j.ckpt" --out "$T/x.json"
else bad "colmap-import/train of the JPEG copy of the synthetic scene"; fi
# a label map truncated
rm -rf "$T/labt"; cp -r "$T/lab" "$T/labt"; lm=$(ls "$T"/labt/*.png | sed -n 2p)
half "$T/lab/$(basename "$lm")" "$lm"
expect_fail "train --labels: a truncated label map" "$(basename "$lm")': Read error" "$T/x.ckpt" \
    $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --iters 10 --lambda-sem 1 --labels "$T/labt"

}
SEC_TITLES[20]="out-of-range options: every numeric option has a range, checked at parse time and named (exit 2, nothing written)"
sec_20() {
section "out-of-range options: every numeric option has a range, checked at parse time and named (exit 2, nothing written)"
oor() { local name=$1 mention=$2 out=$3; shift 3
    expect_fail "$name" "$mention" "$out" "$@"; grep -q "^$(basename "$1"): option\|^$(basename "$1"): --" "$T/e.txt" || bad "$name: the message does not start with the tool's name"; }
oor "train --iters -5" "'--iters' needs an integer in [0, 100000000], not '-5'" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --iters -5
oor "train --threads 0" "'--threads' needs an integer in [1, 1024], not '0'" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --threads 0
oor "train --sh-degree 4" "'--sh-degree' needs an integer in [0, 3]" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --sh-degree 4
oor "train --lr-opacity nan" "'--lr-opacity' needs a number in [0, 1], not 'nan'" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --lr-opacity nan
oor "train --densify-interval 0" "'--densify-interval' needs an integer in [1," "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --densify-interval 0
oor "train --iters 99999999999 (past int)" "'--iters' needs an integer" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --iters 99999999999
oor "train --resume --iters -1" "'--iters' needs an integer" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --resume "$T/a.ckpt" --out "$T/x.ckpt" --iters -1
oor "colmap-import --downsample 0" "'--downsample' needs an integer in [1, 64]" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init none --downsample 0 --out "$T/x.scene"
oor "colmap-import --views -1" "'--views' needs an integer in [0," "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init none --views -1 --out "$T/x.scene"
oor "colmap-import --flow-epi -1" "'--flow-epi' needs a number in [0," "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-epi -1 --out "$T/x.scene"
oor "colmap-import --flow-consist -1" "'--flow-consist' needs an integer in [0, 255]" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-consist -1 --out "$T/x.scene"
expect_fail "colmap-import --flow-method farneback" "--flow-method is dis, deepflow, tvl1, rlof, sgbm or sweep, not 'farneback'" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-method farneback --out "$T/x.scene"
oor "colmap-import --stereo-max-disp 8" "'--stereo-max-disp' needs an integer in [16, 1024]" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-method sgbm --stereo-max-disp 8 --out "$T/x.scene"
oor "colmap-import --sweep-ncc 0" "'--sweep-ncc' needs a number in [0.01, 1], not '0'" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-method sweep --sweep-ncc 0 --out "$T/x.scene"
expect_fail "colmap-import --stereo-speckle maybe" "--stereo-speckle is on or off, not 'maybe'" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-method sgbm --stereo-speckle maybe --out "$T/x.scene"
oor "colmap-import --flow-texture -1" "'--flow-texture' needs a number in [0, 255]" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-texture -1 --out "$T/x.scene"
oor "colmap-import --flow-sens-max nan" "'--flow-sens-max' needs a number in [0," "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-sens-max nan --out "$T/x.scene"
oor "train --lambda-depth -1" "'--lambda-depth' needs a number in [0, 1000]" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --lambda-depth -1
oor "train --depth-until -1" "'--depth-until' needs an integer in [0," "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --depth-until -1
oor "train --lambda-warp nan" "'--lambda-warp' needs a number in [0, 1000]" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --lambda-warp nan
oor "train --warp-disp 0" "'--warp-disp' needs a number in [0.1, 1000]" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --warp-disp 0
oor "train --topo-extrap -1" "'--topo-extrap' needs a number in [0, 10]" "$T/x.ckpt" $BIN/train --scene "$T/s.scene" --out "$T/x.ckpt" --topo-extrap -1
expect_fail "colmap-import --flow-thin grid" "--flow-thin is random, confidence or voxel, not 'grid'" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-thin grid --out "$T/x.scene"
oor "eval-metrics --repeat 0" "'--repeat' needs an integer in [1, 1000]" "$T/x.json" $BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/a.ckpt" --repeat 0 --out "$T/x.json"
oor "topo-repair --topo-eta 2" "'--topo-eta' needs a number in [0, 1], not '2'" "$T/x.ckpt" $BIN/topo-repair --scene "$T/s.scene" --ckpt "$T/a.ckpt" --out "$T/x.ckpt" --topo-eta 2
oor "gnn-refine --threads 0" "'--threads' needs an integer in [1, 1024]" "$T/x.ckpt" $BIN/gnn-refine --scene "$T/s.scene" --ckpt "$T/a.ckpt" --out "$T/x.ckpt" --threads 0
oor "gnn-refine --gnn-ratio 0" "'--gnn-ratio' needs a number in [1e-06, 1]" "$T/x.ckpt" $BIN/gnn-refine --scene "$T/s.scene" --ckpt "$T/a.ckpt" --out "$T/x.ckpt" --gnn-ratio 0
oor "seg-labels --classes 0" "'--classes' needs an integer in [1, 65535]" "$T/xl/labels.json" $BIN/seg-labels --scene "$T/s.scene" --out "$T/xl" --method graph --classes 0
# the word-choice options (cli_choice): a two-word choice, a prefix of a list's last word (a word matches whole), seg-labels' choice
oor "colmap-import --flow-pick far" "--flow-pick is sens or near, not 'far'" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init flow --flow-pick far --out "$T/x.scene"
oor "colmap-import --matcher sequentia" "--matcher is auto, exhaustive or sequential, not 'sequentia'" "$T/x.scene" $BIN/colmap-import --colmap "$T/synth" --init none --matcher sequentia --out "$T/x.scene"
oor "seg-labels --channel-order rgbx" "--channel-order is rgb or bgr, not 'rgbx'" "$T/xl/labels.json" $BIN/seg-labels --scene "$T/s.scene" --out "$T/xl" --method graph --channel-order rgbx
oor "synth-scene --width 0" "'--width' needs an integer in [1, 16384]" "$T/xs/sparse" $BIN/synth-scene --out "$T/xs" --width 0

}
SEC_TITLES[21]="pipelines/table2.mk: the run list, a tiny end-to-end run, redoing only what is unfinished"
sec_21() {
section "pipelines/table2.mk: the run list, a tiny end-to-end run, redoing only what is unfinished"
mkdir -p "$T/fake/llff"
for sc in fern flower horns; do mkdir -p "$T/fake/llff/$sc/images_8"; : > "$T/fake/llff/$sc/poses_bounds.npy"; done
mkdir -p "$T/fake/llff/not_a_scene"
make -s -n -f pipelines/table2.mk DATA="$T/fake" OUT="$T/t2n" BIN=$BIN table2 > "$T/t2n.txt" 2>&1
want=$(for sc in fern flower horns; do for v in 3 6 9; do for m in 3dgs nexusgs tasgs; do echo "$T/t2n/${sc}_${v}v_${m}_s0/scene.bin"; done; done; done | sort)
got=$(grep -o -- "--out $T/t2n/[^ ]*/scene.bin" "$T/t2n.txt" | cut -d' ' -f2 | sort -u)
[ "$want" = "$got" ] && ok "make -n table2 on a fake LLFF layout (3 scenes, one folder without poses_bounds.npy): exactly the 27 runs scene x {3,6,9} views x {3dgs, nexusgs, tasgs}" \
    || bad "make -n table2 lists other runs: $(echo "$got" | head -5)"
# the best-<init> rows and flowinit.sh take their variants from one list (init_variants.txt)
make -s -n -f pipelines/quality.mk DATA="$T/fake" RUNS="$T/qn" BIN=$BIN VIEWS=3 METHODS="best-sgbm-nospeckle best-sweep-mv1" SCENES=fern SEEDS=0 \
    quality-runs > "$T/qn.txt" 2>&1
vi_flags() { sed -n "s/^$1 //p" pipelines/init_variants.txt; }
vi_names=$(grep -v '^#' pipelines/init_variants.txt | cut -d' ' -f1 | tr '\n' ' ')
sh_names=$(LIST=1 bash pipelines/flowinit.sh | cut -d= -f1 | tr '\n' ' ')
grep -q -- "--init-points 200000 $(vi_flags sgbm-nospeckle) --seed" "$T/qn.txt" && grep -q -- "--init-points 200000 $(vi_flags sweep-mv1) --seed" "$T/qn.txt" \
    && [ "$vi_names" = "$sh_names" ] && [ "$(vi_flags sgbm-nospeckle)" = "--flow-method sgbm --stereo-speckle off" ] \
    && ok "best-<init> rows import with init_variants.txt's flags, and flowinit.sh compares the same $(echo $vi_names | wc -w) variants" \
    || bad "init variants: make -n gives $(grep -o -- '--init flow[^|]*--seed' "$T/qn.txt" | head -2 | tr '\n' ';'); flowinit.sh has '$sh_names'"
make -s -n -f pipelines/ablation.mk DATA="$T/fake" OUT="$T/abn" BIN=$BIN SCHEDULE=short ablation > "$T/abn.txt" 2>&1
want=$(for sc in fern flower horns; do for m in nexusgs opacity topo gnn tasgs; do echo "$T/abn/${sc}_3v_${m}_s0/scene.bin"; done; done | sort)
got=$(grep -o -- "--out $T/abn/[^ ]*/scene.bin" "$T/abn.txt" | cut -d' ' -f2 | sort -u)
# each row's train flags are the row above's plus one prior
flags() { grep -o -- "--out $T/abn/fern_3v_$1_s0/model.ckpt.partial .*--quiet" "$T/abn.txt" | sed -e 's/.*\(--preset\)/\1/' -e 's/ --labels [^ ]*//' -e 's/ *--quiet//'; }
chain=ok; prev=$(flags nexusgs)
for m in opacity topo gnn tasgs; do cur=$(flags $m); case "$cur" in "$prev "?*) ;; *) chain="$m: '$cur' does not extend '$prev'";; esac; prev=$cur; done
[ "$want" = "$got" ] && [ "$chain" = ok ] && grep -q -- "--iters 1500" "$T/abn.txt" && ok "make -n ablation SCHEDULE=short: exactly the 15 runs scene x {base, + opacity, + topology, + GNN, + SRB} at 3 views, each row's flags the row above's plus one prior ($(flags tasgs))" \
    || bad "make -n ablation: $chain; runs: $(echo "$got" | head -3)"
for sc in bicycle garden; do mkdir -p "$T/fake/mip360/$sc/sparse/0" "$T/fake/mip360/$sc/images"; done
mkdir -p "$T/fake/mip360/no_model/images" "$T/fake/colmap/beer/sparse/0"
make -s -n -f pipelines/table3.mk DATA="$T/fake" OUT="$T/t3n" BIN=$BIN table3 > "$T/t3n.txt" 2>&1
want=$(for sc in bicycle garden; do for v in 12 24; do for m in 3dgs nexusgs tasgs; do echo "--colmap $T/fake/mip360/$sc --downsample 8 --views $v $T/t3n/${sc}_${v}v_${m}_s0/scene.bin"; done; done; done | sort)
got=$(grep -o -- "--colmap [^ ]* --downsample [0-9]* --views [0-9]* \|--out $T/t3n/[^ ]*/scene.bin" "$T/t3n.txt" | paste -d' ' - - | sed 's/  --out//' | sort -u)
rm -rf "$T/fake/mip360"
make -s -n -f pipelines/table3.mk DATA="$T/fake" OUT="$T/t3b" BIN=$BIN table3 > "$T/t3b.txt" 2>&1
nb=$(grep -o -- "--colmap $T/fake/colmap/beer --downsample 4 --views [0-9]* [^\\]*--out $T/t3b/beer_[0-9]*v_[a-z0-9]*_s0/scene.bin" "$T/t3b.txt" | sort -u | wc -l)
[ "$want" = "$got" ] && [ "$nb" = 6 ] && ok "make -n table3: the 12 runs {bicycle, garden} x {12, 24} views x 3 methods on a fake Mip-NeRF 360 layout (a folder without sparse/0 skipped); without mip360/, the 6 runs of the beer capture at 1/4 size" \
    || bad "make -n table3: beer runs $nb; $(diff <(echo "$want") <(echo "$got") | head -4)"
# stage.sh: a stopped stage is recorded (wall time, exit status) after the tool's own
# shutdown, and a second stage of the same name on the same run waits for nothing: it fails
cat > "$T/slow_tool.sh" <<'TOOL'
trap 'kill $!; sleep 1; echo saved > "$1"; echo "{\"attempt\": \"stopped\"}"; exit 130' TERM
sleep 60 & wait
TOOL
setsid bash pipelines/stage.sh "$T/st" train "$T/st/out" -- bash "$T/slow_tool.sh" "$T/st/out" > /dev/null 2>&1 &
stpid=$!
for i in $(seq 1 50); do [ -f "$T/st/train.json" ] && break; sleep 0.1; done; sleep 0.5
bash pipelines/stage.sh "$T/st" train "$T/st/out" -- true > /dev/null 2> "$T/st2.txt"; second=$?
kill -TERM "$stpid"; wait "$stpid"; strc=$?
rec=$(tail -1 "$T/st/stages.jsonl" 2>/dev/null)
[ $second -ne 0 ] && grep -q "already running" "$T/st2.txt" && [ $strc -eq 143 ] && [ "$(cat "$T/st/out" 2>/dev/null)" = saved ] && \
  echo "$rec" | grep -q '"rc": 130' && [ "$(grep -c '"stage": "train"' "$T/st/stages.jsonl")" = 1 ] && \
  ok "stage.sh: SIGTERM reaches the tool, which finishes its shutdown; the stage is recorded ($rec); a second make's stage on the same run is refused" \
  || bad "stage.sh signals/lock: second rc $second ($(cat "$T/st2.txt")), stage rc $strc, out '$(cat "$T/st/out" 2>/dev/null)', record $rec"
bash pipelines/stage.sh "$T/st" train "$T/st/out" -- bash -c 'echo "{\"attempt\": \"again\"}"' > /dev/null 2>&1
[ "$(cut -d'"' -f4 "$T/st/train.attempts.jsonl" 2>/dev/null | tr '\n' ' ')" = "stopped again " ] && ok "stage.sh keeps every attempt's report (train.attempts.jsonl: stopped, again)" \
  || bad "stage.sh attempts: $(cat "$T/st/train.attempts.jsonl" 2>/dev/null)"
# a stage whose machine stopped (SIGKILL to the stage, the tool and all) is recorded by the
# next attempt from its heartbeat: rc 137, "lost", its wall time up to its last heartbeat
printf 'exec -a "%s" sleep 60\n' "$T/lost_tool.sleep" > "$T/lost_tool.sh"
STAGE_HEARTBEAT=0.2 setsid bash pipelines/stage.sh "$T/sl" train "$T/sl/out" -- bash "$T/lost_tool.sh" > /dev/null 2>&1 &
slpid=$!
sleep 1.5; { kill -9 "$slpid"; wait "$slpid"; } 2> /dev/null; pkill -9 -f "$T/lost_tool"; sleep 0.3
bash pipelines/stage.sh "$T/sl" train "$T/sl/out" -- bash -c "touch $T/sl/out" > /dev/null 2>&1; slrc=$?
lost=$(head -1 "$T/sl/stages.jsonl" 2>/dev/null); lsecs=$(echo "$lost" | grep -o '"seconds": [0-9.]*' | cut -d' ' -f2)
[ $slrc -eq 0 ] && [ "$(wc -l < "$T/sl/stages.jsonl")" = 2 ] && echo "$lost" | grep -q '"rc": 137.*"lost": true' && \
  awk -v s="${lsecs:-0}" 'BEGIN { exit !(s >= 0.5 && s <= 2.0) }' && [ ! -e "$T/sl/.alive.train" ] && \
  ok "stage.sh: an attempt killed with its tool (SIGKILL, as when the machine stops) is recorded by the next one ($lost)" \
  || bad "stage.sh lost attempt: rc $slrc, stages $(cat "$T/sl/stages.jsonl" 2>/dev/null | tr '\n' ' ')"
# a lane lowered with its autogroup's nice keeps it in its tools (each runs in a session, so
# an autogroup, of its own)
mkdir -p "$T/ag"
setsid bash -c 'echo 7 > /proc/$$/autogroup && bash pipelines/stage.sh "$1" probe "$1/out" -- bash -c "sleep 0.5; cat /proc/self/autogroup > $1/out"' _ "$T/ag" > /dev/null 2>&1
if [ ! -e /proc/self/autogroup ]; then skip "stage.sh and autogroup nice (no /proc/self/autogroup here)"
elif grep -q ' nice 7$' "$T/ag/out" 2>/dev/null; then ok "stage.sh: the tool's scheduling group takes the lane's autogroup nice ($(cat "$T/ag/out"))"
else bad "stage.sh: a lane at autogroup nice 7 runs its tool at '$(cat "$T/ag/out" 2>/dev/null)'"; fi
mkdir -p "$T/pd/llff" && cp -r "$T/llff" "$T/pd/llff/synth"
P2=(-f pipelines/table2.mk DATA="$T/pd" OUT="$T/t2" RES="$T/t2res" BIN=$BIN THREADS="$THREADS" VIEWS=3 METHODS="3dgs tasgs" DOWNSAMPLE=1
    MODELS="$T/nomodels" IMPORT_3dgs="--init flow --init-points 3000" IMPORT_nexusgs="--init flow --init-points 3000"
    ITERS_3dgs=40 ITERS_tasgs=60 TRAIN_tasgs="--lambda-opacity 0.01 --topo-every 30 --topo-from 30 --topo-smin 20 --gnn-every 20 --gnn-from 40 --gnn-steps 2 --lambda-sem 1 --sem-from 30")
if make -s "${P2[@]}" table2 > "$T/t2.txt" 2>&1 && [ -f "$T/t2res/table.md" ] && cmp -s "$T/t2res/runs/synth_3v_tasgs_s0.json" "$T/t2/synth_3v_tasgs_s0/run.json"; then
    r=$T/t2/synth_3v_tasgs_s0
    ok "make table2, tiny: 2 runs end to end (import, seg-labels, train with topology + GNN + SRB, eval, export), table: $(grep -c '^| [a-z]' "$T/t2res/table.md") rows; stages recorded: $(cut -d'"' -f4 "$r/stages.jsonl" | tr '\n' ' ')"
    # a make of some of the runs keeps the other runs' rows in RES's table
    rows=$(grep -c '| synth |' "$T/t2res/table.md")
    make -s "${P2[@]}" METHODS=3dgs table2 > "$T/t2a.txt" 2>&1
    [ "$rows" -ge 2 ] && [ "$(grep -c '| synth |' "$T/t2res/table.md")" = "$rows" ] && grep -q '^| TAS-GS | 3 | 60 | synth |' "$T/t2res/table.md" && ok "make table2 METHODS=3dgs after both rows: the table keeps the tasgs row (from RES/runs)" \
        || bad "make table2 of one method: $rows rows before, $(grep -c '| synth |' "$T/t2res/table.md") after"
    n0=$(wc -l < "$r/stages.jsonl"); rm "$r/metrics.json"
    make -s "${P2[@]}" table2 > "$T/t2b.txt" 2>&1
    [ "$(tail -n +$((n0 + 1)) "$r/stages.jsonl" | cut -d'"' -f4 | tr '\n' ' ')" = "eval " ] && ok "after losing one run's metrics.json, make table2 redoes only that eval" \
        || bad "make table2 redid: $(tail -n +$((n0 + 1)) "$r/stages.jsonl" | cut -d'"' -f4 | tr '\n' ' ')"
    # a partial checkpoint left by another train binary is not resumed: the run starts again
    [ -s "$r/train.binary" ] && mv "$r/model.ckpt" "$r/model.ckpt.partial" && echo 0123456789abcdef > "$r/train.binary"
    make -s "${P2[@]}" "$r/model.ckpt" > "$T/t2c.txt" 2>&1
    grep -q "is not the binary this run started with" "$T/t2c.txt" && [ -f "$r/model.ckpt" ] && ! tail -1 "$r/commands.txt" | grep -q -- --resume \
        && ok "a partial checkpoint of another train binary (train.binary) is not resumed: the run starts again" \
        || bad "train binary change: $(cat "$T/t2c.txt"; tail -1 "$r/commands.txt")"
    # a make stopped with SIGTERM in the middle of a TAS-GS train (every prior on) and run
    # again resumes and ends on the checkpoint of the run that was not stopped
    P3=("${P2[@]}" OUT="$T/t2s" ITERS_tasgs=400 TRAIN_tasgs="--lambda-opacity 0.01 --topo-every 50 --topo-from 50 --topo-smin 20 --gnn-every 100 --gnn-from 200 --gnn-steps 2 --lambda-sem 1 --sem-from 100")
    rs=$T/t2s/synth_3v_tasgs_s0
    make -s "${P3[@]}" "$rs/model.ckpt" > /dev/null 2>&1 && mv "$rs/model.ckpt" "$T/t2s_straight.ckpt" && rm -f "$rs/events.jsonl"
    for try in 1 2 3; do   # the signal must land inside the train (a fast machine may finish first): else again
        make -s "${P3[@]}" "$rs/model.ckpt" > "$T/t2s.txt" 2>&1 &
        mp=$!
        for i in $(seq 1 600); do [ -s "$rs/events.jsonl" ] && break; sleep 0.05; done
        kill -TERM $mp; wait $mp; mrc=$?
        stopped=$(grep -o '"interrupted": true' "$rs/train.json" 2>/dev/null)
        [ $mrc -ne 0 ] && [ -n "$stopped" ] && break
        echo "     (try $try: the SIGTERM missed the train: make rc $mrc)"
        rm -f "$rs"/model.ckpt* "$rs/events.jsonl" "$rs/train.json" "$rs/train.attempts.jsonl"
    done
    # pipelines/progress.sh reads the saved iteration out of the partial checkpoint
    sit=$(grep -o '"iter": [0-9]*' "$rs/train.json" | head -1 | cut -d' ' -f2)
    prog=$(bash pipelines/progress.sh "$T" | grep "t2s/synth_3v_tasgs_s0:")
    [ -n "$sit" ] && echo "$prog" | grep -q "iteration $sit of 400," && ok "pipelines/progress.sh: the stopped run's saved iteration ($prog)" \
        || bad "pipelines/progress.sh: '$prog', train.json's iteration '$sit'"
    make -s "${P3[@]}" "$rs/model.ckpt" > "$T/t2s2.txt" 2>&1
    if [ $mrc -ne 0 ] && [ -n "$stopped" ] && tail -1 "$rs/commands.txt" | grep -q -- "--resume" && cmp -s "$T/t2s_straight.ckpt" "$rs/model.ckpt"; then
        ok "make stopped with SIGTERM during a TAS-GS train (at iteration $sit of 400), then run again: it resumes, and the checkpoint is the unstopped run's (bit-identical)"
    else bad "make SIGTERM + resume: make rc $mrc, train report '$stopped', last command $(tail -1 "$rs/commands.txt" | head -c 200), $(cat "$T/t2s2.txt" | tail -3)"; fi
    # a make killed with all its processes (SIGKILL, as when the machine stops) during a
    # train, then run again: it resumes from the last save and ends on the unstopped run's
    # Gaussians; the record counts the killed attempt (rc 137, lost) in the train's seconds
    # and says how many iterations the attempts' reports cover. The run starts again from
    # the import, whose scene and labels differ from the first run's only in the seconds
    # their notes record, and a checkpoint holds its scene file's CRC: so the Gaussians are
    # compared, as PLY.
    P4=("${P3[@]}" SAVE_EVERY=50)
    rk=$rs
    for try in 1 2 3; do   # the kill must land inside the train (a fast machine may finish first): else again
        rm -rf "$rk"
        STAGE_HEARTBEAT=0.2 setsid make -s "${P4[@]}" "$rk/run.json" > /dev/null 2>&1 &
        kp=$!
        for i in $(seq 1 6000); do [ -f "$rk/model.ckpt.partial" ] && break; sleep 0.05; done   # up to 5 minutes on a loaded machine
        { kill -9 -- -$kp; wait $kp; } 2> /dev/null; pkill -9 -f -- "$rk/"; sleep 0.3
        [ -f "$rk/model.ckpt.partial" ] && [ ! -e "$rk/model.ckpt" ] && [ -e "$rk/.alive.train" ] && break
        echo "     (try $try: the kill missed the train: partial $([ -f "$rk/model.ckpt.partial" ] && echo yes || echo no), model.ckpt $([ -e "$rk/model.ckpt" ] && echo yes || echo no), heartbeat $([ -e "$rk/.alive.train" ] && echo yes || echo no))"
    done
    make -s "${P4[@]}" "$rk/run.json" > "$T/t2k.txt" 2>&1
    read -r ki kt kl ka < <(/usr/bin/python3 -c 'import json, sys; r = json.load(open(sys.argv[1]))
print(r["iters"], r["train_iters_timed"], r["train_attempts_lost"], r["stages"]["train"]["attempts"])' "$rk/run.json" 2> /dev/null)
    if [ "$ki" = 400 ] && [ "${kt:-400}" -lt 400 ] && [ "$kl" = 1 ] && [ "$ka" = 2 ] && grep -- "/train " "$rk/commands.txt" | tail -1 | grep -q -- "--resume" \
        && $BIN/export-ply "$T/t2s_straight.ckpt" "$T/t2s_straight.ply" > /dev/null && cmp -s "$T/t2s_straight.ply" "$rk/model.ply"; then
        ok "make killed with SIGKILL during a TAS-GS train, then run again: it resumes from its last save (the reports cover $kt of 400 iterations), the killed attempt is in the record (train attempts $ka, lost $kl), and its Gaussians are the unstopped run's (model.ply byte-identical)"
    else bad "make SIGKILL + resume: iters '$ki', timed '$kt', lost '$kl', attempts '$ka'; $(tail -3 "$T/t2k.txt"); $(cat "$rk/stages.jsonl" 2> /dev/null | cut -c1-80 | tr '\n' ' ')"; fi
else bad "make table2 (tiny): $(tail -5 "$T/t2.txt")"; fi

}
SEC_TITLES[22]="colmap-import --sfm: COLMAP's reconstruction from photos alone (GPU off)"
sec_22() {
section "colmap-import --sfm: COLMAP's reconstruction from photos alone (GPU off)"
# the failure paths need no ../shared: an empty folder, two unrelated images, a damaged photo
mkdir -p "$T/sfm_empty/images"
expect_fail "colmap-import --sfm: an empty images/ folder" "holds 0 image(s)" "$T/x.scene" $BIN/colmap-import --sfm "$T/sfm_empty" --work "$T/wse" --out "$T/x.scene"
mkdir -p "$T/sfm_two/images"; cp "$T/synth/images/view000.png" "$T/sfm_two/images/a.png"; cp "$T/img/noise.png" "$T/sfm_two/images/b.png"
expect_fail "colmap-import --sfm: two unrelated images" "see '$T/wst/sfm/colmap.log'" "$T/x.scene" $BIN/colmap-import --sfm "$T/sfm_two" --work "$T/wst" --out "$T/x.scene" --threads "$THREADS"
BEER=$DATA/colmap/beer
if [ -f "$BEER/images/0011.jpg" ] && [ -d "$BEER/sparse/0" ]; then
    # 12 consecutive frames of the beer capture, SIFT at 800 pixels
    mkdir -p "$T/sfm12/images"; for i in $(seq -f %04g 0 11); do ln -s "$(realpath "$BEER/images/$i.jpg")" "$T/sfm12/images/"; done
    sfm12() { $BIN/colmap-import --sfm "$T/sfm12" --work "$T/ws12" --max-image-size "${1:-800}" --views 0 --threads "$THREADS" --out "$2"; }
    if sfm12 800 "$T/sfm12.scene" > "$T/sfm12.json" 2> "$T/sfm12.err"; then
        reg=$(json_num "$T/sfm12.json" registered)
        [ "$reg" -ge 11 ] && [ "$(grep -c '^colmap-import: sfm [a-z_]* *[0-9.]* s$' "$T/sfm12.err")" = 4 ] \
            && ok "--sfm on 12 beer frames: $reg of 12 registered (>= 90%), one progress line per stage: $(head -c 420 "$T/sfm12.json" | sed 's/.*"sfm": //')" \
            || bad "--sfm on 12 beer frames: $(cat "$T/sfm12.json" "$T/sfm12.err")"
        if $PY tests/sfm_align.py "$T/ws12/sfm/undistorted/sparse" "$BEER/sparse/0" 0.01 1.0 > "$T/al.json"; then
            ok "--sfm poses against the shipped beer model after a similarity fit: median centre error <= 1% of the extent, rotation <= 1 deg: $(cat "$T/al.json")"
        else bad "--sfm poses against the shipped model: $(cat "$T/al.json")"; fi
        sfm12 800 "$T/sfm12b.scene" > "$T/sfm12b.json" 2> "$T/sfm12b.err"
        [ "$(grep -c 'reused' "$T/sfm12b.err")" = 4 ] && cmp -s "$T/sfm12.scene" "$T/sfm12b.scene" \
            && ok "--sfm again on the same --work: every stage reused, the same scene file" || bad "--sfm rerun: $(cat "$T/sfm12b.err")"
        expect_fail "--sfm again with another --max-image-size on the same --work: refused" "made with other options or photos" "$T/x.scene" sfm12 640 "$T/x.scene"
    else bad "--sfm on 12 beer frames: $(tail -5 "$T/sfm12.err")"; fi
    # the README's photo section: one make line from photos to a scored model (short here)
    if make -s -f pipelines/photos.mk PHOTOS="$T/sfm12" OUT="$T/ph" BIN=$BIN THREADS="$THREADS" ITERS=100 DOWNSAMPLE=8 \
            SFM_FLAGS="--max-image-size 800" > "$T/ph.txt" 2>&1 && [ -s "$T/ph/model.ply" ] && [ -s "$T/ph/sheet.png" ] &&
       grep -q "^photos: test PSNR [0-9.]* dB" "$T/ph.txt"; then
        ok "make photos PHOTOS=12 beer frames: sfm, train, eval-metrics, contact sheet, PLY: $(grep '^photos: test' "$T/ph.txt")"
    else bad "make photos: $(tail -5 "$T/ph.txt")"; fi
    mkdir -p "$T/sfmbad/images"; cp -P "$T"/sfm12/images/*.jpg "$T/sfmbad/images/"; rm "$T/sfmbad/images/0005.jpg"
    half "$BEER/images/0005.jpg" "$T/sfmbad/images/0005.jpg"
    expect_fail "colmap-import --sfm: one photo truncated, refused before COLMAP runs" "0005.jpg': JPEG error: Premature end" "$T/x.scene" \
        $BIN/colmap-import --sfm "$T/sfmbad" --work "$T/wsb" --out "$T/x.scene"
    [ ! -e "$T/wsb/sfm/database.db" ] && ok "no COLMAP database made for the damaged folder" || bad "COLMAP ran on a damaged folder"
else skip "colmap-import --sfm on beer frames (needs ../shared)"; fi

}
SEC_TITLES[23]="real data (../shared)"
sec_23() {
section "real data (../shared)"
if [ -d "$DATA/llff/fern" ] && command -v colmap > /dev/null; then
    if $BIN/colmap-import --llff "$DATA/llff/fern" --downsample 8 --views 3 --init colmap --out "$T/fern.scene" --work "$T/fernw" --threads "$THREADS" > "$T/fi.json" 2> "$T/e.txt"; then
        ok "fern 3 views --init colmap: $(cat "$T/fi.json")"
        if $B/tests/unit reproj "$T/fern.scene" "$T/fernw/triangulate/triangulated" > "$T/u.txt" 2>&1; then ok "$(cut -c6- "$T/u.txt")"; else bad "$(cat "$T/u.txt")"; fi
        if $BIN/colmap-import --llff "$DATA/llff/fern" --downsample 8 --views 3 --init flow --out "$T/fernflow.scene" > "$T/ff.json" 2> "$T/e.txt"; then
            ok "fern 3 views --init flow: $(cat "$T/e.txt")"
            if $B/tests/unit flowcmp "$T/fernflow.scene" "$T/fern.scene" > "$T/u.txt" 2>&1; then ok "fern $(cut -c6- "$T/u.txt")"; else bad "$(cat "$T/u.txt")"; fi
            ENET=${MODELS:-../shared/models}/enet-cityscapes/enet-cityscapes-cpu.net
            if [ -f "$ENET" ]; then
                run "seg-labels --model ENet (OpenCV DNN) on fern" $BIN/seg-labels --scene "$T/fernflow.scene" --out "$T/fenet" --model "$ENET" --threads "$THREADS"
                sed 's/^/     /' "$T/out.txt"
                run "fern ENet labels" $B/tests/unit labels "$T/fernflow.scene" "$T/fenet"; sed 's/^/     /' "$T/out.txt"
                expect_fail "seg-labels: ENet at an input size it cannot take" "input-size" "$T/fbad" $BIN/seg-labels --scene "$T/fernflow.scene" --out "$T/fbad" --model "$ENET" --input-size 1000x500
            else skip "seg-labels with ENet (needs ../shared/models/enet-cityscapes)"; fi
            run "seg-labels --method graph on fern" $BIN/seg-labels --scene "$T/fernflow.scene" --out "$T/fgraph" --method graph --threads "$THREADS"
            sed 's/^/     /' "$T/out.txt"
            run "fern graph labels" $B/tests/unit labels "$T/fernflow.scene" "$T/fgraph"; sed 's/^/     /' "$T/out.txt"
        else bad "fern flow import: $(cat "$T/e.txt")"; fi
    else bad "fern colmap import: $(cat "$T/e.txt")"; fi
    if $BIN/colmap-import --llff "$DATA/llff/fern" --downsample 8 --views 9 --init none --out "$T/fern9.scene" > "$T/fi.json" 2>&1 && \
       grep -q '"train": 9, "test": 3' "$T/fi.json" && grep -q '"width": 504, "height": 378' "$T/fi.json"; then ok "fern 9 views: 9 train, 3 test, 504x378"; else bad "fern 9-view import: $(cat "$T/fi.json")"; fi
else skip "LLFF fern import and --init colmap reprojection (needs ../shared/data/llff/fern and colmap)"; fi
if [ -d "$DATA/colmap/beer" ] && command -v colmap > /dev/null; then
    if $BIN/colmap-import --colmap "$DATA/colmap/beer" --downsample 4 --views 12 --init sparse --out "$T/beer.scene" --work "$T/beerw" --threads "$THREADS" > "$T/bi.json" 2> "$T/e.txt" && \
       grep -q "\"train\": 12, \"test\": 9" "$T/bi.json" && [ -f "$T/beerw/undistorted/sparse/cameras.bin" ]; then ok "beer (SIMPLE_RADIAL): undistorted by COLMAP, downsampled x4: $(cat "$T/bi.json")"
    else bad "beer import: $(cat "$T/bi.json" "$T/e.txt")"; fi
    # the undistorted views differ in size (one camera each), and the work folder is given
    # relative to the current directory: the flow init pairs views of different sizes, and
    # COLMAP's links to the resized images must still resolve
    rw="$(realpath --relative-to=. "$T")/beerw"
    if $BIN/colmap-import --colmap "$DATA/colmap/beer" --downsample 4 --views 12 --init flow --out "$T/beerf.scene" --work "$rw" --threads "$THREADS" > "$T/bf.json" 2> "$T/e.txt" && \
       [ "$(json_num "$T/bf.json" points)" -gt 10000 ]; then ok "beer --init flow, views of different sizes: $(cat "$T/bf.json")"
    else bad "beer --init flow: $(cat "$T/bf.json" "$T/e.txt")"; fi
    if $BIN/colmap-import --colmap "$DATA/colmap/beer" --downsample 4 --views 12 --init colmap --out "$T/beerc.scene" --work "$rw" --threads "$THREADS" > "$T/bc.json" 2> "$T/e.txt" && \
       [ "$(json_num "$T/bc.json" points)" -gt 20 ]; then ok "beer --init colmap from a relative work folder: $(cat "$T/bc.json")"
    else bad "beer --init colmap (relative --work): $(cat "$T/bc.json" "$T/e.txt")"; fi
else skip "COLMAP beer undistortion import (needs ../shared/data/colmap/beer and colmap)"; fi

}
SEC_TITLES[24]="pseudo-view co-regularization (train --lambda-co): the pair's checkpoints, kill -9 and resume, its effect"
sec_24() {
section "pseudo-view co-regularization (train --lambda-co): the pair's checkpoints, kill -9 and resume, its effect"
rm -f "$T"/co*.ckpt*
CO_ARGS=(--scene "$T/s.scene" --iters 200 --threads "$THREADS" --seed 3 --densify-from 100 --co-from 50)
co_train() { $BIN/train "${CO_ARGS[@]}" "$@"; }
if co_train --out "$T/co.ckpt" --lambda-co 1 --quiet > "$T/co.json" 2> "$T/e.txt" && [ -f "$T/co.ckpt" ] && [ -f "$T/co.ckpt.co" ] && \
   ! cmp -s "$T/co.ckpt" "$T/co.ckpt.co" && grep -q '"seed": 1073741827' "$T/co.json" && \
   [ "$($PY -c "import json; c = json.load(open('$T/co.json'))['co']; print(c['steps'] + c['skipped'], c['partner']['steps'] + c['partner']['skipped'])")" = "150 150" ]; then
    ok "a run writes its model and its partner's (OUT.co, seed 3 xor 2^30), a pseudo term in each of the 150 steps after --co-from 50 ($($PY -c "import json; print(json.load(open('$T/co.json'))['co']['steps'])") applied)"
else bad "train --lambda-co: $(cat "$T/co.json" "$T/e.txt")"; fi
if ! kill9_midrun "$T/cok.ckpt" $BIN/train "${CO_ARGS[@]}" --out "$T/cok.ckpt" --lambda-co 1 --save-every 20 --quiet; then
    bad "the pair's kill -9: the run finished before the kill in 3 tries"
elif co_train --out "$T/cok.ckpt" --resume "$T/cok.ckpt" --lambda-co 1 --save-every 20 > "$T/cok.json" 2> "$T/cok.err" && \
   grep -q 'from iteration [1-9][0-9]* to 200' "$T/cok.err" && ! grep -q 'from iteration 200 ' "$T/cok.err" && \
   cmp -s "$T/co.ckpt" "$T/cok.ckpt" && cmp -s "$T/co.ckpt.co" "$T/cok.ckpt.co"; then
    ok "kill -9 at a random moment, --resume: both checkpoints == the straight run's (bit-identical; resumed $(grep -o 'from iteration [0-9]*' "$T/cok.err" | head -1))"
else bad "the pair after kill -9 and --resume: $(cat "$T/cok.json" "$T/cok.err" | head -5)"; fi
co_train --out "$T/co1.ckpt" --lambda-co 1 --iters 300 --quiet > "$T/co1.json" 2>&1
co_train --out "$T/co0.ckpt" --lambda-co 0.000001 --iters 300 --quiet > "$T/co0.json" 2>&1
d1=$($PY -c "import json; print(json.load(open('$T/co1.json'))['co']['last100_mean'])")
d0=$($PY -c "import json; print(json.load(open('$T/co0.json'))['co']['last100_mean'])")
$PY -c "import sys; sys.exit(not (float('$d1') < 0.8 * float('$d0')))" && \
    ok "the pair's disagreement on the pseudo views (iterations 201-300): $d1 at weight 1, $d0 at 1e-6" || \
    bad "the co-regularization does not lower the pair's disagreement ($d1 at weight 1, $d0 at 1e-6)"
if co_train --out "$T/cos.ckpt" --lambda-co 1 --co-spread 1 --quiet > "$T/cos.json" 2>&1 && ! cmp -s "$T/cos.ckpt" "$T/co.ckpt" && \
   [ "$($PY -c "import json; print(json.load(open('$T/cos.json'))['co']['steps'])")" -gt 0 ]; then
    ok "--co-spread 1 (pseudo views off the training views) trains the pair, to another model than the views between"
else bad "--co-spread 1: $(cat "$T/cos.json")"; fi
cp "$T/co.ckpt" "$T/coa.ckpt"
rm -f "$T/coa.ckpt.co"
co_train --out "$T/coa.ckpt" --resume "$T/coa.ckpt" --lambda-co 1 --iters 210 --quiet > "$T/coa.json" 2> "$T/e.txt" && bad "--resume without the partner checkpoint ran" || \
    { grep -q 'partner checkpoint' "$T/e.txt" && ok "--resume without OUT.co fails and names it" || bad "--resume without OUT.co: $(cat "$T/e.txt")"; }

}
# The sections in order, or with a PATTERN (tests/run.sh PATTERN, make test T=PATTERN) those
# whose title matches it (grep -iE), each after the sections whose files and state it
# builds on (SEC_NEEDS: the synthetic scene and checkpoint of 9, the LLFF copy of 15, ...)
SEC_NEEDS=([10]="9" [11]="9" [12]="9" [13]="9" [14]="9 13" [15]="9" [16]="15" [17]="9 10 15" [18]="9 15"
           [19]="9 13 15" [20]="9" [21]="15" [22]="9 19" [24]="9")
PATTERN=${1:-}
declare -A sec_done
run_section() {
    local k=$1 d
    [ -n "${sec_done[$k]:-}" ] && return
    for d in ${SEC_NEEDS[$k]:-}; do run_section "$d"; done
    sec_done[$k]=1
    "sec_$k"
}
matched=0
for k in "${!SEC_TITLES[@]}"; do
    if [ -z "$PATTERN" ] || grep -qiE -- "$PATTERN" <<< "${SEC_TITLES[$k]}"; then run_section "$k"; matched=1; fi
done
if [ $matched -eq 0 ]; then
    echo "tests/run.sh: no section matches '$PATTERN'; the sections:" >&2
    for k in "${!SEC_TITLES[@]}"; do echo "  ${SEC_TITLES[$k]}" >&2; done
    exit 2
fi
section "end"
echo
echo "tests: $pass passed, $fail failed, $skip skipped"
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
