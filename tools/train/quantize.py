"""Static int8 quantisation of an exported HapticVisualNet, calibrated on recorded data, and
its accuracy on the held-out split beside the float32 model's.

    .tines/venv/bin/python tools/train/quantize.py models/hapticvisualnet_w64.onnx \
        models/hapticvisualnet_w64_int8.onnx --data .tines/datasets/sim_train

Calibration: up to `--calibration N` (default 200) examples of the dataset's train split,
in record order (the test split is never seen). Weights int8 per output channel,
activations uint8 (the VNNI u8 x s8 kernels of ONNX Runtime's CPU provider), operator
format (QLinearConv / QLinearMatMul) by default or `--format qdq`. The LSTM stays float32
(ONNX Runtime quantises it only dynamically). Then both models run on the whole test split
as Classify runs them; the script prints both accuracies and exits 1 when the int8 model
loses more than `--max-loss` points (default 1.0).
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dataset as ds  # noqa: E402


class Calibration:
    """onnxruntime.quantization's CalibrationDataReader over (image, haptic) examples."""

    def __init__(self, items):
        self.it = iter(items)

    def get_next(self):
        x = next(self.it, None)
        if x is None:
            return None
        return {"image": x[0][None].astype(np.float32), "haptic": x[1][None].astype(np.float32)}


def accuracy(path, items):
    from evaluate import predict_onnx

    p = np.asarray(predict_onnx(path, items, "both"))
    y = np.asarray([x[2] for x in items])
    return 100.0 * float((p == y).mean())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model", help="float32 ONNX model (export.py)")
    ap.add_argument("out", help="int8 ONNX model to write")
    ap.add_argument("--data", required=True, help="dataset root (tines collect)")
    ap.add_argument("--calibration", type=int, default=200)
    ap.add_argument("--format", choices=("qoperator", "qdq"), default="qoperator")
    ap.add_argument("--max-loss", type=float, default=1.0)
    a = ap.parse_args(argv)
    import onnx
    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    train = ds.load_split(a.data, "train")[: a.calibration]
    test = ds.load_split(a.data, "test")
    if not train or not test:
        raise SystemExit(f"{a.data}: need records in both splits (train {len(train)}, test {len(test)})")
    pre = a.out + ".pre.onnx"
    quant_pre_process(a.model, pre)
    quantize_static(
        pre,
        a.out,
        Calibration(train),
        quant_format=QuantFormat.QOperator if a.format == "qoperator" else QuantFormat.QDQ,
        activation_type=QuantType.QUInt8,
        weight_type=QuantType.QInt8,
        per_channel=True,
        calibrate_method=CalibrationMethod.MinMax,
        op_types_to_quantize=["Conv", "MatMul", "Gemm", "Add", "Relu", "MaxPool", "GlobalAveragePool"],
    )
    os.remove(pre)
    m = onnx.load(a.out)
    # Keep the float model's metadata (mode, width, ...) and say what was done.
    src = {p.key: p.value for p in onnx.load(a.model).metadata_props}
    src["quantization"] = f"static int8 ({a.format}), {len(train)} calibration examples of {os.path.basename(os.path.normpath(a.data))}/train"
    del m.metadata_props[:]
    for k, v in src.items():
        m.metadata_props.add(key=k, value=v)
    onnx.save(m, a.out, save_as_external_data=False)
    fp, q = accuracy(a.model, test), accuracy(a.out, test)
    print(f"held-out accuracy on {len(test)} test examples: float32 {fp:.2f}%, int8 {q:.2f}% ({q - fp:+.2f} points)")
    print(f"{a.out}: {os.path.getsize(a.out) / 2**20:.1f} MiB (float32 {os.path.getsize(a.model) / 2**20:.1f} MiB)")
    if fp - q > a.max_loss:
        raise SystemExit(f"int8 loses {fp - q:.2f} points (> {a.max_loss})")


if __name__ == "__main__":
    main()
