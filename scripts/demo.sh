#!/usr/bin/env bash
# The project's main job (README "Quick start", first line): build every FMU into fmus/,
# then run one closed loop of them (trajectory -> controller -> plant) through fmpy.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
# The FMUs ship a win64 library too: it needs the Rust target and mingw-w64 as its linker.
if ! dpkg -s gcc-mingw-w64-x86-64 >/dev/null 2>&1; then
    printf '\n==> apt-get install gcc-mingw-w64-x86-64 (the win64 library'"'"'s linker)\n'
    sudo=""
    if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
    $sudo apt-get update -q
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q gcc-mingw-w64-x86-64
fi
if command -v rustup >/dev/null 2>&1; then
    rustup target list --installed | grep -qx x86_64-pc-windows-gnu || rustup target add x86_64-pc-windows-gnu
fi
source scripts/venv.sh
printf '\n==> building every FMU into fmus/\n'
cargo run --release --bin robofmu -- build
cargo build --release --example scenario_params
printf "\n==> closed loop through fmpy: RR trajectory -> ARFBL -> the plant of table 5.3, sinusoidal disturbance\n"
.venv/bin/python examples/fmpy_closed_loop.py --arm rr --law arfbl --uncertain --out fmus/demo_rr_arfbl.png
