"""Check a study's results run for run against the native simulator.

    .venv/bin/python examples/studies/check_native.py DIR [DIR ...] [--jobs 2]

For every row of DIR/results.parquet, runs `target/{release,debug}/examples/closed_loop_dump`
(`robofmu::simulate`, the Rust closed loop the FMUs must reproduce) with the run's start
values as `--param plant.NAME=VALUE` / `--param controller.NAME=VALUE`, and compares the
aggregate and per-joint RMSE, max |τ| and the chattering with the row: the FMU loop
through fmpy must give the native numbers (the count of bit-identical runs is printed; a
difference above 1e-9 relative fails). A failed row must fail natively too. The dump
takes no trajectory parameters: it runs the thesis' trajectory, so a study whose
trajectory start values differ from the trajectory FMU's defaults is refused.

Prints one line per DIR and exits non-zero on any disagreement.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from pathlib import Path

from fmpy import read_model_description
from robofmu.study import read_results, start_values

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # examples/: thesis_scenarios
from thesis_scenarios import example_executable  # noqa: E402

TOL = 1e-9


@cache
def dump_executable() -> Path:
    """The closed_loop_dump of the latest cargo build (release or dev; built with --release
    if there is none)."""
    return example_executable("closed_loop_dump")


def native(study: dict, law: str, start: dict) -> dict | str:
    args = [str(dump_executable()), "--arm", study["robot"], "--law", law, "--duration", repr(study["stop_time"]), "--step", repr(study["step"])]
    for section in ("plant", "controller"):
        for name, value in start[section].items():
            args += ["--param", f"{section}.{name}={float(value)!r}"]
    proc = subprocess.run(args, capture_output=True, text=True)
    if proc.returncode != 0:
        return proc.stderr.strip()
    return json.loads(proc.stdout)


def check_dir(out: Path, jobs: int) -> tuple[int, int, list[str]]:
    study = json.loads((out / "study.json").read_text())
    rows = read_results(out).to_pylist()
    md = read_model_description(str(out / "fmus" / f"{study['robot']}_trajectory.fmu"))
    defaults = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    problems, identical = [], 0

    def one(row):
        start = start_values(study, row)
        moved = {k: v for k, v in start["trajectory"].items() if float(v) != defaults[k]}
        if moved:
            return f"run {row['run']}: trajectory {moved} differs from the FMU default, which closed_loop_dump runs"
        ref = native(study, row["law"], start)
        if isinstance(ref, str):
            return None if row["status"] == "failed" else f"run {row['run']}: native failed ({ref}), FMU row ok"
        if row["status"] == "failed" and not row["message"].startswith("diverged"):
            return f"run {row['run']}: FMU failed ({row['message'][:200]}), native ran"
        pairs = [("rmse", ref["rmse"]), ("max_abs_tau", ref["max_abs_tau"]), ("chattering", ref["chattering"])]
        pairs += [(f"rmse_{i + 1}", v) for i, v in enumerate(ref["rmse_joint"])]
        exact = True
        for column, want in pairs:
            have = row[column]
            if have != want:
                exact = False
                if not (math.isfinite(want) and abs(have - want) <= TOL * abs(want)):
                    return f"run {row['run']} {column}: FMU {have!r}, native {want!r}"
        return "exact" if exact else "close"

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for verdict in pool.map(one, rows):
            if verdict == "exact":
                identical += 1
            elif verdict not in (None, "close"):
                problems.append(verdict)
    return len(rows), identical, problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dirs", nargs="+", type=Path)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    try:
        dump_executable()
    except subprocess.CalledProcessError as error:
        print(f"closed_loop_dump could not be built ({error}): cargo build --release --example closed_loop_dump", file=sys.stderr)
        return 1
    failed = False
    for out in args.dirs:
        total, identical, problems = check_dir(out, args.jobs)
        print(f"{out}: {total} runs, {identical} bit-identical to the native simulator, {len(problems)} disagreements")
        for p in problems[:10]:
            print(f"  {p}")
        failed |= bool(problems)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
