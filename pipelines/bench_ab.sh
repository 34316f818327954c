#!/usr/bin/env bash
# make bench-ab BASE=path/to/old/bench: a paired comparison of two benchmark binaries on one
# model, for machines whose speed drifts from minute to minute (shared hosts). Each round
# runs A, B, B, A with REPEATS repeats each; per stage the ratio B/A of the round's means,
# and the median of those ratios over the rounds (with their range). A drift that lasts
# longer than a round cancels in its ratio. STAT=min compares instead each round's fastest
# repeat of each stage (the bench's min_ fields; with BENCH_VIEW=k every repeat renders
# view k, so the minimum is the least disturbed run of one workload).
#   usage: bench_ab.sh A_BIN B_BIN SCENE CKPT [THREADS] [GAUSSIANS] [ROUNDS] [REPEATS]
set -euo pipefail
[ $# -ge 4 ] || { echo "usage: bench_ab.sh A_BIN B_BIN SCENE CKPT [THREADS] [GAUSSIANS] [ROUNDS] [REPEATS]" >&2; exit 2; }
A=$1; B=$2; scene=$3; ckpt=$4; threads=${5:-2}; n=${6:-100000}; rounds=${7:-5}; reps=${8:-5}
for f in "$A" "$B"; do [ -x "$f" ] || { echo "bench_ab: $f: not an executable" >&2; exit 1; }; done
for f in "$scene" "$ckpt"; do [ -f "$f" ] || { echo "bench_ab: $f: no such file" >&2; exit 1; }; done
log=$(mktemp)
trap 'rm -f "$log"' EXIT
for r in $(seq "$rounds"); do
    for side in A B B A; do
        bin=$A; [ "$side" = B ] && bin=$B
        echo "$r $side $("$bin" "$scene" "$ckpt" "$threads" "$reps" "$n")" >> "$log"
    done
done
/usr/bin/python3 - "$log" "$A" "$B" "$threads" "$n" "$rounds" "$reps" "${STAT:-mean}" <<'PY'
import json, sys, statistics as st
log, A, B, threads, n, rounds, reps, stat = sys.argv[1:]
runs = {}
for line in open(log):
    r, side, j = line.split(' ', 2)
    runs.setdefault(int(r), {}).setdefault(side, []).append(json.loads(j))
keys = ['ms_project', 'ms_bin_sort', 'ms_blend_fwd', 'ms_loss', 'ms_blend_bwd', 'ms_project_bwd_adam', 'ms_iter']
agg, pre = (min, 'min_') if stat == 'min' else (st.mean, 'ms_')
print(f"A = {A}\nB = {B}\n{n} Gaussians (0: all), {threads} threads, {rounds} rounds of A B B A, {reps} repeats each; per round: the {stat} of the runs' {'fastest repeats' if stat == 'min' else 'medians'}\n")
print("| stage | A ms (median of rounds) | B ms | B/A (median) | B/A range |")
print("|---|---|---|---|---|")
for k in keys:
    f = pre + k[3:]
    a = [agg(x[f] for x in runs[r]['A']) for r in sorted(runs)]
    b = [agg(x[f] for x in runs[r]['B']) for r in sorted(runs)]
    q = [y / max(x, 1e-9) for x, y in zip(a, b)]
    print(f"| {k[3:]} | {st.median(a):.2f} | {st.median(b):.2f} | {st.median(q):.3f} | {min(q):.3f}-{max(q):.3f} |")
PY
