#!/usr/bin/env bash
# The project's test command: `bash scripts/test.sh` (what .ci/run runs).
#
#  1. Python environment: .venv with requirements.txt (scripts/venv.sh).
#  2. Rust: rustfmt check, clippy with warnings as errors, nextest (or cargo test), doctests.
#  3. Artefacts the Python tests use: every FMU, the dynamics and closed-loop dumps.
#  4. pytest over tests/python; "no tests collected" (exit 5) is a failure.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

step() { printf '\n==> %s\n' "$*"; }

# --- 1. Python environment ---------------------------------------------------------------
source scripts/venv.sh

# --- 2. Rust -----------------------------------------------------------------------------
step "cargo fmt --all -- --check"
cargo fmt --all -- --check

step "cargo clippy --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings

if command -v cargo-nextest >/dev/null 2>&1; then
    step "cargo nextest run --workspace"
    cargo nextest run --workspace
else
    step "cargo test --workspace (cargo-nextest not found)"
    cargo test --workspace
fi

step "cargo test --doc --workspace"
cargo test --doc --workspace

# --- 3. Artefacts for the Python tests ---------------------------------------------------
# Every FMU into fmus/ for the fmpy / libcosim tests.
step "cargo run --release --bin robofmu -- build"
cargo run --release --bin robofmu -- build

# The shipped library under valgrind memcheck: leaks and invalid accesses fail the run.
step "bash scripts/memcheck.sh"
bash scripts/memcheck.sh

# The Pinocchio oracle and the FMU-vs-native tests run these examples themselves; building
# them here keeps compile errors in this log and compile time out of pytest's.
step "cargo build --release --example dynamics_dump --example closed_loop_dump"
cargo build --release --example dynamics_dump --example closed_loop_dump

# --- 4. Python tests ---------------------------------------------------------------------
step "pytest tests/python"
rc=0
"$VENV/bin/python" -m pytest tests/python -q || rc=$?
if [ "$rc" -eq 5 ]; then
    echo "pytest collected no tests: failing (tests/python must not be empty)" >&2
    exit 1
fi
if [ "$rc" -ne 0 ]; then
    exit "$rc"
fi
step "all checks passed"
