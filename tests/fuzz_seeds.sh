#!/bin/bash
# Writes the fuzzers' seed corpora (tests/fuzz/corpus/<target>/): small valid files made by
# the project's own tools, in the harness input forms tests/fuzz.c describes. Run from the
# repository root after `make all build/tests/unit`; the committed seeds came from it.
set -euo pipefail
PY=${PY:-/usr/bin/python3}
C=tests/fuzz/corpus
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
rm -rf "$C"; mkdir -p "$C"/{colmap_bin,colmap_txt,npy,ply,scene,ckpt}
build/tests/unit colmap-seed "$T" > /dev/null
join3() { cat "$1/cameras.$2"; printf '@@@@'; cat "$1/images.$2"; printf '@@@@'; cat "$1/points3D.$2"; }
join3 "$T/bin" bin > "$C/colmap_bin/random"
join3 "$T/txt" txt > "$C/colmap_txt/random"
bin/synth-scene --out "$T/synth" --views 8 --width 32 --height 24 --gaussians 200 > /dev/null
join3 "$T/synth/sparse/0" txt > "$C/colmap_txt/synth"
$PY tests/llff_from_colmap.py "$T/synth" "$T/llff" > /dev/null
cp "$T/llff/poses_bounds.npy" "$C/npy/synth"
bin/colmap-import --colmap "$T/synth" --views 3 --init sparse --out "$T/s.scene" > /dev/null
bin/train --scene "$T/s.scene" --iters 3 --threads 1 --out "$T/a.ckpt" 2> /dev/null
# a small checkpoint: thin the scene's points to 40 first
bin/export-ply "$T/a.ckpt" "$T/a.ply" > /dev/null
$PY - "$T/a.ply" "$C/ply/synth40" <<'PY'
import sys
d = open(sys.argv[1], 'rb').read()
h = d.index(b'end_header\n') + 11
head, body = d[:h].decode(), d[h:]
n = int([l for l in head.split('\n') if l.startswith('element vertex')][0].split()[2])
stride = len(body) // n
open(sys.argv[2], 'wb').write(head.replace(f'element vertex {n}', 'element vertex 40').encode() + body[:40 * stride])
PY
bin/export-ply --import "$C/ply/synth40" "$T/small.ckpt" > /dev/null
# framed files in the harness form: byte 0 = 0, then version and payload (the file minus
# magic, length and CRC); and one as-is (byte 0 = 1)
frame() { { printf '\0'; dd if="$1" bs=1 skip=8 count=4 status=none; tail -c +21 "$1" | head -c -4; } > "$2"; { printf '\1'; cat "$1"; } > "$2.raw"; }
frame "$T/s.scene" "$C/scene/synth"
frame "$T/small.ckpt" "$C/ckpt/ply40"
bin/train --scene "$T/s.scene" --iters 2 --threads 1 --gnn-every 1 --gnn-steps 1 --out "$T/g.ckpt" 2> /dev/null || true
ls -la "$C"/*
