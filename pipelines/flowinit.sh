#!/usr/bin/env bash
# make flowinit: the NexusGS base (LLFF fern and flower, 3 views, SCHEDULE=short) from four
# flow inits: DIS preset 2 (the default) or 3 (full-resolution patches), each with and without
# the forward-backward check (--flow-fb 1). Each variant is pipelines/table2.mk with its own
# IMPORT_nexusgs and run folder; the base's folder is Table 2's (runs/table2-short), so its
# runs are made once. results/flowinit/table.md compares them.
set -euo pipefail
DATA=${DATA:-../shared/data} BIN=${BIN:-bin} THREADS=${THREADS:-1} JOBS=${JOBS:-2}
base="--init flow --init-points 200000"
variants=("base=runs/table2-short=$base"
          "fb1=runs/fb1-short=$base --flow-fb 1"
          "p3=runs/p3-short=$base --flow-preset 3"
          "p3fb1=runs/p3fb1-short=$base --flow-preset 3 --flow-fb 1")
for v in "${variants[@]}"; do
    IFS== read -r name out flags <<< "$v"
    res=$out/res; [ "$name" = base ] && res=results/table2
    make -j"$JOBS" -f pipelines/table2.mk DATA="$DATA" BIN="$BIN" THREADS="$THREADS" VIEWS=3 METHODS=nexusgs \
        SCHEDULE=short OUT="$out" RES="$res" IMPORT_nexusgs="$flags" SCENES="fern flower" table2-runs
done
/usr/bin/python3 pipelines/flowinit_table.py results/flowinit "${variants[@]}"
