#!/usr/bin/env bash
# stage.sh RUNDIR NAME OUTPUT -- CMD...: one stage of a pipelines/*.mk run. Appends the
# command line to RUNDIR/commands.txt, runs it (stdout to RUNDIR/NAME.json, stderr to
# RUNDIR/log.txt) under GNU time, appends {stage, seconds, peak_rss_kb, rc, git} to
# RUNDIR/stages.jsonl, and fails unless OUTPUT exists afterwards. The tools write their
# outputs atomically, so a stage cut short leaves no OUTPUT and make redoes it. A stage
# stopped by SIGTERM/SIGINT (train then saves its checkpoint) is recorded too, with its
# exit status, so the wall time of every attempt is in stages.jsonl (run_record.py sums
# them).
set -uo pipefail
rundir=$1 name=$2 output=$3; shift 3
[ "$1" = "--" ] && shift
mkdir -p "$rundir"
printf '%q ' "$@" >> "$rundir/commands.txt"; echo >> "$rundir/commands.txt"
rev=$(git describe --always --dirty 2>/dev/null || echo unknown)
# The tool runs under GNU time (peak memory) in a session of its own, so a SIGTERM/SIGINT
# to make's process group reaches only this script, which passes it on to the tool and
# waits for its shutdown (train saves a checkpoint): time then still reports.
stopped=0
t0=$(date +%s.%N)
setsid /usr/bin/time -f '%e %M' -o "$rundir/.time.$name" "$@" > "$rundir/$name.json" 2>> "$rundir/log.txt" &
pid=$!
trap 'stopped=1; pkill -TERM -P "$pid"' TERM
trap 'stopped=1; pkill -INT -P "$pid"' INT
while :; do wait "$pid"; rc=$?; kill -0 "$pid" 2>/dev/null || break; done   # wait again after a trapped signal
secs=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }')
read -r _ rss < <(tail -1 "$rundir/.time.$name" 2>/dev/null || echo "0 0")
rm -f "$rundir/.time.$name"
printf '{"stage": "%s", "seconds": %s, "peak_rss_kb": %s, "rc": %d, "git": "%s", "host": "%s", "slurm_job": "%s"}\n' \
    "$name" "$secs" "${rss:-0}" "$rc" "$rev" "$(hostname)" "${SLURM_JOB_ID:-}" >> "$rundir/stages.jsonl"
[ $stopped -eq 1 ] && exit 130
[ $rc -eq 0 ] && [ -e "$output" ] || { echo "stage $name of $rundir failed (rc $rc); see $rundir/log.txt" >&2; exit 1; }
