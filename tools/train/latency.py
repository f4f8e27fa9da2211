"""Inference latency of an exported model, batch 1 on CPU: ONNX Runtime (the library the
tines `learned` plugin loads) beside PyTorch eager on the same checkpoint, in one run.

    .tines/venv/bin/python tools/train/latency.py .tines/train/hvn.pth models/hapticvisualnet.onnx

Both run single-threaded, as the Classify node does by default (`threads: 1`). Prints the
median and p95 of each and their ratio.
"""

import argparse
import statistics
import time

import numpy as np
import onnxruntime as ort
import torch

from export import load_checkpoint


def timed(fn, runs):
    for _ in range(10):
        fn()
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t) * 1e3)
    out.sort()
    return statistics.median(out), out[int(0.95 * (len(out) - 1))]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("onnx")
    ap.add_argument("--runs", type=int, default=200)
    a = ap.parse_args()
    torch.set_num_threads(1)
    net, meta = load_checkpoint(a.checkpoint)
    net.eval()
    rng = np.random.default_rng(0)
    image = rng.random((1, 3, 200, 200), dtype=np.float32)
    haptic = rng.random((1, 1, 26), dtype=np.float32) * 5
    ti, th = torch.from_numpy(image), torch.from_numpy(haptic)
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(a.onnx, opts, providers=["CPUExecutionProvider"])
    with torch.inference_mode():
        t_med, t_p95 = timed(lambda: net(ti, th), a.runs)
    o_med, o_p95 = timed(lambda: sess.run(["logits"], {"image": image, "haptic": haptic}), a.runs)
    print(f"{a.onnx} ({meta['mode']}, width {meta['width']}), batch 1, 1 thread, {a.runs} runs")
    print(f"  PyTorch eager : median {t_med:.2f} ms, p95 {t_p95:.2f} ms (torch {torch.__version__})")
    print(f"  ONNX Runtime  : median {o_med:.2f} ms, p95 {o_p95:.2f} ms (onnxruntime {ort.__version__})")
    print(f"  ratio eager / ONNX Runtime: {t_med / o_med:.2f}x")


if __name__ == "__main__":
    main()
