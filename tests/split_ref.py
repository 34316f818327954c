#!/usr/bin/python3
"""The sparse-view split as the literature's loaders compute it (numpy): sorted names,
test = i % 8 == 0, train = np.round(np.linspace(0, len(rest) - 1, n)) over the rest."""
import numpy as np
for size in [20, 34, 42, 62, 26, 25, 41, 55]:
    for n in [3, 6, 9]:
        idx = np.arange(size)
        test = idx[idx % 8 == 0]
        rest = idx[idx % 8 != 0]
        pick = np.round(np.linspace(0, len(rest) - 1, n)).astype(int)
        print(f"{size} {n}: " + " ".join(str(i) for i in rest[pick]) + " | test: " + " ".join(str(i) for i in test))
