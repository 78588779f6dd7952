"""Writes area_golden.json: OpenCV's resize(INTER_AREA) of small seeded f32 images to smaller
sizes, whole ratios (plain block means) and fractional ones (partial pixels weighted by their
overlap): the downscale that follows a native model's output between the shipped factors.

Run: pip install opencv-python-headless numpy && python3 tests/data/make_area_golden.py
The Rust tests (tests/kernels.rs area_matches_opencv_*) read inputs and outputs from the JSON.
"""
import json
import os

import cv2
import numpy as np

rng = np.random.default_rng(20161010)
cases = []
# x2 -> x1.5 (4/3), x3 -> x2.5 (6/5), x4 -> x3.5 (8/7), x2 -> x1.25 (8/5), a whole ratio 3,
# different x and y ratios, one row, one column, the same size.
for (w, h, ow, oh) in [(24, 16, 18, 12), (30, 21, 25, 18), (28, 20, 25, 18), (20, 12, 13, 8), (12, 9, 4, 3),
                       (17, 11, 9, 10), (9, 1, 4, 1), (1, 7, 1, 3), (6, 5, 6, 5)]:
    src = rng.random((h, w), dtype=np.float32)
    dst = cv2.resize(src, (ow, oh), interpolation=cv2.INTER_AREA)
    cases.append({"w": w, "h": h, "out_w": ow, "out_h": oh, "src": src.flatten().tolist(), "dst": dst.flatten().tolist()})
out = os.path.join(os.path.dirname(__file__), "area_golden.json")
with open(out, "w") as f:
    json.dump({"opencv": cv2.__version__, "cases": cases}, f)
