#!/usr/bin/env bash
# The project's main job (README "Quick start", first line): build what the demo needs and
# run one closed loop through fmpy (RR trajectory -> ARFBL -> the plant of table 5.3,
# sinusoidal disturbance).
#
# What the demo needs, and nothing more: the host's library, the `robofmu` tool and the
# scenario_params example, in one `cargo build` of cargo's release profile (the FMUs that
# `robofmu build` ships for every platform use the `fmu` profile: fat LTO, minutes per
# library); the FMUs packaged for this machine only into fmus/demo/ with that library;
# .venv with fmpy, numpy and matplotlib (requirements-demo.txt). The FMUs for linux64 and
# win64: `cargo run --release --bin robofmu -- build` (README, "What you do with it").
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
started=$SECONDS
step() { printf '\n==> %s  [%dm%02ds]\n' "$*" $(((SECONDS - started) / 60)) $(((SECONDS - started) % 60)); }

step ".venv from requirements-demo.txt (beside the build)"
mkdir -p target
REQUIREMENTS=requirements-demo.txt bash scripts/venv.sh > target/demo-venv.log 2>&1 &
venv_pid=$!
step "cargo build --release --lib --bin robofmu --example scenario_params"
cargo build --release --lib --bin robofmu --example scenario_params
if ! wait "$venv_pid"; then
    cat target/demo-venv.log
    echo "making .venv failed" >&2
    exit 1
fi
cat target/demo-venv.log && rm -f target/demo-venv.log
library="target/release/librobofmu.so"
case "$(uname -s)" in
    Darwin) library="target/release/librobofmu.dylib" ;;
    MINGW* | MSYS* | CYGWIN*) library="target/release/robofmu.dll" ;;
esac
step "the FMUs for this machine into fmus/demo/ (robofmu build --library $library)"
target/release/robofmu build --library "$library" --out fmus/demo
step "closed loop through fmpy: RR trajectory -> ARFBL -> the plant of table 5.3, sinusoidal disturbance"
ROBOFMU_FMU_DIR=fmus/demo .venv/bin/python examples/fmpy_closed_loop.py --arm rr --law arfbl --uncertain \
    --out fmus/demo/demo_rr_arfbl.png
step "done"
