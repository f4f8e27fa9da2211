"""Trains SPANet on a tines trial dataset (trees/collect_spanet.yaml, labelled from the
experimenter's record; see spanet_dataset.py).

    /work/venv-train/bin/python tools/train/train_spanet.py --data .tines/datasets/sim_spanet \
        --width 16 --epochs 8 --threads 2 --out .tines/train/spanet.pth

Each trial tried ONE primitive, so only that primitive's score is trained on it: binary
cross-entropy between sigmoid(logit[action]) and the outcome (acquired 1, else 0), the
other 5 outputs untouched, as a contextual bandit with uniformly logged actions. Adam with a
cosine schedule, batch 32; every trial appears `--aug` times per epoch, each time with a
fresh augmentation (turns, mirrors and small affine moves preserve the label, since the
primitives' roll is relative to the item's axis; `--no-augment` turns it off).
`--seed` fixes the result (single-threaded CPU is bit-reproducible). `--fraction` trains on
a share of the training runs. `--init CKPT` continues from a SPANet checkpoint's weights.
"""
import argparse
import json
import os
import random
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import spanet_dataset as sd  # noqa: E402
import spanet_model as SM  # noqa: E402


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="trial dataset directory (RecordTrial layout)")
    p.add_argument("--out", required=True, help="checkpoint to write (.pth)")
    p.add_argument("--width", type=int, default=16, help="backbone base width (16: about 2.8 MB)")
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--epochs", type=int, default=8)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--weight-decay", type=float, default=1e-4)
    p.add_argument("--aug", type=int, default=1, help="copies of each trial per epoch")
    p.add_argument("--no-augment", action="store_true", help="train on the images as recorded")
    p.add_argument("--fraction", type=float, default=1.0, help="share of the training runs used")
    p.add_argument("--init", help="start from this SPANet checkpoint's weights (same width and hidden) instead of a fresh initialisation")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    p.add_argument("--quiet", action="store_true")
    return p.parse_args(argv)


def masked_bce(logits, action, y):
    import torch

    picked = logits.gather(1, action.view(-1, 1)).squeeze(1)
    return torch.nn.functional.binary_cross_entropy_with_logits(picked, y)


def predict(net, items, batch=64):
    """Success probabilities [len(items), 6]."""
    import torch

    net.eval()
    out = []
    with torch.no_grad():
        for k in range(0, len(items), batch):
            img = torch.from_numpy(np.stack([c[0] for c in items[k : k + batch]]))
            out.append(torch.sigmoid(net(img)).numpy())
    return np.concatenate(out) if out else np.zeros((0, SM.ACTIONS), np.float32)


def held_out_loss(net, items):
    if not items:
        return float("nan")
    p = predict(net, items)
    a = np.array([c[1] for c in items])
    y = np.array([c[2] for c in items], np.float64)
    q = np.clip(p[np.arange(len(a)), a].astype(np.float64), 1e-6, 1 - 1e-6)
    return float(-(y * np.log(q) + (1 - y) * np.log(1 - q)).mean())


def train(args, train_items=None, test_items=None):
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    if train_items is None:
        train_items, _ = sd.load_split(args.data, "train", args.fraction, args.seed)
    if test_items is None:
        test_items, _ = sd.load_split(args.data, "test")
    if not train_items:
        raise SystemExit(f"no labelled training trials in {args.data} (finished runs with an experimenter record)")
    net = SM.SPANet(args.width, args.hidden)
    if getattr(args, "init", None):
        ck = torch.load(args.init, map_location="cpu")
        m = ck.get("meta", {})
        if m.get("model") != "spanet" or (int(m.get("width", -1)), int(m.get("hidden", -1))) != (args.width, args.hidden):
            raise SystemExit(f"--init {args.init} is not a SPANet of width {args.width}, hidden {args.hidden} (its metadata: {m.get('model')}, {m.get('width')}, {m.get('hidden')})")
        net.load_state_dict(ck["state_dict"])
    data = sd.TorchDataset(train_items, copies=max(1, args.aug), augment_images=not args.no_augment, seed=args.seed)
    g = torch.Generator().manual_seed(args.seed)
    loader = torch.utils.data.DataLoader(data, batch_size=args.batch, shuffle=True, generator=g, num_workers=0)
    opt = torch.optim.Adam(net.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, args.epochs * len(loader)))
    if not args.quiet:
        rate = sum(c[2] for c in train_items) / len(train_items)
        print(f"SPANet width {args.width}: {len(train_items)} training trials ({100 * rate:.1f}% acquired) x{data.copies}, {len(test_items)} held out", flush=True)
    for epoch in range(args.epochs):
        data.epoch = epoch
        net.train()
        t0, total, n = time.time(), 0.0, 0
        for img, a, y in loader:
            opt.zero_grad()
            loss = masked_bce(net(img), a, y.float())
            loss.backward()
            opt.step()
            sched.step()
            total += loss.item() * len(y)
            n += len(y)
        if not args.quiet:
            print(f"epoch {epoch + 1:2d}/{args.epochs}: loss {total / n:.4f}, held-out log loss {held_out_loss(net, test_items):.4f} ({time.time() - t0:.0f} s)", flush=True)
    meta = {"model": "spanet", "width": args.width, "hidden": args.hidden, "epochs": args.epochs, "aug": args.aug, "lr": args.lr, "fraction": args.fraction, "seed": args.seed, "train_trials": len(train_items), "data": os.path.abspath(args.data), "primitives": list(sd.PRIMITIVES), "init": os.path.abspath(args.init) if getattr(args, "init", None) else None}
    return net, meta


def save(net, meta, path):
    import torch

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    torch.save({"state_dict": net.state_dict(), "meta": meta}, path)
    with open(path + ".json", "w") as f:
        json.dump(meta, f, indent=1)


def main(argv=None):
    args = parse(argv)
    net, meta = train(args)
    save(net, meta, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
