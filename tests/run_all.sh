#!/usr/bin/env bash
# Every test, from a clone: installs the package with its test extras, then
# runs the Rust suite (cargo) and the Python suite (pytest). Any failure stops
# it with that failure's exit code; pytest's 5 (no test collected) is one.
#
# The wheel and the Rust tests are two builds of the crate. The wheel's last
# step compiles the crate as one codegen unit, on one core, so the Rust tests'
# build runs beside pip's, on the other core, instead of after it.
set -euo pipefail
cd "$(dirname "$0")/.."

cargo test --profile ci --no-run --quiet &
rust_build=$!
# If pip fails, the Rust build is not left running behind.
trap 'kill "$rust_build" 2>/dev/null || true' EXIT

python -m pip install ".[test]"
wait "$rust_build"
cargo test --profile ci
python -m pytest
