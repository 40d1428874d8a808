#!/usr/bin/env bash
# The project's test command: `bash scripts/test.sh` (what .ci/run runs).
#
#  1. Python environment: .venv in the repo root with requirements.txt installed. Re-installs
#     only when requirements.txt (or the interpreter) changed since the last install.
#  2. Rust: rustfmt check, clippy with warnings as errors, nextest (or cargo test), doctests.
#  3. Artefacts the Python tests use: FMUs (once the CLI exists) and the dynamics dump.
#  4. pytest over tests/python; "no tests collected" (exit 5) is a failure.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

step() { printf '\n==> %s\n' "$*"; }

# --- 1. Python environment ---------------------------------------------------------------
PYTHON="${PYTHON:-python3}"
VENV=.venv
STAMP="$VENV/.requirements.stamp"

if ! "$VENV/bin/python" -c 'import sys' >/dev/null 2>&1; then
    step "creating $VENV with $("$PYTHON" --version 2>&1)"
    rm -rf "$VENV"
    "$PYTHON" -m venv "$VENV"
fi
want="$(sha256sum requirements.txt | cut -d' ' -f1) $("$VENV/bin/python" -c 'import sys; print(sys.version)' | head -1)"
if [ "$(cat "$STAMP" 2>/dev/null || true)" != "$want" ]; then
    step "installing requirements.txt into $VENV"
    "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input -q -r requirements.txt
    printf '%s\n' "$want" > "$STAMP"
else
    step "$VENV is up to date with requirements.txt"
fi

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
# >>> FMU build step: builds every FMU into fmus/ for the fmpy / libcosim tests. <<<
if [ -f src/bin/robofmu.rs ]; then
    step "cargo run --release --bin robofmu -- build"
    cargo run --release --bin robofmu -- build
fi
# <<< end of FMU build step >>>

# The Pinocchio oracle runs this example itself; building it here keeps compile errors
# in this log and compile time out of pytest's.
step "cargo build --release --example dynamics_dump"
cargo build --release --example dynamics_dump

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
