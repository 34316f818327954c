#!/usr/bin/python3
"""run_record.py RUNDIR SCENE VIEWS METHOD SEED OUT.json: one pipelines/*.mk run as one JSON
record: the test-view metrics, the validation frames' (val_psnr...), the import and train summaries, every stage's wall time and peak
memory (stages.jsonl, all attempts), the command lines (commands.txt) and the code version."""
import json, sys
rundir, scene, views, method, seed, out = sys.argv[1:7]
load = lambda n: json.load(open(f"{rundir}/{n}"))
m, t, imp = load("metrics.json"), load("train.json"), load("import.json")
stages = [json.loads(l) for l in open(f"{rundir}/stages.jsonl") if l.strip()]
rec = {"method": method, "scene": scene, "views": int(views), "seed": int(seed), "iters": t["iter"],
       "psnr": m["psnr"], "ssim": m["ssim"], "lpips": m.get("lpips"), "n_gaussians": m["n_gaussians"],
       "model_bytes": m["model_bytes"], "init_points": imp.get("points"), "train_seconds": t["train_seconds"],
       "render_ms": m["render_ms"], "per_view": m["per_view"], "stages": {},
       "git": sorted({s["git"] for s in stages}), "commands": [c for c in open(f"{rundir}/commands.txt").read().split("\n") if c]}
# the validation frames (neither test nor training views), where choices are made
import os.path
if os.path.exists(f"{rundir}/val_metrics.json"):
    v = load("val_metrics.json")
    rec.update({"val_psnr": v["psnr"], "val_ssim": v["ssim"], "val_views": v["views"], "val_per_view": v["per_view"]})
# a stage's wall time is that of the attempts that made its current output: the last
# successful attempt and the interrupted ones just before it (a train and its resumes),
# summed; a stage redone after success starts again. train_seconds is the train stage's so
# summed wall time (loading and checkpoint saves included); train_loop_seconds is train's
# own loop time of its last attempt.
for st in stages:
    e = rec["stages"].get(st["stage"])
    if e is None or e.pop("_done", False):
        e = rec["stages"][st["stage"]] = {"seconds": 0.0, "peak_rss_mb": 0.0, "attempts": 0}
    e["seconds"] = round(e["seconds"] + st["seconds"], 2)
    e["peak_rss_mb"] = max(e["peak_rss_mb"], round(st["peak_rss_kb"] / 1024, 1))
    e["attempts"] += 1
    if st["rc"] == 0: e["_done"] = True
for e in rec["stages"].values(): e.pop("_done", None)
rec["train_loop_seconds"] = t["train_seconds"]
if "train" in rec["stages"]:
    rec["train_seconds"] = rec["stages"]["train"]["seconds"]
json.dump(rec, open(out + ".tmp", "w"), indent=1)
import os
os.replace(out + ".tmp", out)
print(f"{method} {scene} {views}v seed {seed}: PSNR {m['psnr']:.2f} SSIM {m['ssim']:.3f} N {m['n_gaussians']}")
