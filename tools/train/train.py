"""Trains HapticVisualNet (or a variant) on a tines dataset.

    .tines/venv/bin/python tools/train/train.py --data .tines/datasets/sim_train \
        --mode both --width 16 --out .tines/train/hvn.pth

Defaults are the public code's: Adam lr 1e-4, weight decay 1e-4, batch 8, 20 epochs,
cross-entropy, each training record augmented 8x (image affine + colour, haptic temporal
scaling and shifting; the original is kept as one of the 8). `--seed` fixes the result
(data order, augmentation, initialisation; single-threaded CPU is bit-reproducible,
`--threads` > 1 may differ in the last bits). `--fraction` trains on a class-stratified
share of the training split (the paper's sample-efficiency table).

Writes the state_dict and its metadata (mode, width, ...) to --out; export.py makes the
ONNX file tines loads.
"""
import argparse
import json
import os
import random
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dataset as ds  # noqa: E402
import model as M  # noqa: E402


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="dataset directory (RecordSample layout)")
    p.add_argument("--out", required=True, help="checkpoint to write (.pth)")
    p.add_argument("--mode", default="both", choices=M.MODES, help="both | haptic (haptic-only) | vision (vision-only)")
    p.add_argument("--width", type=int, default=64, help="backbone base width: 64 = ResNet-18 (~50 MB); 16 or 32 for <= 25 MB and CPU training")
    p.add_argument("--epochs", type=int, default=20)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--weight-decay", type=float, default=1e-4)
    p.add_argument("--aug", type=int, default=8, help="copies per record per epoch (1 = no augmentation)")
    p.add_argument("--fraction", type=float, default=1.0, help="share of the training split used")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--quiet", action="store_true")
    return p.parse_args(argv)


def seed_all(seed):
    import torch

    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def accuracy(net, items, device, batch=32):
    import torch

    net.eval()
    correct = 0
    with torch.no_grad():
        for k in range(0, len(items), batch):
            chunk = items[k : k + batch]
            img = torch.from_numpy(np.stack([c[0] for c in chunk])).to(device)
            hap = torch.from_numpy(np.stack([c[1] for c in chunk])).to(device)
            y = torch.tensor([c[2] for c in chunk], device=device)
            correct += (net(img, hap).argmax(1) == y).sum().item()
    return correct / max(1, len(items))


def train(args, train_items=None, test_items=None):
    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    seed_all(args.seed)
    if train_items is None:
        train_items = ds.load_split(args.data, "train", args.fraction, args.seed)
    if test_items is None:
        test_items = ds.load_split(args.data, "test")
    if not train_items:
        raise SystemExit(f"no training records in {args.data}")
    net = M.HapticVisualNet(args.mode, args.width).to(args.device)
    data = ds.TorchDataset(train_items, copies=max(1, args.aug), augment=args.aug > 1, seed=args.seed)
    g = torch.Generator().manual_seed(args.seed)
    loader = torch.utils.data.DataLoader(data, batch_size=args.batch, shuffle=True, generator=g, num_workers=0)
    opt = torch.optim.Adam(net.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    loss_fn = torch.nn.CrossEntropyLoss()
    counts = [sum(1 for x in train_items if x[2] == c) for c in range(2)]
    if not args.quiet:
        print(f"{args.mode} width {args.width}: {len(train_items)} training records (vertical {counts[0]}, angled {counts[1]}) x{data.copies}, {len(test_items)} test; {M.size_mb(net):.1f} MB", flush=True)
    for epoch in range(args.epochs):
        data.epoch = epoch
        net.train()
        t0, total, n = time.time(), 0.0, 0
        for img, hap, y in loader:
            img, hap, y = img.to(args.device), hap.to(args.device), y.to(args.device)
            opt.zero_grad()
            loss = loss_fn(net(img, hap), y)
            loss.backward()
            opt.step()
            total += loss.item() * len(y)
            n += len(y)
        if not args.quiet:
            acc = accuracy(net, test_items, args.device) if test_items else float("nan")
            print(f"epoch {epoch + 1:2d}/{args.epochs}: loss {total / n:.4f}, test accuracy {acc:.3f} ({time.time() - t0:.0f} s)", flush=True)
    meta = {"mode": args.mode, "width": args.width, "epochs": args.epochs, "aug": args.aug, "fraction": args.fraction, "seed": args.seed, "train_records": len(train_items), "data": os.path.abspath(args.data)}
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
    save(net.cpu(), meta, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
