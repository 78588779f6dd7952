"""Writes the seed corpus of the fuzz targets (small, deterministic files).

python3 fuzz/seeds/make_seeds.py   (Pillow, numpy; the weights seeds need no library)
Image seeds: tiny PNG (gray 8/16, RGB, RGBA, palette, gray+alpha), TIFF (8/16), JPEG, and a
truncated PNG. Weights seeds: a valid TEN x2 file is 260 KB, so the seeds are small
safetensors files with the right header layout but wrong shapes, names or dtypes, plus a
the shipped models in weights/ (a second seed folder of the run; see README, "Fuzzing").
"""
import json, os, struct
import numpy as np
from PIL import Image

here = os.path.dirname(os.path.abspath(__file__))
img_dir = os.path.join(here, "load_image")
w_dir = os.path.join(here, "load_weights")
os.makedirs(img_dir, exist_ok=True)
os.makedirs(w_dir, exist_ok=True)
rng = np.random.default_rng(1)

def save(img, name, **kw):
    img.save(os.path.join(img_dir, name), **kw)

g8 = rng.integers(0, 256, (7, 5), dtype=np.uint8)
save(Image.fromarray(g8), "gray8.png")
save(Image.fromarray(g8), "gray8.tif")
save(Image.fromarray(g8), "gray8.jpg", quality=90)
g16 = rng.integers(0, 65536, (5, 3), dtype=np.uint16)
save(Image.fromarray(g16), "gray16.png")
save(Image.fromarray(g16), "gray16.tif")
rgb = rng.integers(0, 256, (4, 6, 3), dtype=np.uint8)
save(Image.fromarray(rgb), "rgb.png")
save(Image.fromarray(rgb), "rgb.jpg", quality=80)
rgba = rng.integers(0, 256, (3, 3, 4), dtype=np.uint8)
save(Image.fromarray(rgba), "rgba.png")
save(Image.fromarray(rgb).convert("P", palette=Image.ADAPTIVE, colors=4), "palette.png")
save(Image.fromarray(np.stack([g8[:3, :3], g8[:3, :3]], -1)), "gray_alpha.png")
save(Image.fromarray(g8[:1, :1]), "one.png")
with open(os.path.join(img_dir, "gray8.png"), "rb") as f:
    data = f.read()
with open(os.path.join(img_dir, "truncated.png"), "wb") as f:
    f.write(data[: len(data) // 2])

def safetensors(tensors, meta):
    header, blobs, off = {"__metadata__": meta}, [], 0
    for name, (dtype, shape, raw) in tensors.items():
        header[name] = {"dtype": dtype, "shape": shape, "data_offsets": [off, off + len(raw)]}
        blobs.append(raw)
        off += len(raw)
    h = json.dumps(header).encode()
    h += b" " * (-len(h) % 8)
    return struct.pack("<Q", len(h)) + h + b"".join(blobs)

meta = {"format_version": "1", "arch": "ten", "scale": "2"}
f32 = lambda n: np.zeros(n, np.float32).tobytes()
seeds = {
    "wrong_shape.safetensors": safetensors({"c1.weight": ("F32", [2, 1, 1, 1], f32(2))}, meta),
    "wrong_dtype.safetensors": safetensors({"c1.weight": ("F16", [1], b"\0\0")}, meta),
    "wrong_name.safetensors": safetensors({"conv.weight": ("F32", [1], f32(1))}, meta),
    "no_meta.safetensors": safetensors({"c1.bias": ("F32", [64], f32(64))}, {}),
    "bad_scale.safetensors": safetensors({"c1.bias": ("F32", [64], f32(64))}, dict(meta, scale="x")),
}
for name, data in seeds.items():
    with open(os.path.join(w_dir, name), "wb") as f:
        f.write(data)
print("wrote", len(os.listdir(img_dir)), "image seeds and", len(os.listdir(w_dir)), "weights seeds")
