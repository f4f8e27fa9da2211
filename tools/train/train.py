"""Trains HapticVisualNet (or a variant) on a tines dataset.

    .tines/venv/bin/python tools/train/train.py --data .tines/datasets/sim_train \
        --mode both --width 16 --out .tines/train/hvn.pth

Defaults are the public code's: Adam lr 1e-4, weight decay 1e-4, batch 8, 20 epochs,
cross-entropy, each training record augmented 8x (image affine + colour, haptic temporal
scaling and shifting; the original is kept as one of the 8). `--seed` fixes the result
(data order, augmentation, initialisation; single-threaded CPU is bit-reproducible,
`--threads` > 1 may differ in the last bits). `--fraction` trains on a class-stratified
share of the training split (the paper's sample-efficiency table). `--init CKPT` continues
from a checkpoint's weights (same mode and width) instead of a fresh initialisation; the
checkpoint's metadata names it.

Model selection: `--val-fraction` (default 0.15) holds a class-stratified share of the
training split out as a validation set; the epoch with the best validation accuracy is kept
(ties: the earlier one), not the last one, and is written to --out each time it improves,
so a run stopped early leaves its best epoch so far on disk. The test split is never used
for the choice, so its accuracy stays an honest held-out figure. `--val-fraction 0` keeps
the last epoch (the earlier behaviour).

Writes the state_dict and its metadata (mode, width, best_epoch, per-epoch validation
accuracies, ...) to --out and --out.json; export.py makes the ONNX file tines loads.
"""
import copy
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
    p.add_argument("--val-fraction", type=float, default=0.15, help="share of the training split held out to choose the best epoch (0: keep the last epoch)")
    p.add_argument("--init", help="start from this checkpoint's weights (same mode and width), e.g. a model of a near-identical world, instead of a fresh initialisation")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--keep-epochs", action="store_true", help="also write every epoch's weights to OUT.epochN.pth (validation curves on other data)")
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


def split_validation(items, fraction, seed):
    """Class-stratified (train, validation) split of `items`; validation keeps at least one
    record of each class present while leaving at least one for training."""
    if fraction <= 0.0:
        return items, []
    if fraction >= 1.0:
        raise SystemExit(f"--val-fraction must be below 1 (got {fraction})")
    rng = random.Random(seed + 7919)
    train, val = [], []
    for c in sorted({x[2] for x in items}):
        group = [x for x in items if x[2] == c]
        rng.shuffle(group)
        k = min(len(group) - 1, max(1, int(round(fraction * len(group)))))
        val += group[:k]
        train += group[k:]
    return train, val


def better(acc, best):
    """Strictly better: ties keep the earlier (less trained) epoch."""
    return best is None or acc > best


def train(args, train_items=None, test_items=None, on_improve=None):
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
    train_items, val_items = split_validation(train_items, args.val_fraction, args.seed)
    net = M.HapticVisualNet(args.mode, args.width).to(args.device)
    if getattr(args, "init", None):
        ck = torch.load(args.init, map_location="cpu")
        m = ck.get("meta", {})
        if (m.get("mode"), int(m.get("width", -1))) != (args.mode, args.width):
            raise SystemExit(f"--init {args.init} is mode {m.get('mode')} width {m.get('width')}; this run is mode {args.mode} width {args.width}")
        net.load_state_dict(ck["state_dict"])
    data = ds.TorchDataset(train_items, copies=max(1, args.aug), augment=args.aug > 1, seed=args.seed, augment_images=args.mode != "haptic")
    g = torch.Generator().manual_seed(args.seed)
    loader = torch.utils.data.DataLoader(data, batch_size=args.batch, shuffle=True, generator=g, num_workers=0)
    opt = torch.optim.Adam(net.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    loss_fn = torch.nn.CrossEntropyLoss()
    counts = [sum(1 for x in train_items if x[2] == c) for c in range(2)]
    if not args.quiet:
        print(f"{args.mode} width {args.width}: {len(train_items)} training records (vertical {counts[0]}, angled {counts[1]}) x{data.copies}, {len(val_items)} validation, {len(test_items)} test; {M.size_mb(net):.1f} MB", flush=True)
    meta = {"mode": args.mode, "width": args.width, "epochs": args.epochs, "aug": args.aug, "fraction": args.fraction, "seed": args.seed, "train_records": len(train_items), "val_records": len(val_items), "val_fraction": args.val_fraction, "data": os.path.abspath(args.data), "init": os.path.abspath(args.init) if getattr(args, "init", None) else None}
    best_acc, best_state, val_history = None, None, []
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
        line = f"epoch {epoch + 1:2d}/{args.epochs}: loss {total / n:.4f}"
        if val_items:
            acc = accuracy(net, val_items, args.device)
            val_history.append(round(acc, 4))
            line += f", validation accuracy {acc:.3f}"
            if better(acc, best_acc):
                best_acc, best_state = acc, copy.deepcopy(net.state_dict())
                meta.update(best_epoch=epoch + 1, best_val_accuracy=round(acc, 4))
                line += " (best so far)"
        else:
            meta.update(best_epoch=epoch + 1, best_val_accuracy=None)
        meta.update(epochs_run=epoch + 1, val_accuracy_per_epoch=val_history)
        if not args.quiet:
            if test_items:
                line += f", test accuracy {accuracy(net, test_items, args.device):.3f}"
            print(f"{line} ({time.time() - t0:.0f} s)", flush=True)
        if on_improve is not None and meta["best_epoch"] == epoch + 1:
            on_improve(net, meta)
        if getattr(args, "keep_epochs", False):
            save(net, dict(meta, kept_epoch=epoch + 1), f"{os.path.splitext(args.out)[0]}.epoch{epoch + 1}.pth")
    if best_state is not None:
        net.load_state_dict(best_state)
    return net, meta


def save(net, meta, path):
    import torch

    net = copy.deepcopy(net).cpu()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    torch.save({"state_dict": net.state_dict(), "meta": meta}, path)
    with open(path + ".json", "w") as f:
        json.dump(meta, f, indent=1)


def main(argv=None):
    args = parse(argv)
    # The best epoch so far goes to disk at once: a run stopped early keeps it.
    net, meta = train(args, on_improve=lambda n, m: save(n, m, args.out))
    save(net, meta, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
