#!/usr/bin/env bash
# Collects a HapticVisualNet training set in the sim: trees/collect.yaml on each training
# plate for seeds FIRST..LAST, through `tines collect` (one run after another, one writer
# per dataset).
#   tools/train/collect.sh [FIRST] [LAST] [PLATE.yaml ...]
# Default plates: config/plates/train_a.yaml and train_b.yaml (the paper's 16 training
# foods). Records go to .tines/datasets/sim_train (TINES_DATASET_DIR to change it). A killed
# collection resumes where it stopped: finished runs are skipped, the run it was in is
# recorded again from its start (its partial records dropped), so nothing is duplicated or
# lost. Exits 1 when a run failed (naming it), 130 when interrupted.
# TINES_BIN: the tines binary (default target/debug/tines); TINES_PLUGIN_DIR: the plugins'
# build folder (default: beside it).
#
# Why not a loop over `tines run`: a shell loop cannot tell a killed run from a finished
# one (re-running duplicated every record), and filtering its output hid failed runs.
set -euo pipefail
cd "$(dirname "$0")/../.."
first=${1:-0}
last=${2:-29}
shift 2 || true
plates=("$@")
[ ${#plates[@]} -gt 0 ] || plates=(config/plates/train_a.yaml config/plates/train_b.yaml)
bin=${TINES_BIN:-target/debug/tines}
plugins=${TINES_PLUGIN_DIR:-$(dirname "$bin")}
dataset=${TINES_DATASET_DIR:-.tines/datasets/sim_train}
list=$(IFS=,; echo "${plates[*]}")
status=0
"$bin" collect trees/collect.yaml --config config/sim.yaml --plugin-path "$plugins" \
  --plates "$list" --seeds "$first-$last" --dataset "$dataset" || status=$?
if [ -f "$dataset/manifest.jsonl" ]; then
  echo "records: $(wc -l < "$dataset/manifest.jsonl")"
fi
exit "$status"
