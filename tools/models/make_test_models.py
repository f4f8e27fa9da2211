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

The perception contracts (`DetectOnnx`, `SkeweringPoseOnnx`, `ServoNet`; see
plugins/learned/src/{detect,pose,servo}.rs):

    DetectOnnx         in  image    float32 [N, 3, H, W]  RGB in [0, 1] (H, W dynamic or fixed)
                       out boxes    float32 [K, 4]        u_min, v_min, u_max, v_max (input px)
                       out scores   float32 [K]
    SkeweringPoseOnnx  in  image    float32 [N, 3, S, S]  crop around the item's box, S fixed
                       out heatmap  float32 [N, 1, A, B]  argmax = skewering point
                       out angle    float32 [N, 1]        major axis, rad from u towards v
    ServoNet           in  image    float32 [N, 3, 200, 200]  wrist crop, as Probe's
                       out heatmaps float32 [N, 2, 200, 200]  0: tine midpoint, 1: food

- detector_tiny.onnx: input fixed at [1, 3, 480, 640] (the sim's overhead frame). Food =
  pixels with saturation above 0.3 and value above 0.15 inside a disc of radius 165 px
  around the image centre (the plate; the brown table is saturated too). Proposes three
  boxes: the bounding box of all food pixels (score 0.9, 0 when there are none), the same
  box shifted by 2 px (score 0.8: non-maximum suppression must drop it) and a fixed
  [0, 0, 10, 10] (score 0.05: the score threshold must drop it). One item → its box.
- skewering_pose_tiny.onnx: S = 64; heatmap [N, 1, 31, 31] peaking at cell (15, 15), which
  maps to the crop's centre (the box centre); angle 0.5 rad. The image only feeds a zero.
- servonet_tiny.onnx: channel 0 a Gaussian (sigma 8 px) at crop pixel (u 100, v 90), where
  the sim's wrist camera sees the nominal tine midpoint (it ignores the fork's drift in
  its mount); channel 1 the saturation (value above 0.15) averaged over 15x15 px and
  weighted by a broad Gaussian (sigma 60 px) around that tine pixel: the nearest saturated
  (food-coloured) blob.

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


I64 = TensorProto.INT64


def i64(name, values):
    return numpy_helper.from_array(np.asarray(values, dtype=np.int64), name)


def saturation(image, out, prefix):
    """[N, 3, H, W] → ([N, 1, H, W] float saturation, [N, 1, H, W] bool value > 0.15)."""
    mx, mn = prefix + "max", prefix + "min"
    return [
        helper.make_node("ReduceMax", [image], [mx], axes=[1], keepdims=1),
        helper.make_node("ReduceMin", [image], [mn], axes=[1], keepdims=1),
        helper.make_node("Sub", [mx, mn], [prefix + "range"]),
        helper.make_node("Add", [mx, "eps"], [prefix + "den"]),
        helper.make_node("Div", [prefix + "range", prefix + "den"], [out]),
        helper.make_node("Greater", [mx, "v_min"], [out + "_lit"]),
    ]


def detector_tiny():
    h, w = 480, 640
    u = np.arange(w, dtype=np.float32)
    v = np.arange(h, dtype=np.float32)
    du2 = ((u + 0.5 - w / 2) ** 2).reshape(1, 1, 1, w)
    dv2 = ((v + 0.5 - h / 2) ** 2).reshape(1, 1, h, 1)
    nodes = saturation("image", "sat", "px_") + [
        helper.make_node("Greater", ["sat", "s_min"], ["saturated"]),
        helper.make_node("Add", ["du2", "dv2"], ["r2"]),
        helper.make_node("Less", ["r2", "plate_r2"], ["on_plate"]),
        helper.make_node("And", ["saturated", "sat_lit"], ["m0"]),
        helper.make_node("And", ["m0", "on_plate"], ["food"]),
        helper.make_node("Where", ["food", "u_idx", "big"], ["u_lo"]),
        helper.make_node("Where", ["food", "v_idx", "big"], ["v_lo"]),
        helper.make_node("Where", ["food", "u_idx1", "neg_big"], ["u_hi"]),
        helper.make_node("Where", ["food", "v_idx1", "neg_big"], ["v_hi"]),
        helper.make_node("ReduceMin", ["u_lo"], ["umin"], keepdims=0),
        helper.make_node("ReduceMin", ["v_lo"], ["vmin"], keepdims=0),
        helper.make_node("ReduceMax", ["u_hi"], ["umax"], keepdims=0),
        helper.make_node("ReduceMax", ["v_hi"], ["vmax"], keepdims=0),
    ]
    for n in ["umin", "vmin", "umax", "vmax"]:
        nodes.append(helper.make_node("Reshape", [n, "shape1"], [n + "_1"]))
    nodes += [
        helper.make_node("Concat", ["umin_1", "vmin_1", "umax_1", "vmax_1"], ["box_flat"], axis=0),
        helper.make_node("Reshape", ["box_flat", "shape14"], ["box0"]),
        helper.make_node("Add", ["box0", "shift"], ["box1"]),
        helper.make_node("Concat", ["box0", "box1", "box_junk"], ["boxes"], axis=0),
        helper.make_node("Cast", ["food"], ["food_f"], to=F32),
        helper.make_node("ReduceMax", ["food_f"], ["any"], keepdims=0),
        helper.make_node("Mul", ["any", "score0"], ["s0"]),
        helper.make_node("Mul", ["any", "score1"], ["s1"]),
        helper.make_node("Reshape", ["s0", "shape1"], ["s0_1"]),
        helper.make_node("Reshape", ["s1", "shape1"], ["s1_1"]),
        helper.make_node("Concat", ["s0_1", "s1_1", "score_junk"], ["scores"], axis=0),
    ]
    inits = [
        const("eps", 1e-6), const("v_min", 0.15), const("s_min", 0.3),
        const("du2", du2), const("dv2", dv2), const("plate_r2", 165.0 ** 2),
        const("u_idx", u.reshape(1, 1, 1, w)), const("v_idx", v.reshape(1, 1, h, 1)),
        const("u_idx1", (u + 1).reshape(1, 1, 1, w)), const("v_idx1", (v + 1).reshape(1, 1, h, 1)),
        const("big", 1e6), const("neg_big", -1e6),
        i64("shape1", [1]), i64("shape14", [1, 4]),
        const("shift", [[2.0, 2.0, 2.0, 2.0]]), const("box_junk", [[0.0, 0.0, 10.0, 10.0]]),
        const("score0", 0.9), const("score1", 0.8), const("score_junk", [0.05]),
    ]
    return model(
        "detector_tiny", nodes,
        [helper.make_tensor_value_info("image", F32, [1, 3, h, w])],
        [helper.make_tensor_value_info("boxes", F32, ["K", 4]), helper.make_tensor_value_info("scores", F32, ["K"])],
        inits,
        "Test detector: bounding box of the saturated pixels on the plate, plus a duplicate and a junk box.",
    )


def zero_of_image(out):
    """[N, 3, ...] image → [N, 1, 1, 1] zeros, so outputs carry the batch axis."""
    return [
        helper.make_node("ReduceMean", ["image"], [out + "_mean"], axes=[1, 2, 3], keepdims=1),
        helper.make_node("Mul", [out + "_mean", "zero"], [out]),
    ]


def gaussian(n_rows, n_cols, row, col, sigma):
    v = np.arange(n_rows, dtype=np.float64).reshape(-1, 1)
    u = np.arange(n_cols, dtype=np.float64).reshape(1, -1)
    return np.exp(-((u - col) ** 2 + (v - row) ** 2) / (2 * sigma ** 2))


def skewering_pose_tiny():
    side, cells = 64, 31
    g = gaussian(cells, cells, 15, 15, 4.0).reshape(1, 1, cells, cells)
    nodes = zero_of_image("z") + [
        helper.make_node("Add", ["z", "peak"], ["heatmap"]),
        helper.make_node("Flatten", ["z"], ["z2"], axis=1),
        helper.make_node("Add", ["z2", "angle_value"], ["angle"]),
    ]
    return model(
        "skewering_pose_tiny", nodes,
        [helper.make_tensor_value_info("image", F32, ["N", 3, side, side])],
        [helper.make_tensor_value_info("heatmap", F32, ["N", 1, cells, cells]), helper.make_tensor_value_info("angle", F32, ["N", 1])],
        [const("zero", 0.0), const("peak", g), const("angle_value", [[0.5]])],
        "Test SkeweringPoseNet: heatmap peaking at the crop centre, axis angle 0.5 rad.",
    )


def servonet_tiny():
    side = 200
    tine = (90, 100)  # (row v, column u) in the 200x200 crop
    u = np.arange(side, dtype=np.float64)
    du2 = ((u - tine[1]) ** 2).reshape(1, 1, 1, side)
    dv2 = ((u - tine[0]) ** 2).reshape(1, 1, side, 1)
    nodes = zero_of_image("z") + [
        helper.make_node("Add", ["du2", "dv2"], ["d2"]),
        helper.make_node("Mul", ["d2", "tine_k"], ["tine_e"]),
        helper.make_node("Exp", ["tine_e"], ["tine_g"]),
        helper.make_node("Add", ["z", "tine_g"], ["tine"]),
    ] + saturation("image", "sat", "px_") + [
        helper.make_node("Cast", ["sat_lit"], ["lit"], to=F32),
        helper.make_node("Mul", ["sat", "lit"], ["food_sat"]),
        helper.make_node("AveragePool", ["food_sat"], ["food_avg"], kernel_shape=[15, 15], pads=[7, 7, 7, 7]),
        helper.make_node("Mul", ["d2", "prior_k"], ["prior_e"]),
        helper.make_node("Exp", ["prior_e"], ["prior"]),
        helper.make_node("Mul", ["food_avg", "prior"], ["food"]),
        helper.make_node("Concat", ["tine", "food"], ["heatmaps"], axis=1),
    ]
    return model(
        "servonet_tiny", nodes,
        [helper.make_tensor_value_info("image", F32, ["N", 3, side, side])],
        [helper.make_tensor_value_info("heatmaps", F32, ["N", 2, side, side])],
        [const("zero", 0.0), const("eps", 1e-6), const("v_min", 0.15), const("du2", du2), const("dv2", dv2),
         const("tine_k", -1.0 / (2 * 8.0 ** 2)), const("prior_k", -1.0 / (2 * 60.0 ** 2))],
        "Test ServoNet: fixed tine-midpoint heatmap; food = pooled saturation near the tines.",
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
        os.path.join(out, "detector_tiny.onnx"): detector_tiny,
        os.path.join(out, "skewering_pose_tiny.onnx"): skewering_pose_tiny,
        os.path.join(out, "servonet_tiny.onnx"): servonet_tiny,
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
