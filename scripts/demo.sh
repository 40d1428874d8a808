#!/usr/bin/env bash
# The project's main job (README "Quick start", first line).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cargo run --release --example arm_demo
