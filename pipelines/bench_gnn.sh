#!/usr/bin/env bash
# make bench (GNN part): forward + backward of the appearance GNN (lib/priors/gnn.c, the paper's
# widths) on N' = 10k, 50k, 250k nodes of a noisy surface with the Mahalanobis k = 8 graph
# (tests/bench_gnn.c): median ms, cache and peak memory, and the growth exponent.
set -euo pipefail
out=${OUT:-results/bench}/gnn
BENCH=${BENCH_GNN_BIN:-build/tests/bench_gnn}
THREADS=${THREADS:-2}
mkdir -p "$out"
if [ -z "${REPORT_ONLY:-}" ]; then
    : > "$out/bench.jsonl"
    for n in ${GNN_NS:-10000 50000 250000}; do "$BENCH" "$THREADS" "${REPS:-3}" "$n" | tee -a "$out/bench.jsonl"; done
fi
/usr/bin/python3 - "$out" "${NOTE:-}" <<'PY'
import json, sys, math
out, note = sys.argv[1], sys.argv[2]
rows = [json.loads(l) for l in open(f"{out}/bench.jsonl")]
def slope(key):
    xs = [math.log(r["nodes"]) for r in rows]; ys = [math.log(max(r[key], 1e-6)) for r in rows]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
L = ["# GNN benchmark (GATv2 3 layers, hidden 64, heads 4/4/1, head MLP; 59 node / 5 edge features)", "",
     "Forward and backward of `lib/priors/gnn.c` on N' nodes of a noisy surface, graph = the Mahalanobis",
     f"k = 8 neighbourhood (K = 32), symmetrized, self loops; {rows[0]['threads']} thread(s), medians of "
     f"{rows[0]['repeats']} repeats. From `make bench` (`pipelines/bench_gnn.sh`).", ""]
if note: L += [note, ""]
L += ["| N' | edges | graph build s | forward ms | backward ms | total ms | us per node | cache MB | peak RSS MB |", "|---|---|---|---|---|---|---|---|---|"]
for r in rows:
    L.append(f"| {r['nodes']} | {r['edges']} | {r['graph_s']:.2f} | {r['forward_ms']:.1f} | {r['backward_ms']:.1f} | {r['total_ms']:.1f} | "
             f"{1e3 * r['total_ms'] / r['nodes']:.1f} | {r['cache_mb']:.0f} | {r['max_rss_mb']:.0f} |")
if len(rows) >= 2:
    L += ["", "Growth exponents (time ~ N'^e, least squares): forward %.2f, backward %.2f, total %.2f, graph build %.2f (paper: linear)."
          % (slope("forward_ms"), slope("backward_ms"), slope("total_ms"), slope("graph_s"))]
open(f"{out}/README.md", "w").write("\n".join(L) + "\n")
print("\n".join(L))
PY
