#!/usr/bin/env bash
# stage.sh RUNDIR NAME OUTPUT -- CMD...: one stage of a pipelines/*.mk run. Appends the
# command line to RUNDIR/commands.txt, runs it (stdout to RUNDIR/NAME.json, every
# attempt's also to RUNDIR/NAME.attempts.jsonl; stderr to RUNDIR/log.txt) under GNU time,
# appends {stage, seconds, peak_rss_kb, rc, git} to RUNDIR/stages.jsonl, and fails unless
# OUTPUT exists afterwards. The tools write their outputs atomically, so a stage cut short
# leaves no OUTPUT and make redoes it. A stage
# stopped by SIGTERM/SIGINT (train then saves its checkpoint) is recorded too, with its
# exit status, so the wall time of every attempt is in stages.jsonl (run_record.py sums
# them). An attempt that could not record itself (its machine or session stopped: SIGKILL
# to everything) is recorded by the next attempt of the stage, from the heartbeat it left
# in RUNDIR/.alive.NAME (its wall time every STAGE_HEARTBEAT seconds, 30 by default):
# rc 137, "lost": true, its time up to its last heartbeat.
set -uo pipefail
rundir=$1 name=$2 output=$3; shift 3
[ "$1" = "--" ] && shift
mkdir -p "$rundir"
# One stage of a run at a time: a second make on the same run folder fails this stage
# instead of starting a second train on the same checkpoint (the tool holds the lock too,
# so a tool that outlives a killed stage.sh still keeps it).
exec 8>> "$rundir/.lock.$name"
flock -n 8 || { echo "stage $name of $rundir is already running (another make?)" >&2; exit 1; }
rev=$(git describe --always --dirty 2>/dev/null || echo unknown)
# record SECONDS PEAK_RSS_KB RC GIT HOST SLURM_JOB [EXTRA]: one attempt's line in stages.jsonl
record() {
    printf '{"stage": "%s", "seconds": %s, "peak_rss_kb": %s, "rc": %d, "git": "%s", "host": "%s", "slurm_job": "%s"%s}\n' \
        "$name" "$1" "$2" "$3" "$4" "$5" "$6" "${7:-}" >> "$rundir/stages.jsonl"
}
alive="$rundir/.alive.$name"
if [ -s "$alive" ]; then   # the lock is ours, so the attempt that left this has ended
    read -r lsecs lrev lhost < "$alive"
    record "${lsecs:-0}" 0 137 "${lrev:-unknown}" "${lhost:-unknown}" "" ', "lost": true'
fi
rm -f "$alive"
printf '%q ' "$@" >> "$rundir/commands.txt"; echo >> "$rundir/commands.txt"
# The tool runs under GNU time (peak memory) in a session of its own, so a SIGTERM/SIGINT
# to make's process group reaches only this script, which passes it on to the tool and
# waits for its shutdown (train saves a checkpoint): time then still reports.
# A background job starts with SIGINT ignored, which the tools keep (train installs its own
# handlers), so every signal is passed on as SIGTERM: the tools stop, train saves first.
stopped=0 pid=
trap 'stopped=1; [ -n "$pid" ] && pkill -TERM -P "$pid"' TERM INT HUP
t0=$(date +%s.%N)
elapsed() { awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }'; }
(   # the heartbeat: while this script lives, its wall time so far, written atomically; a
    # SIGTERM ends it between writes (bash runs the trap after the write's mv), so no write
    # lands after the script has removed the file
    exec 8>&-
    s=
    trap '[ -n "$s" ] && kill "$s" 2>/dev/null; exit 0' TERM
    while kill -0 $$ 2>/dev/null; do
        echo "$(elapsed) $rev $(hostname)" > "$alive.tmp" && mv -f "$alive.tmp" "$alive"
        sleep "${STAGE_HEARTBEAT:-30}" & s=$!
        wait "$s"
    done
) > /dev/null 2>&1 &
hb=$!
setsid /usr/bin/time -f '%e %M' -o "$rundir/.time.$name" "$@" > "$rundir/$name.json" 2>> "$rundir/log.txt" &
pid=$!
# setsid gives the tool a session, so (autogroup scheduling) a scheduling group, of its own:
# it takes this script's group's nice, so that a lane lowered with `echo 19 > /proc/PID/autogroup`
# stays lowered in its tools
ag=$(cat /proc/$$/autogroup 2>/dev/null || true)
if [ -n "$ag" ] && [ "${ag##* nice }" != 0 ]; then
    for _ in $(seq 50); do   # once the tool's setsid has made its group (the fork races it)
        g=$(cat "/proc/$pid/autogroup" 2>/dev/null) || break
        [ "${g%% *}" != "${ag%% *}" ] && { echo "${ag##* nice }" > "/proc/$pid/autogroup" 2>/dev/null; break; }
        sleep 0.02
    done
fi
while kill -0 "$pid" 2>/dev/null; do wait "$pid"; done   # wait again after a trapped signal
wait "$pid"; rc=$?                                        # the exit status, kept by bash
secs=$(elapsed)
# the heartbeat ends at its next write boundary; a SIGTERM can be missed by a bash that is
# forking at that moment (seen under load: the stage then waited forever), so again until it
# has ended, and SIGKILL after 5 s; once it is reaped nothing writes the file any more
hb_ended() { local st=; read -r _ _ st _ 2> /dev/null < "/proc/$hb/stat"; [ -z "$st" ] || [ "$st" = Z ]; }
kill "$hb" 2>/dev/null
for _ in $(seq 100); do hb_ended && break; sleep 0.05; kill "$hb" 2>/dev/null; done
kill -9 "$hb" 2>/dev/null; wait "$hb" 2>/dev/null; rm -f "$alive" "$alive.tmp"
read -r _ rss < <(tail -1 "$rundir/.time.$name" 2>/dev/null || echo "0 0")
rm -f "$rundir/.time.$name"
# NAME.json is the last attempt's report; every attempt's is kept, in order, in NAME.attempts.jsonl
[ -s "$rundir/$name.json" ] && cat "$rundir/$name.json" >> "$rundir/$name.attempts.jsonl"
record "$secs" "${rss:-0}" "$rc" "$rev" "$(hostname)" "${SLURM_JOB_ID:-}"
[ $stopped -eq 1 ] && exit 143
[ $rc -eq 0 ] && [ -e "$output" ] || { echo "stage $name of $rundir failed (rc $rc); see $rundir/log.txt" >&2; exit 1; }
