"""split.py: the image encoder and head it cuts out of an exported HapticVisualNet give
the whole model's logits, with the contract Classify checks (`image` -> `features`
[N, F]; `haptic`, `features` -> `logits`), for a float32 and a static int8 model.
Skipped without torch.

    .tines/venv/bin/python -m pytest tools/train/tests/test_split.py -q
"""
import os
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch is not installed: pip install -r tools/train/requirements.txt")
ort = pytest.importorskip("onnxruntime", reason="onnxruntime is not installed")
onnx = pytest.importorskip("onnx", reason="onnx is not installed")

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import export  # noqa: E402
import model as M  # noqa: E402
import split  # noqa: E402


def examples(n=4, seed=0):
    rng = np.random.default_rng(seed)
    return [(rng.random((3, 200, 200), dtype=np.float32), rng.random((1, 26), dtype=np.float32) * 8) for _ in range(n)]


def signature(path):
    m = onnx.load(path)

    def dims(v):
        return [d.dim_value if d.dim_value else d.dim_param for d in v.type.tensor_type.shape.dim]

    return [(i.name, dims(i)) for i in m.graph.input], [(o.name, dims(o)) for o in m.graph.output]


def exported(tmp_path, mode="both", width=8):
    torch.manual_seed(0)
    net = M.HapticVisualNet(mode, width).eval()
    path = str(tmp_path / f"hvn_{mode}.onnx")
    export.export(net, path)
    return path


def test_float_split_has_the_contract_and_the_whole_models_logits(tmp_path):
    whole = exported(tmp_path)
    image, head, f = split.split(whole, str(tmp_path / "out"))
    assert f == 8 * 8
    assert signature(image) == ([("image", ["N", 3, 200, 200])], [("features", ["N", f])])
    ins, outs = signature(head)
    assert sorted(ins) == sorted([("haptic", ["N", 1, 26]), ("features", ["N", f])])
    assert [o[0] for o in outs] == ["logits"]
    assert split.worst_difference(whole, image, head, examples()) <= 1e-5


def test_int8_split_keeps_the_quantised_nodes(tmp_path):
    from onnxruntime.quantization import QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    whole = exported(tmp_path)
    pre = str(tmp_path / "pre.onnx")
    quant_pre_process(whole, pre)
    calib = iter([{"image": i[None], "haptic": h[None]} for i, h in examples(4, seed=1)])

    class Reader:
        def get_next(self):
            return next(calib, None)

    q = str(tmp_path / "hvn_int8.onnx")
    quantize_static(pre, q, Reader(), quant_format=QuantFormat.QOperator, activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8, per_channel=True, op_types_to_quantize=["Conv", "MatMul", "Gemm", "Add", "Relu", "MaxPool", "GlobalAveragePool"])
    image, head, _ = split.split(q)
    assert any(n.op_type.startswith("QLinear") for n in onnx.load(image).graph.node)
    assert split.worst_difference(q, image, head, examples()) <= 1e-5


def test_a_one_input_model_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="Concat"):
        split.split(exported(tmp_path, mode="haptic"))
