#!/usr/bin/env python3
"""The comparison of docs/performance.md ("Against ONNX Runtime"): the same TEN network, with the
same weights, run by ONNX Runtime's CPU kernels over a folder of gray PNG frames, as one
whole process (decode, bicubic upscale, the four convolutions, encode), to set beside
`ten enhance DIR -o OUT` on the same frames. Not part of the tests.

    pip install onnxruntime onnx pillow numpy safetensors
    python3 scripts/onnx-compare.py IN_DIR OUT_DIR [--weights weights/ten_x2.safetensors]
        [--scale 2] [--threads 2] [--onnx model.onnx]

The graph is written with the `onnx` package: Resize (cubic, a = -0.75, half-pixel: OpenCV's and
ten's bicubic, here without ten's edge border and flat-input correction) then Conv 7x7, 5x5, 3x3,
3x3 with zero padding that keeps the size and ReLU between them. It prints one JSON line: the
frames, the seconds of the whole process and of the network alone, and frames per second.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper
from PIL import Image
from safetensors.numpy import load_file

T0 = time.perf_counter()


def layer(params, i):
    """ten's names (c1..c4) or the ones `ten convert` writes (conv1..conv4)."""
    for name in (f"c{i}", f"conv{i}"):
        if f"{name}.weight" in params:
            return params[f"{name}.weight"], params[f"{name}.bias"]
    sys.exit(f"onnx-compare: no layer {i} (c{i}.weight or conv{i}.weight) in the weights")


def graph(params, scale):
    inits, nodes = [], []
    x = "low"
    inits.append(numpy_helper.from_array(np.array([1, 1, scale, scale], dtype=np.float32), "scales"))
    inits.append(numpy_helper.from_array(np.array([], dtype=np.float32), "roi"))
    nodes.append(helper.make_node("Resize", [x, "roi", "scales"], ["up"], mode="cubic", cubic_coeff_a=-0.75,
                                  coordinate_transformation_mode="half_pixel", exclude_outside=0))
    x = "up"
    for i in range(1, 5):
        w, b = layer(params, i)
        k = w.shape[-1]
        inits += [numpy_helper.from_array(w.astype(np.float32), f"w{i}"), numpy_helper.from_array(b.astype(np.float32), f"b{i}")]
        y = f"y{i}"
        nodes.append(helper.make_node("Conv", [x, f"w{i}", f"b{i}"], [y], kernel_shape=[k, k], pads=[k // 2] * 4))
        if i < 4:
            nodes.append(helper.make_node("Relu", [y], [f"r{i}"]))
            y = f"r{i}"
        x = y
    g = helper.make_graph(nodes, "ten", [helper.make_tensor_value_info("low", TensorProto.FLOAT, [1, 1, None, None])],
                          [helper.make_tensor_value_info(x, TensorProto.FLOAT, [1, 1, None, None])], inits)
    return helper.make_model(g, opset_imports=[helper.make_opsetid("", 17)])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("inputs")
    ap.add_argument("outputs")
    ap.add_argument("--weights", default="weights/ten_x2.safetensors")
    ap.add_argument("--scale", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--onnx", help="also save the graph here")
    a = ap.parse_args()
    model = graph(load_file(a.weights), a.scale)
    onnx.checker.check_model(model)
    if a.onnx:
        onnx.save(model, a.onnx)
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = a.threads
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(model.SerializeToString(), opts, providers=["CPUExecutionProvider"])
    os.makedirs(a.outputs, exist_ok=True)
    files = sorted(f for f in os.listdir(a.inputs) if f.lower().endswith(".png"))
    net = 0.0
    for f in files:
        img = np.asarray(Image.open(os.path.join(a.inputs, f)).convert("L"), dtype=np.float32) / 255.0
        t = time.perf_counter()
        out = sess.run(None, {"low": img[None, None]})[0][0, 0]
        net += time.perf_counter() - t
        q = (np.clip(out, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        Image.fromarray(q).save(os.path.join(a.outputs, f), compress_level=1)
    whole = time.perf_counter() - T0
    print(json.dumps({"engine": f"onnxruntime {ort.__version__} CPU", "threads": a.threads, "frames": len(files),
                      "seconds_whole_process": whole, "seconds_network": net,
                      "frames_per_second": len(files) / whole if whole > 0 else None}))


if __name__ == "__main__":
    main()
