#!/usr/bin/env bash
# pipelines/identity.sh OLD_BIN NEW_BIN [WORK]: does a change leave behaviour alone? Both
# binary folders train the same synthetic scene with every prior on (opacity entropy,
# topology, SRB with graph labels, the GNN) at 1, 2 and 3 threads, render its test views
# (PNG and EXR) and export its PLY, and NEW_BIN renders OLD_BIN's checkpoint too; prints the
# SHA-256 of each output per binary and exits 1 when any differs. The scene and labels are
# made once, with OLD_BIN.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: identity.sh OLD_BIN NEW_BIN [WORK]" >&2; exit 2; }
old=$1 new=$2 w=${3:-$(mktemp -d)}
mkdir -p "$w"
if [ ! -f "$w/s.scene" ]; then
    "$old/synth-scene" --out "$w/synth" --views 12 --width 96 --height 72 --gaussians 3000 > /dev/null
    "$old/colmap-import" --colmap "$w/synth" --init sparse --views 0 --out "$w/s.scene" > /dev/null
    "$old/seg-labels" --scene "$w/s.scene" --out "$w/lab" --method graph > /dev/null
fi
PRIORS=(--iters 400 --seed 5 --densify-from 100 --lambda-opacity 0.01 --topo-every 100 --topo-from 100
        --lambda-sem 1 --sem-from 200 --labels "$w/lab" --gnn-every 50 --gnn-from 300 --gnn-steps 5 --quiet)
fail=0
# compare LABEL A B: the SHA-256 of two outputs, one line; fail=1 when they differ
compare() {
    local a c s
    a=$(sha256sum < "$2" | cut -c1-16); c=$(sha256sum < "$3" | cut -c1-16)
    [ "$a" = "$c" ] && s=same || { s=DIFFERS; fail=1; }
    echo "$1  $a  $c  $s"
}
for th in 1 2 3; do
    for side in old new; do
        b=$old; [ $side = new ] && b=$new
        d="$w/$side$th"; rm -rf "$d"; mkdir -p "$d"
        "$b/train" --scene "$w/s.scene" --out "$d/m.ckpt" --threads $th "${PRIORS[@]}" > /dev/null
        "$b/eval-metrics" --scene "$w/s.scene" --ckpt "$d/m.ckpt" --renders "$d/r" --exr --threads $th --out "$d/m.json" > /dev/null
        "$b/export-ply" "$d/m.ckpt" "$d/m.ply" > /dev/null
    done
    for f in m.ckpt m.ply $(cd "$w/old$th/r" && ls); do
        p=$f; [ -f "$w/old$th/$f" ] || p=r/$f
        compare "$th threads  $p" "$w/old$th/$p" "$w/new$th/$p"
    done
    # the renderer alone: NEW_BIN renders OLD_BIN's checkpoint (same bits here, with other
    # training bits above, is a change to the training's arithmetic only, not to the image)
    "$new/eval-metrics" --scene "$w/s.scene" --ckpt "$w/old$th/m.ckpt" --renders "$w/new$th/ro" --exr --threads $th --out "$w/new$th/ro.json" > /dev/null
    for f in $(cd "$w/old$th/r" && ls); do compare "$th threads  OLD's checkpoint rendered: r/$f" "$w/old$th/r/$f" "$w/new$th/ro/$f"; done
done
exit $fail
