"""Held-out evaluation of an exported SPANet model as tines runs it (ONNX Runtime, the
`Spanet` node's contract) on the test split of a trial dataset.

    /work/venv-train/bin/python tools/train/evaluate_spanet.py --data .tines/datasets/sim_spanet \
        --model models/spanet.onnx [--markdown]

Every held-out trial tried one primitive, chosen uniformly and independently of the image
(ExplorePrimitive), so:

- **score quality**: log loss and ROC AUC of the model's score for the tried primitive
  against the outcome, beside the image-blind baseline that scores each primitive with its
  training-split success rate;
- **choice**: the held-out trials whose tried primitive is the model's choice (its highest
  score) are a sample of what the model would do: their success rate estimates the
  model's success per attempt (with a 95% Wilson interval), beside a uniformly random
  choice (all trials) and the best single primitive of the training split;
- **per food** (the experimenter record's food names, used here only): success of each
  primitive and of the model's choice, and what the model chooses most.
"""
import argparse
import os
import sys
from collections import Counter, defaultdict

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import spanet_dataset as sd  # noqa: E402
from evaluate import wilson  # noqa: E402


def auc(y, s):
    """ROC AUC (ties count half); NaN with one class only."""
    y, s = np.asarray(y), np.asarray(s, np.float64)
    pos, neg = s[y == 1], s[y == 0]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    order = np.argsort(np.concatenate([pos, neg]), kind="mergesort")
    allv = np.concatenate([pos, neg])[order]
    ranks = np.empty(len(allv))
    i = 0
    while i < len(allv):  # average ranks over ties
        j = i
        while j + 1 < len(allv) and allv[j + 1] == allv[i]:
            j += 1
        ranks[i : j + 1] = (i + j) / 2 + 1
        i = j + 1
    r = np.empty(len(allv))
    r[order] = ranks
    return float((r[: len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def log_loss(y, q):
    y, q = np.asarray(y, np.float64), np.clip(np.asarray(q, np.float64), 1e-6, 1 - 1e-6)
    return float(-(y * np.log(q) + (1 - y) * np.log(1 - q)).mean()) if len(y) else float("nan")


def scores_onnx(path, items, batch=64):
    import onnxruntime as ort

    sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    out = []
    for k in range(0, len(items), batch):
        img = np.stack([c[0] for c in items[k : k + batch]]).astype(np.float32)
        out.append(sess.run(["scores"], {"image": img})[0])
    return np.concatenate(out) if out else np.zeros((0, 6), np.float32)


def pct(k, n):
    return f"{100.0 * k / n:.1f}%" if n else "-"


def ci(k, n):
    lo, hi = wilson(k, n)
    return f"{pct(k, n)} [{100 * lo:.1f}, {100 * hi:.1f}] ({k}/{n})" if n else "-"


def evaluate(data, model, split="test"):
    """A dict of the held-out metrics (see the module docs)."""
    items, ts = sd.load_split(data, split)
    train_ts = sd.trials(data, "train")
    if not items:
        raise SystemExit(f"no labelled {split} trials in {data}")
    s = scores_onnx(model, items)
    a = np.array([c[1] for c in items])
    y = np.array([c[2] for c in items])
    tried = s[np.arange(len(a)), a]
    rate = np.zeros(6)
    for k in range(6):
        v = [t["success"] for t in train_ts if int(t["action"]) == k]
        rate[k] = (sum(v) + 1) / (len(v) + 2)  # Laplace: no primitive is certain
    choice = s.argmax(1)
    match = choice == a
    best_fixed = int(rate.argmax())
    fixed = a == best_fixed
    res = {
        "n": len(items),
        "runs": len({t["run"] for t in ts}),
        "acquired": int(y.sum()),
        "log_loss": log_loss(y, tried),
        "log_loss_blind": log_loss(y, rate[a]),
        "auc": auc(y, tried),
        "auc_blind": auc(y, rate[a]),
        "choice": (int(y[match].sum()), int(match.sum())),
        "random": (int(y.sum()), len(y)),
        "best_fixed": (sd.PRIMITIVES[best_fixed], int(y[fixed].sum()), int(fixed.sum())),
        "chosen": Counter(sd.PRIMITIVES[c] for c in choice),
        "per_food": {},
    }
    foods = defaultdict(list)
    for i, t in enumerate(ts):
        foods[t["food"] or "(no item)"].append(i)
    for f, idx in sorted(foods.items()):
        idx = np.array(idx)
        per = {}
        for k in range(6):
            m = a[idx] == k
            per[sd.PRIMITIVES[k]] = (int(y[idx][m].sum()), int(m.sum()))
        mm = match[idx]
        top = Counter(sd.PRIMITIVES[c] for c in choice[idx]).most_common(1)[0]
        res["per_food"][f] = {"per_primitive": per, "choice": (int(y[idx][mm].sum()), int(mm.sum())), "most_chosen": top}
    return res


def report(r, markdown=False):
    lines = [
        f"held out: {r['n']} trials from {r['runs']} runs, {pct(r['acquired'], r['n'])} acquired",
        f"score of the tried primitive: log loss {r['log_loss']:.3f} (image-blind per-primitive rate {r['log_loss_blind']:.3f}), ROC AUC {r['auc']:.3f} (blind {r['auc_blind']:.3f})",
        f"success when the tried primitive is SPANet's choice: {ci(*r['choice'])}",
        f"uniformly random primitive: {ci(*r['random'])}",
        f"best single primitive of the training split ({r['best_fixed'][0]}): {ci(*r['best_fixed'][1:])}",
        "SPANet's choices: " + ", ".join(f"{k} {v}" for k, v in r["chosen"].most_common()),
    ]
    if markdown:
        lines.append("")
        lines.append("| food (held out) | " + " | ".join(sd.PRIMITIVES) + " | SPANet's choice | chosen most |")
        lines.append("|---" * (len(sd.PRIMITIVES) + 3) + "|")
        for f, v in r["per_food"].items():
            cells = [f"{k}/{n}" for k, n in v["per_primitive"].values()]
            k, n = v["choice"]
            lines.append(f"| {f} | " + " | ".join(cells) + f" | {k}/{n} | {v['most_chosen'][0]} |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--model", required=True, help="SPANet ONNX file")
    p.add_argument("--split", default="test")
    p.add_argument("--markdown", action="store_true", help="also the per-food table, as Markdown")
    a = p.parse_args(argv)
    for sp in sd.SPLITS:
        print(f"{sp}: " + sd.summary(sd.trials(a.data, sp)))
    print(report(evaluate(a.data, a.model, a.split), a.markdown))


if __name__ == "__main__":
    main()
