#!/usr/bin/python3
"""make figures: a contact sheet per table row (one PNG per scene and method: ground truth |
render | absolute error | inverse depth, a row per test view) from the checkpoint each
results JSON names, written by eval-metrics --sheet to RESULTS/figures/<row>.png.

   figures.py RESULTS_DIR [BIN_DIR]

The checkpoint and scene of a row are those of the last eval-metrics command in its
"commands" list (else the last --out *.ckpt and its --scene). The sheet's PSNR is checked
against the row's: a row whose checkpoint is gone or scores differently is reported and
gets no figure."""
import glob, json, os, re, subprocess, sys

res = sys.argv[1]
bindir = sys.argv[2] if len(sys.argv) > 2 else 'bin'
threads = os.environ.get('THREADS', '2')
scale = os.environ.get('SHEET_SCALE', '3')   # panels at 1/3 size keep the committed figures small
os.makedirs(os.path.join(res, 'figures'), exist_ok=True)
made = missing = differ = 0
for f in sorted(glob.glob(os.path.join(res, '*.json'))):
    row = json.load(open(f))
    cmds = row.get('commands') or ([row['command']] if row.get('command') else [])
    ckpt = scene = None
    for c in cmds:
        a = dict(re.findall(r'--(scene|ckpt|out) (\S+)', c))
        if 'eval-metrics' in c.split()[0] and 'ckpt' in a:
            ckpt, scene = a['ckpt'], a.get('scene')
        elif a.get('out', '').endswith('.ckpt') and 'eval-metrics' not in c:
            ckpt, scene = a['out'], a.get('scene', scene)
    stem = os.path.splitext(os.path.basename(f))[0]
    if not ckpt or not scene or not os.path.exists(ckpt) or not os.path.exists(scene):
        print(f'skip {stem}: checkpoint or scene not here ({ckpt}, {scene})'); missing += 1; continue
    out = os.path.join(res, 'figures', stem + '.png')
    r = subprocess.run([os.path.join(bindir, 'eval-metrics'), '--scene', scene, '--ckpt', ckpt, '--sheet', out,
                        '--repeat', '1', '--threads', threads, '--sheet-scale', scale], capture_output=True, text=True)
    if r.returncode != 0:
        print(f'FAIL {stem}: {r.stderr.strip()}'); missing += 1; continue
    psnr = json.loads(r.stdout)['psnr']
    if abs(psnr - row['psnr']) > 0.01:
        print(f'DIFF {stem}: the checkpoint scores {psnr:.2f} dB, the row says {row["psnr"]:.2f}: no figure')
        os.remove(out); differ += 1; continue
    print(f'ok   {stem}: {out} ({psnr:.2f} dB, as the row)'); made += 1
print(f'{made} figures, {missing} rows without their checkpoint here, {differ} rows that score differently')
