#!/usr/bin/python3
"""table2.py RESULTS_DIR RUN.json...: results/table2/table.md and table.csv from the runs of
pipelines/table2.mk that exist: one row per scene x views x method (mean +- std over the
seeds run, and how many), then the mean over the scenes present, beside the paper's numbers
where we have them. The paper averages the 8 LLFF scenes; we average what is present."""
import collections, csv, json, math, os, sys

res, runs = sys.argv[1], [r for r in sys.argv[2:] if os.path.exists(r)]
# the paper's LLFF rows as quoted in this project's issues (PSNR, SSIM); others not quoted
PAPER = {("3dgs", 3): (19.22, None), ("3dgs", 9): (25.44, None), ("nexusgs", 3): (21.03, 0.737)}
recs = [json.load(open(r)) for r in runs]
by = collections.defaultdict(list)
for r in recs:
    by[(r["method"], r["views"], r["scene"])].append(r)
def ms(v):
    v = [x for x in v if x is not None]
    if not v: return None, None
    m = sum(v) / len(v)
    return m, (math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0)
def f(m, s, d):
    return "n/a" if m is None else (f"{m:.{d}f}" if not s else f"{m:.{d}f} ± {s:.{d}f}")
rows, out = [], ["| method | views | scene | seeds | PSNR | SSIM | LPIPS | Gaussians | train s |", "|---|---|---|---|---|---|---|---|---|"]
for (meth, v, sc), g in sorted(by.items()):
    p, s, l = ms([x["psnr"] for x in g]), ms([x["ssim"] for x in g]), ms([x["lpips"] for x in g])
    n, t = ms([x["n_gaussians"] for x in g]), ms([x["train_seconds"] for x in g])
    out.append(f"| {meth} | {v} | {sc} | {len(g)} | {f(*p, 2)} | {f(*s, 3)} | {f(*l, 3)} | {n[0]:.0f} | {t[0]:.0f} |")
    rows.append([meth, v, sc, len(g), p[0], p[1], s[0], s[1], l[0], n[0], t[0]])
out += ["", "Mean over the scenes present (the paper: all 8 LLFF scenes):", "",
        "| method | views | scenes | PSNR | SSIM | paper PSNR | paper SSIM |", "|---|---|---|---|---|---|---|"]
scenes = collections.defaultdict(list)
for (meth, v, sc), g in by.items():
    scenes[(meth, v)].append((sc, sum(x["psnr"] for x in g) / len(g), sum(x["ssim"] for x in g) / len(g)))
for (meth, v), g in sorted(scenes.items()):
    pp = PAPER.get((meth, v), (None, None))
    out.append(f"| {meth} | {v} | {', '.join(sorted(x[0] for x in g))} | {sum(x[1] for x in g) / len(g):.2f} | "
               f"{sum(x[2] for x in g) / len(g):.3f} | {f(pp[0], 0, 2)} | {f(pp[1], 0, 3)} |")
out += ["", "LPIPS is n/a where eval-metrics ran without a weights file (see README); 'n/a' paper cells",
        "are numbers not quoted in this project's issues."]
os.makedirs(res, exist_ok=True)
open(os.path.join(res, "table.md"), "w").write("\n".join(out) + "\n")
with open(os.path.join(res, "table.csv"), "w", newline="") as fh:
    w = csv.writer(fh)
    w.writerow(["method", "views", "scene", "seeds", "psnr", "psnr_std", "ssim", "ssim_std", "lpips", "n_gaussians", "train_seconds"])
    w.writerows(rows)
print("\n".join(out))
