"""colmap_model.py: the cameras of a COLMAP model (images.bin or images.txt), numpy only;
imported by pipelines/gain_by_distance.py and tests/sfm_align.py."""
import os
import struct

import numpy as np


def quat_R(w, x, y, z):
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def read_images(d):
    """name -> (R world-to-camera 3x3, t 3) of the model in folder d"""
    out = {}
    b = os.path.join(d, "images.bin")
    if os.path.exists(b):
        with open(b, "rb") as f:
            n = struct.unpack("<Q", f.read(8))[0]
            for _ in range(n):
                _, qw, qx, qy, qz, tx, ty, tz, _ = struct.unpack("<I7dI", f.read(64))
                name = b""
                while (c := f.read(1)) != b"\0":
                    name += c
                k = struct.unpack("<Q", f.read(8))[0]
                f.seek(24 * k, 1)
                out[name.decode()] = (quat_R(qw, qx, qy, qz), np.array([tx, ty, tz]))
        return out
    with open(os.path.join(d, "images.txt")) as f:
        lines = [l for l in f if not l.startswith("#")]
    for l in lines[0::2]:
        v = l.split()
        if len(v) < 10:
            continue
        q, t = [float(x) for x in v[1:5]], [float(x) for x in v[5:8]]
        out[v[9]] = (quat_R(*q), np.array(t))
    return out
