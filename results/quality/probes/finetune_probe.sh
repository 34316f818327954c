#!/bin/bash
# finetune_probe.sh RUNDIR TAG [train flags]: 500 more iterations from RUNDIR's finished 10k
# model (its stored options; the flags override them), then its validation and test scores.
# BIN: the tools (default bin), OUT: where the probe models go (default probes)
d=$1; tag=$2; shift 2
B=${BIN:-bin}
o=${OUT:-probes}/$(basename $d)_$tag; mkdir -p $o
$B/train --scene $d/scene.bin --resume $d/model.ckpt --out $o/model.ckpt --iters 10500 --threads 1 --quiet "$@" > $o/train.json 2> $o/train.log
$B/eval-metrics --scene $d/scene.bin --ckpt $o/model.ckpt --split val --out $o/val.json --threads 1 > /dev/null 2>&1
$B/eval-metrics --scene $d/scene.bin --ckpt $o/model.ckpt --out $o/test.json --threads 1 > /dev/null 2>&1
echo "$(basename $d) $tag val $(grep -o '"psnr": [0-9.]*' $o/val.json | head -1) test $(grep -o '"psnr": [0-9.]*' $o/test.json | head -1)"
