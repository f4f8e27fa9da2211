"""Reads a SPANet trial dataset (RecordTrial's layout, plugins/skills/src/trials.rs) and
labels every trial from the experimenter's record of its run:

    DATASET/manifest.jsonl              one line per trial: split, primitive, action, run,
                                        t_start, t_end, bbox, pose, size
    DATASET/{train,test}/images/%05d.jpg  the pre-contact item crop, 144x144 RGB
    DATASET/experimenter/<run>.jsonl    the world's record of the run: one line per judged
                                        attempt (t_s, success, failure, food, ...)
    DATASET/runs.jsonl                  finished runs (collect_spanet.sh)

A trial's label is the outcome of the attempt the experimenter judged inside its window,
from its start (the crop, t_start) to the start of the run's next trial (or the end of the
run): 1 if the bite was acquired, else 0. The window reaches past t_end (the recording,
just after the lift) so that an experimenter who judges later, e.g. 5 s after the scoop,
still labels the right trial. No judged attempt in the window means the fork never pressed
on anything (a miss): 0. Two or more (rare: a neighbouring item touched as well) count as
acquired if one was. Only runs listed as done in runs.jsonl
are read (an interrupted run is redone under a new id; without runs.jsonl every run with
a record is read). The food name in the record is kept for the evaluation's per-food
table only; it is never an input or a label.

Images are RGB planes in [0, 1], float32 [3, 144, 144]: what the `Spanet` node feeds the
ONNX model (no mean/std normalisation).
"""
import json
import os
import random
from collections import Counter, defaultdict

import numpy as np
from PIL import Image

PRIMITIVES = ("vertical_0", "vertical_90", "tilted_vertical_0", "tilted_vertical_90", "tilted_angled_0", "tilted_angled_90")
SIDE = 144
SPLITS = ("train", "test")
EPS = 1e-6


def _lines(path):
    """Complete JSON lines of a file (a torn last line and unparsable lines are skipped)."""
    if not os.path.exists(path):
        return []
    with open(path, "rb") as f:
        data = f.read()
    out = []
    for line in data[: data.rfind(b"\n") + 1].splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            continue
    return out


def finished_runs(root):
    """Run ids listed as done in runs.jsonl, or None when there is no runs.jsonl."""
    p = os.path.join(root, "runs.jsonl")
    if not os.path.exists(p):
        return None
    return {r["run"] for r in _lines(p) if r.get("status") == "done" and "run" in r}


def label(window, attempts):
    """(success 0/1, how, food) of a trial from its run's attempts judged in `window` =
    (start, end], end None for the run's last trial; how is "judged", "no_attempt" or
    "several"."""
    lo, hi = window
    inside = [a for a in attempts if lo < a.get("t_s", -1.0) and (hi is None or a["t_s"] <= hi + EPS)]
    if not inside:
        return 0, "no_attempt", None
    on_item = [a for a in inside if a.get("item") is not None] or inside
    ok = any(a.get("success") for a in on_item)
    food = next((a.get("food") for a in on_item if a.get("success") == ok), on_item[0].get("food"))
    return int(ok), ("judged" if len(inside) == 1 else "several"), food or None


def trials(root, split=None):
    """Labelled trials (dicts: the manifest line plus `success`, `how`, `food`, `path`) of
    finished runs, in manifest order; for a repeated (split, index) the last line wins."""
    done = finished_runs(root)
    by_key = {}
    for t in _lines(os.path.join(root, "manifest.jsonl")):
        if split is not None and t.get("split") != split:
            continue
        by_key[(t.get("split"), int(t["index"]))] = t
    records, next_start = {}, {}
    by_run = defaultdict(list)
    for t in by_key.values():
        by_run[t.get("run")].append(float(t["t_start"]))
    for run, starts in by_run.items():
        starts.sort()
        next_start[run] = dict(zip(starts, starts[1:] + [None]))
    out = []
    for (sp, idx), t in by_key.items():
        run = t.get("run")
        if run is None or (done is not None and run not in done):
            continue
        rec_path = os.path.join(root, "experimenter", run + ".jsonl")
        if run not in records:
            records[run] = _lines(rec_path) if os.path.exists(rec_path) else None
        if records[run] is None:
            continue
        t = dict(t)
        window = (float(t["t_start"]), next_start[run][float(t["t_start"])])
        t["success"], t["how"], t["food"] = label(window, records[run])
        t["path"] = os.path.join(root, sp, "images", f"{idx:05d}.jpg")
        if int(t["action"]) != PRIMITIVES.index(t["primitive"]):
            raise ValueError(f"{root}: trial {sp}/{idx}: action {t['action']} is not {t['primitive']}")
        out.append(t)
    return out


def load_image(path):
    """float32 [3, 144, 144] RGB planes in [0, 1]."""
    im = Image.open(path).convert("RGB")
    if im.size != (SIDE, SIDE):
        raise ValueError(f"{path}: {im.size[0]}x{im.size[1]}, expected {SIDE}x{SIDE}")
    return np.ascontiguousarray((np.asarray(im, dtype=np.float32) / 255.0).transpose(2, 0, 1))


def load_split(root, split, fraction=1.0, seed=0):
    """(items, trials): items are (image [3,144,144], action, success) per trial of
    `split`; `fraction` keeps a random share of the runs (whole runs, seeded)."""
    ts = trials(root, split)
    if fraction < 1.0:
        runs = sorted({t["run"] for t in ts})
        random.Random(seed).shuffle(runs)
        keep = set(runs[: max(1, int(round(fraction * len(runs))))])
        ts = [t for t in ts if t["run"] in keep]
    items = [(load_image(t["path"]), int(t["action"]), int(t["success"])) for t in ts]
    return items, ts


def summary(ts):
    """Text: trials, success per primitive, and how the labels were found."""
    n = len(ts)
    lines = [f"{n} trials from {len({t['run'] for t in ts})} runs; acquired {sum(t['success'] for t in ts)} ({100.0 * sum(t['success'] for t in ts) / max(1, n):.1f}%)"]
    by = defaultdict(list)
    for t in ts:
        by[t["primitive"]].append(t["success"])
    for p in PRIMITIVES:
        v = by.get(p, [])
        lines.append(f"  {p:<20} {len(v):5d} trials, {100.0 * sum(v) / max(1, len(v)):5.1f}% acquired")
    how = Counter(t["how"] for t in ts)
    lines.append("  labels: " + ", ".join(f"{k} {v}" for k, v in sorted(how.items())))
    return "\n".join(lines)


# ---- augmentation -------------------------------------------------------------------------


def augment(img, rng, torch_mod):
    """Label-preserving for SPANet's primitives (their roll is relative to the item's axis,
    so turning or mirroring the crop changes nothing): a random turn of k*90 degrees plus a
    small rotation, a mirror, a little translation and scale, brightness, contrast, noise."""
    import torchvision.transforms.functional as TF

    x = torch_mod.from_numpy(img)
    k = rng.randrange(4)
    if k:
        x = torch_mod.rot90(x, k, dims=(1, 2))
    if rng.random() < 0.5:
        x = TF.hflip(x)
    x = TF.affine(x, angle=rng.uniform(-15, 15), translate=[rng.randint(-6, 6), rng.randint(-6, 6)], scale=rng.uniform(0.9, 1.1), shear=[0.0])
    x = TF.adjust_brightness(x, rng.uniform(0.8, 1.2))
    x = TF.adjust_contrast(x, rng.uniform(0.8, 1.2))
    g = torch_mod.Generator().manual_seed(rng.randrange(2**31))
    x = x + 0.01 * torch_mod.randn(x.shape, generator=g)
    return x.clamp(0.0, 1.0).numpy()


class TorchDataset:
    """Trials for torch; each appears `copies` times per epoch, each time freshly augmented
    when `augment_images` is set."""

    def __init__(self, items, copies=1, augment_images=False, seed=0):
        import torch

        self.torch = torch
        self.items, self.copies, self.augment = items, copies, augment_images
        self.seed, self.epoch = seed, 0

    def __len__(self):
        return len(self.items) * self.copies

    def __getitem__(self, k):
        img, a, y = self.items[k % len(self.items)]
        if self.augment:
            rng = random.Random(hash((self.seed, self.epoch, k)) & 0xFFFFFFFF)
            img = augment(img, rng, self.torch)
        return self.torch.from_numpy(np.ascontiguousarray(img)), a, float(y)


def main(argv=None):
    import argparse

    p = argparse.ArgumentParser(description="Summarise a SPANet trial dataset: trials and success per primitive, per split.")
    p.add_argument("data")
    a = p.parse_args(argv)
    for sp in SPLITS:
        print(f"{sp}: " + summary(trials(a.data, sp)))


if __name__ == "__main__":
    main()
