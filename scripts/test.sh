#!/usr/bin/env bash
# Runs every test: formatting and lints, Rust unit and SITL integration tests, then the Python client
# tests (real mavsdk and pymavlink against real plant + autopilot processes).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
echo "== cargo fmt --check"; cargo fmt --all -- --check
echo "== cargo clippy"; cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo test (unit + SITL integration)"; cargo test --workspace
echo "== python client tests"; ./scripts/python-tests.sh
echo "== all tests passed in $(( $(date +%s) - start )) s"
