#!/usr/bin/env bash
# make test-viewer: does a real web viewer render our exported models as we do?
# A synthetic scene is trained (1500 iterations, SH degree 1), exported as PLY and .splat
# and shown by @mkkellogg/gaussian-splats-3d in headless Debian Chromium (SwiftShader
# WebGL2, driven by playwright-core) at each test camera; each screenshot is compared with
# eval-metrics' render of the same camera (PSNR over the model's footprint >= 25 dB; the
# .splat keeps SH degree 0 only, so it is compared with a degree-0 render). Negative
# controls, a PLY with linear scales and one mirrored in y, must fail the same check.
# OUT=DIR keeps the screenshots, renders and a summary there.
set -u
cd "$(dirname "$0")/.."
B=${BUILD:-build}; BIN=${BIN:-bin}; PY=/usr/bin/python3
T=$(mktemp -d /tmp/tasgs-viewer.XXXXXX); trap 'rm -rf "$T"' EXIT
pass=0 fail=0
ok()  { echo "ok   $*"; pass=$((pass + 1)); }
bad() { echo "FAIL $*"; fail=$((fail + 1)); }
die() { echo "FAIL $*"; echo "0 passed, 1 failed"; exit 1; }
BAR=25
$BIN/synth-scene --out "$T/synth" --views 16 --width 160 --height 120 > /dev/null || die "synth-scene"
$BIN/colmap-import --colmap "$T/synth" --views 0 --init sparse --out "$T/s.scene" > /dev/null || die "colmap-import"
$BIN/train --scene "$T/s.scene" --iters 1500 --threads "${THREADS:-2}" --seed 1 --out "$T/a.ckpt" 2> /dev/null > "$T/train.json" || die "train"
D=$T/data; mkdir -p "$D"
$BIN/export-ply "$T/a.ckpt" "$D/model.ply" > /dev/null || die "export-ply"
$BIN/export-ply --format splat "$T/a.ckpt" "$D/model.splat" > /dev/null || die "export-ply --format splat"
$BIN/export-ply --cameras "$T/s.scene" "$D/cameras.json" > /dev/null || die "export-ply --cameras"
$PY tests/ply_tamper.py "$D/model.ply" "$D/linear_scales.ply" linear-scales || die "ply_tamper"
$PY tests/ply_tamper.py "$D/model.ply" "$D/flip_y.ply" flip-y || die "ply_tamper"
$BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/a.ckpt" --renders "$T/ours" > "$T/eval.json" || die "eval-metrics"
$BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/a.ckpt" --renders "$T/ours_sh0" --sh-degree 0 > /dev/null || die "eval-metrics --sh-degree 0"
n=$(grep -o '"n_gaussians": [0-9]*' "$T/eval.json" | grep -o '[0-9]*$')
echo "model: $n Gaussians, SH degree $(grep -o '"sh_degree": [0-9]*' "$T/eval.json" | grep -o '[0-9]*$'), 160x120"
cams=$(ls "$T/ours" | grep '\.png$')
summary=$T/summary.txt; : > "$summary"
for cam in $cams; do
    for m in model.ply model.splat linear_scales.ply flip_y.ply; do
        shot="$T/shot_${cam%.png}_${m%.*}_${m##*.}.png"
        if ! node pipelines/viewer/shot.mjs "$D" "$m" "$cam" "$shot" > "$T/shot.json" 2> "$T/shot.err"; then
            bad "viewer screenshot of $m at $cam"; sed 's/^/     /' "$T/shot.err" | tail -5; continue
        fi
        ref=$T/ours/$cam; [ "$m" = model.splat ] && ref=$T/ours_sh0/$cam
        cmp=$($B/tests/imgcmp "$ref" "$shot")
        p=$(echo "$cmp" | grep -o '"psnr_footprint": [0-9.]*' | grep -o '[0-9.]*$')
        ms=$(grep -o '"ms":[0-9.]*' "$T/shot.json" | grep -o '[0-9.]*$')
        echo "$cam $m psnr_footprint=$p ms=${ms%.*} $cmp" >> "$summary"
        pass_bar=$(awk -v p="$p" -v b=$BAR 'BEGIN { print (p >= b) }')
        case $m in
            model.*) [ "$pass_bar" = 1 ] && ok "viewer == eval-metrics: $m at $cam: $p dB >= $BAR (load+sort+draw ${ms%.*} ms)" \
                                         || bad "viewer vs eval-metrics: $m at $cam: $p dB < $BAR" ;;
            *)       [ "$pass_bar" = 0 ] && ok "negative control $m at $cam fails the check: $p dB < $BAR" \
                                         || bad "negative control $m at $cam passes the check ($p dB): the test cannot tell" ;;
        esac
    done
done
if [ -n "${OUT:-}" ]; then
    mkdir -p "$OUT"; cp "$T"/shot_*.png "$OUT/"; for f in "$T"/ours/*.png; do cp "$f" "$OUT/ours_$(basename "$f")"; done
    cp "$summary" "$OUT/summary.txt"
fi
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
