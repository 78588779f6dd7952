"""Reads a TEN model written by `ten convert --to pytorch` with the Python `safetensors` package and
writes it back in the namings of other ports, for tests/convert.rs.

Run: python3 tests/data/port_roundtrip.py PORT.safetensors OUT_DIR
Checks the names, shapes and float type of PORT, then writes into OUT_DIR:
  sequential_f16.safetensors  module.features.{0,2,4,6}.{weight,bias}, float16, no metadata
  keras_hwio.safetensors      conv2d_{1..4}/kernel:0 (HWIO) and conv2d_{1..4}/bias:0, float32
  layer10.safetensors         layer{1,2,3,10}.{weight,bias} (numbers sort as numbers), float64
Needs: pip install safetensors numpy
"""
import os
import sys

import numpy as np
from safetensors.numpy import load_file, save_file

SHAPES = {1: (64, 1, 7, 7), 2: (32, 64, 5, 5), 3: (32, 32, 3, 3), 4: (1, 32, 3, 3)}

port, out = sys.argv[1], sys.argv[2]
t = load_file(port)
assert sorted(t) == sorted(f"conv{i}.{k}" for i in SHAPES for k in ("weight", "bias")), sorted(t)
for i, shape in SHAPES.items():
    assert t[f"conv{i}.weight"].shape == shape and t[f"conv{i}.weight"].dtype == np.float32, (i, t[f"conv{i}.weight"].shape)
    assert t[f"conv{i}.bias"].shape == (shape[0],)
os.makedirs(out, exist_ok=True)
seq = {}
for j, i in enumerate(SHAPES):
    seq[f"module.features.{2 * j}.weight"] = t[f"conv{i}.weight"].astype(np.float16)
    seq[f"module.features.{2 * j}.bias"] = t[f"conv{i}.bias"].astype(np.float16)
save_file(seq, os.path.join(out, "sequential_f16.safetensors"))
keras = {}
for i in SHAPES:
    keras[f"conv2d_{i}/kernel:0"] = np.ascontiguousarray(t[f"conv{i}.weight"].transpose(2, 3, 1, 0))
    keras[f"conv2d_{i}/bias:0"] = t[f"conv{i}.bias"]
save_file(keras, os.path.join(out, "keras_hwio.safetensors"), metadata={"scale": "3"})
names = {1: "layer1", 2: "layer2", 3: "layer3", 4: "layer10"}
wide = {}
for i, n in names.items():
    wide[f"{n}.weight"] = t[f"conv{i}.weight"].astype(np.float64)
    wide[f"{n}.bias"] = t[f"conv{i}.bias"].astype(np.float64)
save_file(wide, os.path.join(out, "layer10.safetensors"), metadata={"scale": "3"})
print("ok", len(t))
