#!/usr/bin/python3
"""Collect result JSON files of a folder into table.md (one row per run, plus means)."""
import json, sys, glob, os, collections
folder = sys.argv[1]
rows = []
for f in sorted(glob.glob(os.path.join(folder, "*.json"))):
    r = json.load(open(f))
    stem = os.path.splitext(os.path.basename(f))[0]   # its contact sheet, from make figures
    r["_figure"] = f"[sheet](figures/{stem}.png)" if os.path.exists(os.path.join(folder, "figures", stem + ".png")) else "-"
    rows.append(r)
rows.sort(key=lambda r: (r["method"], r.get("init", ""), r["views"], r["scene"]))
out = ["| method | init | scene | views | iters | seed | PSNR | SSIM | LPIPS | boundary PSNR enet / graph | Gaussians | init points | train s | ms/iter | figure | note |",
       "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
fmt = lambda v, f: "-" if v is None else format(v, f)
for r in rows:
    out.append(f"| {r['method']} | {r.get('init','')} | {r['scene']} | {r['views']} | {r['iters']} | {r['seed']} | "
               f"{r['psnr']:.2f} | {r['ssim']:.3f} | {fmt(r.get('lpips'), '.3f').replace('-', 'n/a')} | "
               f"{' / '.join(fmt(r.get('boundary_psnr', {}).get(k), '.2f') for k in ('enet', 'graph'))} | {r['n_gaussians']} | {r.get('init_points','')} | "
               f"{fmt(r.get('train_seconds', r.get('train_seconds_2000_to_end')), '.0f')} | {fmt(r.get('ms_per_iter'), '.1f')} | {r['_figure']} | {r.get('status', '')} |")
groups = collections.defaultdict(list)
for r in rows:
    groups[(r["method"], r.get("init", ""), r["views"], "partial" if "status" in r else "complete")].append(r)
out += ["", "Means over the scenes present:", "", "| method | init | views | runs | scenes | mean PSNR | mean SSIM | mean boundary PSNR enet / graph |", "|---|---|---|---|---|---|---|---|"]
for (m, i, v, c), g in sorted(groups.items()):
    out.append(f"| {m} | {i} | {v} | {c} | {', '.join(x['scene'] + ' @' + str(x['iters']) for x in g)} | {sum(x['psnr'] for x in g)/len(g):.2f} | "
               f"{sum(x['ssim'] for x in g)/len(g):.3f} | " + " / ".join(
                   fmt(sum(x['boundary_psnr'][k] for x in g) / len(g) if all(k in x.get('boundary_psnr', {}) for x in g) else None, '.2f')
                   for k in ('enet', 'graph')) + " |")
out += ["", "Figures: each sheet has a row per test view: ground truth | render | absolute error (heat map,",
        "black 0 to bright 64/255 and above) | inverse depth (heat map of the 2nd-98th percentile, black where",
        "alpha < 0.5); panels at 1/3 of 504x378. `make figures` redraws them from the runs' checkpoints."]
open(os.path.join(folder, "table.md"), "w").write("\n".join(out) + "\n")
print("\n".join(out))
