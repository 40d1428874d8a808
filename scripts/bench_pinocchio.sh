#!/usr/bin/env bash
# UR10 forward dynamics, Pinocchio's C++ core against ours, timed on the same machine in
# the same minutes (issue 2): `bash scripts/bench_pinocchio.sh`. Not a test.
#
#  1. .venv (scripts/venv.sh) plus Eigen's headers (benches/pinocchio/requirements.txt).
#  2. Builds examples/fd_timing.rs (release) and benches/pinocchio/ur10_fd.cpp with
#     g++ -O3 -march=native against the Pinocchio headers of the pinned `pin` wheel.
#  3. Saves the UR10 as tests/python/pinocchio_arms.py builds it, and the state.
#  4. ROUNDS rounds (default 5), pinned to CPU (default 1): Pinocchio C++ and ours, in
#     alternating order, then pin.aba from Python. Each program times R repeats of N calls.
#  5. benches/pinocchio/report.py checks every route's q̈ and prints the Markdown table.
#
# Environment: ROUNDS, CPU, ITERATIONS (N, default 1000), REPEATS (R, default 201), CXX
# (default g++).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

ROUNDS="${ROUNDS:-5}"
CPU="${CPU:-1}"
ITERATIONS="${ITERATIONS:-1000}"
REPEATS="${REPEATS:-201}"
OUT=target/pinbench

step() { printf '\n==> %s\n' "$*" >&2; }
fail() { printf 'bench_pinocchio: %s\n' "$*" >&2; exit 1; }

CXX="${CXX:-g++}"
for tool in "$CXX" taskset cargo; do
    command -v "$tool" >/dev/null 2>&1 || fail "$tool not found"
done

# --- 1. Python environment and Eigen -----------------------------------------------------
source scripts/venv.sh >&2
.venv/bin/python -m pip install --disable-pip-version-check --no-input -q -r benches/pinocchio/requirements.txt \
    || fail "could not install benches/pinocchio/requirements.txt into .venv"
PREFIX="$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix"
for header in pinocchio/multibody.hpp eigen3/Eigen/Core boost/version.hpp; do
    [ -f "$PREFIX/include/$header" ] || fail "$PREFIX/include/$header missing: is \`pin\` installed in .venv?"
done

# --- 2. Builds ---------------------------------------------------------------------------
mkdir -p "$OUT"
step "cargo build --release --example fd_timing"
cargo build --release --example fd_timing || fail "cargo build --release --example fd_timing failed"

step "$CXX -O3 -march=native benches/pinocchio/ur10_fd.cpp"
# Header-only Pinocchio: its algorithms are compiled here with these flags. The defines are
# those the wheel's CMake target pinocchio::pinocchio_headers requires; Boost.Serialization
# (for Model::loadFromText) is the wheel's library. -w: GCC 12 warns about Eigen's AVX-512
# code inlined from the headers (-Warray-bounds, -Wstringop-overread), which -isystem
# cannot silence; ur10_fd.cpp itself compiles clean with -Wall -Wextra.
if ! "$CXX" -std=c++17 -O3 -march=native -DNDEBUG -w \
    -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
    -isystem "$PREFIX/include" -isystem "$PREFIX/include/eigen3" \
    benches/pinocchio/ur10_fd.cpp -o "$OUT/ur10_fd" \
    -L "$PREFIX/lib" -Wl,-rpath,"$(realpath "$PREFIX/lib")" -lboost_serialization \
    >"$OUT/compile.log" 2>&1; then
    tail -n 40 "$OUT/compile.log" >&2
    fail "compiling benches/pinocchio/ur10_fd.cpp failed (full log: $OUT/compile.log)"
fi

# --- 3. Model and state ------------------------------------------------------------------
step "UR10 model and state from tests/python/pinocchio_arms.py"
.venv/bin/python benches/pinocchio/ur10_pinocchio.py export "$OUT" || fail "exporting the UR10 model failed"
# shellcheck source=/dev/null
source "$OUT/state.env" # Q, QD, TAU, QDD
STATE=(--q "$Q" --qd "$QD" --tau "$TAU" --iterations "$ITERATIONS" --repeats "$REPEATS")

# --- 4. Interleaved rounds ---------------------------------------------------------------
pinocchio_cpp() { taskset -c "$CPU" "$OUT/ur10_fd" "$OUT/ur10_model.txt" "${STATE[@]}"; }
robofmu() { taskset -c "$CPU" target/release/examples/fd_timing "${STATE[@]}"; }
pinocchio_python() { taskset -c "$CPU" .venv/bin/python benches/pinocchio/ur10_pinocchio.py time "${STATE[@]}"; }

LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"
rm -rf "$OUT/rounds"
mkdir -p "$OUT/rounds"
for round in $(seq 1 "$ROUNDS"); do
    step "round $round of $ROUNDS (CPU $CPU, $REPEATS × $ITERATIONS calls per route)"
    if [ $((round % 2)) -eq 1 ]; then order=(pinocchio_cpp robofmu); else order=(robofmu pinocchio_cpp); fi
    for program in "${order[@]}" pinocchio_python; do
        "$program" >"$OUT/rounds/round${round}_$program.txt" || fail "$program failed in round $round"
    done
done

# --- 5. Check and table ------------------------------------------------------------------
step "report"
{
    printf '%s, %s, %s rounds on CPU %s (load average before: %s)\n\n' \
        "$(date -u +%Y-%m-%d)" "$(lscpu | sed -n 's/^Model name: *//p' | head -n 1), $(nproc) CPUs" \
        "$ROUNDS" "$CPU" "$LOAD_BEFORE"
    .venv/bin/python benches/pinocchio/report.py "$QDD" "$OUT"/rounds/*.txt
} | tee "$OUT/table.md"
