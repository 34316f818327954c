#!/usr/bin/env python3
"""flowinit_table.py OUTDIR NAME=RUNSDIR=FLAGS...: the NexusGS base (3 views) under flow-init
variants: test PSNR/SSIM/N of each run's run.json, and the init's pixel counts and flow time
from the import log, the untrained init's test PSNR (init_metrics.json). Writes OUTDIR/table.md
and copies each run.json and init_metrics.json to OUTDIR/runs/."""
import json, os, re, shutil, sys

out = sys.argv[1]
os.makedirs(os.path.join(out, "runs"), exist_ok=True)
rows = []
for spec in sys.argv[2:]:
    name, runs, flags = spec.split("=", 2)
    per = {}
    for scene in ("fern", "flower"):
        d = os.path.join(runs, f"{scene}_3v_nexusgs_s0")
        r = json.load(open(os.path.join(d, "run.json")))
        log = open(os.path.join(d, "log.txt")).read()
        m = re.search(r"flow init: (\d+) of (\d+) training-view pixels have a depth \(([\d.]+)%; "
                      r"epipolar filter kept ([\d.]+)%.*?flow ([\d.]+) s", log)
        init = json.load(open(os.path.join(d, "init_metrics.json")))
        per[scene] = dict(psnr=r["psnr"], ssim=r["ssim"], n=r["n_gaussians"], init_psnr=init["psnr"], kept=float(m.group(3)),
                          epi=float(m.group(4)), flow_s=float(m.group(5)))
        shutil.copy(os.path.join(d, "run.json"), os.path.join(out, "runs", f"{name}_{scene}.json"))
        shutil.copy(os.path.join(d, "init_metrics.json"), os.path.join(out, "runs", f"{name}_{scene}_init.json"))
    rows.append((name, flags, per))
L = ["| variant | import flags | fern PSNR / SSIM / N | flower PSNR / SSIM / N | mean PSNR | init PSNR, untrained (fern / flower) | pixels with a depth (fern / flower) | epipolar filter kept | flow s |",
     "|---|---|---|---|---|---|---|---|---|"]
for name, flags, p in rows:
    f, w = p["fern"], p["flower"]
    L.append(f"| {name} | `{flags}` | {f['psnr']:.2f} / {f['ssim']:.3f} / {f['n'] // 1000}k | "
             f"{w['psnr']:.2f} / {w['ssim']:.3f} / {w['n'] // 1000}k | {(f['psnr'] + w['psnr']) / 2:.2f} | "
             f"{f['init_psnr']:.2f} / {w['init_psnr']:.2f} | "
             f"{f['kept']:.1f}% / {w['kept']:.1f}% | {f['epi']:.1f}% / {w['epi']:.1f}% | {f['flow_s']:.1f} / {w['flow_s']:.1f} |")
open(os.path.join(out, "table.md"), "w").write("\n".join(L) + "\n")
print("\n".join(L))
