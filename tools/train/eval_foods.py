"""Per food and method: how often a `tines eval` run chose the wrong primitive, and how
often an attempt succeeded, from the experimenter records (`jobs/**/record.jsonl`) of one
or more eval folders. The world's records name the food and its label; no tree read them.

    python tools/train/eval_foods.py /tmp/ev/six50 [--plate plate2] [--thin banana:5] [--first]

Rows: food (split by item thickness for `--thin` foods), label; cells: wrong / attempts
(success %, 95% Wilson interval of success).
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from evaluate import wilson  # noqa: E402


def attempts(root, plate=None):
    """(method, plate, record) of every attempt under root/jobs."""
    for d, _, files in os.walk(os.path.join(root, "jobs")):
        if "record.jsonl" not in files:
            continue
        method = os.path.basename(d).rsplit("-s", 1)[0]
        with open(os.path.join(d, "record.jsonl")) as f:
            for line in f:
                try:
                    v = json.loads(line)
                except ValueError:
                    continue
                if "outcome" not in v or (plate and v.get("plate") != plate):
                    continue
                yield method, v.get("plate"), v


def row_of(v, thin):
    food = v.get("food") or "?"
    t = v.get("item_thickness_mm")
    if food in thin and t is not None:
        food = f"{food} {'<' if t < thin[food] else '>='} {thin[food]:g} mm"
    return food, v.get("label") or "?"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dirs", nargs="+", help="tines eval output folders")
    p.add_argument("--plate", help="only this plate's attempts")
    p.add_argument("--thin", action="append", default=None, help="FOOD:MM (default banana:5)")
    p.add_argument("--first", action="store_true", help="first attempts on each item only (retries repeat a wrong choice, so per-attempt counts weigh it more)")
    a = p.parse_args(argv)
    thin = {f: float(mm) for f, _, mm in (s.partition(":") for s in (a.thin or ["banana:5"]))}
    cells, methods = {}, []
    for root in a.dirs:
        for m, _, v in attempts(root, a.plate):
            if a.first and v.get("attempts_on_item", 1) != 1:
                continue
            if m not in methods:
                methods.append(m)
            c = cells.setdefault((row_of(v, thin), m), [0, 0, 0])
            c[0] += 1
            c[1] += int(v.get("primitive") != v.get("label"))
            c[2] += int(bool(v.get("success")))
    order = [m for m in ("hapticvis", "haptic", "vis", "spanet") if m in methods] + sorted(set(methods) - {"hapticvis", "haptic", "vis", "spanet"})
    print("| food | label | " + " | ".join(order) + " |")
    print("|" + "---|" * (2 + len(order)))
    for row in sorted({r for r, _ in cells}, key=lambda r: (r[1], r[0])):
        out = []
        for m in order:
            n, w, s = cells.get((row, m), [0, 0, 0])
            if n == 0:
                out.append("-")
                continue
            lo, hi = wilson(s, n)
            out.append(f"{w}/{n} ({100 * s / n:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}])")
        print(f"| {row[0]} | {row[1]} | " + " | ".join(out) + " |")


if __name__ == "__main__":
    main()
