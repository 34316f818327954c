#!/usr/bin/env bash
# make test-slurm: the LAUNCH= path of pipelines/table2.mk on a real single-node Slurm
# cluster on this machine (Debian's slurm-wlm and munge; controller and node on localhost,
# a private configuration and spool under a temporary folder, ports 16817/16818). A tiny
# Table 2 run (one synthetic LLFF scene, 2 methods) goes through `make LAUNCH='srun ...'`;
# every stage must have run as a Slurm job on the node, and the table must come out.
set -u
cd "$(dirname "$0")/.."
BIN=${BIN:-bin}; PY=/usr/bin/python3
T=$(mktemp -d /tmp/tasgs-slurm.XXXXXX)
host=$(hostname)
cleanup() { [ -f "$T/slurmd.pid" ] && kill "$(cat "$T/slurmd.pid")" 2>/dev/null; [ -f "$T/slurmctld.pid" ] && kill "$(cat "$T/slurmctld.pid")" 2>/dev/null; sleep 1; rm -rf "$T"; }
trap cleanup EXIT
die() { echo "FAIL $*"; for f in "$T"/*.log; do [ -f "$f" ] && { echo "--- $f"; tail -5 "$f"; }; done; echo "0 passed, 1 failed"; exit 1; }
mem=$(awk '/MemTotal/ { print int($2 / 1024) - 2048 }' /proc/meminfo)
cpus=$(nproc)
mkdir -p "$T/state" "$T/spool"
cat > "$T/slurm.conf" <<CONF
ClusterName=tasgs
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/backfill
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$T/slurm.conf
if ! munge -n 2>/dev/null | unmunge > /dev/null 2>&1; then   # no working munged: start one
    mkdir -p /run/munge; chown munge:munge /run/munge 2>/dev/null
    su -s /bin/sh munge -c munged 2>/dev/null || munged --force || die "munged"
    sleep 1
fi
munge -n | unmunge > /dev/null 2>&1 || die "munge does not round-trip a credential"
slurmctld -f "$SLURM_CONF" || die "slurmctld"
slurmd -f "$SLURM_CONF" || die "slurmd"
for i in $(seq 1 60); do sinfo -h -o '%T' 2>/dev/null | grep -q -E '^idle' && break; sleep 1; done
sinfo -h -o '%T' | grep -q '^idle' || die "the node never became idle: $(sinfo 2>&1)"
echo "ok   single-node cluster up: $(sinfo -h -o '%P %D %T %c CPUs %m MB' | head -1)"
# the tiny Table 2, every stage through srun
$BIN/synth-scene --out "$T/synth" --views 16 --width 96 --height 72 --gaussians 3000 > /dev/null || die "synth-scene"
mkdir -p "$T/pd/llff" && $PY tests/llff_from_colmap.py "$T/synth" "$T/pd/llff/synth" > /dev/null || die "llff_from_colmap"
if make -s -f pipelines/table2.mk DATA="$T/pd" OUT="$T/t2" RES="$T/res" BIN=$BIN THREADS=1 VIEWS=3 METHODS="3dgs tasgs" DOWNSAMPLE=1 \
    MODELS="$T/nomodels" IMPORT_3dgs="--init flow --init-points 3000" IMPORT_nexusgs="--init flow --init-points 3000" \
    ITERS_3dgs=40 ITERS_tasgs=60 TRAIN_tasgs="--lambda-opacity 0.01 --topo-every 30 --topo-from 30 --topo-smin 20 --gnn-every 20 --gnn-from 40 --gnn-steps 2 --lambda-sem 1 --sem-from 30" \
    LAUNCH="srun -N1 -n1 -c1 --mem=2G" -j2 table2 > "$T/make.log" 2>&1; then
    stages=$(cat "$T"/t2/*/stages.jsonl | wc -l)
    jobs=$(cat "$T"/t2/*/stages.jsonl | grep -o '"slurm_job": "[0-9][0-9]*"' | sort -u | wc -l)
    if [ "$jobs" -eq "$stages" ] && [ -f "$T/res/table.md" ]; then
        echo "ok   make LAUNCH='srun -N1 -n1 -c1 --mem=2G' -j2 table2: $stages stages, each its own Slurm job ($jobs job ids), table with $(grep -c '^| [a-z]' "$T/res/table.md") rows"
        echo "1 passed, 0 failed"; exit 0
    fi
    die "stages $stages, Slurm job ids $jobs: $(cat "$T"/t2/*/stages.jsonl | head -3)"
fi
die "make table2 through srun: $(tail -5 "$T/make.log")"
