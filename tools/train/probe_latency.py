"""The inference part of probe-to-decision: ONNX Runtime on the CPU, batch 1, for each
model and each (graph optimisation level, intra-op threads) choice, in interleaved rounds
so a loaded machine's noise falls on every variant alike.

    .tines/venv/bin/python tools/train/probe_latency.py models/hapticvisualnet.onnx \
        models/hapticvisualnet_w64.onnx models/hapticvisualnet_w64_int8.onnx

Probe-to-decision is the 26-sample force window at 1 kHz (26 ms, which the image cannot
overlap: the post-contact image is taken when the window is full) plus this inference
plus Classify's preprocessing (about 0.1 ms for the 200x200 image). Prints the median and
p95 per variant and the total against the 26 + 5 ms target.
"""
import argparse
import statistics
import time

import numpy as np
import onnxruntime as ort

LEVELS = {
    "basic": ort.GraphOptimizationLevel.ORT_ENABLE_BASIC,
    "extended": ort.GraphOptimizationLevel.ORT_ENABLE_EXTENDED,
    "all": ort.GraphOptimizationLevel.ORT_ENABLE_ALL,
}
WINDOW_MS = 26.0


def session(path, level, threads):
    o = ort.SessionOptions()
    o.graph_optimization_level = LEVELS[level]
    o.intra_op_num_threads = threads
    o.inter_op_num_threads = 1
    # As the learned plugin builds its sessions: no spinning between runs.
    o.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(path, o, providers=["CPUExecutionProvider"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="+")
    ap.add_argument("--rounds", type=int, default=60)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--levels", default="basic,extended,all")
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    feed = {
        "image": rng.random((1, 3, 200, 200), dtype=np.float32),
        "haptic": (rng.random((1, 1, 26), dtype=np.float32) * 5),
    }
    variants = []
    for m in a.models:
        for lv in a.levels.split(","):
            for th in map(int, a.threads.split(",")):
                s = session(m, lv, th)
                for _ in range(5):
                    s.run(["logits"], feed)
                variants.append(((m, lv, th), s, []))
    for _ in range(a.rounds):
        for _, s, t in variants:
            t0 = time.perf_counter()
            s.run(["logits"], feed)
            t.append((time.perf_counter() - t0) * 1e3)
    print(f"onnxruntime {ort.__version__}, batch 1, {a.rounds} interleaved rounds")
    print("| model | graph optimisation | threads | median ms | p95 ms | probe-to-decision (26 ms + median) |")
    print("|---|---|---|---|---|---|")
    for (m, lv, th), _, t in variants:
        t.sort()
        med = statistics.median(t)
        p95 = t[int(0.95 * (len(t) - 1))]
        ok = "met" if med <= 5.0 else f"missed by {med - 5.0:.1f} ms"
        print(f"| {m} | {lv} | {th} | {med:.2f} | {p95:.2f} | {WINDOW_MS + med:.1f} ms ({ok}) |")


if __name__ == "__main__":
    main()
