#!/usr/bin/env bash
# The device check: on one accelerator, in one run, every figure that needs it, each as JSON in one
# folder:
#   bench_model.json   bench model --device D (scratch and VLM context encoders; bf16 on CUDA)
#   bench_serve.json   bench serve --device D (overhead, capacity with and without batching, floors)
#   train.json         a short training run on freshly recorded demonstrations (the log's last line)
#   episode.json       one closed-loop episode: tacforcing run against tacforcing serve of that checkpoint
#   summary.json       device, versions, and each step's seconds and exit status
#
#   bash deploy/gpu_check.sh                      # --device cuda: the real check, about 8 minutes
#   bash deploy/gpu_check.sh --device cpu --out DIR   # the same steps at small sizes (CI's dry run)
#   options: --vlm PATH (a local VLM folder for bench model; default: a tiny random one), --out DIR
#   (default: results/gpu_check/DATE-DEVICE), TACFORCING=path/to/tacforcing to pick the command.
set -euo pipefail
cd "$(dirname "$0")/.."

DEVICE=cuda
OUT=""
VLM=tiny
while [[ $# -gt 0 ]]; do
  case "$1" in
    --device) DEVICE="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --vlm) VLM="$2"; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "gpu_check.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [[ -z "${TACFORCING:-}" ]]; then
  if [[ -x .venv/bin/tacforcing ]]; then TACFORCING=.venv/bin/tacforcing; else TACFORCING=tacforcing; fi
fi
PYTHON="$(dirname "$(command -v "$TACFORCING")")/python"
[[ -x "$PYTHON" ]] || PYTHON=python3
OUT="${OUT:-results/gpu_check/$(date -u +%Y-%m-%d)-${DEVICE%%:*}}"
mkdir -p "$OUT"
export MUJOCO_GL="${MUJOCO_GL:-egl}"

# Sizes: the real check fills about 8 minutes of one GPU; the dry run only proves every step works.
if [[ "$DEVICE" == cpu ]]; then
  MODEL_ARGS=(--repeats 1 --quiet-only)
  SERVE_ARGS=(--quick --idle-levels 1 --repeats 1 --interleave 1 --stall-robots 0 --no-rerun-cost)
  EPISODES=2; STEPS=3; BATCH=4; IMAGE=16; MAX_STEPS=30
else
  MODEL_ARGS=(--repeats 30)
  SERVE_ARGS=(--rounds 200 --level-seconds 3 --repeats 2 --max-level 64)
  EPISODES=10; STEPS=300; BATCH=32; IMAGE=32; MAX_STEPS=0
fi

WORK="$(mktemp -d)"
SERVER_PID=""
cleanup() {
  if [[ -n "$SERVER_PID" ]] && kill -0 "$SERVER_PID" 2>/dev/null; then kill "$SERVER_PID"; wait "$SERVER_PID" || true; fi
  rm -rf "$WORK"
}
trap cleanup EXIT

STEPS_JSON="$WORK/steps.jsonl"
: > "$STEPS_JSON"
step() {  # step NAME COMMAND...: run it, log to OUT/NAME.log, record its seconds and status
  local name="$1"; shift
  local start ms status=0
  start=$(date +%s%N)
  echo "== $name: $*"
  "$@" > "$OUT/$name.log" 2>&1 || status=$?
  ms=$(( ($(date +%s%N) - start) / 1000000 ))
  printf '{"step": "%s", "seconds": %d.%03d, "status": %d}\n' "$name" $((ms / 1000)) $((ms % 1000)) "$status" >> "$STEPS_JSON"
  if [[ $status -ne 0 ]]; then echo "   failed ($status), log: $OUT/$name.log"; tail -5 "$OUT/$name.log"; fi
  return 0
}

free_port() { "$PYTHON" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

# Inside `step` a function runs with errexit off: every command is chained, the first failure ends it.
train_run() {
  "$TACFORCING" collect --task lift_can --episodes "$EPISODES" --out "$WORK/demos" --image-size "$IMAGE" &&
    "$TACFORCING" train --data "$WORK/demos" --out "$WORK/run" --preset small --steps "$STEPS" \
      --batch-size "$BATCH" --val-every "$STEPS" --device "$DEVICE" &&
    tail -n 1 "$WORK/run/log.jsonl" > "$OUT/train.json"
}

served_episode() {
  local grpc zmq
  grpc=$(free_port); zmq=$(free_port)
  "$TACFORCING" serve --checkpoint "$WORK/run/checkpoint" --device "$DEVICE" --grpc-port "$grpc" \
    --zmq-port "$zmq" --metrics-port -1 &
  SERVER_PID=$!
  local health
  health="$(dirname "$(command -v "$TACFORCING")")/tacforcing-health"
  until "$health" --port "$grpc" --timeout 1 >/dev/null 2>&1; do  # SERVING: the model is loaded
    kill -0 "$SERVER_PID" || return 1
    sleep 0.2
  done
  local limit=() status=0
  if [[ "$MAX_STEPS" -gt 0 ]]; then limit=(--max-steps "$MAX_STEPS"); fi
  "$TACFORCING" run --task lift_can --server "127.0.0.1:$zmq" --transport zmq --episodes 1 \
    --image-size "$IMAGE" "${limit[@]}" --json "$OUT/episode.json" || status=$?
  kill "$SERVER_PID"; wait "$SERVER_PID" || true; SERVER_PID=""
  # 3: the episode ran through the served model but was cut short (a briefly trained model's first
  # commands can be refused by the robot's step limit): the path works; 4 and others: it does not.
  if [[ "$status" -eq 3 ]]; then return 0; fi
  return "$status"
}

step bench_model "$TACFORCING" bench model --device "$DEVICE" --vlm "$VLM" --json "$OUT/bench_model.json" "${MODEL_ARGS[@]}"
step bench_serve "$TACFORCING" bench serve --device "$DEVICE" --json "$OUT/bench_serve.json" "${SERVE_ARGS[@]}"
step train train_run
step episode served_episode

"$PYTHON" - "$OUT" "$DEVICE" "$STEPS_JSON" <<'EOF'
import json, platform, sys
from pathlib import Path

out, device, steps = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3])
summary = {"device": device, "python": platform.python_version(), "steps": [json.loads(l) for l in steps.read_text().splitlines()]}
try:
    import torch

    summary["torch"] = torch.__version__
    if device.startswith("cuda") and torch.cuda.is_available():
        summary["gpu"] = torch.cuda.get_device_name(0)
        summary["bf16"] = torch.cuda.is_bf16_supported()
except ImportError:
    summary["torch"] = None
summary["ok"] = all(s["status"] == 0 for s in summary["steps"])
(out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
print(json.dumps(summary, indent=2))
sys.exit(0 if summary["ok"] else 1)
EOF
