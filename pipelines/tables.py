#!/usr/bin/python3
"""tables.py TARGET RESULTS_DIR RUN.json...: RESULTS_DIR/table.md and table.csv for one of
the pipelines (table2: LLFF, table3: Mip-NeRF 360, ablation, quality: the base-quality rows) from the runs that exist: one
row per scene x views x method (mean +- std over the seeds run, and how many), then the
mean over the scenes present (LLFF: over the benchmark-format scenes apart from all of them)
beside the paper's number for the same row where this project quotes it, and the paired
differences of rows over the (scene, seed) pairs both ran. The paper averages 8 LLFF / 7-9
Mip-NeRF 360 scenes; we average what is present."""
import collections, csv, json, math, os, sys

target, res, runs = sys.argv[1], sys.argv[2], [r for r in sys.argv[3:] if os.path.exists(r)]
ORDER = ["3dgs", "3dgs-30k", "nexusgs", "nexusgs-dropout", "nexusgs-decay", "opacity", "topo", "gnn", "tasgs"]
NAME = {"3dgs": "3DGS", "3dgs-30k": "3DGS (graphdeco, 30k)", "nexusgs": "NexusGS base", "opacity": "+ L_opacity", "topo": "+ topology",
        "gnn": "+ appearance GNN", "nexusgs-dropout": "NexusGS + dropout", "nexusgs-decay": "NexusGS + opacity decay", "tasgs": "TAS-GS" if target != "ablation" else "+ SRB (TAS-GS)"}
# the paper's numbers (PSNR, SSIM) as quoted in this project's issues and ../shared/README.md;
# a row not quoted there prints n/a
PAPER = {"table2": {("3dgs", 3): (19.22, None), ("3dgs", 9): (25.44, None), ("nexusgs", 3): (21.03, 0.737),
                    ("tasgs", 3): (21.52, None)},
         "ablation": {("nexusgs", 3): (21.03, 0.737), ("opacity", 3): (21.12, None), ("tasgs", 3): (21.52, None)},
         "table3": {}, "quality": {("nexusgs", 3): (21.03, 0.737)}}[target]
SCENES = {"table2": "8 LLFF scenes", "ablation": "8 LLFF scenes", "table3": "the Mip-NeRF 360 scenes",
          "quality": "8 LLFF scenes"}[target]
recs = [json.load(open(r)) for r in runs]
# rows that are another row's flags under a grid name (row_aliases.py): a run of the grid row
# counts as a seed of the named row where that row has no run of the seed and its train flags
# are the named row's (checked against the named row's own records)
from row_aliases import SAME
def train_flags(r):
    cmd = next((c for c in r.get("commands", []) if "/train " in c), "")
    t = cmd.split()
    keep, skip = [], {"--scene", "--out", "--seed", "--threads", "--resume", "--events", "--save-every"}
    i = 0
    while i < len(t):
        if t[i] in skip: i += 2; continue
        if t[i].startswith("--"): keep.append(t[i])
        elif keep: keep[-1] += "=" + str(float(t[i])) if t[i].replace(".", "", 1).isdigit() else "=" + t[i]
        i += 1
    return sorted(keep)
have = {(r["method"], r["views"], r["iters"], r["scene"], r["seed"]) for r in recs}
for r in list(recs):
    m = SAME.get(r["method"])
    if not m or (m, r["views"], r["iters"], r["scene"], r["seed"]) in have: continue
    own = [o for o in recs if o["method"] == m and o["iters"] == r["iters"]]
    if own and all(train_flags(o) == train_flags(r) for o in own):
        recs.append(dict(r, method=m, alias_of=f"{r['scene']}_{r['views']}v_{r['method']}_s{r['seed']}"))
by = collections.defaultdict(list)
for r in recs:
    by[(r["method"], r["views"], r["iters"], r["scene"])].append(r)
key = lambda k: (k[1], ORDER.index(k[0]) if k[0] in ORDER else len(ORDER), k[0]) + tuple(k[2:])
def ms(v):
    v = [x for x in v if x is not None]
    if not v: return None, None
    m = sum(v) / len(v)
    return m, (math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0)
def f(m, s, d):
    return "n/a" if m is None else (f"{m:.{d}f}" if not s else f"{m:.{d}f} ± {s:.{d}f}")
name = lambda m: NAME.get(m, m)
rows, out = [], ["| method | views | iters | scene | seeds | PSNR | SSIM | LPIPS | val PSNR | boundary PSNR | worst test view | Gaussians | model MB | train s | core-h |",
                 "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
part = False
for (meth, v, it, sc), g in sorted(by.items(), key=lambda kv: key(kv[0])):
    p, s, l = ms([x["psnr"] for x in g]), ms([x["ssim"] for x in g]), ms([x["lpips"] for x in g])
    vp, w = ms([x.get("val_psnr") for x in g]), ms([min(pv["psnr"] for pv in x["per_view"]) for x in g])
    n, b, t = ms([x["n_gaussians"] for x in g]), ms([x["model_bytes"] for x in g]), ms([x["train_seconds"] for x in g])
    bp, ch = ms([x.get("boundary_psnr") for x in g]), ms([x.get("core_hours") for x in g])
    # >= where a record's seconds cover only part of its training: fewer iterations timed than
    # trained (run_record.py's train_iters_timed) and no lost attempt recorded for the rest
    ge = ">= " if any(x.get("train_iters_timed", x["iters"]) < x["iters"] and not x.get("train_attempts_lost") for x in g) else ""
    part |= bool(ge)
    out.append(f"| {name(meth)} | {v} | {it} | {sc} | {len(g)} | {f(*p, 2)} | {f(*s, 3)} | {f(*l, 3)} | {f(*vp, 2)} | {f(*bp, 2)} | {f(*w, 2)} | "
               f"{n[0]:.0f} | {b[0] / 1e6:.1f} | {ge}{t[0]:.0f} | {ge}{f(ch[0], 0, 2)} |")
    rows.append([meth, v, it, sc, len(g), p[0], p[1], s[0], s[1], l[0], n[0], b[0], t[0], vp[0]])
out += ["", f"Mean over the scenes present (the paper: {SCENES}):", "",
        "| method | views | iters | scenes | PSNR | SSIM | " + ("delta PSNR | " if target == "ablation" else "") + "paper PSNR | paper SSIM |",
        "|---|---|---|---|---|---|" + ("---|" if target == "ablation" else "") + "---|---|"]
# the scene's layout, from its import command: the LLFF benchmark format (--llff: the poses
# the published numbers use) or a COLMAP model (--colmap: our own poses, comparable between
# our methods only); LLFF means are given over the benchmark scenes apart from all of them
def layout(r):
    imp = next((c for c in r.get("commands", []) if "colmap-import" in c), "")
    return "colmap" if " --colmap " in imp else "llff"
scenes, lay = collections.defaultdict(list), {}
for (meth, v, it, sc), g in by.items():
    scenes[(meth, v, it)].append((sc, sum(x["psnr"] for x in g) / len(g), sum(x["ssim"] for x in g) / len(g)))
    lay[sc] = layout(g[0])
subsets = lambda g: ([[x for x in g if lay[x[0]] == "llff"], g] if target != "table3" and
                     any(lay[x[0]] == "colmap" for x in g) and any(lay[x[0]] == "llff" for x in g) else [g])
prev = {}
for (meth, v, it), g0 in sorted(scenes.items(), key=lambda kv: key(kv[0])):
    for g in subsets(g0):
        pp, mp = PAPER.get((meth, v), (None, None)), sum(x[1] for x in g) / len(g)
        sn = sorted(x[0] for x in g)
        d = ""
        if target == "ablation":   # against the row above, over the same scenes
            d = "- | " if (v, tuple(sn)) not in prev else f"{mp - prev[(v, tuple(sn))]:+.2f} | "
        prev[(v, tuple(sn))] = mp
        out.append(f"| {name(meth)} | {v} | {it} | {', '.join(sn)} | {mp:.2f} | "
                   f"{sum(x[2] for x in g) / len(g):.3f} | {d}{f(pp[0], 0, 2)} | {f(pp[1], 0, 3)} |")
# paired comparisons over the (scene, seed) pairs both rows ran, against the seed spread
# (the mean over scenes of the per-scene std of either row's seeds, where it has two or more)
PAIRS = [("tasgs", "nexusgs"), ("best", "nexusgs"), ("nexusgs-decay-dropout", "nexusgs"), ("tasgs-decay-dropout", "best")]
pair_lines = []
for a, b in PAIRS:
    for v, ita in sorted({(k[1], k[2]) for k in by if k[0] == a}):
        itb = max((k[2] for k in by if k[0] == b and k[1] == v), default=None)   # b at its longest schedule
        ra = {(x["scene"], x["seed"]): x for k, g in by.items() if k[:3] == (a, v, ita) for x in g}
        rb = {(x["scene"], x["seed"]): x for k, g in by.items() if k[:3] == (b, v, itb) for x in g}
        common = sorted(set(ra) & set(rb))
        if not common: continue
        dd = [ra[c]["psnr"] - rb[c]["psnr"] for c in common]
        dv = [ra[c]["val_psnr"] - rb[c]["val_psnr"] for c in common if ra[c].get("val_psnr") and rb[c].get("val_psnr")]
        stds = [ms([x["psnr"] for x in g])[1] for k, g in by.items() if k[:3] in ((a, v, ita), (b, v, itb)) and len(g) > 1]
        spread = sum(stds) / len(stds) if stds else None
        md, sd = ms(dd)
        verdict = "no seed spread yet (one seed per scene)" if spread is None else \
                  ("outside" if abs(md) > spread else "inside") + f" the seed spread ({spread:.2f})"
        pair_lines.append(f"| {name(a)} ({ita}) - {name(b)} ({itb}) | {v} | {len(common)} | {', '.join(f'{c[0]} s{c[1]}' for c in common)} | "
                          f"{md:+.2f} | {f(sd, 0, 2) if len(dd) > 1 else 'n/a'} | {format(ms(dv)[0], '+.2f') if dv else 'n/a'} | {verdict} |")
if pair_lines:
    out += ["", "Paired differences over the (scene, seed) pairs both rows ran (test PSNR; val: the validation frames):", "",
            "| pair (iterations) | views | pairs | which | mean test delta | std | mean val delta | against the seed spread |",
            "|---|---|---|---|---|---|---|---|"] + pair_lines
alias = sorted(f"{r['alias_of']} as {r['method']}" for r in recs if "alias_of" in r)
if alias:
    out += ["", "Counted as seeds of the row their flags are (train's flags compared with that row's own runs): " +
            ", ".join(alias) + "."]
if part:
    out += ["", "'>=' train seconds and core-hours: a record of the row counts only part of its training (an",
            "attempt killed with its machine before stage.sh recorded such attempts; train_iters_timed < iters)."]
out += ["", "LPIPS is n/a where eval-metrics ran without a weights file (see README); 'n/a' paper cells",
        "are numbers not quoted in this project's issues."]
if target == "ablation":
    out += ["The paper's + L_opacity cell is its claimed +0.09 dB over the base; its other middle rows are not quoted."]
os.makedirs(res, exist_ok=True)
open(os.path.join(res, "table.md"), "w").write("\n".join(out) + "\n")
with open(os.path.join(res, "table.csv"), "w", newline="") as fh:
    w = csv.writer(fh)
    w.writerow(["method", "views", "iters", "scene", "seeds", "psnr", "psnr_std", "ssim", "ssim_std", "lpips", "n_gaussians", "model_bytes", "train_seconds", "val_psnr"])
    w.writerows(rows)
print("\n".join(out))
