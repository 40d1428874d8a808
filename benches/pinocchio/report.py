"""Checks and tabulates the rounds of ``scripts/bench_pinocchio.sh``.

``report.py OUT ARM...``: for each arm (a key of ``arms.ARMS``), ``OUT/ARM/state.env`` holds
the q̈ that τ was made from (``QDD=``) and ``OUT/ARM/rounds/`` one file per program and
round, lines ``qdd ROUTE v1 .. vN`` and ``time ROUTE MIN_NS MEDIAN_NS``. Every route's q̈
must equal that q̈ to 1e-9 relative, or this exits non-zero before printing a table. The
table, one column per arm: per route, the median over rounds of each round's median, and
the least of the rounds' minima; then the ratio fastest Pinocchio C++ route / robofmu,
taken round by round (both measured seconds apart, so the VM's drift mostly cancels).
"""

from __future__ import annotations

import statistics
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from arms import ARMS

OURS = "robofmu_fd"
LABELS = {
    "pinocchio_crba_nle_llt": "Pinocchio C++: CRBA + nonLinearEffects + Eigen LLT",
    "pinocchio_crba_nle_cholesky": "Pinocchio C++: CRBA + nonLinearEffects + pinocchio::cholesky",
    "pinocchio_aba_local": "Pinocchio C++: ABA (LOCAL convention, the default)",
    "pinocchio_aba_world": "Pinocchio C++: ABA (WORLD convention)",
    "pinocchio_python_aba": "Pinocchio Python: `pin.aba` in a Python loop",
    OURS: "robofmu: `Arm::forward_dynamics` (CRBA + RNEA + L Λ Lᵀ)",
}
SHORT = {
    "pinocchio_crba_nle_llt": "CRBA + NLE + LLT",
    "pinocchio_crba_nle_cholesky": "CRBA + NLE + pinocchio::cholesky",
    "pinocchio_aba_local": "ABA LOCAL",
    "pinocchio_aba_world": "ABA WORLD",
}
CPP_ROUTES = list(SHORT)
TOLERANCE = 1e-9


@dataclass
class ArmRounds:
    minima: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    medians: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    medians_by_round: dict[str, dict[str, float]] = field(default_factory=lambda: defaultdict(dict))
    largest_error: float = 0.0

    def median(self, route: str) -> float:
        return statistics.median(self.medians[route])

    def ratios(self) -> list[float]:
        """Fastest Pinocchio C++ route / ours, round by round, from the medians."""
        return sorted(min(t[r] for r in CPP_ROUTES) / t[OURS] for t in self.medians_by_round.values())

    def min_ratio(self) -> float:
        return min(min(self.minima[r]) for r in CPP_ROUTES) / min(self.minima[OURS])

    def fastest(self) -> str:
        return min(CPP_ROUTES, key=self.median)


def expected_qdd(state_env: Path) -> list[float]:
    for line in state_env.read_text().splitlines():
        if line.startswith("QDD="):
            return [float(v) for v in line.removeprefix("QDD=").strip("'").split(",")]
    raise SystemExit(f"{state_env}: no QDD=")


def read_arm(directory: Path, failures: list[str]) -> ArmRounds:
    expected = expected_qdd(directory / "state.env")
    scale = max(1.0, max(abs(v) for v in expected))
    result = ArmRounds()
    paths = sorted((directory / "rounds").glob("*.txt"))
    if not paths:
        failures.append(f"{directory}/rounds: no round files")
    for path in paths:
        round_name = path.name.split("_")[0]
        for line in path.read_text().splitlines():
            kind, route, *values = line.split()
            if route not in LABELS:
                failures.append(f"{path}: unknown route {route}")
            elif kind == "qdd":
                error = max(abs(float(v) - e) for v, e in zip(values, expected, strict=True)) / scale
                result.largest_error = max(result.largest_error, error)
                if error > TOLERANCE:
                    failures.append(f"{path}: {route} q̈ = {values}, expected {expected} (error {error:.1e})")
            elif kind == "time":
                minimum, median = map(float, values)
                result.minima[route].append(minimum)
                result.medians[route].append(median)
                result.medians_by_round[round_name][route] = median
    missing = [r for r in LABELS if r not in result.medians]
    if missing:
        failures.append(f"{directory}: no timings for {missing}")
    return result


def main(argv: list[str]) -> int:
    out, names = Path(argv[1]), argv[2:]
    failures: list[str] = []
    arms = {name: read_arm(out / name, failures) for name in names}
    if failures:
        print("bench_pinocchio: results disagree or are missing:", *failures, sep="\n  ", file=sys.stderr)
        return 1

    print(f"| forward dynamics per call: median (min) | {' | '.join(ARMS[n].label for n in names)} |")
    print(f"|---|{'---|' * len(names)}")
    for route, label in LABELS.items():
        cells = (f"{a.median(route):.0f} ns ({min(a.minima[route]):.0f})" for a in arms.values())
        print(f"| {label} | {' | '.join(cells)} |")
    cells = []
    for a in arms.values():
        ratios = a.ratios()
        cells.append(f"**{statistics.median(ratios):.2f}×** (rounds {ratios[0]:.2f}–{ratios[-1]:.2f})")
    print(f"| fastest Pinocchio C++ route / robofmu, round by round (medians) | {' | '.join(cells)} |")
    print(f"| the same from the minima | {' | '.join(f'{a.min_ratio():.2f}×' for a in arms.values())} |")
    print(f"| fastest Pinocchio C++ route | {' | '.join(SHORT[a.fastest()] for a in arms.values())} |")
    print()
    largest_error = max(a.largest_error for a in arms.values())
    print(f"Every route's q̈ equals the q̈ that τ was made from to {largest_error:.0e} (relative).")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
