#!/bin/bash
# ray_sweep.sh RUNDIR TAG T K [T K ...]: ray_probe.py's flattened variants of RUNDIR's model and their
# validation PSNR (BIN: the tools, P: where the variants go; both as below by default)
B=${BIN:-bin}; D=$1; tag=$2; shift 2
P=${P:-probes}; mkdir -p $P; Q=$(dirname "$0")
[ -f $D/model.ply ] || $B/export-ply $D/model.ckpt $D/model.ply >/dev/null
$B/eval-metrics --scene $D/scene.bin --ckpt $D/model.ckpt --split val --threads 1 --out $P/${tag}_orig.val.json >/dev/null 2>&1
echo "$tag orig $(grep -o '"psnr": [0-9.]*' $P/${tag}_orig.val.json | head -1)"
while [ $# -ge 2 ]; do
  t=$1; k=$2; shift 2
  /usr/bin/python3 $Q/ray_probe.py $D/scene.bin $D/model.ply $P/$tag $t $k | grep "f>0.90" | sed "s/^/$tag /"
  v=t$(printf %02d $(echo "$t*100/1" | bc))_k$k
  $B/export-ply --import $P/${tag}_$v.ply $P/${tag}_$v.ckpt >/dev/null
  $B/eval-metrics --scene $D/scene.bin --ckpt $P/${tag}_$v.ckpt --split val --threads 1 --out $P/${tag}_$v.val.json >/dev/null 2>&1
  echo "$tag $v $(grep -o '"psnr": [0-9.]*' $P/${tag}_$v.val.json | head -1)"
  rm -f $P/${tag}_$v.ply $P/${tag}_$v.ckpt
done
