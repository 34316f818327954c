#!/usr/bin/python3
"""make speed-error-paper: speed against error at the paper's schedule, from run records.

   speed_error_paper.py OUT_DIR RECORD.json...

Each record (pipelines/run_record.py) is one point: test PSNR against the core-hours of its
training (train seconds x threads / 3600) and against its Gaussian count. Writes
OUT_DIR/paper_runs.md (the table), OUT_DIR/paper_psnr_vs_core_hours.png and
OUT_DIR/paper_psnr_vs_gaussians.png (gnuplot). A record whose train stage ran over several
processes (a resumed run) has no single timing: it is listed with its seconds marked and left
out of the time plot."""
import json, os, subprocess, sys

out, paths = sys.argv[1], sys.argv[2:]
rows = []
for p in paths:
    r = json.load(open(p))
    st = r.get("stages", {}).get("train", {})
    resumed = st.get("attempts", 1) > 1
    th = r.get("threads") or 1
    secs = r.get("train_seconds") or st.get("seconds")
    sched = r.get("schedule") or {}
    tag = os.path.basename(p)[:-len(".json")]
    rows.append(dict(tag=tag, method=r["method"], iters=sched.get("iters", r.get("iters")), psnr=r["psnr"],
                     val=r.get("val_psnr"), n=r["n_gaussians"], secs=secs, threads=th, resumed=resumed,
                     coarse=sched.get("coarse_until", 0), ch=secs * th / 3600 if secs and not resumed else None))
rows.sort(key=lambda x: (x["ch"] is None, x["ch"] or 0))
os.makedirs(out, exist_ok=True)
with open(os.path.join(out, "paper_runs.md"), "w") as f:
    f.write("| record | method | iterations | coarse until | test PSNR | val PSNR | Gaussians | train s | threads | core-hours |\n")
    f.write("|---|---|---|---|---|---|---|---|---|---|\n")
    for x in rows:
        secs = f"{x['secs']:.0f}" + (" (resumed: this process only)" if x["resumed"] else "")
        ch = "n/a" if x["ch"] is None else f"{x['ch']:.2f}"
        val = f"{x['val']:.2f}" if x["val"] is not None else "n/a"
        f.write(f"| {x['tag']} | {x['method']} | {x['iters']} | {x['coarse'] or '-'} | {x['psnr']:.2f} | {val} | {x['n']} | {secs} | {x['threads']} | {ch} |\n")
for png, key, label in (("paper_psnr_vs_core_hours.png", "ch", "training core-hours (AMD EPYC Zen 5)"),
                        ("paper_psnr_vs_gaussians.png", "n", "Gaussians at the end")):
    pts = [x for x in rows if x[key] is not None]
    clauses = ", ".join(f'"-" using 1:2 with points pt {5 + i % 9} ps 1.6 title "{x["method"]} ({x["iters"]})"' for i, x in enumerate(pts))
    data = "".join(f"{x[key]} {x['psnr']}\ne\n" for x in pts)
    gp = f"""set terminal pngcairo size 900,500 noenhanced
set output "{os.path.join(out, png)}"
set grid
set key outside right top font ",9"
set xlabel "{label}"
set ylabel "test PSNR (dB), fern, 3 views"
set offsets graph 0.05, graph 0.05, graph 0.08, graph 0.08
plot {clauses}
{data}"""
    subprocess.run(["gnuplot"], input=gp.encode(), check=True)
print(open(os.path.join(out, "paper_runs.md")).read())
