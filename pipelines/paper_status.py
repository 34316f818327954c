#!/usr/bin/env python3
"""pipelines/paper_status.py [RESULTS]: which runs of the paper-tables issue have a record.

Reads RESULTS/table2-paper/runs, RESULTS/ablation-paper/runs and RESULTS/table3-paper/runs
(default RESULTS=results) and prints, per table, the runs the issue asks for and the seeds
whose record is there. A record counts when it trained the row's own schedule from the start:
30000 iterations with densification to 30000 for the NexusGS family, and the iterations the
row's own schedule has for `3dgs` (10k, FSGS's setting), `3dgs-30k` (graphdeco's defaults)
and `best` (10k, chosen on the validation frames). Prints markdown; exits 0 either way (it is a report, not a test).
The last lines estimate what the missing runs cost: per run, the median core-hours of the
records of the same row and scene (any views, any seed), else of the same row; runs whose
row has no record yet are counted apart. Core-hours of runs that shared their cores are
what they took there, so the sum is a planning figure, not a benchmark.
"""
import collections
import glob
import json
import os
import statistics
import sys

res = sys.argv[1] if len(sys.argv) > 1 else "results"
OWN_ITERS = {"3dgs": 10000, "3dgs-30k": 30000, "best": 10000}
# the list (item 3): (table, scenes, views, methods, seeds)
WANT = [
    ("table2-paper", ["fern", "flower", "fortress", "room"], [3], ["nexusgs", "tasgs", "best"], [0, 1, 2]),
    ("table2-paper", ["fern", "flower", "fortress", "room"], [3], ["3dgs", "3dgs-30k"], [0]),
    ("table2-paper", ["fern", "flower"], [6, 9], ["nexusgs", "tasgs"], [0]),
    ("ablation-paper", ["fern", "flower"], [3], ["nexusgs", "opacity", "topo", "gnn", "tasgs"], [0]),
    ("table3-paper", ["bonsai"], [12, 24], ["3dgs", "nexusgs", "tasgs"], [0]),
]
from row_aliases import SAME   # rows whose runs are another row's flags under a grid name
# the ablation's runs live in Table 2's folder (pipelines/ablation.mk): both are read for both
SHARED = {"ablation-paper": ["ablation-paper", "table2-paper"], "table2-paper": ["table2-paper", "ablation-paper"]}


def counts(r):
    m = SAME.get(r["method"], r["method"])
    it = r.get("iters")
    if m in OWN_ITERS:
        return it == OWN_ITERS[m]
    sch = r.get("schedule") or {}
    return it == 30000 and sch.get("densify_until", 30000) == 30000


have = collections.defaultdict(set)
hours = {}   # (row, scene, views, seed): core-hours; a record copied into both folders is one key
for table in {w[0] for w in WANT}:
    for folder in SHARED.get(table, [table]):
        for f in glob.glob(os.path.join(res, folder, "runs", "*_s*.json")):
            try:
                r = json.load(open(f))
            except (OSError, ValueError):
                continue
            if not all(k in r for k in ("method", "scene", "views", "seed")) or not counts(r):
                continue
            m = SAME.get(r["method"], r["method"])
            have[(table, m, r["scene"], r["views"])].add(r["seed"])
            if (r.get("core_hours") or 0) > 0:
                hours[(m, r["scene"], r["views"], r["seed"])] = r["core_hours"]

total = done = 0
est, est_n, unknown = 0.0, 0, []
missing = set()   # a run two tables share (the ablation's base and TAS-GS rows) is estimated once
out = []
for table, scenes, views, methods, seeds in WANT:
    out.append(f"\n{table} (seeds {', '.join(map(str, seeds))}):\n")
    out.append("| method | views | " + " | ".join(scenes) + " |")
    out.append("|---|---|" + "---|" * len(scenes))
    for v in views:
        for m in methods:
            cells = []
            for sc in scenes:
                got = have[(table, m, sc, v)]
                n = sum(s in got for s in seeds)
                total += len(seeds); done += n
                for s in seeds:
                    if s in got or (m, sc, v, s) in missing:
                        continue
                    missing.add((m, sc, v, s))
                    c = [h for k, h in hours.items() if k[:2] == (m, sc)] or [h for k, h in hours.items() if k[0] == m]
                    if c:
                        est += statistics.median(c); est_n += 1
                    else:
                        unknown.append(f"{m} {sc} {v}v s{s}")
                cells.append(f"{n}/{len(seeds)}" + ("" if n == len(seeds) else " (missing " + ",".join(f"s{s}" for s in seeds if s not in got) + ")"))
            out.append(f"| {m} | {v} | " + " | ".join(cells) + " |")
print(f"# The paper-tables issue's runs with a record: {done} of {total}")
print("\n".join(out))
print(f"\nMissing: {total - done} runs ({len(missing)} different ones). {est_n} of them, estimated from their row's records (any views; the same scene "
      f"where there is one): about {est:.1f} core-hours." + (f" No record of their row yet: {', '.join(unknown)}." if unknown else ""))
