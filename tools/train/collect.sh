#!/usr/bin/env bash
# Collects a HapticVisualNet training set in the sim: runs trees/collect.yaml on each
# training plate for seeds FIRST..LAST, one run after another (one writer per dataset).
#   tools/train/collect.sh [FIRST] [LAST] [PLATE.yaml ...]
# Default plates: config/plates/train_a.yaml and train_b.yaml (the paper's 16 training
# foods). Records go where trees/collect.yaml says (.tines/datasets/sim_train); a killed
# collection resumes where it stopped. TINES_BIN: the tines binary (default
# target/debug/tines); TINES_PLUGIN_DIR: the plugins' build folder (default: beside it).
set -euo pipefail
cd "$(dirname "$0")/../.."
first=${1:-0}
last=${2:-29}
shift 2 || true
plates=("$@")
[ ${#plates[@]} -gt 0 ] || plates=(config/plates/train_a.yaml config/plates/train_b.yaml)
bin=${TINES_BIN:-target/debug/tines}
plugins=${TINES_PLUGIN_DIR:-$(dirname "$bin")}
for seed in $(seq "$first" "$last"); do
  for plate in "${plates[@]}"; do
    name=$(basename "$plate" .yaml)
    echo "== $name seed $seed"
    TINES_PLATE=$name TINES_SEED=$seed "$bin" run trees/collect.yaml --config config/sim.yaml \
      --plugin-path "$plugins" --plate "$plate" --seed "$seed" --simulated-time 2>&1 \
      | grep -E "recorded sample|failed|SUCCESS|FAILURE" | sed -E 's/\x1b\[[0-9;]*m//g' | grep -oE "(split=[a-z]+ index=[0-9]+ label=[a-z]+|failed: .*|collect: .*)" || true
  done
done
echo "records: $(wc -l < .tines/datasets/sim_train/manifest.jsonl)"
