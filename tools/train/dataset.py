"""Reads a tines dataset (RecordSample's layout, the public HapticVisualNet code's):

    DATASET/{train,test}/images/%05d.jpg   200x200 colour JPEG (RGB as stored)
    DATASET/{train,test}/force/%05d.npy    float32 [26], force magnitude, N
    DATASET/{train,test}/labels/%05d.npy   1-based label (1 vertical, 2 angled)
    DATASET/manifest.jsonl                 one line per complete record

Preprocessing as in the public code: the image as OpenCV would read it -- BGR planes --
scaled to [0, 1], no mean/std normalisation (Pillow reads RGB; the channels are reversed
here, so that the ONNX model matches tines' Classify default `channel_order: bgr`); the
haptic window is the last 26 samples (shorter ones left-padded with the first value,
windows with NaN dropped), shaped [1, 26]; labels minus 1 (class 0 vertical, 1 angled).

Only records listed in manifest.jsonl are read (a record is complete iff its line exists);
without a manifest, every image with its force and label files is.
"""
import json
import math
import os
import random

import numpy as np
from PIL import Image

SPLITS = ("train", "test")
CLASSES = ("vertical", "angled")


def manifest(root, split):
    """{index: manifest line} of the complete records of `split` (for a repeated index the
    last line wins, as the Rust reader does); None without a manifest."""
    man = os.path.join(root, "manifest.jsonl")
    if not os.path.exists(man):
        return None
    lines = {}
    with open(man, "rb") as f:
        data = f.read()
    for line in data[: data.rfind(b"\n") + 1].splitlines():
        try:
            r = json.loads(line)
        except ValueError:
            continue
        if r.get("split") == split:
            lines[int(r["index"])] = r
    return lines


def records(root, split):
    """Indices of the complete records of `split`, sorted."""
    lines = manifest(root, split)
    if lines is not None:
        return sorted(lines)
    d = os.path.join(root, split, "images")
    if not os.path.isdir(d):
        return []
    return sorted(int(n[:-4]) for n in os.listdir(d) if n.endswith(".jpg") and n[:-4].isdigit())


def fix_window(f, n=26):
    f = np.asarray(f, dtype=np.float32).reshape(-1)
    if f.size == 0 or np.isnan(f).any():
        return None
    if f.size >= n:
        return f[-n:]
    return np.concatenate([np.full(n - f.size, f[0], np.float32), f])


def load_image_bgr(path):
    """float32 [3, H, W] in [0, 1], BGR planes (what cv2.imread + ToTensor gives)."""
    rgb = np.asarray(Image.open(path).convert("RGB"), dtype=np.float32) / 255.0
    return np.ascontiguousarray(rgb[:, :, ::-1].transpose(2, 0, 1))


def load_split(root, split, fraction=1.0, seed=0, with_meta=False):
    """Lists of (image [3,200,200], haptic [1,26], class) for a split. `fraction` keeps a
    class-stratified random subset (the sample-efficiency study). `with_meta` appends each
    record's manifest line (a dict; {} without a manifest) as a 4th element: the
    annotator's `food` and `item_height_mm` where the dataset has them (evaluation only;
    training never reads them)."""
    out = []
    lines = manifest(root, split) if with_meta else None
    for i in records(root, split):
        name = f"{i:05d}"
        force = fix_window(np.load(os.path.join(root, split, "force", name + ".npy")))
        if force is None:
            continue
        label = int(np.asarray(np.load(os.path.join(root, split, "labels", name + ".npy"))).reshape(-1)[0]) - 1
        img = load_image_bgr(os.path.join(root, split, "images", name + ".jpg"))
        item = (img, force.reshape(1, -1), label)
        out.append(item + ((lines or {}).get(i, {}),) if with_meta else item)
    if fraction < 1.0:
        rng = random.Random(seed)
        kept = []
        for c in range(len(CLASSES)):
            items = [x for x in out if x[2] == c]
            rng.shuffle(items)
            kept += items[: max(1, int(round(fraction * len(items))))] if items else []
        out = kept
    return out


# ---- augmentation -------------------------------------------------------------------------


def augment_haptic(f, rng):
    """Temporal scaling (resample by 0.8-1.25, anchored at contact onset) and shifting
    (-3..3 samples, edge-padded), plus a little amplitude noise."""
    f = f.reshape(-1)
    n = f.size
    s = math.exp(rng.uniform(math.log(0.8), math.log(1.25)))
    t = np.arange(n, dtype=np.float32) / s
    g = np.interp(t, np.arange(n), f)
    if n > 1:  # beyond the window: extrapolate the last slope rather than hold the value
        g = np.where(t > n - 1, f[-1] + (f[-1] - f[-2]) * (t - (n - 1)), g)
    k = rng.randint(-3, 3)
    if k > 0:
        g = np.concatenate([np.full(k, g[0]), g[:-k]])
    elif k < 0:
        g = np.concatenate([g[-k:], np.full(-k, g[-1])])
    g = g + np.asarray([rng.gauss(0.0, 0.02) for _ in range(n)])
    return np.maximum(g, 0.0).astype(np.float32).reshape(1, n)


def augment_image(img, rng, torch_mod):
    """Small affine (rotation, translation, scale), horizontal flip, brightness, contrast,
    blur and noise, on a [3, H, W] tensor in [0, 1]."""
    import torchvision.transforms.functional as TF

    x = torch_mod.from_numpy(img)
    if rng.random() < 0.5:
        x = TF.hflip(x)
    x = TF.affine(x, angle=rng.uniform(-10, 10), translate=[rng.randint(-10, 10), rng.randint(-10, 10)], scale=rng.uniform(0.9, 1.1), shear=[0.0])
    x = TF.adjust_brightness(x, rng.uniform(0.8, 1.2))
    x = TF.adjust_contrast(x, rng.uniform(0.8, 1.2))
    if rng.random() < 0.2:
        x = TF.gaussian_blur(x, kernel_size=3)
    g = torch_mod.Generator().manual_seed(rng.randrange(2**31))
    x = x + 0.01 * torch_mod.randn(x.shape, generator=g)
    return x.clamp(0.0, 1.0).numpy()


class TorchDataset:
    """A torch-style dataset over load_split's items; with `copies` > 1 each record appears
    that many times per epoch, augmented (the public code's 8x augmentation).
    `augment_images=False` leaves images as they are (a haptic-only model never reads them,
    and their augmentation was most of its training time)."""

    def __init__(self, items, copies=1, augment=False, seed=0, augment_images=True):
        import torch

        self.torch = torch
        self.items, self.copies, self.augment = items, copies, augment
        self.augment_images = augment_images
        self.seed = seed
        self.epoch = 0

    def __len__(self):
        return len(self.items) * self.copies

    def __getitem__(self, k):
        img, f, y = self.items[k % len(self.items)]
        if self.augment and (self.copies == 1 or k >= len(self.items)):
            rng = random.Random(hash((self.seed, self.epoch, k)) & 0xFFFFFFFF)
            if self.augment_images:
                img = augment_image(img, rng, self.torch)
            f = augment_haptic(f, rng)
        return self.torch.from_numpy(np.ascontiguousarray(img)), self.torch.from_numpy(np.ascontiguousarray(f)), y
