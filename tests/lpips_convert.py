#!/usr/bin/python3
"""Write the LPIPS weights file of lib/optim/lpips.h ("TGLPIPS1") from a torchvision backbone and
the LPIPS v0.1 linear layers.

    lpips_convert.py --net alex|vgg --lin v0.1/alex.pth --backbone alexnet-owt-7be5be79.pth --out alex.lpips
    lpips_convert.py --net alex --lin v0.1/alex.pth --random-seed 0 --out test.lpips   (tests only)

The backbone .pth is torchvision's pretrained state dict (download it where you have the
internet: torchvision.models.alexnet(weights="IMAGENET1K_V1"), vgg16(weights=...)). With
--random-seed the backbone is torchvision's random initialization under that seed: only
for checking the C code against PyTorch, never for scoring."""
import argparse, struct, zlib
import torch, torchvision

def backbone(net, path, seed):
    if seed is not None:
        torch.manual_seed(seed)
    m = torchvision.models.alexnet() if net == "alex" else torchvision.models.vgg16()
    if path:
        m.load_state_dict(torch.load(path, map_location="cpu"))
    return m.features.eval()

def lin_layers(path):
    d = torch.load(path, map_location="cpu")
    return [d[f"lin{i}.model.1.weight"].reshape(-1).float() for i in range(5)]

def write(path, net, feats, lins):
    convs = [m for m in feats if isinstance(m, torch.nn.Conv2d)]
    p = bytearray(struct.pack("<II", 0 if net == "alex" else 1, len(convs)))
    for c in convs:
        w = c.weight.detach().float().contiguous()
        p += struct.pack("<III", w.shape[0], w.shape[1], w.shape[2])
        p += w.numpy().astype("<f4").tobytes() + c.bias.detach().float().numpy().astype("<f4").tobytes()
    p += struct.pack("<I", len(lins))
    for l in lins:
        p += struct.pack("<I", l.numel()) + l.numpy().astype("<f4").tobytes()
    b = b"TGLPIPS1" + struct.pack("<IQ", 1, len(p)) + bytes(p)
    b += struct.pack("<I", zlib.crc32(b) & 0xffffffff)
    open(path, "wb").write(b)

if __name__ == "__main__":
    a = argparse.ArgumentParser()
    a.add_argument("--net", choices=["alex", "vgg"], required=True)
    a.add_argument("--lin", required=True)
    a.add_argument("--backbone")
    a.add_argument("--random-seed", type=int)
    a.add_argument("--out", required=True)
    o = a.parse_args()
    if (o.backbone is None) == (o.random_seed is None):
        a.error("give --backbone FILE or --random-seed S")
    write(o.out, o.net, backbone(o.net, o.backbone, o.random_seed), lin_layers(o.lin))
