#!/usr/bin/env python3
"""flowinit_table.py RES OUT QUALITY "SCENES" VARIANT...: the flow-init comparison of
pipelines/flowinit.sh as RES/table.md, and each variant's records as RES/runs/<scene>_<variant>.json
(import.json with the depth-reference scores, init_val.json without per-view rows). A variant
whose folder is not in OUT is read back from its record in RES/runs (run folders do not
outlive their machine; the records are committed). Trained PSNR comes from the quality rows
whose import is the variant (QUALITY/<scene>_3v_<row>_s<seed>.json, the run records of
results/quality/runs; seed 0): the base's rows are ROWS, the best row's BEST_ROWS."""
import json, os, sys

# the quality.mk row whose import is the variant (pipelines/runs.mk)
ROWS = {"nexus": "nexusgs", "mv1": "nexusgs-mv1"}
# best is nexusgs-d995-p20 (the same flags, pipelines/runs.mk); best-<flow> its init variants
BEST_ROWS = {"nexus": ["best", "nexusgs-d995-p20"], **{v: [f"best-{v}"] for v in ("rlof", "deepflow", "sgbm", "sgbm-nospeckle", "sweep-mv1", "fill", "fillfar")}}


def trained(scene, rows):
    """val / test PSNR of the first of rows with a seed-0 record, or which is not run"""
    for row in rows:
        try:
            rj = json.load(open(os.path.join(quality, f"{scene}_3v_{row}_s0.json")))
            return f"{rj['val_psnr']:.2f} / {rj['psnr']:.2f}"
        except (OSError, KeyError, ValueError):
            pass
    return f"({rows[0]}: not run)"


res, out, quality, scenes = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split()
variants = sys.argv[5:]
os.makedirs(os.path.join(res, "runs"), exist_ok=True)
L = ["| scene | variant | import flags | pixels with a depth | points | ref. coverage | ref. median / p90 rel. depth error | "
     "within 1% | untrained val PSNR / SSIM | trained val / test PSNR (10k): base | best |",
     "|---|---|---|---|---|---|---|---|---|---|---|"]
for scene in scenes:
    for v in variants:
        d = os.path.join(out, scene, v)
        if os.path.isfile(os.path.join(d, "import.json")):
            imp = json.load(open(os.path.join(d, "import.json")))
            val = json.load(open(os.path.join(d, "init_val.json")))
            flags = open(os.path.join(d, "flags.txt")).read().strip()
        else:
            rec = json.load(open(os.path.join(res, "runs", f"{scene}_{v}.json")))
            imp, val, flags = rec["import"], rec["init_val"], rec["flags"]
        f, r = imp["flow"], imp["flow"]["ref"]
        kept = f["consist_kept"] if f["consist_checked"] and "--flow-consist" in flags else f["with_depth"]
        base = trained(scene, [ROWS[v]]) if v in ROWS else "-"
        best = trained(scene, BEST_ROWS[v]) if v in BEST_ROWS else "-"
        L.append(f"| {scene} | {v} | `{flags}` | {100 * kept / f['pixels']:.1f}% | {imp['points'] // 1000}k | "
                 f"{100 * r['coverage']:.1f}% of {r['samples']} | {r['median_rel_err']:.4f} / {r['p90_rel_err']:.4f} | "
                 f"{100 * r['within_1pct']:.1f}% | {val['psnr']:.2f} / {val['ssim']:.3f} | {base} | {best} |")
        val.pop("per_view", None)
        json.dump({"scene": scene, "variant": v, "flags": flags, "import": imp, "init_val": val},
                  open(os.path.join(res, "runs", f"{scene}_{v}.json"), "w"), indent=1)
open(os.path.join(res, "table.md"), "w").write("\n".join(L) + "\n")
print("\n".join(L))
