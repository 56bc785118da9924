#!/usr/bin/env bash
# One entry point for a fresh machine: sets up everything, then runs the demo or the tests.
#   bash deploy/quickstart.sh demo [tacforcing demo options]
#   bash deploy/quickstart.sh test [pytest options]   (ruff check, ruff format --check, stale-protobuf check, pytest)
# Environment: TACFORCING_VENV (default .venv), PYTHON (default python3).
set -euo pipefail
cd "$(dirname "$0")/.."
job=${1:-}; shift || true
venv=${TACFORCING_VENV:-.venv}
python=${PYTHON:-python3}

need_system_packages() {
  # Offscreen MuJoCo rendering needs EGL (or OSMesa) and GL from the system.
  ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' && ldconfig -p 2>/dev/null | grep -q 'libGL.so.1' && return 1
  return 0
}

sudo_cmd=""; [ "$(id -u)" = 0 ] || sudo_cmd="sudo"
if need_system_packages && command -v apt-get >/dev/null; then
  echo "[quickstart] installing EGL/OSMesa system libraries"
  $sudo_cmd apt-get update -qq && $sudo_cmd env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
    libegl1 libgl1 libgles2 libosmesa6 >/dev/null
fi

# The session-affine routing test runs a real nginx in front of two replicas (deploy/nginx/).
# RUNLEVEL=1: the package's own service is not started (the test runs its own nginx on loopback).
if [ "$job" = test ] && ! command -v nginx >/dev/null && [ ! -x /usr/sbin/nginx ] && command -v apt-get >/dev/null; then
  echo "[quickstart] installing nginx (the proxy of tests/serving/test_affinity_proxy.py)"
  { $sudo_cmd apt-get update -qq && $sudo_cmd env DEBIAN_FRONTEND=noninteractive RUNLEVEL=1 apt-get install -y -qq \
    nginx >/dev/null; } || echo "[quickstart] nginx could not be installed: that test will be skipped, saying so"
fi

if [ ! -x "$venv/bin/python" ]; then
  echo "[quickstart] creating $venv"
  "$python" -m venv "$venv"
fi
pip="$venv/bin/python -m pip"
# Ask for the CPU wheel explicitly: an unpinned torch would pull a multi-GB CUDA build.
if ! "$venv/bin/python" -c "import torch" 2>/dev/null; then
  echo "[quickstart] installing torch==2.13.0"
  $pip install -q torch==2.13.0
fi
# The tests also build a tiny VLM (the vlm extra) and write LeRobot folders; the demo needs neither.
extras="server,sim,viz,dev"; [ "$job" = test ] && extras="$extras,vlm,lerobot"
$pip install -q -e ".[$extras]"

case "$job" in
  demo) exec "$venv/bin/tacforcing" demo "$@" ;;
  test)
    # CI guards before the tests: lint, formatting, generated protocol code, then pytest (golden numerics included).
    "$venv/bin/ruff" check .
    "$venv/bin/ruff" format --check .
    "$venv/bin/python" protos/generate.py --check
    exec "$venv/bin/python" -m pytest "$@" ;;
  *) echo "usage: bash deploy/quickstart.sh demo|test [args]" >&2; exit 2 ;;
esac
