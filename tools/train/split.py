"""Splits an exported HapticVisualNet (float32 or int8, export.py / quantize.py) into its
image encoder and the rest, so Classify can run the image branch while the force window
is still arriving and only the haptic branch and the head after it.

    python tools/train/split.py models/hapticvisualnet_w64_int8.onnx

writes, beside the input (or under --out-dir):

- `<stem>_image.onnx`: `image` float32 [N, 3, 200, 200] -> `features` float32 [N, F]
  (the image branch's pooled, flattened features: F = 8 * width);
- `<stem>_head.onnx`: `haptic` float32 [N, 1, 26] and `features` -> `logits` [N, 2].

Both are cut out of the whole graph (onnx.utils.Extractor) at the float tensor that
carries the image branch into the head's Concat, so they are the whole model's own
nodes and weights: nothing is retrained or re-quantised. The script runs the whole
model and the pair on `--data`'s test split (or random inputs without --data) and fails
when their logits differ by more than `--tol` (default 1e-5).
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

FEATURES = "features"


def producers(graph):
    return {o: n for n in graph.node for o in n.output}


def ancestors_reach(graph, tensor, source):
    """Whether graph input `source` is among the ancestors of `tensor`."""
    made_by = producers(graph)
    seen, todo = set(), [tensor]
    while todo:
        t = todo.pop()
        if t == source:
            return True
        if t in seen or t not in made_by:
            continue
        seen.add(t)
        todo.extend(i for i in made_by[t].input if i)
    return False


def feature_tensor(graph):
    """The image branch's input to the head's Concat (the only Concat that joins a tensor
    made from `image` and one made from `haptic`)."""
    for n in graph.node:
        if n.op_type != "Concat":
            continue
        img = [i for i in n.input if ancestors_reach(graph, i, "image")]
        hap = [i for i in n.input if ancestors_reach(graph, i, "haptic")]
        if len(img) == 1 and hap and img[0] not in hap:
            return img[0]
    raise SystemExit("no Concat joins the image branch and the haptic branch: is this a `both` HapticVisualNet?")


def rename(model, old, new):
    for n in model.graph.node:
        n.input[:] = [new if i == old else i for i in n.input]
        n.output[:] = [new if o == old else o for o in n.output]
    for v in list(model.graph.input) + list(model.graph.output) + list(model.graph.value_info):
        if v.name == old:
            v.name = new


def fix_features_shape(vi, width):
    """`features` [N, F]: N symbolic as in the whole model, F fixed."""
    import onnx

    vi.type.tensor_type.elem_type = onnx.TensorProto.FLOAT
    shape = vi.type.tensor_type.shape
    del shape.dim[:]
    shape.dim.add().dim_param = "N"
    shape.dim.add().dim_value = width


def split(path, out_dir=None):
    import onnx
    from onnx import shape_inference, utils

    whole = onnx.load(path)
    inferred = shape_inference.infer_shapes(whole)
    feat = feature_tensor(inferred.graph)
    info = {v.name: v for v in list(inferred.graph.value_info) + list(inferred.graph.output)}
    dims = [d.dim_value for d in info[feat].type.tensor_type.shape.dim] if feat in info else []
    if len(dims) != 2 or dims[1] <= 0:
        raise SystemExit(f"{path}: the image features `{feat}` have no known [N, F] shape ({dims})")
    if info[feat].type.tensor_type.elem_type != onnx.TensorProto.FLOAT:
        raise SystemExit(f"{path}: the image features `{feat}` are not float32")
    stem = os.path.splitext(os.path.basename(path))[0]
    out_dir = out_dir or os.path.dirname(os.path.abspath(path))
    os.makedirs(out_dir, exist_ok=True)
    outs = {}
    ex = utils.Extractor(inferred)
    for part, inputs, outputs in (("image", ["image"], [feat]), ("head", ["haptic", feat], ["logits"])):
        m = ex.extract_model(inputs, outputs)
        rename(m, feat, FEATURES)
        for v in list(m.graph.input) + list(m.graph.output):
            if v.name == FEATURES:
                fix_features_shape(v, dims[1])
        # Inferred shapes of the inner tensors are left out: ONNX Runtime infers them again.
        del m.graph.value_info[:]
        m.ir_version, m.producer_name = whole.ir_version, "tines split.py"
        del m.opset_import[:]
        m.opset_import.extend(whole.opset_import)
        del m.metadata_props[:]
        for p in whole.metadata_props:
            m.metadata_props.add(key=p.key, value=p.value)
        m.metadata_props.add(key="split", value=f"{part} of {os.path.basename(path)}: image -> features [N, {dims[1]}]; haptic + features -> logits")
        onnx.checker.check_model(m)
        out = os.path.join(out_dir, f"{stem}_{part}.onnx")
        onnx.save(m, out, save_as_external_data=False)
        outs[part] = out
    return outs["image"], outs["head"], dims[1]


def worst_difference(whole, image, head, examples):
    """Max abs difference of the pair's logits from the whole model's, over `examples`
    ((image [3,200,200], haptic [1,26]) pairs), batch 1 as Classify runs them."""
    import onnxruntime as ort

    def sess(p):
        return ort.InferenceSession(p, providers=["CPUExecutionProvider"])

    w, i, h = sess(whole), sess(image), sess(head)
    worst = 0.0
    for img, hap in examples:
        feed = {"image": img[None].astype(np.float32), "haptic": hap[None].astype(np.float32)}
        ref = w.run(["logits"], feed)[0]
        f = i.run([FEATURES], {"image": feed["image"]})[0]
        got = h.run(["logits"], {"haptic": feed["haptic"], FEATURES: f})[0]
        assert got.shape == ref.shape == (1, 2), (got.shape, ref.shape)
        worst = max(worst, float(np.abs(ref - got).max()))
    return worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model", help="a `both` HapticVisualNet ONNX file (float32 or int8)")
    ap.add_argument("--out-dir", help="where the two files go (default: beside the model)")
    ap.add_argument("--data", help="dataset root: check on its test split (default: 8 random inputs)")
    ap.add_argument("--tol", type=float, default=1e-5)
    a = ap.parse_args(argv)
    image, head, width = split(a.model, a.out_dir)
    if a.data:
        import dataset as ds

        examples = [(x[0], x[1]) for x in ds.load_split(a.data, "test")]
    else:
        rng = np.random.default_rng(0)
        examples = [(rng.random((3, 200, 200), dtype=np.float32), rng.random((1, 26), dtype=np.float32) * 5) for _ in range(8)]
    diff = worst_difference(a.model, image, head, examples)
    mib = lambda p: os.path.getsize(p) / 2**20  # noqa: E731
    print(f"wrote {image} ({mib(image):.1f} MiB, features [N, {width}]) and {head} ({mib(head):.1f} MiB); logits differ from the whole model's by at most {diff:.3g} over {len(examples)} examples")
    if diff > a.tol:
        raise SystemExit(f"the split's logits differ by {diff:.3g} (> {a.tol})")


if __name__ == "__main__":
    main()
