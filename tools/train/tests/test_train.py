"""tools/train end to end on a tiny synthetic dataset written in RecordSample's layout:
load, train, export (parity with PyTorch), evaluate, and convert a public-layout
checkpoint. Skipped when torch is not importable (install tools/train/requirements.txt).

    .tines/venv/bin/python -m pytest tools/train/tests -q
"""
import json
import os
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch is not installed: pip install -r tools/train/requirements.txt")
ort = pytest.importorskip("onnxruntime", reason="onnxruntime is not installed")

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import convert  # noqa: E402
import dataset as ds  # noqa: E402
import evaluate  # noqa: E402
import export  # noqa: E402
import model as M  # noqa: E402
import train  # noqa: E402
from PIL import Image  # noqa: E402


def npy_like_rust(path, arr):
    np.save(path, arr)


def write_dataset(root, n_train=12, n_test=6, seed=0):
    """Hard items (vertical, label file 1): reddish, steep force; soft (angled, 2): bluish, flat."""
    rng = np.random.default_rng(seed)
    man = []
    for split, n in (("train", n_train), ("test", n_test)):
        for sub in ("images", "force", "labels"):
            os.makedirs(os.path.join(root, split, sub), exist_ok=True)
        for i in range(n):
            c = i % 2
            rgb = np.zeros((200, 200, 3), np.uint8)
            rgb[..., 0 if c == 0 else 2] = 200
            rgb = np.clip(rgb + rng.integers(0, 30, rgb.shape), 0, 255).astype(np.uint8)
            Image.fromarray(rgb).save(os.path.join(root, split, "images", f"{i:05d}.jpg"), quality=95)
            f = (np.arange(26) * (0.4 if c == 0 else 0.02) + 0.3).astype(np.float32)
            npy_like_rust(os.path.join(root, split, "force", f"{i:05d}.npy"), f)
            npy_like_rust(os.path.join(root, split, "labels", f"{i:05d}.npy"), np.array([c + 1], np.int64))
            man.append({"index": i, "split": split, "label": ds.CLASSES[c], "class": c, "pose": [0] * 7})
    with open(os.path.join(root, "manifest.jsonl"), "w") as fh:
        for r in man:
            fh.write(json.dumps(r) + "\n")
        fh.write('{"index": 99, "split": "train"')  # a torn line: ignored
    return root


def test_dataset_reads_the_rust_layout(tmp_path):
    root = write_dataset(str(tmp_path / "ds"))
    items = ds.load_split(root, "train")
    assert len(items) == 12
    img, hap, y = items[1]
    assert img.shape == (3, 200, 200) and img.dtype == np.float32 and 0.0 <= img.min() and img.max() <= 1.0
    # BGR planes: item 1 is bluish in RGB, so plane 0 (B) is the bright one.
    assert img[0].mean() > 0.6 and img[2].mean() < 0.2
    assert hap.shape == (1, 26) and y == 1
    assert items[0][2] == 0, "label files are 1-based; classes 0-based"
    assert len(ds.load_split(root, "train", fraction=0.5, seed=1)) == 6
    assert ds.fix_window([1.0, 2.0]).tolist() == [1.0] * 25 + [2.0]
    assert ds.fix_window([np.nan] * 26) is None


def test_augmentations_keep_shapes():
    import random

    rng = random.Random(0)
    f = np.linspace(0, 5, 26, dtype=np.float32).reshape(1, 26)
    g = ds.augment_haptic(f, rng)
    assert g.shape == (1, 26) and (g >= 0).all()
    img = np.random.default_rng(0).random((3, 200, 200), dtype=np.float32)
    out = ds.augment_image(img, rng, torch)
    assert out.shape == img.shape and 0.0 <= out.min() and out.max() <= 1.0


@pytest.mark.parametrize("mode", M.MODES)
def test_tiny_training_export_and_evaluate(tmp_path, mode):
    root = write_dataset(str(tmp_path / "ds"))
    args = train.parse(["--data", root, "--out", str(tmp_path / "m.pth"), "--mode", mode, "--width", "4", "--epochs", "3", "--aug", "2", "--lr", "3e-3", "--quiet", "--threads", "1"])
    net, meta = train.train(args)
    train.save(net, meta, args.out)
    # --seed fixes the result.
    net2, _ = train.train(args)
    for (k, a), b in zip(net.state_dict().items(), net2.state_dict().values()):
        assert torch.equal(a, b), k
    loaded, meta2 = export.load_checkpoint(args.out)
    assert meta2["mode"] == mode and meta2["width"] == 4
    onnx_path = str(tmp_path / "m.onnx")
    diff = export.export(loaded, onnx_path)
    assert diff < 1e-4
    sess = ort.InferenceSession(onnx_path, providers=["CPUExecutionProvider"])
    assert [i.name for i in sess.get_inputs()] == ["image", "haptic"]
    assert [o.name for o in sess.get_outputs()] == ["logits"]
    shapes = {i.name: i.shape for i in sess.get_inputs()}
    assert shapes["image"][1:] == [3, 200, 200] and shapes["haptic"][1:] == [1, 26]
    assert not isinstance(shapes["image"][0], int), "dynamic batch"
    assert not os.path.exists(onnx_path + ".data") and not [n for n in os.listdir(tmp_path) if n.endswith(".data")]
    items = ds.load_split(root, "test")
    inputs = {"both": "both", "haptic": "haptic", "vision": "vision"}[mode]
    p = evaluate.predict_onnx(onnx_path, items, inputs)
    o, v, a, cm = evaluate.scores([c[2] for c in items], p)
    assert cm.sum() == len(items) and 0.0 <= o <= 1.0
    if mode in ("both", "haptic"):
        assert o == 1.0, f"the synthetic force is separable ({cm.tolist()})"
    png = str(tmp_path / "cm.png")
    evaluate.save_confusion_png(cm, png, "test")
    assert os.path.getsize(png) > 0


def test_convert_public_layout_checkpoint(tmp_path):
    # A state_dict laid out like the public code's (resnet.N..., haptic_net.rnn/fc,
    # linear with 3 outputs), saved under DataParallel's `module.` prefix.
    src = M.HapticVisualNet("both", width=64)
    sd = {"module." + k: v.clone() for k, v in src.state_dict().items()}
    sd["module.linear.weight"] = torch.cat([sd["module.linear.weight"], torch.randn(1, 640)])
    sd["module.linear.bias"] = torch.cat([sd["module.linear.bias"], torch.randn(1)])
    net = convert.convert_state_dict(sd)
    assert net.mode == "both"
    image, haptic = torch.rand(2, 3, 200, 200), torch.rand(2, 1, 26)
    src.eval()
    with torch.no_grad():
        assert torch.allclose(net(image, haptic), src(image, haptic))
    out = str(tmp_path / "public.onnx")
    assert export.export(net, out) < 1e-4
    # haptic-only checkpoints are recognised from the head's size.
    h = M.HapticVisualNet("haptic")
    assert convert.convert_state_dict(h.state_dict()).mode == "haptic"


def test_validation_split_is_stratified_and_disjoint():
    items = [(None, None, c) for c in [0] * 20 + [1] * 10]
    for k, x in enumerate(items):
        items[k] = (k, None, x[2])
    tr, val = train.split_validation(items, 0.2, seed=3)
    assert sorted(x[0] for x in tr + val) == list(range(30)), "nothing lost, nothing doubled"
    assert [x[2] for x in val].count(0) == 4 and [x[2] for x in val].count(1) == 2
    assert train.split_validation(items, 0.2, seed=3) == (tr, val), "--seed fixes the split"
    assert train.split_validation(items, 0.0, seed=3) == (items, [])
    # A class with one record stays in training.
    tr1, val1 = train.split_validation(items[:20] + items[20:21], 0.5, seed=0)
    assert [x[2] for x in tr1].count(1) == 1 and [x[2] for x in val1].count(1) == 0
    with pytest.raises(SystemExit):
        train.split_validation(items, 1.0, seed=0)


def test_keeps_the_best_epoch_not_the_last(tmp_path, monkeypatch):
    """Validation accuracies 0.5, 0.9, 0.7, 0.9: epoch 2 is kept (ties keep the earlier),
    its weights are the ones returned and on disk, and the .json names it."""
    root = write_dataset(str(tmp_path / "ds"), n_train=20)
    out = str(tmp_path / "m.pth")
    args = train.parse(["--data", root, "--out", out, "--mode", "haptic", "--width", "4", "--epochs", "4", "--aug", "1", "--lr", "3e-3", "--quiet", "--threads", "1", "--val-fraction", "0.2"])
    scripted = iter([0.5, 0.9, 0.7, 0.9])
    snapshots = []
    real_accuracy = train.accuracy

    def fake_accuracy(net, items, device, batch=32):
        if len(items) == 4:  # the validation set (2 of each class)
            snapshots.append({k: v.clone() for k, v in net.state_dict().items()})
            return next(scripted)
        return real_accuracy(net, items, device, batch)

    monkeypatch.setattr(train, "accuracy", fake_accuracy)
    train.main(["--data", root, "--out", out, "--mode", "haptic", "--width", "4", "--epochs", "4", "--aug", "1", "--lr", "3e-3", "--quiet", "--threads", "1", "--val-fraction", "0.2"])
    assert len(snapshots) == 4 and args.val_fraction == 0.2
    meta = json.load(open(out + ".json"))
    assert meta["best_epoch"] == 2 and meta["best_val_accuracy"] == 0.9 and meta["epochs_run"] == 4
    assert meta["val_accuracy_per_epoch"] == [0.5, 0.9, 0.7, 0.9] and meta["val_records"] == 4
    saved = torch.load(out, weights_only=False)["state_dict"]
    for k, v in saved.items():
        assert torch.equal(v, snapshots[1][k]), k
    assert any(not torch.equal(snapshots[1][k], snapshots[3][k]) for k in saved), "the last epoch differs"


def test_per_food_accuracy_from_the_annotated_manifest(tmp_path):
    root = write_dataset(str(tmp_path / "ds"))
    # Old datasets name no food: the per-food table is skipped, nothing else changes.
    items = ds.load_split(root, "test", with_meta=True)
    assert len(items) == 6 and all(it[3].get("food") is None for it in items)
    assert evaluate.per_food(items, ["full"], [np.zeros(6, int)], {}) is None
    # The annotator's food and height, as RecordSample writes them since they exist.
    man = os.path.join(root, "manifest.jsonl")
    lines = [json.loads(line) for line in open(man).read().splitlines()[:-1]]
    for r in lines:
        r["food"] = "carrot" if r["class"] == 0 else "banana"
        r["item_height_mm"] = 3.0 + r["index"]
    with open(man, "w") as fh:
        fh.write("".join(json.dumps(r) + "\n" for r in lines))
    items = ds.load_split(root, "test", with_meta=True)
    y = np.asarray([it[2] for it in items])
    right, wrong_on_bananas = y.copy(), np.zeros_like(y)
    table = evaluate.per_food(items, ["full", "haptic-only"], [right, wrong_on_bananas], {"banana": 5.0})
    rows = {line.split(" | ")[0].lstrip("| "): line for line in table.splitlines()[2:]}
    # test indices 0..5: bananas are 1, 3, 5 -> heights 4, 6, 8 mm.
    assert set(rows) == {"carrot", "banana < 5 mm", "banana >= 5 mm", "all"}
    assert "100.0% [43.8, 100.0] 3/3" in rows["carrot"] and rows["carrot"].count("3/3") == 2
    assert rows["banana >= 5 mm"].endswith("0.0% [0.0, 65.8] 0/2 |")
    assert "6/6" in rows["all"] and "3/6" in rows["all"]
    assert evaluate.paired(items, ["full", "haptic-only"], [right, wrong_on_bananas]) == [
        "full vs haptic-only: right only by full 3, only by haptic-only 0 (exact sign test p = 0.25)"
    ]
    # Training reads the same records as before (no metadata element).
    assert all(len(it) == 3 for it in ds.load_split(root, "test"))


def test_init_refuses_a_checkpoint_of_another_mode(tmp_path):
    root = write_dataset(str(tmp_path / "ds"))
    base = ["--data", root, "--width", "4", "--epochs", "1", "--aug", "1", "--quiet", "--threads", "1"]
    a = train.parse(base + ["--out", str(tmp_path / "h.pth"), "--mode", "haptic", "--keep-epochs"])
    net, meta = train.train(a)
    train.save(net, meta, a.out)
    assert json.load(open(str(tmp_path / "h.epoch1.pth.json")))["kept_epoch"] == 1
    b = train.parse(base + ["--out", str(tmp_path / "b.pth"), "--mode", "haptic", "--init", a.out, "--epochs", "0"])
    net2, meta2 = train.train(b)
    for x, z in zip(net.state_dict().values(), net2.state_dict().values()):
        assert torch.equal(x, z), "--init starts from the checkpoint's weights"
    assert meta2["init"] == os.path.abspath(a.out)
    with pytest.raises(SystemExit, match="mode haptic"):
        train.train(train.parse(base + ["--out", str(tmp_path / "v.pth"), "--mode", "vision", "--init", a.out]))
