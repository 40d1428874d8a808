#!/usr/bin/env bash
# The project's test command: `bash scripts/test.sh` (what .ci/run runs).
#
#  1. System and Python environment: libclang-dev (the `fmi` crate of importer-tests runs
#     bindgen), qemu-user (emulated CPUs for the dispatch test), .venv with
#     requirements.txt (scripts/venv.sh).
#  2. Rust: rustfmt check, clippy with warnings as errors.
#  3. Every FMU into fmus/ (and their no-op variants into fmus/noop/): the importer tests
#     (Rust and Python) load them. The first build also writes the SSP packages, fmus/ssp/.
#  4. nextest (or cargo test) over the workspace, importer-tests included; doctests; the
#     shipped library under valgrind memcheck (scripts/memcheck.sh) beside the shipped
#     linux64 and win64 libraries on their platforms, win64 under Wine (scripts/platforms.sh).
#  5. Artefacts the Python tests use: the dynamics, closed-loop and URDF dumps, the scenario
#     parameters (robofmu.master takes the tables' plants from them); the study files
#     of examples/studies/ checked against robofmu::scenarios, docs/thesis_tables.md's tables
#     5.3 and 5.10 against a run of them.
#  6. pytest over tests/python (the robofmu Python package of python/ included: its batch
#     studies start local and real Dask clusters on 127.0.0.1), in two processes
#     (pytest-xdist; `--dist worksteal`: an idle process takes tests queued for the other,
#     so that a few long tests do not leave one core idle: 9 min 10 s against 16 min with
#     whole files per process); "no tests collected" (exit 5) is a failure.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

# Each step's heading says how much disk is left and how much target/ holds: CI runs
# stopped twice on a full disk.
# The time since the start, too: where the run's minutes go (CI's limit is 30 on 2 cores).
step() {
    printf '\n==> %s  [%dm%02ds, %s free, target/ %s]\n' "$*" $((SECONDS / 60)) $((SECONDS % 60)) \
        "$(df -h --output=avail . | tail -1 | tr -d ' ')" "$({ du -sh target 2>/dev/null || echo 0; } | cut -f1)"
}
# Removes build outputs that no later step needs once the step that used them has passed
# (cargo rebuilds them when a later run of this command needs them again): on a CI machine
# with ~7 GB for the clone, the test and Wine builds left no room for the Python tests.
free_disk() {
    local what="$1"
    shift
    local before
    before="$(du -sm "$@" 2>/dev/null | awk '{s += $1} END {print s + 0}')"
    rm -rf "$@"
    echo "freed ${before} MB: ${what}"
}

# One run from a fresh clone gains nothing from incremental caches; they cost disk.
export CARGO_INCREMENTAL=0

# Jobs that run beside the steps, each in a process group of its own with its output in
# target/logs/<name>.log (/ and spaces as _): `await_background <name>` waits for one,
# prints its log and fails the run if it failed. A run that stops (an error, Ctrl-C) stops
# those still running.
declare -A background_pids=()
background_log() { printf 'target/logs/%s.log' "${1//[^A-Za-z0-9._-]/_}"; }
start_background() {
    local name="$1"
    shift
    mkdir -p target/logs
    setsid "$@" > "$(background_log "$name")" 2>&1 < /dev/null &
    background_pids[$name]=$!
}
await_background() {
    local name="$1" rc=0
    wait "${background_pids[$name]}" || rc=$?
    unset "background_pids[$name]"
    step "$name (beside the steps above): its log"
    cat "$(background_log "$name")"
    if [ "$rc" -ne 0 ]; then
        echo "$name failed (exit $rc)" >&2
        exit "$rc"
    fi
}
stop_background() {
    local pid
    for pid in "${background_pids[@]}"; do
        kill -- "-$pid" 2>/dev/null || true
    done
}
trap stop_background EXIT
trap 'exit 130' INT TERM

# --- 1. System packages and Python environment ------------------------------------------
# importer-tests depends on the `fmi` crate, whose fmi-sys generates its bindings with
# bindgen at build time: that needs libclang (clippy --workspace builds it too), so it is
# installed first. The others (~1.2 GB installed, libwine 650 MB of it) install beside the
# static checks when this runs as root, like .venv: the first step after those checks needs
# them.
# qemu-user runs the dynamics on emulated CPUs with and without AVX2, so that both builds
# of the dispatched hot calls are tested (tests/python/test_cpu_dispatch.py); the win64
# library: mingw-w64 links it, Wine runs its tests (scripts/platforms.sh); valgrind runs
# scripts/memcheck.sh.
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
missing() {
    local package
    for package in "$@"; do
        dpkg -s "$package" >/dev/null 2>&1 || printf '%s\n' "$package"
    done
}
mapfile -t missing_first < <(missing libclang-dev)
mapfile -t missing_later < <(missing qemu-user gcc-mingw-w64-x86-64 wine64 valgrind)
if [ "${#missing_first[@]}" -gt 0 ] || [ "${#missing_later[@]}" -gt 0 ]; then
    step "apt-get update"
    $sudo apt-get update
fi
if [ "${#missing_first[@]}" -gt 0 ]; then
    step "apt-get install ${missing_first[*]}"
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y "${missing_first[@]}"
fi
if [ "${#missing_later[@]}" -gt 0 ] && [ -n "$sudo" ]; then
    # sudo may have to ask for a password: not from a job without a terminal.
    step "apt-get install ${missing_later[*]}"
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y "${missing_later[@]}"
elif [ "${#missing_later[@]}" -gt 0 ]; then
    step "apt-get install ${missing_later[*]} (beside the next steps)"
    start_background "apt-get install" env DEBIAN_FRONTEND=noninteractive apt-get install -y "${missing_later[@]}"
fi

step ".venv from requirements.txt (scripts/venv.sh, beside the next steps)"
start_background "scripts/venv.sh" bash scripts/venv.sh
VENV=.venv
if command -v rustup >/dev/null 2>&1; then
    rustup target list --installed | grep -qx x86_64-pc-windows-gnu || rustup target add x86_64-pc-windows-gnu
fi

# --- 2. Rust static checks ---------------------------------------------------------------
step "cargo fmt --all -- --check"
cargo fmt --all -- --check

step "cargo clippy --workspace --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings

# --- 3. The FMUs -------------------------------------------------------------------------
# cargo-zigbuild and zig (the linux64 library) come from .venv; mingw-w64 links win64.
await_background "scripts/venv.sh"
# The Python side's static checks, now that .venv has ruff and mypy.
step "ruff check (ruff.toml); mypy python/robofmu (python/pyproject.toml)"
"$VENV/bin/ruff" check python tests/python examples scripts
(cd python && "../$VENV/bin/mypy" robofmu)
if [ -n "${background_pids["apt-get install"]:-}" ]; then
    await_background "apt-get install"
fi
# Before the Rust tests: importer-tests runs closed loops of fmus/*.fmu through the fmi crate.
# The FMUs' libraries are the `fmu` profile's, as `cargo run --release --bin robofmu -- build`
# makes them; the tool that packages them is the dev build the Rust tests build anyway
# (`--profile fmu` names the libraries' profile; CARGO: the cargo that builds them, which
# `cargo run` would set). The release build of the tool and of the examples the Python
# tests run took ~7 CPU-min of a run (3.7 min of the 2 cores) and was built for nothing
# else. --workspace, here and below: the features of the Rust tests' build (the `fmi` crate
# of importer-tests turns on more of zip's), so that no dependency compiles twice.
step "cargo build --workspace --bin robofmu"
cargo build --workspace --bin robofmu
step "target/debug/robofmu build --profile fmu"
CARGO="$(command -v cargo)" target/debug/robofmu build --profile fmu
step "target/debug/robofmu build --noop --profile fmu"
CARGO="$(command -v cargo)" target/debug/robofmu build --noop --profile fmu

# --- 4. Rust tests -----------------------------------------------------------------------
if command -v cargo-nextest >/dev/null 2>&1; then
    # --lib --bins --tests: not the examples, which clippy has checked and the steps that
    # run one build (a minute of the 2 cores for the ~30 of them).
    step "cargo nextest run --workspace --lib --bins --tests"
    cargo nextest run --workspace --lib --bins --tests
else
    step "cargo test --workspace (cargo-nextest not found)"
    cargo test --workspace
fi

step "cargo test --doc --workspace"
cargo test --doc --workspace
# The debug test and example executables (~1.5 GB; the libraries they link stay for the
# dev-profile example built below).
free_disk "the debug test and example executables" \
    $(find target/debug/deps -maxdepth 1 -type f -perm -u+x ! -name '*.so' ! -name '*.rlib' ! -name '*.rmeta' ! -name '*.d') \
    target/debug/examples

# The shipped library under valgrind memcheck (leaks and invalid accesses fail the run),
# and linux64: glibc <= 2.17 and the FMI 2.0 exports; win64: imports, exports, the ABI tests
# under Wine and closed loops bit-identical to linux64. Side by side: memcheck builds in a
# target folder of its own and mostly runs one compiler or valgrind job at a time, which
# leaves a core for the win64 test build (the two one after the other: 8.6 min).
step "bash scripts/memcheck.sh (beside the next step, its log after it)"
start_background "scripts/memcheck.sh" bash scripts/memcheck.sh
step "bash scripts/platforms.sh"
bash scripts/platforms.sh
await_background "scripts/memcheck.sh"
free_disk "the win64 test builds and the Wine prefix" target/x86_64-pc-windows-gnu/debug target/wine

# --- 5. Artefacts for the Python tests ---------------------------------------------------
# The Pinocchio oracle, the URDF and FMU-vs-native tests run these examples themselves (dev
# builds, as tests/python/conftest.py's `example` makes them); building them here keeps
# compile errors in this log and compile time out of pytest's.
step "cargo build --workspace --example dynamics_dump --example closed_loop_dump --example scenario_params --example urdf_dump --example thesis_studies --example thesis_tables"
cargo build --workspace --example dynamics_dump --example closed_loop_dump --example scenario_params \
    --example urdf_dump --example thesis_studies --example thesis_tables
# The study files of examples/studies/ are written from robofmu::scenarios: stale ones fail.
step "target/debug/examples/thesis_studies --check"
target/debug/examples/thesis_studies --check
# docs/thesis_tables.md: tables 5.3 and 5.10 run again (about a second) and must appear in
# it as written; a stale document fails.
step "target/debug/examples/thesis_tables --check"
target/debug/examples/thesis_tables --check

# --- 6. Python tests ---------------------------------------------------------------------
step "pytest tests/python -n 2 --dist worksteal"
rc=0
# --durations=25: the slowest tests, for the CI time. tmp_path_retention_policy=failed: a
# passing test's tmp_path is removed at its end (the study tests' output folders hold
# copies of their FMUs: ~1 GB over the suite otherwise).
"$VENV/bin/python" -m pytest tests/python -q -n 2 --dist worksteal --durations=25 -o tmp_path_retention_policy=failed || rc=$?
if [ "$rc" -eq 5 ]; then
    echo "pytest collected no tests: failing (tests/python must not be empty)" >&2
    exit 1
fi
if [ "$rc" -ne 0 ]; then
    exit "$rc"
fi
du -sh target .venv 2>/dev/null || true
step "all checks passed"
