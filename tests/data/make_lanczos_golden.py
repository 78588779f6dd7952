"""Writes lanczos_golden.json: Pillow's resize(Image.LANCZOS) of small seeded 32-bit float
images to smaller sizes. Pillow's LANCZOS is the antialiased Lanczos-3 (its support widened by
the shrink, taps past the edge dropped and the weights renormalised): the filter of
`kernels::lanczos` at 3 lobes, computed by an independent implementation. The shipped filter is
Lanczos-2, the same code with another lobe count.

Run: pip install pillow numpy && python3 tests/data/make_lanczos_golden.py
The Rust tests (tests/kernels.rs lanczos_matches_pillow_*) read inputs and outputs from the JSON.
"""
import json
import os

import numpy as np
import PIL
from PIL import Image

rng = np.random.default_rng(20161011)
cases = []
# x2 -> x1.5 (4/3), x3 -> x2.5 (6/5), x4 -> x3.5 (8/7), x2 -> x1.1, a whole ratio 3, different
# x and y ratios, one row, one column, the same size.
for (w, h, ow, oh) in [(24, 16, 18, 12), (30, 21, 25, 18), (28, 20, 25, 18), (22, 12, 12, 7), (12, 9, 4, 3),
                       (17, 11, 9, 10), (9, 1, 4, 1), (1, 7, 1, 3), (6, 5, 6, 5)]:
    src = rng.random((h, w), dtype=np.float32)
    dst = np.asarray(Image.fromarray(src, mode="F").resize((ow, oh), Image.LANCZOS), dtype=np.float32)
    cases.append({"w": w, "h": h, "out_w": ow, "out_h": oh, "src": src.flatten().tolist(), "dst": dst.flatten().tolist()})
out = os.path.join(os.path.dirname(__file__), "lanczos_golden.json")
with open(out, "w") as f:
    json.dump({"pillow": PIL.__version__, "lobes": 3, "cases": cases}, f)
