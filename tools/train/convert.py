"""Converts a checkpoint of the public HapticVisualNet code (github.com/priyasundaresan/
hapticvisualnet, src/model.py: a state_dict saved with torch.save) to tines' ONNX contract.

    .tines/venv/bin/python tools/train/convert.py checkpoint.pth models/hapticvisualnet.onnx [--mode both]

The public model keys its torchvision ResNet-18 (fc removed) as `resnet.0..8`, its LSTM
as `haptic_net.rnn`, its haptic Linear as `haptic_net.fc` and its head as `linear`; model.py
uses the same names at width 64, so the weights load directly (a `module.` prefix from
DataParallel is stripped). The variant follows from the head's input size (640 both, 512
vision-only, 128 haptic-only) unless --mode says otherwise; the branch a variant does not
use is dropped. The public code's default head has 3 outputs (vertical, angled, fail); the
third ("fail", unused with 2 classes) is dropped so that `logits` is [N, 2]. Images must be
preprocessed as in training: BGR planes in [0, 1] (Classify's default channel_order).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import export as E  # noqa: E402
import model as M  # noqa: E402


def convert_state_dict(sd, mode=None):
    sd = {k[len("module."):] if k.startswith("module.") else k: v for k, v in sd.items()}
    if "state_dict" in sd and isinstance(sd["state_dict"], dict):
        sd = sd["state_dict"]
    if "linear.weight" not in sd:
        raise SystemExit("not a HapticVisualNet state_dict: no `linear.weight`")
    feat = sd["linear.weight"].shape[1]
    mode = mode or {640: "both", 512: "vision", 128: "haptic"}.get(feat)
    if mode is None:
        raise SystemExit(f"head takes {feat} features; expected 640, 512 or 128 (width 64)")
    net = M.HapticVisualNet(mode=mode, width=64)
    want = net.state_dict()
    out = {}
    for k, v in want.items():
        if k not in sd:
            raise SystemExit(f"checkpoint lacks {k}")
        src = sd[k]
        if k.startswith("linear.") and src.shape[0] == 3 and v.shape[0] == 2:
            src = src[:2]  # drop the unused "fail" class
        if tuple(src.shape) != tuple(v.shape):
            raise SystemExit(f"{k}: checkpoint {tuple(src.shape)}, model {tuple(v.shape)}")
        out[k] = src
    net.load_state_dict(out)
    return net.eval()


def main(argv=None):
    import torch

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint")
    p.add_argument("out")
    p.add_argument("--mode", choices=M.MODES, help="override the variant read from the head's size")
    a = p.parse_args(argv)
    sd = torch.load(a.checkpoint, map_location="cpu", weights_only=False)
    if not isinstance(sd, dict):  # a whole pickled module
        sd = sd.state_dict()
    net = convert_state_dict(sd, a.mode)
    diff = E.export(net, a.out)
    print(f"wrote {a.out} ({os.path.getsize(a.out) / 2**20:.1f} MB, {net.mode}); max abs difference from PyTorch: {diff:.3g}")


if __name__ == "__main__":
    main()
