#!/usr/bin/env bash
# The Python client tests: real `mavsdk` (4.x and the classic 3.x gRPC API) and `pymavlink`
# against the real `sitl-plant` and `autopilot` processes on free loopback ports.
#
#   scripts/python-tests.sh                 # build the binaries, set up the venvs, run pytest
#   scripts/python-tests.sh -k square -x    # extra arguments go to pytest
#
# Needs Python >= 3.11 with venv + pip, and cargo. Creates (or reuses, while the pins are
# unchanged) `.venv` from gcs-scripts/requirements.txt (+ requirements-mavproxy.txt) and `.venv-grpc` from
# gcs-scripts/requirements-grpc.txt: mavsdk 4 took over the `mavsdk` import name, so the
# classic API (mavsdk==3.17.4) used by unmodified old scripts lives in its own venv.
# MPC_SITL_NO_BUILD=1 skips `cargo build`; MPC_SITL_BIN_DIR points at other binaries;
# MPC_SITL_REQUIRE_BINARIES=0 lets flight tests skip (instead of fail) on unusable binaries.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

./scripts/setup-python.sh

# The dev profile is optimised (and is what `cargo test --workspace` already built).
if [ "${MPC_SITL_NO_BUILD:-0}" != 1 ]; then
    cargo build --bins -p sitl-plant -p autopilot -p mpc-sitl
fi
export MPC_SITL_BIN_DIR=${MPC_SITL_BIN_DIR:-$root/target/debug}
export MPC_SITL_GRPC_PYTHON=$root/.venv-grpc/bin/python
[ -x "$root/.venv-ray/bin/python" ] && export MPC_SITL_RAY_PYTHON=$root/.venv-ray/bin/python
# We just built the binaries: a flight test must not turn into a skip because they lack the contract.
export MPC_SITL_REQUIRE_BINARIES=${MPC_SITL_REQUIRE_BINARIES:-1}

cd gcs-scripts
exec "$root/.venv/bin/python" -m pytest "$@"
