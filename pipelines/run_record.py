#!/usr/bin/python3
"""run_record.py RUNDIR SCENE VIEWS METHOD SEED OUT.json: one pipelines/*.mk run as one JSON
record: the test-view metrics (boundary PSNR included), the validation frames' (val_psnr...), the
import and train summaries, the schedule trained, each prior's mechanism (per topology cycle, per
GNN refinement: events.jsonl), every stage's wall time and peak memory (stages.jsonl, all
attempts), the command lines (commands.txt) and the code version."""
import json, os, sys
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
if os.path.exists(f"{rundir}/val_metrics.json"):
    v = load("val_metrics.json")
    rec.update({"val_psnr": v["psnr"], "val_ssim": v["ssim"], "val_views": v["views"], "val_per_view": v["per_view"]})
def last_output(attempts, done):
    """the attempts that made a stage's current output: those after the last completed one
    before the end (an attempt redone after a completion starts again)"""
    group = []
    for a in attempts:
        if group and done(group[-1]): group = []
        group.append(a)
    return group
# a stage's wall time is that of the attempts that made its current output: the last
# successful attempt and the interrupted ones just before it (a train and its resumes),
# summed. train_seconds is the train stage's so summed wall time (loading and checkpoint
# saves included); train_loop_seconds is train's own loop time of its last attempt.
for name in dict.fromkeys(st["stage"] for st in stages):
    e = rec["stages"][name] = {"seconds": 0.0, "peak_rss_mb": 0.0, "attempts": 0}
    for st in last_output([st for st in stages if st["stage"] == name], lambda st: st["rc"] == 0):
        e["seconds"] = round(e["seconds"] + st["seconds"], 2)
        e["peak_rss_mb"] = max(e["peak_rss_mb"], round(st["peak_rss_kb"] / 1024, 1))
        e["attempts"] += 1
rec["train_loop_seconds"] = t["train_seconds"]
# the iterations that the recorded train attempts trained (each report's train_seconds over its
# ms_per_iter, over the reports of the attempts that made the checkpoint). Fewer than iters
# where an attempt was killed without a report: its time is in train_seconds if stage.sh
# recorded it (train_attempts_lost, rc 137 "lost"), and missing from it if the attempt
# predates those records (train_attempts_lost 0).
if os.path.exists(f"{rundir}/train.attempts.jsonl"):
    reports = [json.loads(l) for l in open(f"{rundir}/train.attempts.jsonl") if l.strip()]
    group = last_output(reports, lambda a: not a.get("interrupted", False))
    rec["train_iters_timed"] = sum(round(a["train_seconds"] * 1e3 / a["ms_per_iter"]) for a in group if a.get("ms_per_iter"))
    rec["train_attempts_lost"] = sum(1 for st in stages if st["stage"] == "train" and st.get("lost"))
# the schedule trained (train's options in force: a resumed run's are its checkpoint's) and each
# prior's mechanism: train.json's summaries, and events.jsonl (train --events) per cycle/refinement
for k in ("schedule", "opacity", "kept_by_score", "nonfinite_gaussians_removed", "coarse"):
    if k in t: rec[k] = t[k]
if "sem" in t:
    rec["srb"] = {k: t["sem"][k] for k in ("from", "steps", "classes_present", "rare", "rare_share", "boundary_share") if k in t["sem"]}
for k in ("boundary_psnr", "boundary_fraction"):
    if k in m: rec[k] = m[k]
if os.path.exists(f"{rundir}/events.jsonl"):
    ev = [json.loads(l) for l in open(f"{rundir}/events.jsonl") if l.strip()]
    grace = {e["data"]["cycle"]: e["data"]["tagged"] for e in ev if e["event"] == "topo_grace"}
    end = {e["data"]["cycle"]: e["data"]["tagged"] for e in ev if e["event"] == "topo_end"}
    keys = ("cam_pair", "cam_t", "hole_pixels", "boundary_pixels", "components", "pruned_components", "pruned_gaussians",
            "bridges", "fills", "n_before", "n_after")
    cycles = []
    for e in ev:
        if e["event"] != "topo": continue
        c = {"it": e["it"], **{k: e["data"][k] for k in keys}}
        c["inserted"] = c["n_after"] - c["n_before"] + c["pruned_gaussians"]
        c["tagged_at_grace_end"], c["tagged_at_end"] = grace.get(e["it"]), end.get(e["it"])
        cycles.append(c)
    if cycles: rec["topo_cycles"] = cycles
    gkeys = ("nodes", "visible", "invisible_fraction", "mean_change_visible", "mean_change_invisible",
             "p95_change_visible", "p95_change_invisible", "mean_score", "loss_first", "loss_last", "seconds")
    gnn = [{"it": e["it"], **{k: e["data"].get(k) for k in gkeys}} for e in ev if e["event"] == "gnn"]
    if gnn: rec["gnn_refinements"] = gnn
    kept = sum(e["data"]["kept_by_score"] for e in ev if e["event"] == "prune")
    if gnn or kept: rec["gnn_kept_by_score"] = kept
if "train" in rec["stages"]:
    rec["train_seconds"] = rec["stages"]["train"]["seconds"]
# wall time and core-hours of the whole run (every stage at the train command's --threads)
import re
th = [int(x) for c in rec["commands"] if "/train " in c for x in re.findall(r"--threads (\d+)", c)]
rec["threads"] = th[-1] if th else None
rec["wall_seconds"] = round(sum(e["seconds"] for e in rec["stages"].values()), 2)
rec["core_hours"] = round(rec["wall_seconds"] * (rec["threads"] or 1) / 3600, 4)
json.dump(rec, open(out + ".tmp", "w"), indent=1)
os.replace(out + ".tmp", out)
print(f"{method} {scene} {views}v seed {seed}: PSNR {m['psnr']:.2f} SSIM {m['ssim']:.3f} N {m['n_gaussians']}")
