#!/usr/bin/env bash
# The full-width (the paper's ResNet-18, width 64) HapticVisualNet option, from a trained
# checkpoint to the files tines loads, with its held-out figures:
#   tools/train/full_width.sh [CHECKPOINT]       (default .tines/train/hvn64.pth)
# The checkpoint: python tools/train/train.py --data .tines/datasets/sim_train --mode both \
#   --width 64 --epochs 6 --aug 1 --threads 2 --out .tines/train/hvn64.pth
# 1. export.py → .tines/models/hapticvisualnet_w64.onnx (float32, about 48 MiB: not
#    shipped) with the ONNX-PyTorch parity check;
# 2. quantize.py → .tines/models/hapticvisualnet_w64_int8.onnx (static int8, calibrated on
#    200 train-split records; held-out accuracy of both, fails past a 1-point loss);
# 3. split.py on both → <stem>_image.onnx (image → features) and <stem>_head.onnx
#    (haptic, features → logits), checked against the whole model on the test split
#    (logits within 1e-5): the int8 pair goes to models/ (shipped: 16 MiB; Classify runs
#    the pair in both orders, so the whole int8 file is not shipped beside it), the
#    float32 pair beside its model;
# 4. split.py on the shipped width-16 model → .tines/models (for the latency bench).
# PYTHON: the training interpreter (default .tines/venv/bin/python).
set -euo pipefail
cd "$(dirname "$0")/../.."
ck=${1:-.tines/train/hvn64.pth}
py=${PYTHON:-.tines/venv/bin/python}
data=.tines/datasets/sim_train
mkdir -p .tines/models
fp32=.tines/models/hapticvisualnet_w64.onnx
int8=.tines/models/hapticvisualnet_w64_int8.onnx
"$py" tools/train/export.py "$ck" "$fp32"
"$py" tools/train/quantize.py "$fp32" "$int8" --data "$data"
"$py" tools/train/split.py "$int8" --data "$data" --out-dir models
"$py" tools/train/split.py "$fp32" --data "$data"
"$py" tools/train/split.py models/hapticvisualnet.onnx --out-dir .tines/models
"$py" tools/train/evaluate.py --data "$data" --model "$fp32:both" --model "$int8:both"
