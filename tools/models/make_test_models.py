#!/usr/bin/env python3
"""Writes the small ONNX models the `learned` plugin's tests use, deterministically.

Built with the `onnx` package's helper API only (no PyTorch), with fixed weights, so the
files are reproduced byte-for-byte on every run. Set up the interpreter with
`tools/setup-onnxruntime --with-python`, then from the repository root:

    .tines/venv/bin/python tools/models/make_test_models.py            # models/test/*.onnx
    .tines/venv/bin/python tools/models/make_test_models.py --full      # + the benchmark model
    .tines/venv/bin/python tools/models/make_test_models.py --check     # fail if a file differs

The HapticVisualNet contract (what the `Classify` node checks when a tree loads):

    input  image   float32 [N, 3, 200, 200]  CHW, values in [0, 1]
    input  haptic  float32 [N, 1, 26]        one time step of 26 force magnitudes (N)
    output logits  float32 [N, 2]            class 0 = vertical skewer, 1 = angled skewer

Models written to models/test/:

- hapticvis_tiny.onnx: f = mean force (N), m = mean image intensity in [0, 1];
    logit_vertical = (f - 3) + 0.5 * (0.5 - m)
    logit_angled   = (3 - f) - 0.5 * (0.5 - m)
  so a probe force above about 3 N says "vertical" and a softer one "angled", as the
  haptic-only model in the paper learned; a darker image leans slightly to vertical.
- haptic_only_tiny.onnx: only the `haptic` input; logits = [f - 3, 3 - f].
- vision_only_tiny.onnx: only the `image` input; logits = [0.5 - m, m - 0.5] (dark → vertical).
- bad_shapes.onnx: WRONG on purpose: `haptic` is [N, 26] (no time axis) and `logits` is
  [N, 3]; the node must refuse it at load time.

With --full, also .tines/models/hapticvisualnet_full.onnx (not committed, about 50 MB):
the public code's architecture with random weights, for the latency benchmark only:
ResNet-18 trunk (BatchNorm folded into the convolutions) on the image → 512,
LSTM(26 → 256, 3 layers) on the haptic step → Linear 128, concat 640 → Linear 2.
"""

import argparse
import io
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
OPSET = 17
IR_VERSION = 8  # old enough for any recent ONNX Runtime

F32 = TensorProto.FLOAT


def image_input():
    return helper.make_tensor_value_info("image", F32, ["N", 3, 200, 200])


def haptic_input(shape=("N", 1, 26)):
    return helper.make_tensor_value_info("haptic", F32, list(shape))


def logits_output(classes=2):
    return helper.make_tensor_value_info("logits", F32, ["N", classes])


def const(name, array):
    return numpy_helper.from_array(np.asarray(array, dtype=np.float32), name)


def model(name, nodes, inputs, outputs, initializers, doc):
    graph = helper.make_graph(nodes, name, inputs, outputs, initializer=initializers, doc_string=doc)
    m = helper.make_model(
        graph,
        producer_name="tines/tools/models/make_test_models.py",
        producer_version="1",
        opset_imports=[helper.make_opsetid("", OPSET)],
        doc_string=doc,
    )
    m.ir_version = IR_VERSION
    onnx.checker.check_model(m, full_check=True)
    return m


def mean_of(input_name, out):
    """[N, ...] → [N, 1]: the mean of everything but the batch axis."""
    return [
        helper.make_node("Flatten", [input_name], [out + "_flat"], axis=1),
        helper.make_node("ReduceMean", [out + "_flat"], [out], axes=[1], keepdims=1),
    ]


def hapticvis_tiny():
    nodes = mean_of("image", "m") + mean_of("haptic", "f")
    nodes.append(helper.make_node("Concat", ["f", "m"], ["fm"], axis=1))  # [N, 2] = (f, m)
    nodes.append(helper.make_node("Gemm", ["fm", "W", "b"], ["logits"]))
    # logits = fm @ W + b
    w = [[1.0, -1.0], [-0.5, 0.5]]
    b = [-3.0 + 0.25, 3.0 - 0.25]
    return model(
        "hapticvis_tiny", nodes, [image_input(), haptic_input()], [logits_output()],
        [const("W", w), const("b", b)],
        "Test model: mean force and mean intensity through one Gemm; high force -> vertical.",
    )


def haptic_only_tiny():
    nodes = mean_of("haptic", "f")
    nodes.append(helper.make_node("Gemm", ["f", "W", "b"], ["logits"]))
    return model(
        "haptic_only_tiny", nodes, [haptic_input()], [logits_output()],
        [const("W", [[1.0, -1.0]]), const("b", [-3.0, 3.0])],
        "Test model: mean force through one Gemm; high force -> vertical. No image input.",
    )


def vision_only_tiny():
    nodes = mean_of("image", "m")
    nodes.append(helper.make_node("Gemm", ["m", "W", "b"], ["logits"]))
    return model(
        "vision_only_tiny", nodes, [image_input()], [logits_output()],
        [const("W", [[-1.0, 1.0]]), const("b", [0.5, -0.5])],
        "Test model: mean intensity through one Gemm; dark -> vertical. No haptic input.",
    )


def bad_shapes():
    nodes = mean_of("image", "m") + [
        helper.make_node("ReduceMean", ["haptic"], ["f"], axes=[1], keepdims=1),
        helper.make_node("Concat", ["f", "m"], ["fm"], axis=1),
        helper.make_node("Gemm", ["fm", "W", "b"], ["logits"]),
    ]
    return model(
        "bad_shapes", nodes, [image_input(), haptic_input(("N", 26))], [logits_output(3)],
        [const("W", np.ones((2, 3))), const("b", np.zeros(3))],
        "Test model that breaks the contract: haptic [N,26] and logits [N,3].",
    )


def hapticvisualnet_full():
    """HapticVisualNet's shapes with random weights (seeded), for benchmarks."""
    rng = np.random.default_rng(2022)
    nodes, inits = [], []
    counter = [0]

    def fresh(prefix):
        counter[0] += 1
        return f"{prefix}{counter[0]}"

    def conv(x, cin, cout, k, stride, relu=True):
        w, b, y = fresh("w"), fresh("b"), fresh("conv")
        std = np.sqrt(2.0 / (cin * k * k))
        inits.append(const(w, rng.normal(0.0, std, (cout, cin, k, k))))
        inits.append(const(b, np.zeros(cout)))
        pad = k // 2
        nodes.append(helper.make_node("Conv", [x, w, b], [y], kernel_shape=[k, k], strides=[stride, stride], pads=[pad] * 4))
        if relu:
            r = fresh("relu")
            nodes.append(helper.make_node("Relu", [y], [r]))
            return r
        return y

    def block(x, cin, cout, stride):
        y = conv(x, cin, cout, 3, stride)
        y = conv(y, cout, cout, 3, 1, relu=False)
        skip = x if (stride == 1 and cin == cout) else conv(x, cin, cout, 1, stride, relu=False)
        s, r = fresh("add"), fresh("relu")
        nodes.append(helper.make_node("Add", [y, skip], [s]))
        nodes.append(helper.make_node("Relu", [s], [r]))
        return r

    x = conv("image", 3, 64, 7, 2)
    nodes.append(helper.make_node("MaxPool", [x], ["pool0"], kernel_shape=[3, 3], strides=[2, 2], pads=[1, 1, 1, 1]))
    x, c = "pool0", 64
    for cout, stride in [(64, 1), (128, 2), (256, 2), (512, 2)]:
        x = block(x, c, cout, stride)
        x = block(x, cout, cout, 1)
        c = cout
    nodes.append(helper.make_node("GlobalAveragePool", [x], ["gap"]))
    nodes.append(helper.make_node("Flatten", ["gap"], ["vis"], axis=1))  # [N, 512]

    # Haptic branch: [N, 1, 26] (batch first) → time-major [1, N, 26] for ONNX LSTM.
    nodes.append(helper.make_node("Transpose", ["haptic"], ["h0"], perm=[1, 0, 2]))
    h, feat, hidden = "h0", 26, 256
    for layer in range(3):
        w, r, b = f"lstm{layer}_W", f"lstm{layer}_R", f"lstm{layer}_B"
        k = 1.0 / np.sqrt(hidden)
        inits.append(const(w, rng.uniform(-k, k, (1, 4 * hidden, feat))))
        inits.append(const(r, rng.uniform(-k, k, (1, 4 * hidden, hidden))))
        inits.append(const(b, rng.uniform(-k, k, (1, 8 * hidden))))
        y = f"lstm{layer}_Y"
        nodes.append(helper.make_node("LSTM", [h, w, r, b], [y], hidden_size=hidden))  # [1, 1, N, H]
        sq = f"lstm{layer}_out"
        nodes.append(helper.make_node("Squeeze", [y, "axis1"], [sq]))  # [1, N, H]
        h, feat = sq, hidden
    inits.append(numpy_helper.from_array(np.array([1], dtype=np.int64), "axis1"))
    inits.append(numpy_helper.from_array(np.array([0], dtype=np.int64), "axis0"))
    nodes.append(helper.make_node("Squeeze", [h, "axis0"], ["last"]))  # [N, H]: the one (last) step
    inits.append(const("hap_W", rng.normal(0.0, 0.05, (hidden, 128))))
    inits.append(const("hap_b", np.zeros(128)))
    nodes.append(helper.make_node("Gemm", ["last", "hap_W", "hap_b"], ["hap"]))  # [N, 128]
    nodes.append(helper.make_node("Concat", ["vis", "hap"], ["both"], axis=1))  # [N, 640]
    inits.append(const("head_W", rng.normal(0.0, 0.05, (640, 2))))
    inits.append(const("head_b", np.zeros(2)))
    nodes.append(helper.make_node("Gemm", ["both", "head_W", "head_b"], ["logits"]))
    return model(
        "hapticvisualnet_full", nodes, [image_input(), haptic_input()], [logits_output()], inits,
        "HapticVisualNet-shaped (ResNet-18 + 3-layer LSTM), random weights: benchmarks only.",
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="also write .tines/models/hapticvisualnet_full.onnx")
    ap.add_argument("--check", action="store_true", help="write nothing; fail if a committed model differs")
    args = ap.parse_args()
    out = os.path.join(ROOT, "models", "test")
    wanted = {
        os.path.join(out, "hapticvis_tiny.onnx"): hapticvis_tiny,
        os.path.join(out, "haptic_only_tiny.onnx"): haptic_only_tiny,
        os.path.join(out, "vision_only_tiny.onnx"): vision_only_tiny,
        os.path.join(out, "bad_shapes.onnx"): bad_shapes,
    }
    if args.full:
        wanted[os.path.join(ROOT, ".tines", "models", "hapticvisualnet_full.onnx")] = hapticvisualnet_full
    differs = []
    for path, make in wanted.items():
        data = make().SerializeToString(deterministic=True)
        rel = os.path.relpath(path, ROOT)
        if args.check:
            try:
                with open(path, "rb") as f:
                    same = f.read() == data
            except FileNotFoundError:
                same = False
            if not same:
                differs.append(rel)
            continue
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path + ".part", "wb") as f:
            f.write(data)
        os.replace(path + ".part", path)
        print(f"wrote {rel} ({len(data)} bytes)")
    if differs:
        sys.exit("differs from what this script makes: " + ", ".join(differs))


if __name__ == "__main__":
    main()
