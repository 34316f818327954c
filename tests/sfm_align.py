#!/usr/bin/python3
"""sfm_align.py MODEL REFERENCE [MAX_CENTRE_FRAC MAX_ROT_DEG]: poses of a COLMAP model
(images.bin or images.txt) against a reference model of the same photos, after the
similarity (scale, rotation, translation) that best maps the model's cameras onto the
reference's (robust_fit), over the images both hold (matched by name). The errors are
over every common image, inliers of the fit or not.

Prints JSON: images in both, the median and 90th percentile camera-centre error as a
fraction of the reference's camera extent (the largest distance between two of its
centres), the median and 90th percentile rotation error in degrees. With the two bounds
given, exits 1 when a median exceeds its bound. A test reference: numpy only."""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "pipelines"))
from colmap_model import read_images  # noqa: E402


def umeyama(src, dst):
    """s, R, t minimising sum |s R src_i + t - dst_i|^2 (Umeyama 1991)"""
    ms, md = src.mean(0), dst.mean(0)
    a, b = src - ms, dst - md
    U, S, Vt = np.linalg.svd(b.T @ a / len(src))
    D = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2, 2] = -1
    R = U @ D @ Vt
    s = np.trace(np.diag(S) @ D) / (a ** 2).sum(1).mean()
    return s, R, md - s * R @ ms


def fit_similarity(model, ref, names, cm, cr):
    """The similarity X_ref = s R X_model + t from whole poses: R is the chordal mean of the
    per-camera rotations R_ref_i^T R_model_i that carry each model camera's orientation onto
    the reference's (every camera's three axes, not only the centres, whose spread is small
    and nearly planar on a short stretch of video); then s and t by least squares on the
    centres with R fixed. The centres-only fit (Umeyama) is reported beside it."""
    M = sum(ref[n][0].T @ model[n][0] for n in names)
    U, _, Vt = np.linalg.svd(M)
    D = np.eye(3)
    D[2, 2] = np.sign(np.linalg.det(U @ Vt))
    R = U @ D @ Vt
    a = (R @ (cm - cm.mean(0)).T).T
    b = cr - cr.mean(0)
    s = (a * b).sum() / (a * a).sum()
    return s, R, cr.mean(0) - s * R @ cm.mean(0)


def errors(model, ref, names, cm, cr, extent, s, R, t):
    """per camera: centre error / extent, rotation error in degrees"""
    ce = np.linalg.norm((s * (R @ cm.T)).T + t - cr, axis=1) / extent
    re = []
    for n in names:
        # camera-to-world rotations: the model's, carried into the reference frame by R
        d = ref[n][0] @ (R @ model[n][0].T)
        re.append(np.degrees(np.arccos(np.clip((np.trace(d) - 1) / 2, -1, 1))))
    return ce, np.array(re)


def robust_fit(model, ref, names, cm, cr, extent, trials=500):
    """fit_similarity on the largest set of cameras that agree: RANSAC over triples of
    cameras (Umeyama on their centres), inliers within 2% of the extent and 2 degrees,
    the fit redone on the inliers (as COLMAP's model_aligner --robust_alignment does).
    A capture of a symmetric object can be reconstructed with whole segments of cameras
    mirrored, in either model: those are the outliers, and their count is reported."""
    rng = np.random.default_rng(0)
    best = None
    for _ in range(trials):
        k = rng.choice(len(names), 3, replace=False)
        s, R, t = umeyama(cm[k], cr[k])
        if not (s > 0):
            continue
        ce, re = errors(model, ref, names, cm, cr, extent, s, R, t)
        inl = (ce < 0.02) & (re < 2)
        if best is None or inl.sum() > best.sum():
            best = inl
    if best is None or best.sum() < 3:
        best = np.ones(len(names), bool)
    sel = [n for n, b in zip(names, best) if b]
    s, R, t = fit_similarity(model, ref, sel, cm[best], cr[best])
    return s, R, t, best


def main():
    model, ref = read_images(sys.argv[1]), read_images(sys.argv[2])
    names = sorted(set(model) & set(ref))
    if len(names) < 3:
        print(json.dumps({"common": len(names), "error": "fewer than 3 images in both models"}))
        return 1
    C = lambda m, n: -m[n][0].T @ m[n][1]
    cm = np.array([C(model, n) for n in names])
    cr = np.array([C(ref, n) for n in names])
    extent = max(np.linalg.norm(cr[i] - cr[j]) for i in range(len(cr)) for j in range(i + 1, len(cr)))
    s, R, t, inl = robust_fit(model, ref, names, cm, cr, extent)
    cerr, rerr = errors(model, ref, names, cm, cr, extent, s, R, t)
    su, Ru, tu = umeyama(cm, cr)
    uerr = np.linalg.norm((su * (Ru @ cm.T)).T + tu - cr, axis=1) / extent
    rep = {"common": len(names), "inliers": int(inl.sum()), "model_images": len(model), "reference_images": len(ref), "scale": float(s),
           "extent": float(extent), "centre_error_frac_median": float(np.median(cerr)),
           "centre_error_frac_p90": float(np.percentile(cerr, 90)), "rotation_error_deg_median": float(np.median(rerr)),
           "rotation_error_deg_p90": float(np.percentile(rerr, 90)),
           "umeyama_centre_error_frac_median": float(np.median(uerr))}
    print(json.dumps(rep))
    if len(sys.argv) >= 5:
        ok = rep["centre_error_frac_median"] <= float(sys.argv[3]) and rep["rotation_error_deg_median"] <= float(sys.argv[4])
        return 0 if ok else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
