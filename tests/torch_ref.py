#!/usr/bin/python3
"""PyTorch reference for the C rasterizer: a dense renderer with the reference 3DGS rules
(EWA + 0.3 dilation, near cull 0.2, 1.3 tan(fov) clamp with the reference's gradient rule,
3-sigma radius and 16x16 tile binning, depth order, alpha = min(0.99, o exp(power)) with a
straight-through clamp, skip below 1/255, stop at T < 1e-4, SH degree 3 + 0.5 clamped at 0).
Written here from the equations, float64, autograd for gradients. On random scenes
(<= 64 Gaussians, 64x48) the image and every parameter gradient must agree with
build/tests/raster_dump (float32) within the stated tolerances."""
import math, os, struct, subprocess, sys, tempfile
import torch

torch.set_default_dtype(torch.float64)
C0 = 0.28209479177387814
C1 = 0.4886025119029199
C2 = [1.0925484305920792, -1.0925484305920792, 0.31539156525252005, -1.0925484305920792, 0.5462742152960396]
C3 = [-0.5900435899266435, 2.890611442640554, -0.4570457994644658, 0.3731763325901154, -0.4570457994644658,
      1.445305721320277, -0.5900435899266435]


def sh_eval(deg, sh, d):  # sh [n,16,3], d [n,3] unit
    x, y, z = d[:, 0:1], d[:, 1:2], d[:, 2:3]
    r = C0 * sh[:, 0]
    if deg > 0:
        r = r - C1 * y * sh[:, 1] + C1 * z * sh[:, 2] - C1 * x * sh[:, 3]
    if deg > 1:
        xx, yy, zz, xy, yz, xz = x * x, y * y, z * z, x * y, y * z, x * z
        r = (r + C2[0] * xy * sh[:, 4] + C2[1] * yz * sh[:, 5] + C2[2] * (2 * zz - xx - yy) * sh[:, 6]
             + C2[3] * xz * sh[:, 7] + C2[4] * (xx - yy) * sh[:, 8])
    if deg > 2:
        r = (r + C3[0] * y * (3 * xx - yy) * sh[:, 9] + C3[1] * xy * z * sh[:, 10]
             + C3[2] * y * (4 * zz - xx - yy) * sh[:, 11] + C3[3] * z * (2 * zz - 3 * xx - 3 * yy) * sh[:, 12]
             + C3[4] * x * (4 * zz - xx - yy) * sh[:, 13] + C3[5] * z * (xx - yy) * sh[:, 14]
             + C3[6] * x * (xx - 3 * yy) * sh[:, 15])
    return r + 0.5


def quat_R(q):
    q = q / q.norm(dim=1, keepdim=True)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], 1).reshape(-1, 3, 3)


def render(P, cam, deg):
    mean, lscale, rot, opac, sh = P
    W, H, fx, fy, cx, cy, Rc, tc, bg = cam
    n = mean.shape[0]
    t = mean @ Rc.T + tc
    tz = t[:, 2]
    limx, limy = 1.3 * (0.5 * W / fx), 1.3 * (0.5 * H / fy)
    # the reference's clamp: x/y gradient zeroed outside, z sees the clamped point as a constant
    inx = (t[:, 0] / tz).abs() <= limx
    iny = (t[:, 1] / tz).abs() <= limy
    txc = torch.where(inx, t[:, 0], ((t[:, 0] / tz).clamp(-limx, limx) * tz).detach())
    tyc = torch.where(iny, t[:, 1], ((t[:, 1] / tz).clamp(-limy, limy) * tz).detach())
    Rg = quat_R(rot)
    M = Rg * torch.exp(lscale)[:, None, :]
    S = M @ M.transpose(1, 2)
    J = torch.zeros(n, 2, 3)
    J[:, 0, 0] = fx / tz
    J[:, 0, 2] = -fx * txc / tz ** 2
    J[:, 1, 1] = fy / tz
    J[:, 1, 2] = -fy * tyc / tz ** 2
    T = J @ Rc
    cov = T @ S @ T.transpose(1, 2)
    a, b, c = cov[:, 0, 0] + 0.3, cov[:, 0, 1], cov[:, 1, 1] + 0.3
    det = a * c - b * b
    ca, cb, cc = c / det, -b / det, a / det
    mid = 0.5 * (a + c)
    lam = mid + torch.sqrt(torch.clamp(mid * mid - det, min=0.1))
    radius = torch.ceil(3 * torch.sqrt(lam.detach())).long()
    u = fx * t[:, 0] / tz + cx - 0.5
    v = fy * t[:, 1] / tz + cy - 0.5
    d = mean - (-Rc.T @ tc)
    d = d / d.norm(dim=1, keepdim=True)
    col = torch.clamp(sh_eval(deg, sh.reshape(n, 16, 3), d), min=0)
    o = torch.sigmoid(opac)
    tw, th = (W + 15) // 16, (H + 15) // 16
    # tile rect, truncation toward zero as the reference's (int) casts
    def trunc_div(x):
        return torch.trunc(x.detach() / 16).long()
    x0 = trunc_div(u - radius).clamp(0, tw); x1 = trunc_div(u + radius + 15).clamp(0, tw)
    y0 = trunc_div(v - radius).clamp(0, th); y1 = trunc_div(v + radius + 15).clamp(0, th)
    visible = (tz > 0.2) & (det != 0) & ((x1 - x0) * (y1 - y0) > 0)
    py, px = torch.meshgrid(torch.arange(H, dtype=torch.float64), torch.arange(W, dtype=torch.float64), indexing="ij")
    px, py = px.reshape(-1), py.reshape(-1)
    ptx, pty = (px // 16).long(), (py // 16).long()
    order = sorted(range(n), key=lambda i: (float(tz[i]), i))
    Tt = torch.ones(H * W)
    Cimg = torch.zeros(3, H * W)
    stopped = torch.zeros(H * W, dtype=torch.bool)
    for i in order:
        if not bool(visible[i]):
            continue
        inb = (ptx >= x0[i]) & (ptx < x1[i]) & (pty >= y0[i]) & (pty < y1[i])
        dx, dy = u[i] - px, v[i] - py
        power = -0.5 * (ca[i] * dx * dx + cc[i] * dy * dy) - cb[i] * dx * dy
        raw = o[i] * torch.exp(power)
        al = raw - torch.clamp(raw - 0.99, min=0).detach()     # min(0.99, .), straight through
        ok = inb & (power <= 0) & (al >= 1 / 255) & ~stopped
        testT = Tt * (1 - al)
        fin = ok & (testT < 1e-4)
        acc = ok & ~fin
        w = torch.where(acc, al * Tt, torch.zeros(()))
        Cimg = Cimg + w[None, :] * col[i][:, None]
        Tt = torch.where(acc, testT, Tt)
        stopped = stopped | fin
    img = Cimg + Tt[None, :] * bg[:, None]
    return img.reshape(3, H, W), radius * visible


def scene(seed, n, W, H):
    g = torch.Generator().manual_seed(seed)
    U = lambda *s, lo=0.0, hi=1.0: lo + (hi - lo) * torch.rand(*s, generator=g)
    mean = torch.stack([U(n, lo=-1.6, hi=1.6), U(n, lo=-1.2, hi=1.2), U(n, lo=1.0, hi=4.0)], 1)
    mean[: n // 8, 2] = U(n // 8, lo=0.05, hi=0.2)    # some behind the near plane
    lscale = torch.log(U(n, 3, lo=0.02, hi=0.3))
    rot = U(n, 4, lo=-1, hi=1)
    opac = U(n, lo=-3, hi=4)                            # includes o near the 0.99 clamp
    sh = U(n, 48, lo=-0.4, hi=0.4)
    sh[:, :3] = U(n, 3, lo=-1.5, hi=1.5)                # some colours clamp at 0
    fx, fy = 55.0, 52.0
    cx, cy = W / 2 + 0.3, H / 2 - 0.6
    q = torch.tensor([[1.0, 0.04, -0.02, 0.03]])
    Rc = quat_R(q)[0]
    tc = torch.tensor([0.05, -0.02, 0.1])
    bg = torch.tensor([0.2, 0.1, 0.4])
    cot = U(3, H, W, lo=-1, hi=1)
    return [mean, lscale, rot, opac, sh], (W, H, fx, fy, cx, cy, Rc, tc, bg), cot


def run_c(exe, P, cam, cot, deg):
    W, H, fx, fy, cx, cy, Rc, tc, bg = cam
    n = P[0].shape[0]
    with tempfile.TemporaryDirectory() as d:
        fi, fo = os.path.join(d, "in"), os.path.join(d, "out")
        with open(fi, "wb") as f:
            f.write(struct.pack("<4i", n, W, H, deg))
            head = [fx, fy, cx, cy] + Rc.reshape(-1).tolist() + tc.tolist() + bg.tolist() + [0, 0, 0]
            f.write(struct.pack("<22f", *head))
            for p in P:
                f.write(p.detach().float().contiguous().numpy().tobytes())
            f.write(cot.float().contiguous().numpy().tobytes())
        subprocess.run([exe, fi, fo], check=True)
        raw = open(fo, "rb").read()
    import numpy as np
    a = np.frombuffer(raw, dtype="<f4")
    img = torch.from_numpy(a[: 3 * H * W].astype("f8")).reshape(3, H, W)
    g = torch.from_numpy(a[3 * H * W: 3 * H * W + 59 * n].astype("f8"))
    rad = np.frombuffer(raw[4 * (3 * H * W + 59 * n):], dtype="<i4")
    return img, g, rad


def main():
    exe = sys.argv[1] if len(sys.argv) > 1 else "build/tests/raster_dump"
    W, H = 64, 48
    names = ["mean", "scale", "rot", "opacity", "sh"]
    worst = {k: 0.0 for k in names + ["image"]}
    fails = 0
    for seed, n, deg in [(1, 16, 0), (2, 32, 1), (3, 48, 2), (4, 64, 3), (5, 64, 3)]:
        P, cam, cot = scene(seed, n, W, H)
        # the C side sees float32 parameters: run the reference on the same rounded values
        P = [p.float().double().requires_grad_(True) for p in P]
        cot = cot.float().double()
        img, rad = render(P, cam, deg)
        (img * cot).sum().backward()
        cimg, cg, crad = run_c(exe, P, cam, cot, deg)
        e_img = (img.detach() - cimg).abs().max().item()
        worst["image"] = max(worst["image"], e_img)
        if not (rad.numpy() == crad).all():
            print(f"seed {seed}: radii differ"); fails += 1
        off = 0
        for name, p in zip(names, P):
            k = p.numel()
            ref = p.grad.reshape(-1)
            got = cg[off: off + k]
            off += k
            scale = ref.abs().max().item() + 1e-12
            e = (ref - got).abs().max().item() / scale
            worst[name] = max(worst[name], e)
    tol = {"image": 1e-5, "mean": 1e-4, "scale": 1e-4, "rot": 1e-4, "opacity": 1e-4, "sh": 1e-4}
    for k, v in worst.items():
        ok = v <= tol[k]
        fails += not ok
        what = "max abs error" if k == "image" else "max error / max |grad|"
        print(f"torch reference  {k:8s} {what:22s} {v:.2e} (tol {tol[k]:.0e})  {'ok' if ok else 'FAIL'}")
    print(f"{1 if fails == 0 else 0} passed, {1 if fails else 0} failed")
    sys.exit(1 if fails else 0)


if __name__ == "__main__":
    main()
