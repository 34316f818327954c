# ensemble probe (results/quality/README.md): the validation renders of two models of one
# scene (other seeds), each and their pixel mean, scored as 8-bit images against the
# ground truth; PSNR per image, averaged over the images (eval-metrics' rule).
#   usage: /usr/bin/python3 ensemble_probe.py GT_DIR RENDERS_A RENDERS_B
import os, sys, numpy as np
from PIL import Image
gt_dir, ra, rb = sys.argv[1:4]
def load(p): return np.asarray(Image.open(p).convert('RGB'), dtype=np.float64)
def psnr(x, y): return -10 * np.log10(np.mean((x / 255 - y / 255) ** 2) + 1e-20)
names = sorted(f for f in os.listdir(ra) if f.endswith('.png'))
rows = []
for f in names:
    g, a, b = load(os.path.join(gt_dir, f)), load(os.path.join(ra, f)), load(os.path.join(rb, f))
    m = np.clip(np.rint((a + b) / 2), 0, 255)
    rows.append((psnr(a, g), psnr(b, g), psnr(m, g), psnr(a, b)))
r = np.array(rows)
for f, x in zip(names, rows): print('%s A %.2f B %.2f mean %.2f A-vs-B %.2f' % (f, *x))
print('views %d: A %.3f  B %.3f  mean-of-renders %.3f  (gain over the mean of A and B %+.3f)  A against B %.2f'
      % (len(r), r[:, 0].mean(), r[:, 1].mean(), r[:, 2].mean(), r[:, 2].mean() - r[:, :2].mean(), r[:, 3].mean()))
