#!/usr/bin/python3
"""Writes an LLFF folder (poses_bounds.npy + images/) describing the same cameras as a
COLMAP text model, so colmap-import --llff and --colmap can be compared (axis conventions)."""
import os, sys, shutil
import numpy as np
src, dst = sys.argv[1], sys.argv[2]
cams = {}
for line in open(f"{src}/sparse/0/cameras.txt"):
    if line.startswith("#") or not line.strip():
        continue
    p = line.split()
    cams[int(p[0])] = (int(p[2]), int(p[3]), float(p[4]))
rows, names = [], []
lines = [l for l in open(f"{src}/sparse/0/images.txt") if not l.startswith("#")]
for i in range(0, len(lines), 2):
    p = lines[i].split()
    if not p:
        continue
    qw, qx, qy, qz, tx, ty, tz = map(float, p[1:8])
    w, h, f = cams[int(p[8])]
    q = np.array([qw, qx, qy, qz]) / np.linalg.norm([qw, qx, qy, qz])
    w_, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w_ * z), 2 * (x * z + w_ * y)],
                  [2 * (x * y + w_ * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w_ * x)],
                  [2 * (x * z - w_ * y), 2 * (y * z + w_ * x), 1 - 2 * (x * x + y * y)]])
    c2w = R.T
    C = -R.T @ np.array([tx, ty, tz])
    llff = np.stack([c2w[:, 1], c2w[:, 0], -c2w[:, 2], C, [h, w, f]], 1)   # down, right, back
    rows.append(np.concatenate([llff.reshape(-1), [0.5, 10.0]]))
    names.append(p[9])
order = np.argsort(names)
os.makedirs(f"{dst}/images", exist_ok=True)
for n in names:
    shutil.copy(f"{src}/images/{n}", f"{dst}/images/{n}")
np.save(f"{dst}/poses_bounds.npy", np.array(rows)[order])
