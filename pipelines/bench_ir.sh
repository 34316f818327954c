#!/usr/bin/env bash
# make bench-ir BASE=path/to/old/bench: the instructions two benchmark binaries execute per
# stage, counted by valgrind's cachegrind (exact and repeatable, where timings on a shared
# machine drift by 10-30%). One repeat at 1 thread each; a repeat runs the forward twice
# (render_forward, then its stages one by one), the backward once and project backward
# twice (plain and with Adam fused). Per stage: A's and B's instruction counts and B/A.
# valgrind runs through pipelines/vg.sh, which refuses sanitizer builds; it cannot run
# AVX-512 code: compare default (x86-64-v3) builds.
#   usage: bench_ir.sh A_BIN B_BIN SCENE CKPT [GAUSSIANS]
set -euo pipefail
[ $# -ge 4 ] || { echo "usage: bench_ir.sh A_BIN B_BIN SCENE CKPT [GAUSSIANS]" >&2; exit 2; }
A=$1; B=$2; scene=$3; ckpt=$4; n=${5:-100000}
for f in "$A" "$B"; do [ -x "$f" ] || { echo "bench_ir: $f: not an executable" >&2; exit 1; }; done
for f in "$scene" "$ckpt"; do [ -f "$f" ] || { echo "bench_ir: $f: no such file" >&2; exit 1; }; done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for side in A B; do
    bin=$A; [ "$side" = B ] && bin=$B
    if ! bash "$(dirname "$0")/vg.sh" --tool=cachegrind --cache-sim=no --cachegrind-out-file="$tmp/$side.out" -- \
            "$bin" "$scene" "$ckpt" 1 1 "$n" > "$tmp/$side.json" 2> "$tmp/$side.err"; then
        echo "bench_ir: $bin failed under valgrind:" >&2; tail -5 "$tmp/$side.err" >&2; exit 1
    fi
    cg_annotate --auto=no --threshold=0 "$tmp/$side.out" > "$tmp/$side.txt"
done
/usr/bin/python3 - "$tmp" "$A" "$B" "$n" <<'PY'
import re, sys
tmp, A, B, n = sys.argv[1:]
# stage -> the functions (cg_annotate's file:function, OpenMP outlined bodies included) it runs
stages = [("project", r"project_forward"), ("bin_sort", r"bin_tiles|sort_keys"),
          ("blend_fwd", r"blend_forward"), ("loss", r"/loss\.c:"), ("blend_bwd", r"blend_backward"),
          ("project_bwd", r"project_backward|adam|optim\.c:"), ("geo8 (both projects)", r":geo8")]
def counts(path):
    fn = {}
    for line in open(path):
        m = re.match(r"^\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(\S+:\S+)\s*$", line)
        if m: fn[m.group(2)] = fn.get(m.group(2), 0) + int(m.group(1).replace(",", ""))
    return {s: sum(v for k, v in fn.items() if re.search(rx, k)) for s, rx in stages}
a, b = counts(f"{tmp}/A.txt"), counts(f"{tmp}/B.txt")
print(f"A = {A}\nB = {B}\n{n} Gaussians (0: all), 1 thread, one repeat (two forwards, one backward), instructions (cachegrind)\n")
print("| stage | A instructions | B instructions | B/A |")
print("|---|---|---|---|")
for s, _ in stages:
    print(f"| {s} | {a[s]:,} | {b[s]:,} | {b[s] / max(a[s], 1):.4f} |")
ta, tb = sum(a[s] for s, _ in stages), sum(b[s] for s, _ in stages)
print(f"| all stages | {ta:,} | {tb:,} | {tb / max(ta, 1):.4f} |")
PY
