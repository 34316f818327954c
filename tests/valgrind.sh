#!/usr/bin/env bash
# make test-valgrind: memcheck on a short train run, an eval and a PLY export (the portable
# x86-64-v3 build: valgrind cannot run AVX-512 code). Any invalid access, use of
# uninitialized memory, or definite/indirect leak fails. valgrind runs through
# pipelines/vg.sh (libhwy's RDTSCP shim preloaded).
set -u
cd "$(dirname "$0")/.."
B=${BUILD:-build}; BIN=${BIN:-bin}
T=$(mktemp -d /tmp/tasgs-valgrind.XXXXXX); trap 'rm -rf "$T"' EXIT
$BIN/synth-scene --out "$T/synth" --views 8 --width 48 --height 36 --gaussians 500 > /dev/null || exit 1
$BIN/colmap-import --colmap "$T/synth" --init sparse --views 0 --out "$T/s.scene" > /dev/null || exit 1
pass=0 fail=0
vg() {
    local name=$1; shift
    bash pipelines/vg.sh --leak-check=full --errors-for-leak-kinds=definite,indirect --show-leak-kinds=definite,indirect \
        --error-exitcode=3 -- "$@" > "$T/o.txt" 2> "$T/vg.txt"
    local rc=$?
    local sum; sum=$(grep -E 'ERROR SUMMARY|definitely lost|indirectly lost|possibly lost' "$T/vg.txt" | sed 's/^==[0-9]*== *//' | tr '\n' ';')
    if [ $rc -eq 0 ]; then echo "ok   valgrind $name: $sum"; pass=$((pass + 1))
    else echo "FAIL valgrind $name (rc $rc): $sum"; grep -A12 -E 'Invalid|uninitialised|definitely lost in' "$T/vg.txt" | head -40; fail=$((fail + 1)); fi
}
vg "train 40 iterations (densification at 20, 2 threads)" $BIN/train --scene "$T/s.scene" --iters 40 --densify-from 10 --densify-interval 10 --threads 2 --quiet --out "$T/a.ckpt"
vg "eval-metrics with EXR and a contact sheet" $BIN/eval-metrics --scene "$T/s.scene" --ckpt "$T/a.ckpt" --renders "$T/r" --exr --sheet "$T/sheet.png" --repeat 1 --threads 2
vg "export-ply" $BIN/export-ply "$T/a.ckpt" "$T/a.ply"
vg "export-ply --import" $BIN/export-ply --import "$T/a.ply" "$T/b.ckpt"
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
