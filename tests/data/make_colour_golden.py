"""Writes colour_in.png and colour_x2_opencv.png for tests/cli_enhance.rs: a seeded 8-bit RGB image
and its x2 enhancement as ten defines it for colour (luma through the upscaler, chroma by bicubic)
computed with OpenCV alone: cvtColor to YCrCb (float, delta 0.5), each plane resized with
INTER_CUBIC by fx = fy = 2, back with YCrCb2RGB, rounded. With `--method bicubic` the luma is
bicubic too, so ten's output must match this within a level.

Run: pip install opencv-python-headless numpy && python3 tests/data/make_colour_golden.py
"""
import os

import cv2
import numpy as np

here = os.path.dirname(__file__)
rng = np.random.default_rng(20161010)
h, w = 13, 17
yy, xx = np.mgrid[0:h, 0:w]
# Smooth colour gradients plus a little texture: every channel differs, so swapped planes show.
rgb = np.stack([40 + 12 * xx, 200 - 9 * yy, 90 + 5 * xx + 6 * yy], axis=-1).astype(np.float32)
rgb = np.clip(rgb + rng.normal(0, 6, rgb.shape), 0, 255).round().astype(np.uint8)
cv2.imwrite(os.path.join(here, "colour_in.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
f = rgb.astype(np.float32) / 255.0
ycc = cv2.cvtColor(f, cv2.COLOR_RGB2YCrCb)
up = np.stack([cv2.resize(ycc[..., c], None, fx=2, fy=2, interpolation=cv2.INTER_CUBIC) for c in range(3)], axis=-1)
out = cv2.cvtColor(up, cv2.COLOR_YCrCb2RGB)
out = (np.clip(out, 0, 1) * 255).round().astype(np.uint8)
cv2.imwrite(os.path.join(here, "colour_x2_opencv.png"), cv2.cvtColor(out, cv2.COLOR_RGB2BGR))
print(cv2.__version__, out.shape)
