#!/usr/bin/env bash
# tests/layers.sh [LIB_DIR]: every #include "x.h" of a library file names a header of its own
# layer or a lower one. The layers, lowest first, are the folders of lib/:
#   core < render < io < optim < priors < vision < train
# A quoted include that is in no layer (cmd/cli.h, say) fails too. Prints one line per
# violation and a summary; exit 1 on any.
set -u
lib=${1:-lib}
layers=(core render io optim priors vision train)
declare -A rank where
for i in "${!layers[@]}"; do
    rank[${layers[$i]}]=$i
    [ -d "$lib/${layers[$i]}" ] || { echo "layers: no folder $lib/${layers[$i]}"; exit 1; }
    for h in "$lib/${layers[$i]}"/*.h; do [ -e "$h" ] && where[$(basename "$h")]=${layers[$i]}; done
done
stray=$(find "$lib" -maxdepth 1 -type f | head -1)
[ -z "$stray" ] || { echo "layers: $stray lies outside the layer folders"; exit 1; }
bad=0 n=0
for L in "${layers[@]}"; do
    for f in "$lib/$L"/*; do
        [ -f "$f" ] || continue
        while IFS= read -r inc; do
            n=$((n + 1))
            to=${where[$inc]:-}
            if [ -z "$to" ]; then echo "layers: $f includes \"$inc\", which is in no layer"; bad=$((bad + 1))
            elif [ "${rank[$to]}" -gt "${rank[$L]}" ]; then echo "layers: $f ($L) includes \"$inc\" of a higher layer ($to)"; bad=$((bad + 1)); fi
        done < <(sed -n 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"\([^"]*\)".*/\1/p' "$f")
    done
done
echo "layers: $n includes in $lib, $bad upward or outside the layers"
[ $bad -eq 0 ]
