#!/usr/bin/env bash
# Forward dynamics, Pinocchio's C++ core against ours, timed on the same machine in the
# same minutes: `bash scripts/bench_pinocchio.sh`. Not a test.
#
#  1. .venv (scripts/venv.sh) plus Eigen's headers (benches/pinocchio/requirements.txt).
#  2. Builds examples/fd_timing.rs (the `fmu` profile) and benches/pinocchio/forward_dynamics.cpp
#     with g++ -O3 -march=native against the Pinocchio headers of the pinned `pin` wheel.
#  3. Per arm (benches/pinocchio/arms.py: the DH UR10 of tests/python/pinocchio_arms.py,
#     and the UR5 and the Panda's arm chain from example-robot-data's URDFs, which both
#     sides load), saves Pinocchio's model and the state.
#  4. ROUNDS rounds (default 5), pinned to CPU (default 1); in each, per arm, Pinocchio
#     C++ and ours in alternating order, then pin.aba from Python. Each program times R
#     repeats of N calls.
#  5. benches/pinocchio/report.py checks every route's q̈ and prints the Markdown table.
#
# Environment: ARMS (default "ur10 ur5 panda"), ROUNDS, CPU, ITERATIONS (N, default 1000),
# REPEATS (R, default 201), CXX (default g++).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

read -r -a ARM_NAMES <<<"${ARMS:-ur10 ur5 panda}"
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
# The `fmu` profile (Cargo.toml): the code generation of the libraries the FMUs ship.
step "cargo build --profile fmu --example fd_timing"
cargo build --profile fmu --example fd_timing || fail "cargo build --profile fmu --example fd_timing failed"

step "$CXX -O3 -march=native benches/pinocchio/forward_dynamics.cpp"
# Header-only Pinocchio: its algorithms are compiled here with these flags. The defines are
# those the wheel's CMake target pinocchio::pinocchio_headers requires; Boost.Serialization
# (for Model::loadFromText) is the wheel's library. -w: GCC 12 warns about Eigen's AVX-512
# code inlined from the headers (-Warray-bounds, -Wstringop-overread), which -isystem
# cannot silence; forward_dynamics.cpp itself compiles clean with -Wall -Wextra.
if ! "$CXX" -std=c++17 -O3 -march=native -DNDEBUG -w \
    -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
    -isystem "$PREFIX/include" -isystem "$PREFIX/include/eigen3" \
    benches/pinocchio/forward_dynamics.cpp -o "$OUT/forward_dynamics" \
    -L "$PREFIX/lib" -Wl,-rpath,"$(realpath "$PREFIX/lib")" -lboost_serialization \
    >"$OUT/compile.log" 2>&1; then
    tail -n 40 "$OUT/compile.log" >&2
    fail "compiling benches/pinocchio/forward_dynamics.cpp failed (full log: $OUT/compile.log)"
fi

# --- 3. Models and states ---------------------------------------------------------------
for arm in "${ARM_NAMES[@]}"; do
    step "$arm: Pinocchio's model and the state (benches/pinocchio/arms.py)"
    rm -rf "${OUT:?}/$arm"
    .venv/bin/python benches/pinocchio/arms.py export "$arm" "$OUT/$arm" || fail "exporting the $arm model failed"
    mkdir -p "$OUT/$arm/rounds"
done

# --- 4. Interleaved rounds ---------------------------------------------------------------
# Each reads the state of one arm ($OUT/$arm/state.env: CONFIG, Q, QD, TAU, TAU_ROBOFMU,
# QDD and our side's --arm/--tip, ROBOFMU_ARM), sourced in a subshell.
pinocchio_cpp() {
    taskset -c "$CPU" "$OUT/forward_dynamics" "$OUT/$arm/model.txt" \
        --q "$CONFIG" --qd "$QD" --tau "$TAU" --iterations "$ITERATIONS" --repeats "$REPEATS"
}
robofmu() {
    taskset -c "$CPU" target/fmu/examples/fd_timing "${ROBOFMU_ARM[@]}" \
        --q "$Q" --qd "$QD" --tau "$TAU_ROBOFMU" --iterations "$ITERATIONS" --repeats "$REPEATS"
}
pinocchio_python() {
    taskset -c "$CPU" .venv/bin/python benches/pinocchio/arms.py time "$OUT/$arm/model.txt" \
        --q "$CONFIG" --qd "$QD" --tau "$TAU" --iterations "$ITERATIONS" --repeats "$REPEATS"
}

LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"
for round in $(seq 1 "$ROUNDS"); do
    step "round $round of $ROUNDS (CPU $CPU, $REPEATS × $ITERATIONS calls per route and arm)"
    if [ $((round % 2)) -eq 1 ]; then order=(pinocchio_cpp robofmu); else order=(robofmu pinocchio_cpp); fi
    for arm in "${ARM_NAMES[@]}"; do
        for program in "${order[@]}" pinocchio_python; do
            (
                # shellcheck source=/dev/null
                source "$OUT/$arm/state.env"
                "$program" >"$OUT/$arm/rounds/round${round}_$program.txt"
            ) || fail "$program failed for $arm in round $round"
        done
    done
done
LOAD_AFTER="$(cut -d' ' -f1-3 /proc/loadavg)"

# --- 5. Check and table ------------------------------------------------------------------
step "report"
{
    printf '%s, %s, %s rounds on CPU %s (load average before: %s; after: %s)\n\n' \
        "$(date -u +%Y-%m-%d)" "$(lscpu | sed -n 's/^Model name: *//p' | head -n 1), $(nproc) CPUs" \
        "$ROUNDS" "$CPU" "$LOAD_BEFORE" "$LOAD_AFTER"
    .venv/bin/python benches/pinocchio/report.py "$OUT" "${ARM_NAMES[@]}"
} | tee "$OUT/table.md"
