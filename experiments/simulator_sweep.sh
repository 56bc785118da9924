#!/usr/bin/env bash
# The simulator's ceilings, the figures every learned arm is read against (docs/testbed.md):
# the information-latency oracle (the reactive expert reading touch every R steps), its precision
# envelope (noise on the executed commands), the best touch-free plan and the leak probe.
#   bash experiments/simulator_sweep.sh [TASK ...]    (default: every task)
# Resumable: a finished result file of the current simulator version is kept, an interrupted one
# or one of an older version is redone. EPISODES (200) test
# episodes per condition from SEED0 (2000000), seeds no tuning used. Then: python -m experiments.pages
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-.venv/bin/python}
out=results/simulator
episodes=${EPISODES:-200}
seed0=${SEED0:-2000000}
mkdir -p "$out"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MUJOCO_GL=${MUJOCO_GL:-egl}
tasks=${*:-$("$py" -c "from tacforcing.sim import TASKS; print(' '.join(TASKS))")}

current() {  # current FILE: the file is a record of this simulator version
  "$py" -c "import json, sys; from tacforcing.sim.spec import SIMULATOR_VERSION as v
sys.exit(json.load(open(sys.argv[1]))[0].get('simulator') != v)" "$1" 2>/dev/null
}

run() {  # run NAME MODULE ARGS...: writes $out/NAME.json unless this simulator's record is there
  local file="$out/$1.json" module=$2
  shift 2
  [ -s "$file" ] && current "$file" && return 0
  echo "[simulator_sweep] $file" >&2
  "$py" -m "$module" "$@" --json "$file.part" >/dev/null && mv "$file.part" "$file"
}

for task in $tasks; do
  common=(--task "$task" --episodes "$episodes" --seed0 "$seed0")
  for refresh in step block 10 15 25 chunk never; do
    run "${task}_refresh_${refresh}" tacforcing.sim.expert_eval "${common[@]}" --tune-episodes 0 --touch-refresh "$refresh"
  done
  for noise in "1 0" "2 0" "0 0.5" "0 1" "2 1"; do
    read -r grip arm <<<"$noise"
    run "${task}_noise_grip${grip}_arm${arm}" tacforcing.sim.expert_eval "${common[@]}" --tune-episodes 0 \
      --grip-noise-mm "$grip" --arm-noise-mm "$arm"
  done
  run "${task}_touch_free" tacforcing.sim.expert_eval "${common[@]}" --tune-episodes 50
  run "${task}_leak_probe" tacforcing.sim.leak_probe --task "$task" --train-episodes 150 --test-episodes 50
  run "${task}_touch_study" tacforcing.sim.touch_study --task "$task"
  run "${task}_leak_probe_replay" tacforcing.sim.leak_probe --task "$task" --train-episodes 150 --test-episodes 50 \
    --rollout expert-replay
done
