# ray-extent probe (results/quality/README.md): for each Gaussian of a PLY, f = the largest, over
# the training cameras that see its centre, of d^T Sigma d / tr(Sigma) (d: the unit ray from the
# camera centre to the Gaussian). Writes OUT_t<T>_k<K>.ply: the Gaussians with f > T get the scale
# of their axis most along that ray divided by K (no training), to be imported with
# `export-ply --import` and scored with `eval-metrics --split val`.
#   usage: /usr/bin/python3 ray_probe.py scene.bin model.ply OUT T[,T...] K[,K...]
import sys, numpy as np
from probe_io import scene, ply
cams = [c for c in scene(sys.argv[1]) if c['split'] == 0]
hdr, A = ply(sys.argv[2]); out = sys.argv[3]
mu = A[:, :3].astype(np.float64); op = 1 / (1 + np.exp(-A[:, -8].astype(np.float64)))
S = np.exp(A[:, -7:-4].astype(np.float64)); q = A[:, -4:].astype(np.float64)
q /= np.linalg.norm(q, axis=1, keepdims=True); w, x, y, z = q.T
R = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
              2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
              2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], 1).reshape(-1, 3, 3)
var = S ** 2; tr = var.sum(1)
fmax = np.zeros(len(A)); amax = np.zeros(len(A), int)
for c in cams:
    C = -c['R'].T @ c['t']; pc = mu @ c['R'].T + c['t']
    fx, fy, cx, cy = c['K']; zc = pc[:, 2]
    u = fx * pc[:, 0] / np.maximum(zc, 1e-9) + cx; v = fy * pc[:, 1] / np.maximum(zc, 1e-9) + cy
    vis = (zc > 0.2) & (u >= 0) & (u < c['w']) & (v >= 0) & (v < c['h'])
    d = mu - C; d /= np.linalg.norm(d, axis=1, keepdims=True)
    proj = np.einsum('nij,ni->nj', R, d)          # d in the Gaussian's axes
    f = (proj ** 2 * var).sum(1) / tr
    upd = vis & (f > fmax); fmax[upd] = f[upd]
    amax[upd] = np.argmax(proj[upd] ** 2 * var[upd], 1)
print('n', len(A), 'cams', len(cams))
for t in [0.34, 0.5, 0.7, 0.9]:
    m = fmax > t; print('f>%.2f: %.1f%% of Gaussians, %.1f%% of opacity mass' % (t, 100 * m.mean(), 100 * op[m].sum() / op.sum()))
for t in [float(a) for a in sys.argv[4].split(",")]:
    for K in [int(a) for a in sys.argv[5].split(",")]:
        B = A.copy(); m = fmax > t
        B[m, -7 + amax[m]] -= np.log(K)
        open('%s_t%02d_k%d.ply' % (out, round(t * 100), K), 'wb').write(hdr.encode() + B.astype('<f4').tobytes())
