#!/usr/bin/env bash
# The README's Evaluation sweep: the four trees (HapticVis, Haptic, Vis, SPANet) over the
# paper's six plates and over the fresh plates of config/plates/fresh/, N seeds each, with
# `tines eval` (release build), then the failure tables by mechanism. Writes
#   OUT/paper/   the eval of plates 1-6 (tables.txt: Table 1, success with 95% intervals,
#                failure modes, plate clearing; results.jsonl; per-job records)
#   OUT/fresh/   the same for the fresh plates
#   OUT/tables.md  both tables.txt and both mechanism tables (wrong primitive on floret
#                heads, thin and thick banana, raw and boiled squash), with the commands,
#                the commit and the date: what the README quotes.
#
#   tools/eval/paper_plates.sh [SEEDS] [OUT]      # defaults: 50 seeds, .tines/eval/paper_plates
#   JOBS=2 (parallel jobs), TINES_BUILD=0 (skip the release build)
#
# A sweep that was stopped continues where it stopped (`tines eval --resume`): run the same
# command again. About 0.7 CPU-s per plate: 50 seeds x (6 + 4 plates) x 4 trees is 2000
# plates, ~12-15 min with 2 jobs on two free cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
seeds=${1:-50}
out=${2:-.tines/eval/paper_plates}
jobs=${JOBS:-2}
case "$seeds" in '' | *[!0-9]*) echo "SEEDS must be a whole number, got '$seeds'" >&2; exit 2 ;; esac
trees=trees/hapticvis.yaml,trees/haptic.yaml,trees/vis.yaml,trees/spanet.yaml
paper=config/plates/plate1.yaml,config/plates/plate2.yaml,config/plates/plate3.yaml,config/plates/plate4.yaml,config/plates/plate5.yaml,config/plates/plate6.yaml
fresh=config/plates/fresh/

if [ "${TINES_BUILD:-1}" != 0 ]; then
  cargo build --release -p tines -p tines-eval -p tines-sim -p tines-skills -p tines-learned
  cargo build --release -p tines-sim --example mechanisms
fi
bin=target/release/tines
mech=target/release/examples/mechanisms
for f in "$bin" "$mech"; do
  [ -x "$f" ] || { echo "missing $f (run without TINES_BUILD=0)" >&2; exit 1; }
done

mkdir -p "$out"
sweep() { # NAME PLATES
  local dir="$out/$1" resume=()
  [ -f "$dir/eval.json" ] && resume=(--resume)
  local cmd=("$bin" eval --trees "$trees" --plates "$2" --seeds "$seeds" --jobs "$jobs"
    --config config/sim.yaml --out "$dir" --no-report "${resume[@]}")
  echo "${cmd[*]}" > "$out/$1.command"
  "${cmd[@]}"
  "$mech" "$dir" > "$dir/mechanisms.md"
}
sweep paper "$paper"
sweep fresh "$fresh"

{
  echo "# Evaluation sweep, $seeds seeds per plate"
  echo
  echo "$(date -u '+%Y-%m-%d %H:%M UTC'), commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown)$(git diff --quiet HEAD 2>/dev/null || echo ' (with uncommitted changes)')"
  echo "command: tools/eval/paper_plates.sh $seeds $out"
  for part in paper fresh; do
    echo
    echo "## $part plates"
    echo
    echo '```'
    echo "\$ $(cat "$out/$part.command")"
    cat "$out/$part/tables.txt"
    echo '```'
    echo
    echo "Failure tables by mechanism (\`$mech $out/$part\`):"
    echo
    cat "$out/$part/mechanisms.md"
  done
} > "$out/tables.md"
echo "tables: $out/tables.md"
