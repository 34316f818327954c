#!/usr/bin/env bash
# pipelines/vg.sh VALGRIND_ARGS... -- PROGRAM ARGS...: the one way the project runs valgrind
# (make test-valgrind, make bench-ir, the tests that call them). It preloads
# pipelines/valgrind_hwy.c, built once per build folder, so that libhwy's static initializer
# does not execute RDTSCP, which valgrind 3.19 cannot decode (Intel with AVX-512, AMD Zen 4
# and 5: SIGILL before main). A sanitizer build is refused by name: its runtime and
# valgrind's exclude each other. Valgrind cannot run AVX-512 code either: give it the
# default x86-64-v3 build, not NATIVE=1.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
command -v valgrind > /dev/null || { echo "vg: needs valgrind (apt-get install valgrind)" >&2; exit 1; }
args=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do args+=("$1"); shift; done
[ $# -ge 2 ] || { echo "usage: vg.sh VALGRIND_ARGS... -- PROGRAM ARGS..." >&2; exit 2; }
shift
prog=$1
path=$(command -v "$prog" || true)
[ -n "$path" ] || { echo "vg: $prog: not found" >&2; exit 1; }
# the whole ldd listing first: grep -q would leave ldd to die of SIGPIPE under pipefail
libs=$(ldd "$path" 2> /dev/null || true)
if grep -qE 'lib(a|t|ub)san' <<< "$libs"; then
    echo "vg: $prog is built with a sanitizer; valgrind cannot run it" >&2; exit 1
fi
shim_dir=${VG_SHIM_DIR:-${BUILD:-$here/../build}}
mkdir -p "$shim_dir"
shim=$shim_dir/valgrind_hwy.so
if [ ! -f "$shim" ] || [ "$here/valgrind_hwy.c" -nt "$shim" ]; then
    gcc -O2 -shared -fPIC "$here/valgrind_hwy.c" -o "$shim.tmp.$$" && mv "$shim.tmp.$$" "$shim"
fi
LD_PRELOAD="$shim${LD_PRELOAD:+:$LD_PRELOAD}" exec valgrind "${args[@]}" "$@"
