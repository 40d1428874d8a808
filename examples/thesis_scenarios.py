"""The thesis' uncertain plants (src/scenarios.rs), for the examples and tests of this
repository: `scenario(name)` asks the crate itself (`cargo run --example scenario_params`,
built on first use), the one source of the scenario definitions. This is repository code
next to the examples, not part of the `robofmu` Python package, which runs cargo never.

The SSP packages (`fmus/ssp/<arm>_<law>.ssp`) carry the same scenarios as parameter sets,
for users of the installed package (docs/ssp.md).
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]

# The disturbance table of each arm (src/scenarios.rs) and its rows by disturbance_kind.
TABLES = {"rr": "5_3", "scara": "5_6", "ur10": "5_10"}
# A law of each table (any: every cell of a row has the same plant).
TABLE_LAW = {"rr": "fbl", "scara": "fbl", "ur10": "rfbl"}
ROWS = {0: "none", 1: "constant", 2: "sinusoidal"}


def built_executable(relative: str) -> Path | None:
    """``target/<profile>/RELATIVE`` of this repository's cargo builds, the release or the dev
    one, whichever was built last (the test command builds only the dev one); None if neither."""
    built = [path for path in (REPO_ROOT / "target" / p / relative for p in ("release", "debug")) if path.is_file()]
    return max(built, key=lambda path: path.stat().st_mtime, default=None)


def example_executable(name: str) -> Path:
    """``examples/NAME`` of this repository's cargo build (``built_executable``); when neither
    build has it, ``cargo build --release --example NAME`` makes it first."""
    path = built_executable(f"examples/{name}")
    if path is None:
        subprocess.run(
            [os.environ.get("CARGO", "cargo"), "build", "--quiet", "--release", "--example", name],
            cwd=REPO_ROOT,
            check=True,
        )
        path = REPO_ROOT / "target/release/examples" / name
    return path


def scenario(name: str, seed: int | None = None) -> dict:
    """A scenario of src/scenarios.rs by its stable name (`rr.5_3.constant.fbl`), as
    `{"plant": start values, "controller": overrides}`."""
    args = [str(example_executable("scenario_params")), name] + ([str(seed)] if seed is not None else [])
    out = subprocess.run(args, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def plant_params(arm: str, disturbance_kind: int, seed: int | None = None) -> dict:
    """The plant start values of the tables' uncertain plant of `arm` (seeded perturbation,
    payload, friction, per-joint scaled disturbance) with the disturbance of
    `disturbance_kind` (0 none, 1 constant, 2 sinusoidal)."""
    name = f"{arm}.{TABLES[arm]}.{ROWS[disturbance_kind]}.{TABLE_LAW[arm]}"
    return scenario(name, seed)["plant"]
