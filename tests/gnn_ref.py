"""The GATv2 + head of lib/priors/gnn.c in PyTorch (plain tensors, float64, no torch-geometric),
compared with the C float forward and backward dumped by tests/gnn_dump.c.
usage: gnn_ref.py GNN_DUMP_BIN OUTDIR  (runs it on random graphs of 50..200 nodes)"""
import subprocess, sys
import numpy as np
import warnings
import torch
warnings.filterwarnings("ignore", message="scatter_reduce")

def load(path):
    d = open(path, "rb").read()
    o = 0
    def take(dtype, count):
        nonlocal o
        a = np.frombuffer(d, dtype=dtype, count=count, offset=o)
        o += a.nbytes
        return a
    n, ne, din, dedge, hid, dout, h0, h1, h2 = take(np.int32, 9)
    r = dict(n=n, ne=ne, din=din, dedge=dedge, hid=hid, dout=dout, heads=[h0, h1, h2])
    r["off"] = take(np.int32, n + 1); r["adj"] = take(np.int32, ne)
    r["x"] = take(np.float32, n * din).reshape(n, din); r["e"] = take(np.float32, ne * dedge).reshape(ne, dedge)
    r["w"] = take(np.float32, n * dout).reshape(n, dout)
    shapes = []   # the slab layout of gnn_shape()
    for l in range(3):
        fin = din if l == 0 else hid
        shapes += [(f"Wi{l}", (fin, hid)), (f"Wj{l}", (fin, hid)), (f"We{l}", (dedge, hid)), (f"bz{l}", (hid,)),
                   (f"a{l}", (hid,)), (f"V{l}", (fin, hid)), (f"bv{l}", (hid,))]
    shapes += [("M1", (hid, hid)), ("c1", (hid,)), ("M2", (hid, dout)), ("c2", (dout,))]
    npar = sum(int(np.prod(s)) for _, s in shapes)
    flat = take(np.float32, npar); r["out"] = take(np.float32, n * dout).reshape(n, dout); gflat = take(np.float32, npar)
    r["dx"] = take(np.float32, n * din).reshape(n, din); r["de"] = take(np.float32, ne * dedge).reshape(ne, dedge)
    assert o == len(d), (o, len(d))
    r["params"], r["grads"], k = {}, {}, 0
    for name, s in shapes:
        m = int(np.prod(s)); r["params"][name] = flat[k:k + m].reshape(s); r["grads"][name] = gflat[k:k + m].reshape(s); k += m
    return r

def forward(r, P, x, e):
    n, hid = r["n"], r["hid"]
    src = torch.repeat_interleave(torch.arange(n), torch.from_numpy(np.diff(r["off"]).astype(np.int64)))
    dst = torch.from_numpy(r["adj"].astype(np.int64))
    h = x
    for l in range(3):
        H = r["heads"][l]; F = hid // H
        Pn, Qn, Rn = h @ P[f"Wi{l}"], h @ P[f"Wj{l}"], h @ P[f"V{l}"] + P[f"bv{l}"]
        z = Pn[src] + Qn[dst] + e @ P[f"We{l}"] + P[f"bz{l}"]
        s = (torch.nn.functional.leaky_relu(z, 0.2).view(-1, H, F) * P[f"a{l}"].view(H, F)).sum(-1)   # [ne, H]
        mx = torch.full((n, H), -float("inf"), dtype=s.dtype).scatter_reduce(0, src[:, None].expand(-1, H), s, "amax")
        ex = torch.exp(s - mx[src])
        den = torch.zeros((n, H), dtype=s.dtype).index_add(0, src, ex)
        alpha = ex / den[src]
        msg = (alpha[:, :, None] * Rn[dst].view(-1, H, F)).view(-1, hid)
        h = torch.tanh(torch.zeros((n, hid), dtype=s.dtype).index_add(0, src, msg))
    return torch.tanh(h @ P["M1"] + P["c1"]) @ P["M2"] + P["c2"]

def main():
    exe, outdir = sys.argv[1], sys.argv[2]
    worst = {}
    for n, k, seed in [(50, 4, 1), (120, 8, 2), (200, 8, 3), (200, 2, 4)]:
        path = f"{outdir}/gnn_{n}_{seed}.bin"
        subprocess.run([exe, path, str(n), str(k), str(seed)], check=True, capture_output=True)
        r = load(path)
        P = {k_: torch.tensor(v, dtype=torch.float64, requires_grad=True) for k_, v in r["params"].items()}
        x = torch.tensor(r["x"], dtype=torch.float64, requires_grad=True)
        e = torch.tensor(r["e"], dtype=torch.float64, requires_grad=True)
        out = forward(r, P, x, e)
        (out * torch.tensor(r["w"], dtype=torch.float64)).sum().backward()
        def rel(a, b):   # max |a - b| over max |b|
            b = b.detach().numpy() if torch.is_tensor(b) else b
            return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-30))
        errs = {"out": rel(r["out"], out), "dx": rel(r["dx"], x.grad), "de": rel(r["de"], e.grad)}
        for name in P:
            errs["d" + name] = rel(r["grads"][name], P[name].grad)
        for key, v in errs.items():
            worst[key] = max(worst.get(key, 0), v)
        print(f"n {n} ({r['ne']} edges): output {errs['out']:.1e}, inputs {errs['dx']:.1e}, edge features {errs['de']:.1e}, "
              f"worst parameter gradient {max(v for k_, v in errs.items() if k_.startswith('d') and k_ not in ('dx', 'de')):.1e}")
    tol = 1e-4
    bad = {k_: v for k_, v in worst.items() if v > tol}
    print(f"{len(worst)} quantities (output, inputs, edge features, {len(worst) - 3} parameter blocks): worst "
          f"{max(worst.values()):.1e} ({max(worst, key=worst.get)}); tolerance {tol:g} of each one's largest magnitude")
    sys.exit(1 if bad else 0)

main()
