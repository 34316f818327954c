# coverage probe: per validation frame, the share of the squared error (8-bit) in pixels that no
# training view sees, taking each pixel at the model's median depth in that frame and at its
# 10th/90th percentile (covered: inside a training image at all three; uncovered: at none)
#   usage: /usr/bin/python3 coverage_probe.py scene.bin model.ply renders_dir gt_dir
import sys, numpy as np
from PIL import Image
from probe_io import scene, ply
cs = scene(sys.argv[1]); hdr, A = ply(sys.argv[2]); mu = A[:, :3].astype(np.float64)
op = 1 / (1 + np.exp(-A[:, -8].astype(np.float64)))
tr = [c for c in cs if c['split'] == 0]; va = [c for c in cs if c['split'] == 2]
def proj(c, X):
    pc = X @ c['R'].T + c['t']; fx, fy, cx, cy = c['K']
    z = pc[:, 2]; u = fx * pc[:, 0] / np.maximum(z, 1e-9) + cx; v = fy * pc[:, 1] / np.maximum(z, 1e-9) + cy
    return u, v, z
rows = []
for c in va:
    name = c['name'].decode(); w, h = c['w'], c['h']
    u, v, z = proj(c, mu); m = (z > 0.2) & (u >= 0) & (u < w) & (v >= 0) & (v < h) & (op > 0.1)
    zs = np.percentile(z[m], [10, 50, 90])
    fx, fy, cx, cy = c['K']; C = -c['R'].T @ c['t']
    uu, vv = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    d = np.stack([(uu - cx) / fx, (vv - cy) / fy, np.ones_like(uu)], -1).reshape(-1, 3) @ c['R']   # world dirs (z = 1 in cam)
    hits = []
    for zz in zs:
        X = C + d * zz; hit = np.zeros(len(X), bool)
        for t in tr:
            a, b, zt = proj(t, X); hit |= (zt > 0) & (a >= 0) & (a < t['w']) & (b >= 0) & (b < t['h'])
        hits.append(hit)
    hits = np.array(hits); cov = hits.all(0); unc = ~hits.any(0)
    R = np.asarray(Image.open(sys.argv[3] + '/' + name).convert('RGB'), np.float64)
    G = np.asarray(Image.open(sys.argv[4] + '/' + name).convert('RGB'), np.float64)
    e = ((R - G) ** 2).mean(-1).reshape(-1)
    psnr = 10 * np.log10(255 ** 2 / e.mean())
    pc = lambda mk: 10 * np.log10(255 ** 2 / e[mk].mean()) if mk.any() else float('nan')
    rows.append((name, psnr, unc.mean(), e[unc].sum() / e.sum(), pc(cov), pc(unc)))
    print('%s psnr %.2f  uncovered %.1f%% of pixels, %.1f%% of the error; psnr covered %.2f uncovered %.2f' % ((rows[-1][0],) + tuple(np.array(rows[-1][1:]) * [1, 100, 100, 1, 1])))
r = np.array([x[1:] for x in rows])
print('mean psnr %.2f; uncovered %.1f%% of pixels, %.1f%% of the error; psnr over the covered pixels %.2f, over the uncovered %.2f (means over frames)' % (r[:, 0].mean(), 100 * r[:, 1].mean(), 100 * r[:, 2].mean(), r[:, 3].mean(), np.nanmean(r[:, 4])))
