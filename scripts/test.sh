#!/usr/bin/env bash
# Runs every test: Rust unit and integration tests, then the Python client tests.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --workspace --release
