#!/usr/bin/env bash
# Runs every check of the workspace on a fresh machine: installs what is missing (apt packages,
# a Python venv with pinned packages), then formatting, lints, Rust tests, packaging and the
# Python tests that load the FMU with fmpy.
set -euo pipefail
cd "$(dirname "$0")/../.."
source tools/scripts/setup.sh
setup_apt
setup_python

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy"
cargo clippy --release --workspace --all-targets --quiet -- -D warnings

step "cargo test"
cargo test --release --workspace

step "package target/fmu/PrnnAbc.fmu"
cargo xtask fmu

step "pytest (fmpy, FMU Manipulation Toolbox, lxml)"
.venv/bin/python -m pytest -q tests/python
