#!/usr/bin/env python3
"""Writes the tiny SPANet models the `learned` plugin's tests use (models/test/spanet_*.onnx),
deterministically, with the `onnx` helper API only (no PyTorch). From the repository root:

    /work/venv-train/bin/python tools/train/make_spanet_test_models.py [--check]

The `Spanet` contract: input `image` float32 [N, 3, 144, 144] (RGB in [0, 1]); output
`scores` float32 [N, 6], success probabilities in the order of the metadata entry
`primitives` (vertical_0, vertical_90, tilted_vertical_0, tilted_vertical_90,
tilted_angled_0, tilted_angled_90).

- spanet_tiny.onnx: m = per-channel means [N, 3]; scores = sigmoid(4 * (m @ W) - 1) with W
  rows R -> tilted_angled_90, G -> tilted_vertical_0, B -> vertical_90: a red crop chooses
  tilted_angled_90, a green one tilted_vertical_0, a blue one vertical_90; black gives
  sigmoid(-1) everywhere (the first, vertical_0, wins the tie).
- spanet_wrong_order.onnx: spanet_tiny with its metadata listing the primitives in another
  order: the node must refuse it.
- spanet_logits.onnx: spanet_tiny without the sigmoid (values outside [0, 1]): refused at
  load, since the warm-up scores are not probabilities.
- spanet_five_scores.onnx: `scores` [N, 5]: refused by the contract.
"""
import argparse
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PRIMITIVES = ("vertical_0", "vertical_90", "tilted_vertical_0", "tilted_vertical_90", "tilted_angled_0", "tilted_angled_90")
F32 = TensorProto.FLOAT


def tiny(name, order=PRIMITIVES, sigmoid=True, actions=6):
    w = np.zeros((3, actions), np.float32)
    w[0, actions - 1] = w[1, 2] = w[2, 1] = 1.0
    nodes = [
        helper.make_node("ReduceMean", ["image", "axes"], ["m"], keepdims=0),  # [N, 3]
        helper.make_node("MatMul", ["m", "W"], ["z"]),
        helper.make_node("Mul", ["z", "four"], ["z4"]),
        helper.make_node("Sub", ["z4", "one"], ["logits" if sigmoid else "scores"]),
    ]
    if sigmoid:
        nodes.append(helper.make_node("Sigmoid", ["logits"], ["scores"]))
    init = [
        numpy_helper.from_array(np.array([2, 3], np.int64), "axes"),
        numpy_helper.from_array(w, "W"),
        numpy_helper.from_array(np.array(4.0, np.float32), "four"),
        numpy_helper.from_array(np.array(1.0, np.float32), "one"),
    ]
    g = helper.make_graph(
        nodes, name,
        [helper.make_tensor_value_info("image", F32, ["N", 3, 144, 144])],
        [helper.make_tensor_value_info("scores", F32, ["N", actions])],
        initializer=init,
    )
    m = helper.make_model(g, producer_name="tines/tools/train/make_spanet_test_models.py", producer_version="1", opset_imports=[helper.make_opsetid("", 18)])
    m.ir_version = 8
    helper.set_model_props(m, {"primitives": ",".join(order)})
    onnx.checker.check_model(m, full_check=True)
    return m


def models():
    return {
        "spanet_tiny.onnx": tiny("spanet_tiny"),
        "spanet_wrong_order.onnx": tiny("spanet_wrong_order", order=PRIMITIVES[::-1]),
        "spanet_logits.onnx": tiny("spanet_logits", sigmoid=False),
        "spanet_five_scores.onnx": tiny("spanet_five_scores", order=PRIMITIVES[:5], actions=5),
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--check", action="store_true", help="fail if a file in models/test differs")
    a = p.parse_args(argv)
    out = os.path.join(ROOT, "models", "test")
    os.makedirs(out, exist_ok=True)
    bad = []
    for name, m in models().items():
        data = m.SerializeToString()
        path = os.path.join(out, name)
        if a.check:
            if not os.path.exists(path) or open(path, "rb").read() != data:
                bad.append(name)
            continue
        with open(path, "wb") as f:
            f.write(data)
        print(f"wrote {path} ({len(data)} bytes)")
    if bad:
        sys.exit(f"differ from the generator: {', '.join(bad)}")


if __name__ == "__main__":
    main()
