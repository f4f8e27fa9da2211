"""Held-out evaluation of exported models, as tines runs them (ONNX Runtime, the Classify
contract), and the paper's sample-efficiency table.

    # accuracy overall and per class, confusion matrix printed and saved as PNG
    .tines/venv/bin/python tools/train/evaluate.py --data .tines/datasets/sim_train \
        --model models/hapticvisualnet.onnx:both --model models/haptic_only.onnx:haptic \
        --model models/vision_only.onnx:vision --out .tines/train/eval

    # sample-efficiency table: trains at 100/75/50/25/10% of the training split (train.py
    # options after --train-args) and evaluates each on the test split
    .tines/venv/bin/python tools/train/evaluate.py --data ... --efficiency \
        --train-args "--width 16 --epochs 20"

`PATH:INPUTS` feeds the inputs as Classify does for `inputs: both|haptic|vision`: the one
left out is fed zeros.
"""
import argparse
import os
import shlex
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dataset as ds  # noqa: E402

FRACTIONS = (1.0, 0.75, 0.5, 0.25, 0.1)


def predict_onnx(path, items, inputs="both", batch=32):
    import onnxruntime as ort

    sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    preds = []
    for k in range(0, len(items), batch):
        chunk = items[k : k + batch]
        img = np.stack([c[0] for c in chunk]).astype(np.float32)
        hap = np.stack([c[1] for c in chunk]).astype(np.float32)
        if inputs == "haptic":
            img = np.zeros_like(img)
        elif inputs == "vision":
            hap = np.zeros_like(hap)
        preds.append(sess.run(["logits"], {"image": img, "haptic": hap})[0].argmax(1))
    return np.concatenate(preds) if preds else np.zeros(0, int)


def predict_torch(net, items, batch=32):
    import torch

    net.eval()
    out = []
    with torch.no_grad():
        for k in range(0, len(items), batch):
            chunk = items[k : k + batch]
            img = torch.from_numpy(np.stack([c[0] for c in chunk]))
            hap = torch.from_numpy(np.stack([c[1] for c in chunk]))
            out.append(net(img, hap).argmax(1).numpy())
    return np.concatenate(out)


def scores(y, p):
    """(overall, vertical, angled) accuracy and the 2x2 confusion matrix (rows: truth)."""
    y, p = np.asarray(y), np.asarray(p)
    cm = np.zeros((2, 2), int)
    for a, b in zip(y, p):
        cm[a, b] += 1
    per = [cm[c, c] / cm[c].sum() if cm[c].sum() else float("nan") for c in range(2)]
    return float((y == p).mean()) if len(y) else float("nan"), per[0], per[1], cm


def print_confusion(name, cm):
    print(f"{name}: confusion matrix (rows truth, columns predicted)")
    print(f"{'':>10} {'vertical':>9} {'angled':>9}")
    for c, n in enumerate(ds.CLASSES):
        print(f"{n:>10} {cm[c, 0]:>9d} {cm[c, 1]:>9d}")


def save_confusion_png(cm, path, title):
    from PIL import Image, ImageDraw

    cell, pad = 120, 90
    im = Image.new("RGB", (pad + 2 * cell + 20, pad + 2 * cell + 40), "white")
    d = ImageDraw.Draw(im)
    d.text((10, 10), title, fill="black")
    d.text((pad, pad - 30), "predicted: vertical      angled", fill="black")
    for r in range(2):
        d.text((10, pad + r * cell + cell // 2), ds.CLASSES[r], fill="black")
        tot = max(1, cm[r].sum())
        for c in range(2):
            v = cm[r, c] / tot
            shade = int(255 - 200 * v)
            x0, y0 = pad + c * cell, pad + r * cell
            d.rectangle([x0, y0, x0 + cell - 2, y0 + cell - 2], fill=(shade, shade, 255), outline="black")
            d.text((x0 + 30, y0 + cell // 2 - 6), f"{cm[r, c]} ({100 * v:.0f}%)", fill="black")
    d.text((10, pad + 2 * cell + 10), "rows: annotator's label", fill="black")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    im.save(path)


def table(rows):
    lines = ["| training set | overall | vertical | angled |", "|---|---|---|---|"]
    for name, (o, v, a, _) in rows:
        lines.append(f"| {name} | {100 * o:.1f}% | {100 * v:.1f}% | {100 * a:.1f}% |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--model", action="append", default=[], help="PATH.onnx[:both|haptic|vision]")
    p.add_argument("--out", default=".tines/train/eval", help="folder for confusion-matrix PNGs")
    p.add_argument("--efficiency", action="store_true", help="train and evaluate at 100/75/50/25/10%% of the training split")
    p.add_argument("--train-args", default="--width 16", help="train.py options for --efficiency")
    a = p.parse_args(argv)
    items = ds.load_split(a.data, a.split)
    y = [c[2] for c in items]
    print(f"{a.split}: {len(items)} records (vertical {y.count(0)}, angled {y.count(1)})")
    rows = []
    for spec in a.model:
        path, _, inputs = spec.partition(":")
        inputs = inputs or "both"
        s = scores(y, predict_onnx(path, items, inputs))
        name = os.path.basename(path)
        rows.append((f"{name} ({inputs})", s))
        print_confusion(name, s[3])
        png = os.path.join(a.out, os.path.splitext(name)[0] + "_confusion.png")
        save_confusion_png(s[3], png, f"{name}, {a.split} split: {100 * s[0]:.1f}% correct")
        print(f"saved {png}")
    if rows:
        print(table(rows))
    if a.efficiency:
        import train as T

        eff = []
        for f in FRACTIONS:
            args = T.parse(["--data", a.data, "--out", os.devnull, "--fraction", str(f), "--quiet"] + shlex.split(a.train_args))
            net, meta = T.train(args, test_items=items)
            s = scores(y, predict_torch(net, items))
            print(f"{int(f * 100)}% ({meta['train_records']} records): {100 * s[0]:.1f}%", flush=True)
            eff.append((f"{int(f * 100)}%", s))
        print(table(eff))


if __name__ == "__main__":
    main()
