#!/usr/bin/env python3
"""flowinit_table.py RES OUT QUALITY "SCENES" VARIANT...: the flow-init comparison of
pipelines/flowinit.sh as RES/table.md, and each variant's records as RES/runs/<scene>_<variant>.json
(import.json with the depth-reference scores, init_val.json without per-view rows). Trained
PSNR comes from the quality row of the variant (QUALITY/<scene>_3v_<row>_s0/run.json) when
there is one: the row names are ROWS below."""
import json, os, sys

# the quality.mk row whose import is the variant (pipelines/runs.mk)
ROWS = {"nexus": "nexusgs", "mv1": "nexusgs-mv1"}

res, out, quality, scenes = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split()
variants = sys.argv[5:]
os.makedirs(os.path.join(res, "runs"), exist_ok=True)
L = ["| scene | variant | import flags | pixels with a depth | points | ref. coverage | ref. median / p90 rel. depth error | "
     "within 1% | untrained val PSNR / SSIM | trained val / test PSNR (10k) |",
     "|---|---|---|---|---|---|---|---|---|---|"]
for scene in scenes:
    for v in variants:
        d = os.path.join(out, scene, v)
        imp = json.load(open(os.path.join(d, "import.json")))
        val = json.load(open(os.path.join(d, "init_val.json")))
        flags = open(os.path.join(d, "flags.txt")).read().strip()
        f, r = imp["flow"], imp["flow"]["ref"]
        kept = f["consist_kept"] if f["consist_checked"] and "--flow-consist" in flags else f["with_depth"]
        trained = "-"
        row = ROWS.get(v)
        if row:
            rd = os.path.join(quality, f"{scene}_3v_{row}_s0")
            try:
                rj = json.load(open(os.path.join(rd, "run.json")))
                trained = f"{rj['val_psnr']:.2f} / {rj['psnr']:.2f}"
            except (OSError, KeyError, ValueError):
                trained = f"({row}: not run)"
        L.append(f"| {scene} | {v} | `{flags}` | {100 * kept / f['pixels']:.1f}% | {imp['points'] // 1000}k | "
                 f"{100 * r['coverage']:.1f}% of {r['samples']} | {r['median_rel_err']:.4f} / {r['p90_rel_err']:.4f} | "
                 f"{100 * r['within_1pct']:.1f}% | {val['psnr']:.2f} / {val['ssim']:.3f} | {trained} |")
        val.pop("per_view", None)
        json.dump({"scene": scene, "variant": v, "flags": flags, "import": imp, "init_val": val},
                  open(os.path.join(res, "runs", f"{scene}_{v}.json"), "w"), indent=1)
open(os.path.join(res, "table.md"), "w").write("\n".join(L) + "\n")
print("\n".join(L))
