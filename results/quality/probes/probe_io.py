# the probes' readers: the cameras of a scene file (scene.bin) and the vertex
# table of a 3DGS PLY (binary little-endian floats), as numpy arrays
import struct, numpy as np
def scene(p):
    b = open(p, 'rb').read(); o = 20
    def u32():
        nonlocal o; v = struct.unpack_from('<I', b, o)[0]; o += 4; return v
    def s():
        nonlocal o; n = u32(); v = b[o:o + n]; o += n; return v
    s(); n = u32(); cams = []
    for i in range(n):
        name = s(); s(); w, h = u32(), u32()
        f = struct.unpack_from('<4d9d3d', b, o); o += 16 * 8
        sp = b[o]; o += 1
        cams.append(dict(name=name, w=w, h=h, K=f[:4], R=np.array(f[4:13]).reshape(3, 3), t=np.array(f[13:16]), split=sp))
    return cams
def ply(p):
    b = open(p, 'rb').read(); i = b.index(b'end_header\n') + 11
    hdr = b[:i].decode(); n = int(hdr.split('element vertex ')[1].split()[0]); nf = hdr.count('property float')
    return hdr, np.frombuffer(b[i:], dtype='<f4', count=n * nf).reshape(n, nf).copy()
