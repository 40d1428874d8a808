"""One run of a study: a closed loop (or an SSP system) with fresh FMU instances, reduced
to its row (``execute_run``), serially in this process (``run_serial``)."""

from __future__ import annotations

import math
import os
import socket
import time
from pathlib import Path

import numpy as np

from .master import ClosedLoop, System, metrics
from .studyfile import Run, Study

# --- One run --------------------------------------------------------------------------


def result_columns(joints: int, swept: list[str]) -> list[str]:
    return [
        "run",
        "law",
        *[k for k in swept if k != "law"],
        "seed",
        "status",
        "message",
        "rmse",
        *[f"rmse_{i}" for i in range(1, joints + 1)],
        "max_abs_tau",
        "chattering",
        "max_abs_error",
        "wall_s",
        "worker",
    ]


def execute_run(spec: dict, paths: dict[str, Path]) -> dict:
    """Run one closed loop (fresh instances) and reduce it to its row. Never raises for
    a failing run: the exception and the FMUs' log become the row's message."""
    n = spec["joints"]
    row = {"run": spec["run"], "law": spec["law"], **{k: v for k, v in spec["point"].items() if k != "law"}}
    row["seed"] = spec["seed"]
    nan = float("nan")
    row.update({"rmse": nan, **{f"rmse_{i}": nan for i in range(1, n + 1)}, "max_abs_tau": nan, "chattering": nan, "max_abs_error": nan})
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    log: list[str] = []
    started = time.perf_counter()
    try:
        if "ssp" in spec:
            q_ref, q, tau = run_system(spec, paths, log)
        else:
            loop = ClosedLoop(spec["robot"], spec["law"], paths=paths, log=log)
            try:
                result = loop.run(
                    spec["stop_time"],
                    spec["step"],
                    spec["start"]["plant"],
                    spec["start"]["controller"],
                    spec["start"]["trajectory"],
                    spec["schedule"],
                )
            finally:
                loop.close()
            q_ref, q, tau = result.q_ref, result.q, result.tau
        m = metrics(q_ref, q, tau)
        row["rmse"] = m["rmse"]
        for i in range(n):
            row[f"rmse_{i + 1}"] = float(m["rmse_joint"][i])
        row["max_abs_tau"] = m["max_abs_tau"]
        row["chattering"] = m["chattering"]
        row["max_abs_error"] = float(np.max(np.abs(q_ref - q)))
        values = [row["rmse"], row["max_abs_tau"], row["chattering"], row["max_abs_error"]]
        if not all(math.isfinite(v) for v in values):
            row["status"], row["message"] = "failed", "diverged: a metric is not finite"
        elif spec["max_error"] is not None and row["max_abs_error"] > spec["max_error"]:
            row["status"] = "failed"
            row["message"] = f"diverged: max |q_ref - q| = {row['max_abs_error']:.6g} > max_error = {spec['max_error']:g}"
        else:
            row["status"], row["message"] = "ok", ""
    except Exception as e:  # an FMI error or a discarded step: a row, not a stop
        row["status"] = "failed"
        row["message"] = f"{type(e).__name__}: {e}"
    if row["status"] == "failed" and log:
        row["message"] += " | FMU log: " + " ".join(log[-5:])
    row["wall_s"] = time.perf_counter() - started
    return row


def run_system(spec: dict, paths: dict[str, Path], log: list[str] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An SSP study's run: the package's components (``paths``, in SSD order) coupled by
    ``robofmu.master.System`` (the "spec" schedule; the SSD's connections were checked
    to be its by-name connections at load), start values per component; (q_ref, q, tau)
    over the communication points."""
    system = System(paths, log=log)
    try:
        out = system.run(spec["stop_time"], spec["step"], spec["start"])
    finally:
        system.close()
    n, where = spec["joints"], spec["signals"]
    column = lambda signal: np.column_stack([out[where[signal]][f"{signal}[{i}]"] for i in range(1, n + 1)])  # noqa: E731
    return column("q_ref"), column("q"), column("tau")


def failed_row(spec: dict, message: str) -> dict:
    n = spec["joints"]
    nan = float("nan")
    row = {"run": spec["run"], "law": spec["law"], **{k: v for k, v in spec["point"].items() if k != "law"}, "seed": spec["seed"]}
    row.update({"status": "failed", "message": message, "rmse": nan, **{f"rmse_{i}": nan for i in range(1, n + 1)}})
    row.update({"max_abs_tau": nan, "chattering": nan, "max_abs_error": nan, "wall_s": nan, "worker": ""})
    return row


def run_serial(study: Study, runs: list[Run] | None = None) -> list[dict]:
    """Every run of ``study`` one by one in this process (the reference of the tests)."""
    rows = []
    for run in study.runs() if runs is None else runs:
        spec = run.spec(study)
        paths = {role: study.fmu_file(model) for role, model in study.models(run.law).items()}
        rows.append(execute_run(spec, paths))
    return rows
