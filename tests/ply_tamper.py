#!/usr/bin/python3
"""Negative controls of the viewer test: rewrite a 3DGS PLY the way a broken exporter would.
   ply_tamper.py IN.ply OUT.ply linear-scales|flip-y
linear-scales stores exp(scale) where the format wants log scales; flip-y negates y (the
positions and the y-rows of the rotations), a mirrored model."""
import sys
import numpy as np

src, dst, how = sys.argv[1:4]
data = open(src, 'rb').read()
end = data.index(b'end_header\n') + len(b'end_header\n')
head = data[:end].decode()
props = [l.split()[2] for l in head.split('\n') if l.startswith('property float')]
assert all(l.split()[1] == 'float' for l in head.split('\n') if l.startswith('property')), 'float properties only'
v = np.frombuffer(data[end:], dtype=np.dtype([(p, '<f4') for p in props])).copy()
if how == 'linear-scales':
    for k in range(3):
        v[f'scale_{k}'] = np.exp(v[f'scale_{k}'])
elif how == 'flip-y':
    v['y'] = -v['y']
    # mirror the rotation: R' = S R S with S = diag(1,-1,1) is q = (w, -x, y, -z)
    v['rot_1'] = -v['rot_1']
    v['rot_3'] = -v['rot_3']
else:
    sys.exit(f'unknown tamper {how!r}')
open(dst, 'wb').write(data[:end] + v.tobytes())
