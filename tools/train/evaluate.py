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

Per food: where the dataset's manifest names the food of each record (the annotator's, at
data-creation time; datasets recorded before that have none and skip this table), held-out
accuracy per food and per model with 95% Wilson intervals, `--thin FOOD:MM` splitting a
food by the annotated item height (default banana:5, the paper's thin slices), and a paired
comparison of the first model against each other one on the same records (records only one
of the two gets right, exact two-sided sign test).
"""
import argparse
import math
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


def wilson(k, n, z=1.96):
    """95% Wilson score interval of k successes in n."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (c - h, c + h)


def cell(k, n):
    lo, hi = wilson(k, n)
    return f"{100 * k / n:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}] {k}/{n}" if n else "-"


def group_of(meta, thin):
    """The per-food row of a record: its food, split by height for foods in `thin`; None
    when the record names no food."""
    food = meta.get("food")
    if food is None:
        return None
    h = meta.get("item_height_mm")
    if food in thin and h is not None:
        return f"{food} {'<' if h < thin[food] else '>='} {thin[food]:g} mm"
    return food


def sign_test(a, b):
    """Exact two-sided sign test of a vs b discordant pairs."""
    n = a + b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(a, b) + 1)) / 2**n
    return min(1.0, 2 * tail)


def per_food(items, names, preds, thin):
    """Markdown: held-out accuracy per food (rows: annotated label, then food) per model."""
    groups = {}
    for k, it in enumerate(items):
        g = group_of(it[3], thin)
        if g is not None:
            groups.setdefault((it[2], g), []).append(k)
    if not groups:
        return None
    head = "| food | label | n | " + " | ".join(names) + " |"
    lines = [head, "|" + "---|" * (3 + len(names))]
    y = np.asarray([it[2] for it in items])
    for (c, g), ks in sorted(groups.items()):
        row = [g, ds.CLASSES[c], str(len(ks))]
        row += [cell(int((p[ks] == y[ks]).sum()), len(ks)) for p in preds]
        lines.append("| " + " | ".join(row) + " |")
    row = ["all", "", str(len(y))] + [cell(int((p == y).sum()), len(y)) for p in preds]
    lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def paired(items, names, preds):
    """Lines comparing the first model with each other on the same records."""
    y = np.asarray([it[2] for it in items])
    out = []
    first = preds[0] == y
    for name, p in zip(names[1:], preds[1:]):
        other = p == y
        a, b = int((first & ~other).sum()), int((~first & other).sum())
        out.append(f"{names[0]} vs {name}: right only by {names[0]} {a}, only by {name} {b} (exact sign test p = {sign_test(a, b):.3g})")
    return out


INPUT_NAMES = {"both": "full", "haptic": "haptic-only", "vision": "vision-only"}


def table(rows):
    lines = ["| training set | overall | vertical | angled |", "|---|---|---|---|"]
    for name, (o, v, a, _) in rows:
        lines.append(f"| {name} | {100 * o:.1f}% | {100 * v:.1f}% | {100 * a:.1f}% |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test", help="test, or train,test for a dataset recorded on other seeds than the training set")
    p.add_argument("--model", action="append", default=[], help="PATH.onnx[:both|haptic|vision]")
    p.add_argument("--out", default=".tines/train/eval", help="folder for confusion-matrix PNGs")
    p.add_argument("--efficiency", action="store_true", help="train and evaluate at 100/75/50/25/10%% of the training split")
    p.add_argument("--train-args", default="--width 16", help="train.py options for --efficiency")
    p.add_argument("--thin", action="append", default=None, help="FOOD:MM splits FOOD's per-food row by annotated item height (default banana:5)")
    a = p.parse_args(argv)
    thin = {}
    for spec in a.thin if a.thin is not None else ["banana:5"]:
        food, _, mm = spec.partition(":")
        try:
            thin[food] = float(mm)
        except ValueError:
            p.error(f"--thin {spec}: expected FOOD:MM, e.g. banana:5")
    # "train,test": a dataset recorded on seeds no model trained on is held out whole.
    items = [it for sp in a.split.split(",") for it in ds.load_split(a.data, sp, with_meta=True)]
    y = [c[2] for c in items]
    print(f"{a.split}: {len(items)} records (vertical {y.count(0)}, angled {y.count(1)})")
    rows, names, preds = [], [], []
    for spec in a.model:
        path, _, inputs = spec.partition(":")
        inputs = inputs or "both"
        pred = predict_onnx(path, items, inputs)
        name = INPUT_NAMES.get(inputs, inputs)
        names.append(name if name not in names else os.path.basename(path))
        preds.append(pred)
        s = scores(y, pred)
        name = os.path.basename(path)
        rows.append((f"{name} ({inputs})", s))
        print_confusion(name, s[3])
        png = os.path.join(a.out, os.path.splitext(name)[0] + "_confusion.png")
        save_confusion_png(s[3], png, f"{name}, {a.split} split: {100 * s[0]:.1f}% correct")
        print(f"saved {png}")
    if rows:
        print(table(rows))
        foods = per_food(items, names, preds, thin)
        if foods is None:
            print("per food: the dataset names no food (recorded before the annotator named foods)")
        else:
            print(f"per food ({a.split} split, 95% Wilson intervals):")
            print(foods)
        for line in paired(items, names, preds):
            print(line)
    if a.efficiency:
        import train as T

        eff = []
        for f in FRACTIONS:
            args = T.parse(["--data", a.data, "--out", os.devnull, "--fraction", str(f), "--quiet"] + shlex.split(a.train_args))
            net, meta = T.train(args, test_items=[it[:3] for it in items])
            s = scores(y, predict_torch(net, items))
            print(f"{int(f * 100)}% ({meta['train_records']} records): {100 * s[0]:.1f}%", flush=True)
            eff.append((f"{int(f * 100)}%", s))
        print(table(eff))


if __name__ == "__main__":
    main()
