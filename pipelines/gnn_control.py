#!/usr/bin/env python3
"""gnn_control.py - the two small conversions of pipelines/gnn_control.sh.

layout RING OUT [--grey]: RING is a synth-scene folder (24 cameras on a ring, camera i at
15 i degrees, images viewNNN.png). OUT gets the same cameras renamed so that the project's
split (names sorted, test = index % 8 == 0, 3 training views = rint(linspace) over the rest)
puts the training views on a 60-degree arc (cameras 22, 0, 2) and the test views at 90, 180
and 270 degrees from its middle (cameras 6, 12, 18): the far side of the scene is seen by
test and validation cameras and by no training camera. --grey sets every sparse point's
colour to 128, so that an init Gaussian no training view sees carries no colour.

table RES RECORDS...: RES/table.md from the per-arm records (JSON lines) the script wrote.
"""
import json
import os
import shutil
import statistics
import sys

TEST = {0: 12, 8: 6, 16: 18}      # sorted position -> ring camera
TRAIN = {1: 22, 11: 0, 23: 2}     # rint(linspace(0, 20, 3)) = 0, 10, 20 of the rest


def layout(ring, out, grey):
    fixed = {**TEST, **TRAIN}
    rest = [c for c in range(24) if c not in fixed.values()]
    perm = [fixed[p] if p in fixed else None for p in range(24)]
    for p in range(24):
        if perm[p] is None:
            perm[p] = rest.pop(0)
    name = {c: 'p%03d.png' % p for p, c in enumerate(perm)}
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out + '/images')
    os.makedirs(out + '/sparse/0')
    for c in range(24):
        shutil.copy('%s/images/view%03d.png' % (ring, c), '%s/images/%s' % (out, name[c]))
    shutil.copy(ring + '/sparse/0/cameras.txt', out + '/sparse/0/cameras.txt')
    lines = []
    for line in open(ring + '/sparse/0/images.txt'):
        t = line.split()
        if len(t) >= 10 and t[-1].startswith('view'):
            t[-1] = name[int(t[-1][4:7])]
            line = ' '.join(t) + '\n'
        lines.append(line)
    open(out + '/sparse/0/images.txt', 'w').writelines(lines)
    lines = []
    for line in open(ring + '/sparse/0/points3D.txt'):
        t = line.split()
        if grey and t and not line.startswith('#'):
            t[4:7] = ['128'] * 3
            line = ' '.join(t) + '\n'
        lines.append(line)
    open(out + '/sparse/0/points3D.txt', 'w').writelines(lines)


def table(res, paths):
    recs = [json.loads(l) for p in paths for l in open(p) if l.strip()]
    arms = []
    for r in recs:
        if (r['init'], r['arm']) not in arms:
            arms.append((r['init'], r['arm']))

    def ms(xs):
        return '%.2f' % xs[0] if len(xs) == 1 else '%.2f ± %.2f' % (statistics.mean(xs), statistics.stdev(xs))
    rows = ['| init colours | GNN | seeds | test PSNR | back view (180°) | val PSNR | invisible | change: invisible (mean / p95) | visible (mean / p95) |',
            '|---|---|---|---|---|---|---|---|---|']
    for init, arm in arms:
        rs = [r for r in recs if r['init'] == init and r['arm'] == arm]
        inv = [r['invisible_fraction'] for r in rs if r.get('invisible_fraction') is not None]
        ch = [(r['mean_change'], r['p95_change']) for r in rs if r.get('mean_change') is not None]
        cv = [(r['mean_change_visible'], r['p95_change_visible']) for r in rs if r.get('mean_change_visible') is not None]
        rows.append('| %s | %s | %d | %s | %s | %s | %s | %s | %s |' % (
            init, arm, len(rs), ms([r['test_psnr'] for r in rs]), ms([r['back_psnr'] for r in rs]),
            ms([r['val_psnr'] for r in rs]),
            ('%.2f%%' % (100 * statistics.mean(inv))) if inv else '',
            ('%.3f / %.3f' % tuple(statistics.mean(c[i] for c in ch) for i in (0, 1))) if ch else '',
            ('%.3f / %.3f' % tuple(statistics.mean(c[i] for c in cv) for i in (0, 1))) if cv else ''))
    # paired differences against the same seed's run without the GNN
    rows += ['', '| init colours | GNN | test - no GNN | back view - no GNN | val - no GNN |', '|---|---|---|---|---|']
    for init, arm in arms:
        if arm == 'none':
            continue
        d = {k: [] for k in ('test_psnr', 'back_psnr', 'val_psnr')}
        for r in recs:
            if r['init'] != init or r['arm'] != arm:
                continue
            b = [q for q in recs if q['init'] == init and q['arm'] == 'none' and q['seed'] == r['seed']]
            for k in d:
                if b:
                    d[k].append(r[k] - b[0][k])
        rows.append('| %s | %s | %s | %s | %s |' % (init, arm, *('%+.3f' % statistics.mean(d[k]) if d[k] else '' for k in d)))
    open(res + '/table.md', 'w').write('\n'.join(rows) + '\n')
    print('\n'.join(rows))


if __name__ == '__main__':
    a = sys.argv[1:]
    if a and a[0] == 'layout' and len(a) in (3, 4):
        layout(a[1], a[2], len(a) == 4 and a[3] == '--grey')
    elif a and a[0] == 'table' and len(a) >= 3:
        table(a[1], a[2:])
    else:
        sys.exit(__doc__)
