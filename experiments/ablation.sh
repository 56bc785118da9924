#!/usr/bin/env bash
# The ablation in our simulator: the paper's four arms plus strict isolation and the
# schedule window chosen on validation seeds, every arm under one protocol (same demonstrations, same
# steps, same progress sampling, same chunk starts, same expert evaluations per chunk), several
# training seeds, paired test episodes.
#   bash experiments/ablation.sh [collect|train|eval|continuity|report|all]      (default all)
# Resumable from what is committed: a run whose results/runs/eval-<arm>-s<seed>.json exists is
# skipped whole; an interrupted training resumes from its train_state.pt; finished checkpoints are kept.
# Knobs: ABLATION_CODE (the frozen commit), ABLATION_CODE_DIR (its worktree, .ablation-code),
#        STEPS (6000, the budget from the pilot's learning curves), SEEDS ("0 1 2"), EVAL_EPISODES per task (100),
#        VAL_EPISODES per task (20), ARMS, WINDOWS ("5"), JOBS parallel runs (2, one thread each),
#        PROTOCOL (the flags every arm shares), DEVICE (cpu), CONTINUITY ("0 5": the continuity stage's C values).
# The continuity stage (an inference setting, so no training): the paper arms' checkpoints evaluated
# on the test seeds with chunk-start continuity C (--continuity-actions) and, as its paired control
# on the same machine and code, C = 0 -> eval-<arm>_c<C>-s<seed>.json. It runs on the current
# checkout (the frozen commits predate the setting) and uses the seeds whose checkpoint is here
# (runs/ablation/<arm>-s<seed>/checkpoint, or seed 0's committed one).
set -euo pipefail
cd "$(dirname "$0")/.."
stage=${1:-all}

# Every run of the sweep uses one frozen code version, whatever main has become since: training and
# evaluation run from a worktree of ABLATION_CODE (the commit seed 0 of every arm was trained and
# evaluated with), sharing data/ and runs/, and committed results are synced both ways. The report
# stage reads results only, so it runs on the current checkout.
# Later sweeps, each the four arms with one input change, frozen at the commit that introduced it
# (its own worktree); one sweep per invocation, WINDOWS="" by default:
#   _la  (ARMS="base_la fixed_tactile_la no_eata_la tacforcing_la"): the context also reads the last
#        commanded action (--last-action-input, commit 41e778a)
#   _rel (ARMS="base_rel fixed_tactile_rel no_eata_rel tacforcing_rel"): and the expert writes
#        actions as offsets from it (--relative-actions, commit 9855bbd: c4d1886 introduced it, 9855bbd taught this script its arms)
ABLATION_LA_CODE=${ABLATION_LA_CODE:-41e778a77788b674664d93305d0e69307eb9e546}
ABLATION_REL_CODE=${ABLATION_REL_CODE:-9855bbdb8598491c6a9e67aa6e55003d2a2bd811}
sweep_of() { case $1 in *_la) echo la ;; *_rel) echo rel ;; *) echo first ;; esac; }
sweeps=$(for a in ${ARMS:-base}; do sweep_of "$a"; done | sort -u | paste -sd " ")
(( $(wc -w <<< "$sweeps") == 1 )) || { echo "ARMS: arms of one sweep only (each has its own code version): $sweeps" >&2; exit 2; }
case $sweeps in
  la) ABLATION_CODE=${ABLATION_CODE:-$ABLATION_LA_CODE}; ABLATION_CODE_DIR=${ABLATION_CODE_DIR:-.ablation-code-la} ;;
  rel) ABLATION_CODE=${ABLATION_CODE:-$ABLATION_REL_CODE}; ABLATION_CODE_DIR=${ABLATION_CODE_DIR:-.ablation-code-rel} ;;
esac
[[ $sweeps == first ]] || export WINDOWS=${WINDOWS-}  # the window study is the first sweep's
ABLATION_CODE=${ABLATION_CODE:-9cb149b964f61842645a4b8aa9145ac2d4cafe1c}
if [[ -z ${ABLATION_FROZEN:-} && $stage != report && $stage != continuity && $(git rev-parse HEAD) != "$ABLATION_CODE" ]]; then
  code=${ABLATION_CODE_DIR:-.ablation-code}
  [[ -d $code ]] || git worktree add --detach "$code" "$ABLATION_CODE"
  if [[ ! -x $code/.venv/bin/tacforcing ]]; then
    python3 -m venv "$code/.venv"
    "$code/.venv/bin/python" -c "import torch" 2>/dev/null || "$code/.venv/bin/pip" install -q torch==2.13.0
    "$code/.venv/bin/pip" install -q -e "$code[server,sim]"
  fi
  for shared in data runs; do mkdir -p "$shared"; [[ -e $code/$shared ]] || ln -s "$PWD/$shared" "$code/$shared"; done
  mkdir -p "$code/deploy/results/runs" && cp -r results/runs/. "$code/deploy/results/runs/"
  STEPS=${STEPS:-6000} ABLATION_FROZEN=1 bash "$code/deploy/ablation.sh" "$stage"  # that commit's default was 4000
  cp -r "$code/deploy/results/runs/." results/runs/
  [[ ! -d $code/deploy/results/checkpoints ]] || cp -r "$code/deploy/results/checkpoints/." results/checkpoints/
  [[ $stage != all ]] || bash "$0" report
  exit 0
fi
bin=.venv/bin/tacforcing
py=.venv/bin/python
root=runs/ablation; results=results; data=data/demos32v2
STEPS=${STEPS:-6000}; SEEDS=${SEEDS:-"0 1 2"}; EVAL_EPISODES=${EVAL_EPISODES:-100}; VAL_EPISODES=${VAL_EPISODES:-20}
ARMS=${ARMS:-"base fixed_tactile no_eata tacforcing tacforcing_strict"}; WINDOWS=${WINDOWS-"5"}
JOBS=${JOBS:-2}; DEVICE=${DEVICE:-cpu}
PROTOCOL=${PROTOCOL:-"--progress-power 2 --start-stride 5 --preset small"}
TEST_SEED0=300000  # fresh test scenes; validation scenes start at 200000; demonstrations use 0..49
VAL_SEED0=200000
mkdir -p "$root" "$results/runs"
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE  # JOBS processes share the cores without spinning

arm_flags() {  # arm -> train flags; ARM_la, ARM_rel: the later sweeps' input changes (above)
  local arm=$1 extra=""
  if [[ $arm == *_la ]]; then arm=${arm%_la}; extra=" --last-action-input"; fi
  if [[ $arm == *_rel ]]; then arm=${arm%_rel}; extra=" --relative-actions"; fi
  case $arm in
    tacforcing_strict) echo "--mode tacforcing --strict-isolation$extra" ;;
    tacforcing_w*) echo "--mode tacforcing --window ${arm#tacforcing_w}$extra" ;;
    *) echo "--mode $arm$extra" ;;
  esac
}
arms() { for a in $ARMS; do echo "$a"; done; for w in $WINDOWS; do echo "tacforcing_w$w"; done; }
committed() { [[ -f $results/runs/eval-$1-s$2.json ]]; }
trained() { [[ -f $root/$1-s$2/checkpoint/meta.json ]] && grep -q "\"step\": $STEPS" "$root/$1-s$2/checkpoint/meta.json"; }
throttle() { while (( $(jobs -rp | wc -l) >= JOBS )); do wait -n || true; done; }

train_one() {  # arm seed
  # shellcheck disable=SC2046
  $bin train --data "$data" $(arm_flags "$1") $PROTOCOL --steps "$STEPS" --seed "$2" --device "$DEVICE" \
    --out "$root/$1-s$2" > "$root/train-$1-s$2.log" 2>&1 < /dev/null
}
eval_one() {  # arm seed: test seeds -> the committed slim record (and seed 0's checkpoint of the paper arms)
  local ckpt=$root/$1-s$2/checkpoint
  $bin eval --checkpoint "$ckpt" --task all --episodes "$EVAL_EPISODES" --seed0 $TEST_SEED0 \
    --json "$root/eval-$1-s$2.json" > "$root/eval-$1-s$2.log" 2>&1 < /dev/null
  $py -m experiments.ablation_stats "$root/eval-$1-s$2.json" "$ckpt" "$results/runs/eval-$1-s$2.json"
  if [[ $2 == 0 && " base fixed_tactile no_eata tacforcing tacforcing_la tacforcing_rel " == *" $1 "* ]]; then
    mkdir -p "$results/checkpoints/$1" && cp "$ckpt"/* "$results/checkpoints/$1/"
  fi
  if [[ $1 == tacforcing_w* || $1 == tacforcing || $1 == *_la || $1 == *_rel ]]; then  # chosen on validation
    mkdir -p "$root/val" "$results/runs/val"
    $bin eval --checkpoint "$ckpt" --task all --episodes "$VAL_EPISODES" --seed0 $VAL_SEED0 \
      --json "$root/val/eval-$1-s$2.json" > "$root/val/eval-$1-s$2.log" 2>&1 < /dev/null
    $py -m experiments.ablation_stats "$root/val/eval-$1-s$2.json" "$ckpt" "$results/runs/val/eval-$1-s$2.json"
  fi
}

if [[ $stage == collect || $stage == all ]]; then
  $bin collect --task all --episodes 50 --out "$data" --image-size 32 --seed 0
fi
if [[ $stage == train || $stage == all ]]; then
  for seed in $SEEDS; do for arm in $(arms); do
    committed "$arm" "$seed" || trained "$arm" "$seed" || { throttle; train_one "$arm" "$seed" & }
  done; done
  wait
fi
if [[ $stage == eval || $stage == all ]]; then
  for seed in $SEEDS; do for arm in $(arms); do
    committed "$arm" "$seed" || ! trained "$arm" "$seed" || { throttle; eval_one "$arm" "$seed" & }
  done; done
  wait
fi
if [[ $stage == continuity ]]; then
  continuity_one() {  # arm seed C checkpoint
    local name=$1_c$3
    $bin eval --checkpoint "$4" --task all --episodes "$EVAL_EPISODES" --seed0 $TEST_SEED0 --continuity-actions "$3" \
      --json "$root/eval-$name-s$2.json" > "$root/eval-$name-s$2.log" 2>&1 < /dev/null
    $py -m experiments.ablation_stats "$root/eval-$name-s$2.json" "$4" "$results/runs/eval-$name-s$2.json"
  }
  for seed in $SEEDS; do for arm in base fixed_tactile no_eata tacforcing; do
    ckpt=$root/$arm-s$seed/checkpoint
    [[ -f $ckpt/meta.json || $seed != 0 ]] || ckpt=$results/checkpoints/$arm
    [[ -f $ckpt/meta.json ]] || { echo "continuity: no checkpoint of $arm seed $seed here (skipped)"; continue; }
    for c in ${CONTINUITY:-0 5}; do
      committed "${arm}_c$c" "$seed" || { throttle; continuity_one "$arm" "$seed" "$c" "$ckpt" & }
    done
  done; done
  wait
fi
if [[ $stage == report || $stage == all ]]; then
  $py -m experiments.ablation_report "$results/runs"
  $py -m experiments.ablation_plot "$results/runs" "$results/ablation.png"
  if compgen -G "$results/runs/eval-*_c[0-9]*-s*.json" > /dev/null; then
    $py -m experiments.ablation_plot "$results/runs" "$results/continuity.png" '*_c[0-9]*'
  fi
  $py -m experiments.pages  # docs/results.md, docs/benchmarks.md and the README's summary
fi
