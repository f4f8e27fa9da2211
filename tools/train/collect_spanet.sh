#!/usr/bin/env bash
# Collects a SPANet training set in the sim: runs trees/collect_spanet.yaml (try one of the
# 6 primitives on every item, record the pre-contact crop) on each training plate for seeds
# FIRST..LAST, one run after another (one writer per dataset), with the world's experimenter
# record of each run kept in the dataset as experimenter/<run>.jsonl: the trials' labels.
#   tools/train/collect_spanet.sh [FIRST] [LAST] [PLATE.yaml ...]
# Default plates: config/plates/train_a.yaml and train_b.yaml (the paper's 16 training
# foods). Dataset: $TINES_SPANET_DATA or .tines/datasets/sim_spanet (trees/collect_spanet.yaml
# writes there). A finished run is listed in runs.jsonl and skipped when the script runs
# again; a run that did not finish is redone under a new run id, and the training tools read
# only finished runs, so an interrupted collection resumes without duplicates.
# TINES_BIN: the tines binary (default target/release/tines if built, else target/debug/tines);
# TINES_PLUGIN_DIR: the plugins' build folder (default: beside it).
set -euo pipefail
cd "$(dirname "$0")/../.."
first=${1:-0}
last=${2:-29}
shift 2 || true
plates=("$@")
[ ${#plates[@]} -gt 0 ] || plates=(config/plates/train_a.yaml config/plates/train_b.yaml)
default_bin=target/debug/tines
[ -x target/release/tines ] && default_bin=target/release/tines
bin=${TINES_BIN:-$default_bin}
plugins=${TINES_PLUGIN_DIR:-$(dirname "$bin")}
data=$PWD/.tines/datasets/sim_spanet
tree=trees/collect_spanet.yaml
if [ -n "${TINES_SPANET_DATA:-}" ]; then
  # Another dataset: a copy of the tree that writes there.
  data=$(realpath -m "$TINES_SPANET_DATA")
  tree=$(mktemp --suffix=.yaml -p trees .collect_spanet.XXXXXX)
  trap 'rm -f "$tree"' EXIT
  sed "s#\.\./\.tines/datasets/sim_spanet#$data#" trees/collect_spanet.yaml > "$tree"
fi
mkdir -p "$data/experimenter"
touch "$data/runs.jsonl"
for seed in $(seq "$first" "$last"); do
  for plate in "${plates[@]}"; do
    name=$(basename "$plate" .yaml)
    if grep -q "\"plate\": \"$name\", \"seed\": \"$seed\", \"status\": \"done\"" "$data/runs.jsonl"; then
      echo "== $name seed $seed: done before, skipped"
      continue
    fi
    run="$name-s$seed-$(date +%s%N)"
    echo "== $name seed $seed (run $run)"
    rc=0
    TINES_PLATE=$name TINES_SEED=$seed TINES_RUN=$run "$bin" run "$tree" --config config/sim.yaml \
      --plugin-path "$plugins" --plate "$plate" --seed "$seed" --simulated-time \
      --record "$data/experimenter/$run.jsonl" > "$data/experimenter/$run.log" 2>&1 || rc=$?
    status=done
    [ "$rc" -eq 0 ] || status=failed
    grep -oE "items acquired / total attempts: [0-9]+/[0-9]+" "$data/experimenter/$run.log" | sed 's/^/   /' || true
    [ "$rc" -eq 0 ] || { echo "   run failed (exit $rc); see $data/experimenter/$run.log"; tail -3 "$data/experimenter/$run.log"; }
    echo "{\"run\": \"$run\", \"plate\": \"$name\", \"seed\": \"$seed\", \"status\": \"$status\", \"rc\": $rc}" >> "$data/runs.jsonl"
  done
done
echo "trials: $(wc -l < "$data/manifest.jsonl" 2>/dev/null || echo 0) in $data"
