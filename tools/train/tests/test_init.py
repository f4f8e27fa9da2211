"""train.py --init: a run continues from a checkpoint's weights (a stopped run picked up
again), and without it starts from fresh ones. Skipped without torch.

    .tines/venv/bin/python -m pytest tools/train/tests/test_init.py -q
"""
import os
import sys

import pytest

torch = pytest.importorskip("torch", reason="torch is not installed: pip install -r tools/train/requirements.txt")

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import train  # noqa: E402
from test_train import write_dataset  # noqa: E402


def weights(net):
    return {k: v.clone() for k, v in net.named_parameters()}


def test_init_starts_from_the_checkpoint(tmp_path):
    root = str(tmp_path / "ds")
    write_dataset(root)
    first = str(tmp_path / "a.pth")
    common = ["--data", root, "--width", "4", "--epochs", "1", "--aug", "1", "--quiet", "--threads", "1", "--val-fraction", "0"]
    net, meta = train.train(train.parse(common + ["--out", first, "--lr", "3e-3"]))
    train.save(net, meta, first)
    # lr 0: the optimiser moves nothing, so the weights are the checkpoint's exactly.
    cont, meta2 = train.train(train.parse(common + ["--out", str(tmp_path / "b.pth"), "--lr", "0", "--init", first]))
    assert meta2["init"] == first
    a, b = weights(net), weights(cont)
    assert all(torch.equal(a[k], b[k]) for k in a)
    # Without --init (another seed) the run starts elsewhere.
    fresh, _ = train.train(train.parse(common + ["--out", str(tmp_path / "c.pth"), "--lr", "0", "--seed", "3"]))
    c = weights(fresh)
    assert not all(torch.equal(a[k], c[k]) for k in a)
