"""Checks and tabulates the rounds of ``scripts/bench_pinocchio.sh``.

``report.py EXPECTED_QDD ROUND_FILE...``: each file is one program's output in one round,
lines ``qdd ROUTE v1 .. vN`` and ``time ROUTE MIN_NS MEDIAN_NS``. Every route's q̈ must equal
EXPECTED_QDD (comma-separated) to 1e-9 relative, or this exits non-zero before printing a
table. The table: per route, the median over rounds of each round's median, and the least
of the rounds' minima; then the ratio fastest Pinocchio C++ route / robofmu, taken round by
round (both measured minutes apart at most, so the VM's drift mostly cancels).
"""

from __future__ import annotations

import statistics
import sys
from collections import defaultdict
from pathlib import Path

OURS = "robofmu_fd"
LABELS = {
    "pinocchio_crba_nle_llt": "Pinocchio C++: CRBA + nonLinearEffects + Eigen LLT",
    "pinocchio_crba_nle_cholesky": "Pinocchio C++: CRBA + nonLinearEffects + pinocchio::cholesky",
    "pinocchio_aba_local": "Pinocchio C++: ABA (LOCAL convention, the default)",
    "pinocchio_aba_world": "Pinocchio C++: ABA (WORLD convention)",
    "pinocchio_python_aba": "Pinocchio Python: `pin.aba` in a Python loop",
    OURS: "robofmu: `Arm::forward_dynamics` (CRBA + RNEA + L Λ Lᵀ)",
}
CPP_ROUTES = [r for r in LABELS if r.startswith("pinocchio_") and r != "pinocchio_python_aba"]
TOLERANCE = 1e-9


def main(argv: list[str]) -> int:
    expected = [float(v) for v in argv[1].split(",")]
    scale = max(1.0, max(abs(v) for v in expected))
    minima: dict[str, list[float]] = defaultdict(list)
    medians: dict[str, list[float]] = defaultdict(list)
    medians_by_round: dict[str, dict[str, float]] = defaultdict(dict)
    failures = []
    largest_error = 0.0
    for path in map(Path, argv[2:]):
        round_name = path.name.split("_")[0]
        for line in path.read_text().splitlines():
            kind, route, *values = line.split()
            if route not in LABELS:
                failures.append(f"{path}: unknown route {route}")
            elif kind == "qdd":
                error = max(abs(float(v) - e) for v, e in zip(values, expected, strict=True)) / scale
                largest_error = max(largest_error, error)
                if error > TOLERANCE:
                    failures.append(f"{path}: {route} q̈ = {values}, expected {expected} (error {error:.1e})")
            elif kind == "time":
                minimum, median = map(float, values)
                minima[route].append(minimum)
                medians[route].append(median)
                medians_by_round[round_name][route] = median
    missing = [r for r in LABELS if r not in medians]
    if missing:
        failures.append(f"no timings for {missing}")
    if failures:
        print("bench_pinocchio: results disagree or are missing:", *failures, sep="\n  ", file=sys.stderr)
        return 1

    print("| UR10 forward dynamics, per call | median | min |")
    print("|---|---|---|")
    for route, label in LABELS.items():
        print(f"| {label} | {statistics.median(medians[route]):.0f} ns | {min(minima[route]):.0f} ns |")

    ratios = sorted(
        min(times[r] for r in CPP_ROUTES) / times[OURS] for times in medians_by_round.values()
    )
    fastest = min(CPP_ROUTES, key=lambda r: statistics.median(medians[r]))
    min_ratio = min(min(minima[r]) for r in CPP_ROUTES) / min(minima[OURS])
    print()
    print(
        f"Fastest Pinocchio C++ route / robofmu, per round (medians): {statistics.median(ratios):.2f}× "
        f"(rounds: {', '.join(f'{r:.2f}' for r in ratios)}); from the minima: {min_ratio:.2f}×. "
        f"Fastest Pinocchio C++ route here: {LABELS[fastest]}."
    )
    print()
    print(f"Every route's q̈ equals the q̈ that τ was made from to {largest_error:.0e} (relative).")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
