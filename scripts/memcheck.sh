#!/usr/bin/env bash
# Valgrind memcheck of the shipped library: for the three plants and an adaptive controller,
# the .so inside fmus/<id>.fmu (binaries/linux64/<id>.so, as an importer loads it) runs
# CYCLES × (fmi2Instantiate, SetupExperiment, Enter/ExitInitializationMode, an FMU-state
# round trip, STEPS × fmi2SetReal inputs / fmi2GetReal outputs / fmi2DoStep with h = 1 ms,
# fmi2Terminate, fmi2FreeInstance) under
#   valgrind --tool=memcheck --leak-check=full --errors-for-leak-kinds=definite,indirect
# driven by scripts/memcheck_driver.c. Fails on any memcheck error (invalid access, use of
# uninitialised memory, definitely or indirectly lost bytes), on any status other than
# fmi2OK and on any logged warning or error.
#
# It also measures, per model, from two more short runs (one cycle without steps, then
# exit; the same with HOLD initialized instances left alive):
#  - bytes/inst.: the heap of one initialized instance = (bytes in use at exit with HOLD
#    instances alive - bytes in use at exit without) / HOLD;
#  - bytes/cycle: the heap allocated (and freed again) per cycle = (total bytes allocated
#    by the CYCLES run - by the one-cycle run) / (CYCLES - 1).
# valgrind counts the bytes asked of malloc, without the allocator's own overhead.
#
# Needs the FMUs built (`cargo run --release --bin robofmu -- build`), cargo-zigbuild in
# .venv (scripts/venv.sh), a C compiler and valgrind (installed with apt-get if missing).
# Usage: bash scripts/memcheck.sh
# Environment: ROBOFMU_MEMCHECK_CYCLES (default 100), ROBOFMU_MEMCHECK_STEPS (1000),
# ROBOFMU_MEMCHECK_MODELS (default "rr_plant scara_plant ur10_plant ur10_asmc").
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

CYCLES="${ROBOFMU_MEMCHECK_CYCLES:-100}"
STEPS="${ROBOFMU_MEMCHECK_STEPS:-1000}"
MODELS="${ROBOFMU_MEMCHECK_MODELS:-rr_plant scara_plant ur10_plant ur10_asmc}"
HOLD=10
OUT=target/memcheck
PYTHON="${PYTHON:-python3}"

if ! command -v valgrind >/dev/null 2>&1; then
    echo "valgrind not found: installing it with apt-get"
    sudo_if_needed=()
    if [ "$(id -u)" -ne 0 ]; then sudo_if_needed=(sudo); fi
    "${sudo_if_needed[@]}" apt-get update -q
    "${sudo_if_needed[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends valgrind
fi
CC="${CC:-cc}"
mkdir -p "$OUT"
"$CC" -std=c11 -O1 -g -Wall -Wextra -Werror -o "$OUT/memcheck_driver" scripts/memcheck_driver.c -ldl -lm

# Debian 12's valgrind (3.19) cannot decode every VEX instruction that LLVM emits in the
# AVX2 build of the hot calls (the first met: vmovq xmm, xmm in its 0xD6 form), so the
# shipped library, which takes that build on an AVX2 CPU, stops under it with SIGILL. The
# runs below therefore use the same source built once more with the AVX2 copies left out
# (feature `baseline-only`, src/dynamics/mod.rs): the baseline x86-64 build that the
# shipped library itself runs on CPUs without AVX2, beside the FMU's own modelDescription.
# It is the linux64 build of `robofmu build` (src/bin/robofmu.rs: cargo-zigbuild for glibc
# 2.17, the `fmu` profile) with that feature added, in a target folder of its own seeded
# with a copy of that build's: cargo finds the copied dependencies fresh and compiles only
# this crate. In target/ itself, each feature change would recompile this crate, for this
# build and again for the next `robofmu build`; its own folder also lets this script run
# beside builds in target/ (scripts/test.sh runs it beside scripts/platforms.sh).
BASELINE_TARGET=target/memcheck-build
LINUX64=x86_64-unknown-linux-gnu
rm -rf "$BASELINE_TARGET"
mkdir -p "$BASELINE_TARGET/$LINUX64"
if [ -d "target/$LINUX64/fmu" ] && [ -d target/fmu ]; then
    cp -a target/fmu "$BASELINE_TARGET/fmu"
    cp -a "target/$LINUX64/fmu" "$BASELINE_TARGET/$LINUX64/fmu"
fi
echo "memcheck: building the baseline-only library (feature baseline-only)"
PATH="$PWD/.venv/bin:$PATH" cargo zigbuild --quiet --lib --target "$LINUX64.2.17" --profile fmu \
    --features baseline-only --target-dir "$BASELINE_TARGET"
BASELINE_LIBRARY="$OUT/librobofmu_baseline.so"
cp "$BASELINE_TARGET/$LINUX64/fmu/librobofmu.so" "$BASELINE_LIBRARY"
# Only the library is needed: its build folder (the copy of the linux64 build's) goes, to
# keep the test command's disk use down.
rm -rf "$BASELINE_TARGET"

VALGRIND=(valgrind --tool=memcheck --leak-check=full --errors-for-leak-kinds=definite,indirect
          --error-exitcode=99 --track-origins=no)

# Unpack <id>.fmu; print "GUID INPUT_VRS OUTPUT_VRS" from its modelDescription.xml.
unpack() {
    local id=$1
    local fmu="fmus/$id.fmu"
    if [ ! -f "$fmu" ]; then
        echo "memcheck: $fmu is missing: run cargo run --release --bin robofmu -- build first" >&2
        exit 1
    fi
    rm -rf "${OUT:?}/$id"
    "$PYTHON" - "$fmu" "$OUT/$id" <<'EOF'
import sys, zipfile, xml.etree.ElementTree as ET
fmu, out = sys.argv[1:]
with zipfile.ZipFile(fmu) as archive:
    archive.extractall(out)
root = ET.parse(f"{out}/modelDescription.xml").getroot()
def vrs(causality):
    found = [v.get("valueReference") for v in root.iter("ScalarVariable")
             if v.get("causality") == causality and v.find("Real") is not None]
    return ",".join(found) or "-"
print(root.get("guid"), vrs("input"), vrs("output"))
EOF
    cp "$BASELINE_LIBRARY" "$OUT/$id/binaries/linux64/$id.so"
}

# "<in use at exit bytes> <total bytes allocated>" from a valgrind log.
heap_numbers() {
    local log=$1
    local in_use total
    in_use=$(sed -n 's/.*in use at exit: \([0-9,]*\) bytes.*/\1/p' "$log" | tr -d ,)
    total=$(sed -n 's/.*total heap usage: .* frees, \([0-9,]*\) bytes allocated.*/\1/p' "$log" | tr -d ,)
    echo "${in_use:-0} ${total:-0}"
}

lost_bytes() { # kind ("definitely" or "indirectly"), log
    local bytes
    bytes=$(sed -n "s/.*$1 lost: \([0-9,]*\) bytes.*/\1/p" "$2" | tr -d ,)
    echo "${bytes:-0}"
}

# The check itself must be able to fail: a deliberately leaked instance has to show up.
first=${MODELS%% *}
read -r guid inputs outputs < <(unpack "$first")
library="$OUT/$first/binaries/linux64/$first.so"
if "${VALGRIND[@]}" --log-file="$OUT/self_check.log" "$OUT/memcheck_driver" "$library" "$guid" 0 0 -1 "$inputs" "$outputs" >/dev/null 2>&1; then
    echo "memcheck: valgrind did not report a deliberately leaked instance ($OUT/self_check.log)" >&2
    exit 1
fi
if [ "$(lost_bytes definitely "$OUT/self_check.log")" -eq 0 ]; then
    echo "memcheck: the deliberately leaked instance is not reported as definitely lost ($OUT/self_check.log)" >&2
    exit 1
fi

# One model: the checked run, then the two measuring runs; the results as one line in
# $OUT/<id>.result for the table below. Runs in the background, several models at once.
check_model() {
    local id=$1 guid inputs outputs library log rc=0 cpu
    read -r guid inputs outputs < <(unpack "$id")
    library="$OUT/$id/binaries/linux64/$id.so"
    log="$OUT/$id.log"
    # bash's `time` reports the CPU seconds of the valgrind run, whatever else shares the cores.
    cpu=$( { TIMEFORMAT=%U; time "${VALGRIND[@]}" --log-file="$log" "$OUT/memcheck_driver" "$library" "$guid" \
        "$CYCLES" "$STEPS" 0 "$inputs" "$outputs" >"$OUT/$id.out" 2>&1 || echo "rc=$?" >>"$OUT/$id.out"; } 2>&1 )
    grep -q '^rc=' "$OUT/$id.out" && rc=$(sed -n 's/^rc=//p' "$OUT/$id.out")
    local errors definitely indirectly
    errors=$(sed -n 's/.*ERROR SUMMARY: \([0-9,]*\) errors.*/\1/p' "$log" | tr -d ,)
    definitely=$(lost_bytes definitely "$log")
    indirectly=$(lost_bytes indirectly "$log")
    "${VALGRIND[@]}" --log-file="$OUT/$id.one.log" "$OUT/memcheck_driver" "$library" "$guid" 1 0 0 "$inputs" "$outputs" >/dev/null
    "${VALGRIND[@]}" --log-file="$OUT/$id.held.log" "$OUT/memcheck_driver" "$library" "$guid" 1 0 "$HOLD" "$inputs" "$outputs" >/dev/null
    local one_in_use one_total held_in_use cycles_total
    read -r one_in_use one_total < <(heap_numbers "$OUT/$id.one.log")
    read -r held_in_use _ < <(heap_numbers "$OUT/$id.held.log")
    read -r _ cycles_total < <(heap_numbers "$log")
    local per_instance=$(( (held_in_use - one_in_use) / HOLD ))
    local per_cycle=$(( CYCLES > 1 ? (cycles_total - one_total) / (CYCLES - 1) : 0 ))
    echo "$id $rc ${errors:-?} $definitely $indirectly $cpu $per_instance $per_cycle" >"$OUT/$id.result"
}

JOBS="${ROBOFMU_MEMCHECK_JOBS:-$(nproc)}"
started=${EPOCHREALTIME/./}
pids=()
# The slowest (last listed) first, so that the cores stay busy to the end.
for id in $(printf '%s\n' $MODELS | tac); do
    rm -f "$OUT/$id.result"
    while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || true; done
    check_model "$id" &
    pids+=($!)
done
for pid in "${pids[@]}"; do wait "$pid" || true; done
elapsed_us=$(( ${EPOCHREALTIME/./} - started ))

failed=0
printf '\n%-11s %6s %6s %7s %11s %11s %8s %12s %12s\n' model cycles steps errors "definitely" "indirectly" "cpu s" \
    "bytes/inst." "bytes/cycle"
for id in $MODELS; do
    if [ ! -s "$OUT/$id.result" ]; then
        echo "memcheck: $id: no result (see $OUT/$id.log)" >&2
        failed=1
        continue
    fi
    read -r _ rc errors definitely indirectly cpu per_instance per_cycle <"$OUT/$id.result"
    printf '%-11s %6d %6d %7s %11s %11s %8s %12d %12d\n' "$id" "$CYCLES" "$STEPS" "$errors" "$definitely" "$indirectly" \
        "$cpu" "$per_instance" "$per_cycle"
    if [ "$rc" -ne 0 ] || [ "$errors" != 0 ] || [ "$definitely" -ne 0 ] || [ "$indirectly" -ne 0 ]; then
        echo "memcheck: $id failed (driver exit code $rc); see $OUT/$id.log and $OUT/$id.out:" >&2
        cat "$OUT/$id.out" >&2
        grep -E 'Invalid|uninitialised|lost|Mismatched' "$OUT/$id.log" | head -20 >&2 || true
        failed=1
    fi
done
printf 'wall time %d.%d s with %d jobs\n' $(( elapsed_us / 1000000 )) $(( elapsed_us / 100000 % 10 )) "$JOBS"
if [ "$failed" -ne 0 ]; then
    exit 1
fi
echo "memcheck: no errors, no leaks (logs in $OUT/)"
