#!/usr/bin/env bash
# The paper's ablation in our simulator, plus the schedule-window sweep of issue 7:
#   collect → train every configuration with the same budget, for each training seed → evaluate every
#   checkpoint on every task (test seeds; windows also on validation seeds) → tables.
# Usage: bash deploy/ablation.sh [collect|train|eval|report|all]   (default all; finished work is skipped)
# Knobs: EPISODES demos per task (50), STEPS (1500), SEEDS ("0 1 2"), EVAL_EPISODES per task (50),
#        VAL_EPISODES per task (20), CONFIGS, WINDOWS ("1 2 5"; K = 10 is the paper schedule).
# Logs and results: runs/ablation/ (train-*.log, */checkpoint, eval-*.json, table.md).
set -euo pipefail
cd "$(dirname "$0")/.."
stage=${1:-all}
bin=.venv/bin/tacforcing
root=runs/ablation
data=data/demos32
EPISODES=${EPISODES:-50}; STEPS=${STEPS:-1500}; SEEDS=${SEEDS:-"0 1 2"}
EVAL_EPISODES=${EVAL_EPISODES:-50}; VAL_EPISODES=${VAL_EPISODES:-20}
CONFIGS=${CONFIGS:-"tacforcing base fixed_tactile no_eata"}; WINDOWS=${WINDOWS-"1 2 5"}  # set WINDOWS="" for none
VAL_SEED0=200000  # validation scenes; test scenes start at 100000; demonstrations use 0..EPISODES-1
mkdir -p "$root"

runs() {  # name config window
  for cfg in $CONFIGS; do echo "$cfg $cfg -"; done
  for w in $WINDOWS; do echo "tacforcing_w$w tacforcing $w"; done
}

if [[ $stage == collect || $stage == all ]]; then
  $bin collect --task all --episodes "$EPISODES" --out "$data" --image-size 32 --seed 0
fi
if [[ $stage == train || $stage == all ]]; then
  for seed in $SEEDS; do
    runs | while read -r name cfg w; do
      out="$root/$name-s$seed"
      [[ -f $out/checkpoint/meta.json ]] && grep -q "\"step\": $STEPS" "$out/checkpoint/meta.json" && continue
      window=(); [[ $w != - ]] && window=(--window "$w")
      $bin train --data "$data" --mode "$cfg" "${window[@]}" --steps "$STEPS" --seed "$seed" --out "$out" \
        > "$root/train-$name-s$seed.log" 2>&1 < /dev/null
    done
  done
fi
if [[ $stage == eval || $stage == all ]]; then
  for seed in $SEEDS; do
    runs | while read -r name cfg w; do
      ckpt="$root/$name-s$seed/checkpoint"; [[ -d $ckpt ]] || continue
      [[ -f $root/eval-$name-s$seed.json ]] || $bin eval --checkpoint "$ckpt" --task all \
        --episodes "$EVAL_EPISODES" --json "$root/eval-$name-s$seed.json" > "$root/eval-$name-s$seed.log" 2>&1 < /dev/null
      if [[ $w != - ]] && [[ ! -f $root/val/eval-$name-s$seed.json ]]; then
        mkdir -p "$root/val"
        $bin eval --checkpoint "$ckpt" --task all --episodes "$VAL_EPISODES" --seed0 $VAL_SEED0 \
          --json "$root/val/eval-$name-s$seed.json" > "$root/val/eval-$name-s$seed.log" 2>&1 < /dev/null
      fi
    done
  done
fi
if [[ $stage == report || $stage == all ]]; then
  .venv/bin/python -m tacforcing.server.evaluation.ablation_report "$root"
  [[ -d $root/val ]] && .venv/bin/python -m tacforcing.server.evaluation.ablation_report "$root/val"
fi
