#!/usr/bin/env bash
# progress.sh [RUNS]: where each unfinished run under RUNS (default runs) stands: the
# iteration and Gaussian count its model.ckpt.partial was saved at, and when. A run's
# checkpoint is a framed file (lib/core: magic "TGSCKPT1", u32 version, u64 size, u32 crc)
# whose payload starts u32 n, u32 sh_degree, u32 sh_max, u32 iter (lib/train/ckpt.c).
set -euo pipefail
RUNS=${1:-runs}
found=0
for f in "$RUNS"/*/*/model.ckpt.partial; do
  [ -f "$f" ] || continue
  found=1
  d=$(dirname "$f"); name=$(basename "$(dirname "$d")")/$(basename "$d")
  if [ "$(head -c 8 "$f")" != TGSCKPT1 ]; then echo "$name: not a checkpoint"; continue; fi
  n=$(od -An -tu4 -j20 -N4 "$f" | tr -d ' '); it=$(od -An -tu4 -j32 -N4 "$f" | tr -d ' ')
  of=$(grep -o -- '--iters [0-9]*' "$d/commands.txt" 2>/dev/null | tail -1 | cut -d' ' -f2 || true)
  echo "$name: iteration $it${of:+ of $of}, $n Gaussians, saved $(date -r "$f" '+%F %T')"
done
[ $found = 1 ] || echo "no unfinished run under $RUNS"
