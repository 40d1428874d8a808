#!/usr/bin/env bash
# The project's main job (README "Quick start", first line): build every FMU into fmus/,
# then run one closed loop of them (trajectory -> controller -> plant) through fmpy.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source scripts/venv.sh
printf '\n==> building every FMU into fmus/\n'
cargo run --release --bin robofmu -- build
cargo build --release --example scenario_params
printf "\n==> closed loop through fmpy: RR trajectory -> ARFBL -> the plant of table 5.3, sinusoidal disturbance\n"
.venv/bin/python examples/fmpy_closed_loop.py --arm rr --law arfbl --uncertain --out fmus/demo_rr_arfbl.png
