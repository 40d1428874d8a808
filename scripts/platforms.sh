#!/usr/bin/env bash
# The shipped libraries on their platforms (docs/fmus.md "Platforms"), after the FMU build:
#
#  linux64 (binaries/linux64/<id>.so, built by cargo-zigbuild for glibc 2.17):
#   - its version needs (objdump -p, "Version References") name no glibc newer than 2.17
#     (manylinux2014: RHEL/Rocky 7 and 8, Ubuntu 18.04 and newer load it);
#   - it exports exactly the FMI 2.0 co-simulation functions (and only them).
#  win64 (binaries/win64/<id>.dll, cross-built with mingw-w64):
#   - its import table names only DLLs of a bare Windows 10 (no libgcc, libwinpthread,
#     libstdc++ DLLs);
#   - its export table is exactly the FMI 2.0 co-simulation functions, unmangled;
#   - under Wine, the ABI, numerics, fuzz and concurrency tests (tests/fmi2_*.rs, built for
#     x86_64-pc-windows-gnu, Wine as cargo's runner) run against this very DLL;
#   - closed loops of all three arms (examples/fmu_loop_dump.rs) give the same bits for τ
#     and q through the DLL under Wine as through the linux64 .so natively, and as through
#     the .so on an emulated CPU without AVX (qemu-user; the dispatch's baseline build).
#
# Wine 8.0 has no bcryptprimitives.dll (ProcessPrng, which Rust's std imports; Windows 10
# and later have it): the test prefix (target/wine) gets a stand-in built here from
# scripts/wine/bcryptprimitives.c. Needs: the FMUs (cargo run --release --bin robofmu --
# build), wine64 and gcc-mingw-w64-x86-64 (scripts/test.sh installs them), python3.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

OUT=target/platforms
FMU=fmus/rr_plant.fmu
WINDOWS=x86_64-pc-windows-gnu
MINGW=x86_64-w64-mingw32
step() { printf '\n==> %s\n' "$*"; }
fail() { echo "platforms: $*" >&2; exit 1; }

[ -f "$FMU" ] || fail "$FMU is missing: run cargo run --release --bin robofmu -- build first"
rm -rf "$OUT"
mkdir -p "$OUT"
python3 - "$FMU" "$OUT" <<'PY'
import sys, zipfile
fmu, out = sys.argv[1:]
with zipfile.ZipFile(fmu) as archive:
    for platform, suffix in (("linux64", "so"), ("win64", "dll")):
        name = f"binaries/{platform}/rr_plant.{suffix}"
        with open(f"{out}/robofmu.{suffix}", "wb") as file:
            file.write(archive.read(name))
PY
SO="$OUT/robofmu.so"
DLL="$OUT/robofmu.dll"

# The FMI 2.0 functions a co-simulation FMU exports (fmi2Functions.h): tests/common/mod.rs
# resolves each of them.
sed -n 's/^    \(fmi2[A-Za-z]*\): fn(.*/\1/p' tests/common/mod.rs | sort > "$OUT/fmi2_functions"
[ "$(wc -l < "$OUT/fmi2_functions")" -eq 34 ] || fail "expected 34 FMI 2.0 functions in tests/common/mod.rs"

# --- linux64 ------------------------------------------------------------------------------
step "linux64: glibc symbol versions needed by $FMU's .so"
objdump -p "$SO" | sed -n '/^Version References:/,/^$/p' > "$OUT/so_version_needs"
grep -o 'GLIBC_[0-9.]*' "$OUT/so_version_needs" | sort -u -V | tr '\n' ' '
echo
newest=$(grep -o 'GLIBC_[0-9.]*' "$OUT/so_version_needs" | sed 's/GLIBC_//' | sort -V | tail -1)
[ -n "$newest" ] || fail "no glibc version needs found in $SO"
if [ "$(printf '%s\n2.17\n' "$newest" | sort -V | tail -1)" != "2.17" ]; then
    fail "the linux64 library needs GLIBC_$newest, newer than 2.17"
fi
echo "newest: GLIBC_$newest (<= 2.17)"
nm -D --defined-only "$SO" | awk '$2 == "T" { print $3 }' | sort > "$OUT/so_exports"
diff -u "$OUT/fmi2_functions" "$OUT/so_exports" || fail "the linux64 exports are not the FMI 2.0 set"
echo "exports: the 34 FMI 2.0 functions, nothing else"

# --- win64: headers -----------------------------------------------------------------------
step "win64: import and export tables of $FMU's .dll"
"$MINGW-objdump" -p "$DLL" > "$OUT/dll_headers"
sed -n 's/^\tDLL Name: //p' "$OUT/dll_headers" | sort -f > "$OUT/dll_imports"
cat "$OUT/dll_imports" | tr '\n' ' '
echo
# DLLs every Windows 10 and later has (api-ms-win-core-* are its API sets).
while read -r dll; do
    case "$(printf '%s' "$dll" | tr '[:upper:]' '[:lower:]')" in
        kernel32.dll | ntdll.dll | msvcrt.dll | advapi32.dll | bcryptprimitives.dll | \
            userenv.dll | ws2_32.dll | api-ms-win-core-*.dll) ;;
        *) fail "the win64 library imports $dll, which a bare Windows does not have" ;;
    esac
done < "$OUT/dll_imports"
echo "imports: system DLLs only"
sed -n '/^\[Ordinal\/Name Pointer\] Table/,/^$/p' "$OUT/dll_headers" \
    | sed -n 's/^\t\[ *[0-9]*\] //p' | sort > "$OUT/dll_exports"
diff -u "$OUT/fmi2_functions" "$OUT/dll_exports" || fail "the win64 exports are not the FMI 2.0 set"
echo "exports: the 34 FMI 2.0 functions, unmangled, nothing else"

# --- win64 under Wine ---------------------------------------------------------------------
step "win64: Wine prefix target/wine with a bcryptprimitives.dll stand-in"
export WINEPREFIX="$PWD/target/wine" WINEDEBUG=-all WINEDLLOVERRIDES="mscoree,mshtml="
if [ ! -f "$WINEPREFIX/system.reg" ]; then
    wineboot --init >/dev/null 2>&1 || true
    wineserver --wait || true
fi
"$MINGW-gcc" -shared -O2 -Wall -Wextra -Werror -o "$WINEPREFIX/drive_c/windows/system32/bcryptprimitives.dll" \
    scripts/wine/bcryptprimitives.c scripts/wine/bcryptprimitives.def -ladvapi32
wine --version
# One persistent wineserver for every wine process below, stopped when this script exits:
# with the default (a server that quits 3 s after its last client) a test binary that
# starts as the previous one's server is quitting can lose its connection ("wine client
# error: recvmsg: Connection reset by peer", seen once in a fresh-clone run).
wineserver -p
trap 'wineserver -k 2>/dev/null || true' EXIT

step "win64: cargo test --target $WINDOWS (Wine as runner) against the shipped DLL"
export CARGO_TARGET_X86_64_PC_WINDOWS_GNU_RUNNER=wine
dll_for_wine="Z:$(realpath "$DLL" | tr / '\\')"
# --workspace: the host's build scripts and proc macros get the features of the workspace's
# other builds (clippy, nextest), so they are reused, not compiled again with the features
# of this package alone (a fresh-clone run spent 2 to 3 min of this step and of the example
# build below on such rebuilds).
# Unoptimised, dependencies included (WIN64_TEST_BUILD): these tests and the loop example
# below drive the shipped DLL, whose code is the `fmu` profile's; their own code and its
# dependencies at the dev profile's opt-levels 1 and 3 took 4.4 CPU-min (user + system) to
# build for Windows, 2.3 min on 2 cores, against 2.0 and 1.1 at opt-level 0, for ~10 s of
# tests under Wine.
WIN64_TEST_BUILD=(--config 'profile.dev.opt-level=0' --config 'profile.dev.package."*".opt-level=0')
ROBOFMU_LIBRARY="$dll_for_wine" cargo test "${WIN64_TEST_BUILD[@]}" --workspace --target "$WINDOWS" \
    --test fmi2_abi --test fmi2_numerics --test fmi2_random_calls --test fmi2_concurrency

step "closed loops: the DLL under Wine against the .so natively, bit for bit"
cargo build "${WIN64_TEST_BUILD[@]}" --workspace --target "$WINDOWS" --example fmu_loop_dump
cargo build --workspace --example fmu_loop_dump
ROBOFMU_LIBRARY="$(realpath "$SO")" target/debug/examples/fmu_loop_dump > "$OUT/loops_linux64.txt"
ROBOFMU_LIBRARY="$dll_for_wine" wine "target/$WINDOWS/debug/examples/fmu_loop_dump.exe" \
    | tr -d '\r' > "$OUT/loops_win64.txt"
[ -s "$OUT/loops_linux64.txt" ] || fail "no loop output on linux64"
if ! cmp "$OUT/loops_linux64.txt" "$OUT/loops_win64.txt"; then
    fail "the closed loops differ between win64 under Wine and linux64"
fi
awk '{ printf "%s: %d values equal\n", $1, NF - 1 }' "$OUT/loops_linux64.txt"

# The CPU dispatch survives the zig link: on an emulated CPU without AVX (where the AVX2
# build would crash) the shipped .so takes its baseline build and gives the same bits.
if command -v qemu-x86_64 >/dev/null 2>&1; then
    step "closed loops: the linux64 .so on an emulated CPU without AVX (qemu -cpu Westmere)"
    ROBOFMU_LIBRARY="$(realpath "$SO")" qemu-x86_64 -cpu Westmere target/debug/examples/fmu_loop_dump \
        > "$OUT/loops_linux64_baseline.txt"
    cmp "$OUT/loops_linux64.txt" "$OUT/loops_linux64_baseline.txt" \
        || fail "the baseline-CPU run of the linux64 library differs from the native one"
    echo "baseline CPU: the same bits"
fi
step "platforms: all checks passed"
