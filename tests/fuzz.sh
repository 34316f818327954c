#!/bin/bash
# make fuzz: runs each named libFuzzer harness (build-fuzz/fuzz_<t>) for FUZZ_TIME seconds
# on a working copy of its committed seeds; crashing inputs are kept in
# tests/fuzz/crashes/<t>/ (commit them: make test replays them), and a summary line per
# harness (executions, corpus size, crashes) goes to build-fuzz/<t>.log and stdout.
set -uo pipefail
FUZZ_TIME=${FUZZ_TIME:-60}
BINDIR=${FUZZ_BINDIR:-build-fuzz}   # where the harnesses are (a copy, for long runs)
status=0
for t in "$@"; do
    work=build-fuzz/corpus/$t; crashes=tests/fuzz/crashes/$t
    mkdir -p "$work" "$crashes"
    cp -n tests/fuzz/corpus/$t/* "$work/" 2>/dev/null
    log=build-fuzz/$t.log
    before=$(ls "$crashes" | wc -l)
    ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$BINDIR/fuzz_$t" -max_total_time="$FUZZ_TIME" -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=20 \
        -print_final_stats=1 -artifact_prefix="$crashes/" "$work" > "$log" 2>&1
    rc=$?
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
    ncrash=$(( $(ls "$crashes" | wc -l) - before ))
    printf '%-11s %5ds  %10s executions  corpus %5d  new crashes %d  rc %d\n' "$t" "$FUZZ_TIME" "${execs:-?}" "$(ls "$work" | wc -l)" "$ncrash" "$rc" | tee -a build-fuzz/summary.txt
    [ "$rc" = 0 ] && [ "$ncrash" = 0 ] || status=1
done
exit $status
