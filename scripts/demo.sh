#!/usr/bin/env bash
# Set up and run the demo (scenario S1) on a fresh machine: builds the workspace, creates the Python
# virtualenv with the pinned client packages (for the ground-station scripts), then flies the "MPC"
# letters mission in lockstep SITL and prints the summary. Extra arguments go to `mpc-sitl demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "cargo not found: install the Rust toolchain (rustup)"; exit 1; }
./scripts/setup-python.sh
cargo run --release -- demo "$@"
