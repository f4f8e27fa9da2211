#!/usr/bin/env bash
# Re-records both datasets in the sim and retrains every shipped model, as the README's
# Learning section reports them:
#   tools/train/retrain_all.sh [HVN_LAST_SEED] [SPANET_LAST_SEED]     (defaults 59, 79)
# 1. HapticVisualNet probes: trees/collect.yaml on train_a/train_b, seeds 0..HVN_LAST
#    → .tines/datasets/sim_train (collect.sh).
# 2. SPANet trials: trees/collect_spanet.yaml on train_a/train_b, seeds 0..SPANET_LAST
#    → .tines/datasets/sim_spanet (collect_spanet.sh).
# 3. Trains HapticVisualNet, vision-only and haptic-only (width 16, 6 epochs, x2
#    augmentation, best epoch on a 15% validation share of the training split; the shipped
#    image models were stopped after epochs 2 and 3, keeping their best epoch so far, see
#    the README) side by side once (1) is done, and SPANet (width 16, 8 epochs) once (2) is, niced, one
#    thread each; exports each to models/ with the ONNX-PyTorch parity check; evaluates on
#    the held-out splits.
# Both datasets must not exist yet (move old ones away): recordings of different worlds
# must not mix. PYTHON: the training interpreter (default .tines/venv/bin/python); the
# release build of tines, tines-eval (which runs `tines collect`) and the plugins must be
# current (cargo build --release -p tines -p tines-eval -p tines-sim -p tines-skills
# -p tines-learned).
set -euo pipefail
cd "$(dirname "$0")/../.."
hvn_last=${1:-59}
spanet_last=${2:-79}
py=${PYTHON:-.tines/venv/bin/python}
for d in .tines/datasets/sim_train .tines/datasets/sim_spanet; do
  if [ -s "$d/manifest.jsonl" ]; then
    echo "$d already holds records; move it away first (recordings of different worlds must not mix)" >&2
    exit 1
  fi
done
[ -x target/release/tines ] && [ -x target/release/tines-eval ] || { echo "build first: cargo build --release -p tines -p tines-eval -p tines-sim -p tines-skills -p tines-learned" >&2; exit 1; }
mkdir -p .tines/train/logs
common="--data .tines/datasets/sim_train --width 16 --seed 0 --threads 1"
declare -A budget=([both]="--epochs 6 --aug 2" [vision]="--epochs 6 --aug 2" [haptic]="--epochs 6 --aug 2")
hvn() {
  TINES_BIN=target/release/tines nice tools/train/collect.sh 0 "$hvn_last" > .tines/train/logs/collect_hvn.log 2>&1
  for mode in both haptic vision; do
    nice "$py" tools/train/train.py $common ${budget[$mode]} --mode "$mode" --out ".tines/train/hvn_$mode.pth" > ".tines/train/logs/train_$mode.log" 2>&1 &
  done
  wait
}
spanet() {
  nice tools/train/collect_spanet.sh 0 "$spanet_last" > .tines/train/logs/collect_spanet.log 2>&1
  nice "$py" tools/train/train_spanet.py --data .tines/datasets/sim_spanet --width 16 --epochs 8 --seed 0 --threads 1 --out .tines/train/spanet.pth > .tines/train/logs/train_spanet.log 2>&1
}
# Each model trains as soon as its dataset is recorded.
hvn &
spanet &
wait
tail -n 1 .tines/train/logs/collect_hvn.log .tines/train/logs/collect_spanet.log
"$py" tools/train/export.py .tines/train/hvn_both.pth models/hapticvisualnet.onnx
"$py" tools/train/export.py .tines/train/hvn_haptic.pth models/haptic_only.onnx
"$py" tools/train/export.py .tines/train/hvn_vision.pth models/vision_only.onnx
"$py" tools/train/export_spanet.py .tines/train/spanet.pth models/spanet.onnx
"$py" tools/train/evaluate.py --data .tines/datasets/sim_train --model models/hapticvisualnet.onnx:both --model models/haptic_only.onnx:haptic --model models/vision_only.onnx:vision --out .tines/train/eval
"$py" tools/train/evaluate_spanet.py --data .tines/datasets/sim_spanet --model models/spanet.onnx --markdown
