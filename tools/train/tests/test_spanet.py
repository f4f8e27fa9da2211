"""SPANet tools end to end on a tiny synthetic trial dataset in RecordTrial's layout, with
experimenter records: labels from the record by time window, unfinished runs ignored,
training, export (parity with PyTorch, the contract's names and metadata), evaluation.
Skipped when torch is not importable.

    /work/venv-train/bin/python -m pytest tools/train/tests/test_spanet.py -q
"""
import json
import os
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch is not installed: pip install -r tools/train/requirements.txt")
ort = pytest.importorskip("onnxruntime", reason="onnxruntime is not installed")

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import evaluate_spanet as ev  # noqa: E402
import export_spanet  # noqa: E402
import spanet_dataset as sd  # noqa: E402
import train_spanet  # noqa: E402
from PIL import Image  # noqa: E402


def write_dataset(root, runs=6, trials_per_run=12, seed=0):
    """Red items are acquired only by tilted_angled_*, blue ones by every other primitive:
    the best primitive depends on the image, and an image-blind rate (1/2 for every
    primitive) cannot find it."""
    rng = np.random.default_rng(seed)
    os.makedirs(os.path.join(root, "experimenter"), exist_ok=True)
    man, done = [], []
    for r in range(runs):
        run = f"plate-s{r}-1"
        split = "test" if r >= runs - 2 and runs > 2 else "train"
        attempts = []
        for k in range(trials_per_run):
            idx = sum(1 for m in man if m["split"] == split)
            red = (k + r) % 2 == 0
            action = int(rng.integers(0, 6))
            ok = action >= 4 if red else action < 4
            rgb = np.zeros((144, 144, 3), np.uint8)
            rgb[32:112, 32:112, 0 if red else 2] = 220
            rgb = np.clip(rgb.astype(int) + rng.integers(0, 20, rgb.shape), 0, 255).astype(np.uint8)
            d = os.path.join(root, split, "images")
            os.makedirs(d, exist_ok=True)
            Image.fromarray(rgb).save(os.path.join(d, f"{idx:05d}.jpg"), quality=95)
            t0 = 10.0 * k + 1.0
            man.append({"index": idx, "split": split, "primitive": sd.PRIMITIVES[action], "action": action, "plate": "plate", "seed": str(r), "run": run, "t_start": t0, "t_end": t0 + 5.0, "bbox": [0, 0, 1, 1], "pose": [], "size": 144})
            attempts.append({"plate": "plate", "seed": r, "t_s": t0 + 2.0, "item": k, "food": "red" if red else "blue", "success": bool(ok)})
        with open(os.path.join(root, "experimenter", run + ".jsonl"), "w") as f:
            for a in attempts:
                f.write(json.dumps(a) + "\n")
        done.append({"run": run, "plate": "plate", "seed": str(r), "status": "done", "rc": 0})
    # An interrupted run: its trials must be ignored.
    man.append({"index": 999, "split": "train", "primitive": "vertical_0", "action": 0, "run": "plate-s0-0", "t_start": 0.0, "t_end": 1.0, "size": 144})
    done.append({"run": "plate-s0-0", "plate": "plate", "seed": "0", "status": "failed", "rc": 1})
    with open(os.path.join(root, "manifest.jsonl"), "w") as f:
        for m in man:
            f.write(json.dumps(m) + "\n")
        f.write('{"index": 5, "split": "tr')  # a torn line
    with open(os.path.join(root, "runs.jsonl"), "w") as f:
        for d in done:
            f.write(json.dumps(d) + "\n")
    return root


def test_labels_come_from_the_record_inside_the_window():
    w = (10.0, 20.0)  # from this trial's start to the next one's
    assert sd.label(w, [{"t_s": 15.0, "success": True, "item": 1, "food": "kiwi"}]) == (1, "judged", "kiwi")
    assert sd.label(w, [{"t_s": 9.0, "success": True, "item": 1}, {"t_s": 21.0, "success": True, "item": 1}])[:2] == (0, "no_attempt")
    assert sd.label(w, [{"t_s": 10.0, "success": True, "item": 1}])[:2] == (0, "no_attempt"), "the window is open at its start"
    assert sd.label(w, [{"t_s": 20.0, "success": False, "item": 1}])[:2] == (0, "judged"), "and closed at its end"
    assert sd.label((10.0, None), [{"t_s": 99.0, "success": True, "item": 1}])[:2] == (1, "judged"), "the last trial's runs to the end"
    both = [{"t_s": 12.0, "success": False, "item": None}, {"t_s": 14.0, "success": True, "item": 2}]
    assert sd.label(w, both)[:2] == (1, "several")


def test_a_late_judgement_labels_its_own_trial(tmp_path):
    """The experimenter may judge after the trial was recorded (t_end); the attempt still
    belongs to the trial whose window it falls in, not to the next one."""
    root = write_dataset(str(tmp_path / "ds"), runs=1, trials_per_run=3)
    rec = os.path.join(root, "experimenter", "plate-s0-1.jsonl")
    lines = [json.loads(l) for l in open(rec)]
    for a in lines:
        a["t_s"] += 6.0  # after t_end (t_start + 5), before the next trial (t_start + 10)
    with open(rec, "w") as f:
        f.writelines(json.dumps(a) + "\n" for a in lines)
    ts = sd.trials(root, "train")
    assert [t["how"] for t in ts] == ["judged"] * 3
    assert [t["food"] for t in ts] == [a["food"] for a in lines]
    assert [t["success"] for t in ts] == [int(a["success"]) for a in lines]


def test_dataset_reads_finished_runs_only(tmp_path):
    root = write_dataset(str(tmp_path / "ds"))
    tr = sd.trials(root, "train")
    assert len(tr) == 4 * 12 and all(t["run"] != "plate-s0-0" for t in tr)
    assert all(t["how"] == "judged" for t in tr)
    items, ts = sd.load_split(root, "test")
    assert len(items) == 24 and items[0][0].shape == (3, 144, 144) and items[0][0].dtype == np.float32
    assert {t["food"] for t in ts} == {"red", "blue"}
    half, _ = sd.load_split(root, "train", fraction=0.5, seed=1)
    assert len(half) == 2 * 12, "whole runs"
    assert "48 trials from 4 runs" in sd.summary(tr)


def test_training_export_and_evaluation(tmp_path):
    root = write_dataset(str(tmp_path / "ds"), runs=8)
    out = str(tmp_path / "sp.pth")
    args = train_spanet.parse(["--data", root, "--out", out, "--width", "4", "--hidden", "8", "--epochs", "8", "--aug", "2", "--lr", "1e-2", "--quiet", "--threads", "1"])
    net, meta = train_spanet.train(args)
    train_spanet.save(net, meta, out)
    net2, _ = train_spanet.train(args)
    for (k, a), b in zip(net.state_dict().items(), net2.state_dict().values()):
        assert torch.equal(a, b), f"--seed fixes the result: {k}"
    loaded, meta2 = export_spanet.load_checkpoint(out)
    assert meta2["model"] == "spanet" and meta2["primitives"] == list(sd.PRIMITIVES)
    onnx_path = str(tmp_path / "sp.onnx")
    assert export_spanet.export(loaded, onnx_path) < 1e-4
    sess = ort.InferenceSession(onnx_path, providers=["CPUExecutionProvider"])
    assert [i.name for i in sess.get_inputs()] == ["image"] and [o.name for o in sess.get_outputs()] == ["scores"]
    assert sess.get_inputs()[0].shape[1:] == [3, 144, 144] and not isinstance(sess.get_inputs()[0].shape[0], int)
    assert sess.get_modelmeta().custom_metadata_map["primitives"] == ",".join(sd.PRIMITIVES)
    r = ev.evaluate(root, onnx_path)
    assert r["n"] == 24 and sum(r["chosen"].values()) == 24
    k, n = r["choice"]
    assert 0 <= k <= n <= 24
    # The colours decide the best primitive; the network sees them, the blind rate cannot.
    assert r["log_loss"] < r["log_loss_blind"], r
    assert r["auc"] > 0.8, r
    text = ev.report(r, markdown=True)
    assert "| red |" in text and "SPANet's choice" in text


def test_a_non_spanet_checkpoint_is_refused(tmp_path):
    p = str(tmp_path / "hvn.pth")
    torch.save({"state_dict": {}, "meta": {"mode": "both", "width": 4}}, p)
    with pytest.raises(SystemExit, match="not a SPANet checkpoint"):
        export_spanet.load_checkpoint(p)


def test_wilson_and_auc():
    lo, hi = ev.wilson(5, 10)
    assert 0.23 < lo < 0.24 and 0.76 < hi < 0.77
    assert ev.auc([0, 0, 1, 1], [0.1, 0.2, 0.8, 0.9]) == 1.0
    assert ev.auc([0, 1], [0.5, 0.5]) == 0.5
    assert np.isnan(ev.auc([1, 1], [0.1, 0.2]))


def test_init_continues_from_a_spanet_checkpoint_only(tmp_path):
    root = write_dataset(str(tmp_path / "ds"), runs=4)
    out = str(tmp_path / "sp.pth")
    base = ["--data", root, "--width", "4", "--hidden", "8", "--quiet", "--threads", "1"]
    net, meta = train_spanet.train(train_spanet.parse(base + ["--out", out, "--epochs", "1"]))
    train_spanet.save(net, meta, out)
    net2, meta2 = train_spanet.train(train_spanet.parse(base + ["--out", out + "2", "--epochs", "0", "--init", out]))
    for a, b in zip(net.state_dict().values(), net2.state_dict().values()):
        assert torch.equal(a, b)
    assert meta2["init"] == os.path.abspath(out)
    hvn = str(tmp_path / "hvn.pth")
    torch.save({"state_dict": {}, "meta": {"mode": "both", "width": 4}}, hvn)
    with pytest.raises(SystemExit, match="not a SPANet"):
        train_spanet.train(train_spanet.parse(base + ["--out", out + "3", "--init", hvn]))
