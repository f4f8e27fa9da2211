#!/usr/bin/env bash
# Re-records both datasets in the sim and retrains every shipped model, as the README's
# Learning section reports them:
#   tools/train/retrain_all.sh [HVN_LAST_SEED] [SPANET_LAST_SEED]     (defaults 159, 179)
# 1. HapticVisualNet probes: trees/collect.yaml on train_a/train_b, seeds FIRST..HVN_LAST
#    (FIRST=100 unless HVN_FIRST is set) → .tines/datasets/sim_train (collect.sh).
# 2. SPANet trials: trees/collect_spanet.yaml on train_a/train_b, seeds SPANET_FIRST (100)
#    ..SPANET_LAST → .tines/datasets/sim_spanet (collect_spanet.sh).
# 3. Trains HapticVisualNet, vision-only and haptic-only (width 16, x2 augmentation, best
#    epoch on a 15% validation share of the training split) side by side once (1) is done,
#    and SPANet once (2) is, niced, one thread each; exports each to models/ with the
#    ONNX-PyTorch parity check; evaluates on the held-out splits (per food too).
#    Budget: from scratch 6 epochs (the measured plateau, README), or with INIT_DIR=DIR
#    (DIR/hvn_{both,haptic,vision}.pth: models of a near-identical world) FINETUNE_EPOCHS
#    (default 3) epochs from those weights, as the shipped classifiers were. SPANet: 8
#    epochs from scratch (INIT_DIR/spanet.pth is used only with SPANET_FROM_INIT=1).
# Both datasets must not exist yet (move old ones away): recordings of different worlds
# must not mix. PYTHON: the training interpreter (default .tines/venv/bin/python); the
# release build of tines, tines-eval (which runs `tines collect`) and the plugins must be
# current (cargo build --release -p tines -p tines-eval -p tines-sim -p tines-skills
# -p tines-learned).
set -euo pipefail
cd "$(dirname "$0")/../.."
hvn_first=${HVN_FIRST:-100}
spanet_first=${SPANET_FIRST:-100}
hvn_last=${1:-159}
spanet_last=${2:-179}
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
spanet_budget="--epochs 8"
if [ -n "${INIT_DIR:-}" ]; then
  ft=${FINETUNE_EPOCHS:-3}
  for mode in both haptic vision; do budget[$mode]="--epochs $ft --aug 2 --init $INIT_DIR/hvn_$mode.pth"; done
  if [ "${SPANET_FROM_INIT:-0}" = 1 ]; then spanet_budget="--epochs $ft --init $INIT_DIR/spanet.pth"; fi
fi
hvn() {
  TINES_BIN=target/release/tines nice tools/train/collect.sh "$hvn_first" "$hvn_last" > .tines/train/logs/collect_hvn.log 2>&1
  for mode in both haptic vision; do
    nice "$py" tools/train/train.py $common ${budget[$mode]} --mode "$mode" --out ".tines/train/hvn_$mode.pth" > ".tines/train/logs/train_$mode.log" 2>&1 &
  done
  wait
}
spanet() {
  nice tools/train/collect_spanet.sh "$spanet_first" "$spanet_last" > .tines/train/logs/collect_spanet.log 2>&1
  nice "$py" tools/train/train_spanet.py --data .tines/datasets/sim_spanet --width 16 $spanet_budget --seed 0 --threads 1 --out .tines/train/spanet.pth > .tines/train/logs/train_spanet.log 2>&1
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
