#!/usr/bin/env bash
# Creates the Python virtualenvs the ground-station scripts and their tests use, from exact pins:
#   .venv       mavsdk 4 (native), mavsdk-grpc, pymavlink, MAVProxy (console), matplotlib, pytest
#   .venv-grpc  the classic gRPC API under its old import name (mavsdk==3.x), for unmodified old
#               scripts: mavsdk 4 took over the `mavsdk` import name, so it cannot share a venv.
#   .venv-ray   ray, for gcs-scripts/campaign_ray.py and its test (~285 MB, ~21 s to install;
#               MPC_SITL_NO_RAY=1 skips it and the Ray test skips with the reason).
# Installed with `pip install --no-deps`: every dependency is pinned in the requirements files.
# Idempotent: a venv whose requirements did not change is reused.
set -euo pipefail
cd "$(dirname "$0")/.."

py=${PYTHON:-}
if [ -z "$py" ]; then
    for c in python3.11 python3 python; do
        if command -v "$c" >/dev/null 2>&1; then py=$c; break; fi
    done
fi
"$py" -c 'import sys; assert sys.version_info >= (3, 11), sys.version' \
    || { echo "setup-python: need Python >= 3.11 (set PYTHON=...)" >&2; exit 1; }

# venv DIR REQUIREMENTS...: (re)create DIR when missing or when the pins changed.
venv() {
    local dir=$1; shift
    local stamp=$dir/.requirements.sha want
    want=$(cat "$@" | sha256sum | cut -d' ' -f1)
    if [ -x "$dir/bin/python" ] && [ "$(cat "$stamp" 2>/dev/null)" = "$want" ]; then
        return
    fi
    echo "setup-python: setting up $dir from $*"
    rm -rf "$dir"
    "$py" -m venv "$dir"
    for req in "$@"; do
        "$dir/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps -r "$req"
    done
    echo "$want" >"$stamp"
}
venv .venv gcs-scripts/requirements.txt gcs-scripts/requirements-mavproxy.txt
venv .venv-grpc gcs-scripts/requirements-grpc.txt
if [ "${MPC_SITL_NO_RAY:-0}" != 1 ]; then
    venv .venv-ray gcs-scripts/requirements-ray.txt
fi
