#!/usr/bin/env bash
# stage.sh RUNDIR NAME OUTPUT -- CMD...: one stage of a pipelines/*.mk run. Appends the
# command line to RUNDIR/commands.txt, runs it (stdout to RUNDIR/NAME.json, stderr to
# RUNDIR/log.txt) under GNU time, appends {stage, seconds, peak_rss_kb, rc, git} to
# RUNDIR/stages.jsonl, and fails unless OUTPUT exists afterwards. The tools write their
# outputs atomically, so a stage cut short leaves no OUTPUT and make redoes it.
set -uo pipefail
rundir=$1 name=$2 output=$3; shift 3
[ "$1" = "--" ] && shift
mkdir -p "$rundir"
printf '%q ' "$@" >> "$rundir/commands.txt"; echo >> "$rundir/commands.txt"
rev=$(git describe --always --dirty 2>/dev/null || echo unknown)
/usr/bin/time -f '%e %M' -o "$rundir/.time.$name" "$@" > "$rundir/$name.json" 2>> "$rundir/log.txt"
rc=$?
read -r secs rss < <(tail -1 "$rundir/.time.$name" 2>/dev/null || echo "0 0")
rm -f "$rundir/.time.$name"
printf '{"stage": "%s", "seconds": %s, "peak_rss_kb": %s, "rc": %d, "git": "%s", "host": "%s", "slurm_job": "%s"}\n' \
    "$name" "${secs:-0}" "${rss:-0}" "$rc" "$rev" "$(hostname)" "${SLURM_JOB_ID:-}" >> "$rundir/stages.jsonl"
[ $rc -eq 0 ] && [ -e "$output" ] || { echo "stage $name of $rundir failed (rc $rc); see $rundir/log.txt" >&2; exit 1; }
