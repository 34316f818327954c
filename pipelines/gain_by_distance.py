#!/usr/bin/env python3
"""gain_by_distance.py SPARSE VIEWS A.json B.json [A.json B.json ...]: where on the
validation frames run A gains over run B, against each frame's distance to the nearest
training camera.

SPARSE is a COLMAP model folder (images.bin or images.txt; camera centres C = -R^T t). The
split is the project's: names sorted, test = index % 8 == 0, VIEWS training views =
rint(linspace(0, len(rest) - 1, VIEWS)) over the rest. A and B are run records
(val_per_view). For each pair it prints the mean validation gain, its correlation with
the distance and with the angle to the nearest training camera, and the mean gain over
the nearest and the farthest quarter of the frames (with B's PSNR there)."""
import json, sys

import numpy as np

from colmap_model import read_images


def val_psnr(path):
    return {v["name"]: v["psnr"] for v in json.load(open(path))["val_per_view"]}


def main(argv):
    if len(argv) < 5 or len(argv) % 2 == 0:
        sys.exit(__doc__)
    cams = {k: (-R.T @ t, R[2]) for k, (R, t) in read_images(argv[1]).items()}   # centre, viewing direction
    names = sorted(cams)
    rest = [m for i, m in enumerate(names) if i % 8]
    train = [rest[int(i)] for i in np.rint(np.linspace(0, len(rest) - 1, int(argv[2])))]
    for a, b in zip(argv[3::2], argv[4::2]):
        A, B = val_psnr(a), val_psnr(b)
        ks = sorted(k for k in A if k in B)
        g = np.array([A[k] - B[k] for k in ks])
        dist = np.array([min(np.linalg.norm(cams[k][0] - cams[t][0]) for t in train) for k in ks])
        ang = np.array([min(np.degrees(np.arccos(np.clip(cams[k][1] @ cams[t][1], -1, 1))) for t in train) for k in ks])
        o = np.argsort(dist)
        q = max(1, len(o) // 4)
        print(f"{a} - {b}: {len(ks)} frames, mean {g.mean():+.3f} dB; corr with distance {np.corrcoef(g, dist)[0, 1]:.2f},"
              f" with angle {np.corrcoef(g, ang)[0, 1]:.2f}; nearest quarter {g[o[:q]].mean():+.2f}"
              f" (B {np.mean([B[ks[i]] for i in o[:q]]):.2f}), farthest {g[o[-q:]].mean():+.2f}"
              f" (B {np.mean([B[ks[i]] for i in o[-q:]]):.2f})")


if __name__ == "__main__":
    main(sys.argv)
