"""Exports a SPANet checkpoint (train_spanet.py) to the ONNX contract of tines' `Spanet`
node, and checks it against PyTorch.

    /work/venv-train/bin/python tools/train/export_spanet.py .tines/train/spanet.pth models/spanet.onnx

Contract: input `image` float32 [N, 3, 144, 144] (RGB planes in [0, 1]); output `scores`
float32 [N, 6], the success probability of each primitive in the order of the metadata
entry `primitives` (vertical_0, vertical_90, tilted_vertical_0, tilted_vertical_90,
tilted_angled_0, tilted_angled_90); N dynamic; one self-contained file. Fails if ONNX
Runtime and PyTorch differ by more than 1e-4 on random inputs of batch 1 and 3.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import spanet_dataset as sd  # noqa: E402
import spanet_model as SM  # noqa: E402

OPSET = 17


def load_checkpoint(path):
    import torch

    ck = torch.load(path, map_location="cpu", weights_only=False)
    if ck.get("meta", {}).get("model") != "spanet":
        raise SystemExit(f"{path} is not a SPANet checkpoint (train_spanet.py writes meta.model = spanet)")
    net = SM.build(ck["meta"])
    net.load_state_dict(ck["state_dict"])
    return net.eval(), ck["meta"]


def export(net, out, check=True, tol=1e-4):
    import onnx
    import torch

    w = SM.Scores(net.eval()).eval()
    image = torch.rand(1, 3, SM.SIDE, SM.SIDE)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    kw = dict(input_names=["image"], output_names=["scores"], opset_version=OPSET, dynamic_axes={"image": {0: "N"}, "scores": {0: "N"}}, do_constant_folding=True)
    try:
        torch.onnx.export(w, (image,), out, dynamo=False, **kw)
    except TypeError:  # torch without the dynamo switch
        torch.onnx.export(w, (image,), out, **kw)
    w.eval()
    m = onnx.load(out)
    entry = m.metadata_props.add()
    entry.key, entry.value = "primitives", ",".join(sd.PRIMITIVES)
    onnx.checker.check_model(m)
    onnx.save(m, out, save_as_external_data=False)
    names = ([i.name for i in m.graph.input], [o.name for o in m.graph.output])
    assert names == (["image"], ["scores"]), names
    diff = parity(w, out) if check else None
    if diff is not None and diff > tol:
        raise SystemExit(f"ONNX and PyTorch differ by {diff:.3g} (> {tol})")
    return diff


def parity(torch_model, onnx_path, seed=0):
    import onnxruntime as ort
    import torch

    sess = ort.InferenceSession(onnx_path, providers=["CPUExecutionProvider"])
    g = torch.Generator().manual_seed(seed)
    worst = 0.0
    for n in (1, 3):
        image = torch.rand(n, 3, SM.SIDE, SM.SIDE, generator=g)
        with torch.no_grad():
            ref = torch_model(image).numpy()
        got = sess.run(["scores"], {"image": image.numpy()})[0]
        assert got.shape == (n, SM.ACTIONS), got.shape
        worst = max(worst, float(np.abs(ref - got).max()))
    return worst


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint")
    p.add_argument("out")
    a = p.parse_args(argv)
    net, meta = load_checkpoint(a.checkpoint)
    diff = export(net, a.out)
    print(f"wrote {a.out} ({os.path.getsize(a.out) / 2**20:.1f} MB, SPANet width {meta['width']}); max abs difference from PyTorch: {diff:.3g}")


if __name__ == "__main__":
    main()
