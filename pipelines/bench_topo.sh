#!/usr/bin/env bash
# make bench (topology part): one topology cycle on a synthetic sheet of N Gaussians
# (tests/bench_topo.c) for N = 10k, 100k, 1M: seconds per phase, peak RSS, and the growth
# exponent of each phase (least-squares slope of log time against log N).
set -euo pipefail
out=${OUT:-results/bench}/topo
BENCH=${BENCH_TOPO_BIN:-build/tests/bench_topo}
THREADS=${THREADS:-2}
mkdir -p "$out"
# REPORT_ONLY=1: rewrite README.md from an existing bench.jsonl
if [ -z "${REPORT_ONLY:-}" ]; then
    : > "$out/bench.jsonl"
    for n in ${TOPO_NS:-10000 100000 1000000}; do
        reps=3; [ "$n" -ge 1000000 ] && reps=1
        "$BENCH" "$n" "$THREADS" "$reps" | tee -a "$out/bench.jsonl"
    done
fi
/usr/bin/python3 - "$out" "${NOTE:-}" <<'PY'
import json, sys, math
out, note = sys.argv[1], sys.argv[2]
rows = [json.loads(l) for l in open(f"{out}/bench.jsonl")]
def slope(key):
    xs = [math.log(r["n"]) for r in rows]; ys = [math.log(max(r[key], 1e-6)) for r in rows]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
L = ["# Topology cycle benchmark (synthetic sheet, 504x378 hole cameras)", "",
     "One `topo_cycle` (lib/priors/topo.c) on a curved sheet of N Gaussians with a disc-shaped hole and",
     "N/5000 floater clusters, K = 100 candidates, k = 8 neighbours, 2 hole cameras between the",
     f"2 training cameras; {rows[0]['threads']} threads; medians over 3 repeats (1 at 1M). From `make bench`.", ""]
if note: L += [note, ""]
L += ["| N | graph s | components s | holes s | repair s | total s | pruned | boundary | fills | bridges | peak RSS MB |",
      "|---|---|---|---|---|---|---|---|---|---|---|"]
for r in rows:
    L.append(f"| {r['n']} | {r['s_graph']:.3f} | {r['s_components']:.4f} | {r['s_holes']:.3f} | {r['s_repair']:.4f} | "
             f"{r['s_total']:.3f} | {r['pruned_gaussians']} | {r['boundary_gaussians']} | {r['fills']} | {r['bridges']} | {r['peak_rss_mb']:.0f} |")
if len(rows) >= 2:
    L += ["", "Growth exponents (time ~ N^e, least squares over the rows): " +
          ", ".join(f"{k[2:]} {slope(k):.2f}" for k in ("s_graph", "s_components", "s_holes", "s_total")) + "."]
open(f"{out}/README.md", "w").write("\n".join(L) + "\n")
print("\n".join(L))
PY
