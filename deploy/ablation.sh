#!/usr/bin/env bash
# The paper's ablation in our simulator: collect → train four configurations with identical budgets →
# evaluate each on every task. Logs and results land in runs/ablation/. Usage:
#   bash deploy/ablation.sh [collect|train|eval|all]   (default all; stages skip finished work)
# Budget knobs: EPISODES (demos per task, 50), STEPS (2500), EVAL_EPISODES (50), SEED (0).
set -euo pipefail
cd "$(dirname "$0")/.."
stage=${1:-all}
bin=.venv/bin/tacforcing
root=runs/ablation
data=data/demos32
EPISODES=${EPISODES:-50}; STEPS=${STEPS:-2500}; EVAL_EPISODES=${EVAL_EPISODES:-50}; SEED=${SEED:-0}
CONFIGS=${CONFIGS:-"tacforcing base fixed_tactile no_eata"}
mkdir -p "$root"

if [[ $stage == collect || $stage == all ]]; then
  $bin collect --task all --episodes "$EPISODES" --out "$data" --image-size 32 --seed 0
fi
if [[ $stage == train || $stage == all ]]; then
  for cfg in $CONFIGS; do
    $bin train --data "$data" --config "$cfg" --steps "$STEPS" --seed "$SEED" --out "$root/$cfg-s$SEED" \
      > "$root/train-$cfg-s$SEED.log" 2>&1
  done
fi
if [[ $stage == eval || $stage == all ]]; then
  for cfg in $CONFIGS; do
    $bin eval --checkpoint "$root/$cfg-s$SEED/checkpoint" --task all --episodes "$EVAL_EPISODES" \
      --json "$root/eval-$cfg-s$SEED.json" > "$root/eval-$cfg-s$SEED.log" 2>&1
  done
fi
