"""Writes metrics_golden.json: scikit-image PSNR and SSIM of small seeded 8-bit image pairs.

Run: pip install scikit-image numpy && python3 tests/data/make_metrics_golden.py
SSIM settings: gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=255
(Wang et al. 2004), on the images with `border` pixels cropped from each side.
"""
import json
import os

import numpy as np
import skimage
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

rng = np.random.default_rng(2004)
cases = []
for (w, h, border) in [(40, 33, 0), (37, 29, 2), (64, 48, 3)]:
    yy, xx = np.mgrid[0:h, 0:w]
    a = (127 + 80 * np.sin(xx / 5.0) * np.cos(yy / 7.0) + rng.normal(0, 10, (h, w))).clip(0, 255).round()
    b = (a + rng.normal(0, 12, (h, w))).clip(0, 255).round()
    ac = a[border:h - border, border:w - border]
    bc = b[border:h - border, border:w - border]
    s = structural_similarity(ac, bc, gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=255)
    p = peak_signal_noise_ratio(ac, bc, data_range=255)
    cases.append({"w": w, "h": h, "border": border, "a": a.flatten().astype(int).tolist(), "b": b.flatten().astype(int).tolist(), "ssim": s, "psnr": p})
out = os.path.join(os.path.dirname(__file__), "metrics_golden.json")
with open(out, "w") as f:
    json.dump({"skimage": skimage.__version__, "cases": cases}, f)
print(out, skimage.__version__, [(c["ssim"], c["psnr"]) for c in cases])
