#!/usr/bin/python3
"""LPIPS in PyTorch (the lpips package's v0.1 computation written out: scaling layer,
torchvision features, unit-normalized taps, squared differences, 1x1 linear layers,
spatial means) against the C implementation (build/tests/lpips_dump), on a randomly
initialized backbone (fixed seed) with the real LPIPS linear layers.
usage: lpips_ref.py LPIPS_DUMP LIN_DIR TMPDIR"""
import subprocess, sys, os
import numpy as np, torch
sys.path.insert(0, os.path.dirname(__file__))
import lpips_convert as conv

dump, lindir, tmp = sys.argv[1:4]
TAPS = {"alex": [1, 4, 7, 9, 11], "vgg": [3, 8, 15, 22, 29]}
TOL = 1e-4
torch.set_grad_enabled(False)

def ref(feats, lins, net, a, b):
    shift = torch.tensor([-.030, -.088, -.188]).view(1, 3, 1, 1)
    scale = torch.tensor([.458, .448, .450]).view(1, 3, 1, 1)
    def taps(x):
        x = ((2 * x - 1) - shift) / scale
        out = []
        for i, m in enumerate(feats):
            x = m(x)
            if i in TAPS[net]:
                out.append(x.clone())
            if i == TAPS[net][-1]:
                break
        return out
    fa, fb = taps(a.double()), taps(b.double())
    d = 0
    for l in range(5):
        na = fa[l] / (torch.sqrt((fa[l] ** 2).sum(1, keepdim=True)) + 1e-10)
        nb = fb[l] / (torch.sqrt((fb[l] ** 2).sum(1, keepdim=True)) + 1e-10)
        d += ((na - nb) ** 2 * lins[l].double().view(1, -1, 1, 1)).sum(1).mean()
    return float(d)

fails = 0
rng = np.random.default_rng(5)
for net in ["alex", "vgg"]:
    lin = os.path.join(lindir, f"{net}.pth")
    wpath = os.path.join(tmp, f"{net}.lpips")
    feats = conv.backbone(net, None, 0)
    lins = conv.lin_layers(lin)
    conv.write(wpath, net, feats, lins)
    feats = feats.double()
    sizes = [(64, 48), (96, 72)] if net == "vgg" else [(64, 48), (160, 120)]
    for (w, h) in sizes:
        for trial in range(2):
            a = rng.random((3, h, w), dtype=np.float32)
            b = np.clip(a + rng.normal(0, 0.1 + 0.2 * trial, a.shape).astype(np.float32), 0, 1)
            a.astype("<f4").tofile(os.path.join(tmp, "a.f32")); b.astype("<f4").tofile(os.path.join(tmp, "b.f32"))
            c = float(subprocess.run([dump, wpath, os.path.join(tmp, "a.f32"), os.path.join(tmp, "b.f32"), str(w), str(h)],
                                     capture_output=True, text=True, check=True).stdout)
            r = ref(feats, lins, net, torch.from_numpy(a)[None], torch.from_numpy(b)[None])
            ok = abs(c - r) <= TOL
            fails += not ok
            print(f"lpips-{net} {w}x{h} trial {trial}: C {c:.7f}  torch {r:.7f}  |diff| {abs(c - r):.2e} (tol {TOL:g})  {'ok' if ok else 'FAIL'}")
print(f"{fails} failed")
sys.exit(1 if fails else 0)
