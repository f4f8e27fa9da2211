"""Exports a checkpoint from train.py (or convert.py) to the ONNX contract of tines'
Classify node, and checks it against PyTorch.

    .tines/venv/bin/python tools/train/export.py .tines/train/hvn.pth models/hapticvisualnet.onnx

Contract: inputs `image` float32 [N, 3, 200, 200] (BGR planes in [0, 1]) and `haptic`
float32 [N, 1, 26]; output `logits` float32 [N, 2] (class 0 vertical, 1 angled); N
dynamic; one self-contained file (no external data). Every variant keeps both inputs
(haptic-only ignores `image`, vision-only ignores `haptic`; Classify feeds zeros to an
input its `inputs` port leaves out). Prints the max abs difference from PyTorch on random
inputs of batch 1 and 3.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model as M  # noqa: E402

OPSET = 17



def load_checkpoint(path):
    import torch

    ck = torch.load(path, map_location="cpu", weights_only=False)
    net = M.build(ck["meta"])
    net.load_state_dict(ck["state_dict"])
    net.eval()
    return net, ck["meta"]


def export(net, out, check=True, tol=1e-4):
    import onnx
    import torch

    net = net.eval()

    class Wrapped(torch.nn.Module):
        def __init__(self, inner):
            super().__init__()
            self.inner = inner

        def forward(self, image, haptic):
            logits = self.inner(image, haptic)
            # A variant ignores one input; 0 * (first element) keeps it a graph input at
            # no cost, so every exported file has the same two inputs.
            if self.inner.mode == "haptic":
                logits = logits + 0.0 * image[:, :1, 0, 0]
            elif self.inner.mode == "vision":
                logits = logits + 0.0 * haptic[:, 0, :1]
            return logits

    w = Wrapped(net).eval()
    image = torch.rand(1, 3, M.IMAGE_SIZE, M.IMAGE_SIZE)
    haptic = torch.rand(1, 1, M.HAPTIC_LEN) * 5
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    kw = dict(input_names=["image", "haptic"], output_names=["logits"], opset_version=OPSET, dynamic_axes={"image": {0: "N"}, "haptic": {0: "N"}, "logits": {0: "N"}}, do_constant_folding=True)
    try:
        torch.onnx.export(w, (image, haptic), out, dynamo=False, **kw)
    except TypeError:  # torch without the dynamo switch
        torch.onnx.export(w, (image, haptic), out, **kw)
    w.eval()  # the exporter restores the mode it found; make sure parity runs in eval
    m = onnx.load(out)
    onnx.checker.check_model(m)
    onnx.save(m, out, save_as_external_data=False)  # one self-contained file
    names = ([i.name for i in m.graph.input], [o.name for o in m.graph.output])
    assert names == (["image", "haptic"], ["logits"]), names
    diff = parity(w, out) if check else None
    if diff is not None and diff > tol:
        raise SystemExit(f"ONNX and PyTorch differ by {diff:.3g} (> {tol})")
    return diff


def parity(torch_model, onnx_path, seed=0):
    import onnxruntime as ort
    import torch

    torch_model.eval()

    sess = ort.InferenceSession(onnx_path, providers=["CPUExecutionProvider"])
    g = torch.Generator().manual_seed(seed)
    worst = 0.0
    for n in (1, 3):
        image = torch.rand(n, 3, M.IMAGE_SIZE, M.IMAGE_SIZE, generator=g)
        haptic = torch.rand(n, 1, M.HAPTIC_LEN, generator=g) * 10
        with torch.no_grad():
            ref = torch_model(image, haptic).numpy()
        got = sess.run(["logits"], {"image": image.numpy(), "haptic": haptic.numpy()})[0]
        assert got.shape == (n, 2), got.shape
        worst = max(worst, float(np.abs(ref - got).max()))
    return worst


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint")
    p.add_argument("out")
    a = p.parse_args(argv)
    net, meta = load_checkpoint(a.checkpoint)
    diff = export(net, a.out)
    print(f"wrote {a.out} ({os.path.getsize(a.out) / 2**20:.1f} MB, {meta['mode']}, width {meta['width']}); max abs difference from PyTorch: {diff:.3g}")


if __name__ == "__main__":
    main()
