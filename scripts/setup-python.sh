#!/usr/bin/env bash
# Creates .venv (and .venv-grpc for the classic gRPC MAVSDK API) from the pinned requirements.
# Idempotent: a venv whose requirements file did not change is left as it is.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
make_venv() { # dir requirements
  local dir=$1 req=$2 stamp=$1/.requirements.sha
  [ -f "$req" ] || return 0
  local sum; sum=$(sha256sum "$req" | cut -d' ' -f1)
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$sum" ]; then return 0; fi
  echo "setting up $dir from $req"
  "$PY" -m venv "$dir"
  "$dir/bin/pip" install --quiet --disable-pip-version-check -r "$req"
  echo "$sum" > "$stamp"
}
make_venv .venv gcs-scripts/requirements.txt
make_venv .venv-grpc gcs-scripts/requirements-grpc.txt
