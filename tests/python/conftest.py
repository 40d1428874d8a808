"""Shared pytest setup for the Python-side checks of robofmu."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from ctypes import byref
from functools import cache
from pathlib import Path

import fmpy
import pytest
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, printLogMessage
from fmpy.logging import addLoggerProxy

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
# examples/thesis_scenarios.py: the thesis' plants from the crate (repository code, not the
# package's).
sys.path.insert(1, str(REPO_ROOT / "examples"))
# The FMUs the tests use, wherever pytest runs from (robofmu.master reads the variable when
# it is imported, below).
os.environ.setdefault("ROBOFMU_FMU_DIR", str(REPO_ROOT / "fmus"))


# fmpy's native logger proxy forwards every message of an FMU run with fmpy's default
# callbacks to one process-wide Python logger: the one of the latest proxied callbacks.
# `simulate_fmu(..., logger=f)` leaves that pointer at a thunk freed on return, and the next
# FMU message under the default callbacks, in the same test or a later one, would crash the
# whole run (see test_fmu_closed_loop.py::
# test_a_failed_start_is_reported_after_fmpy_logged_elsewhere). So right after every such
# call, point it back at fmpy's printer, held for the session. Test modules import
# `simulate_fmu` from fmpy after this conftest has replaced it.
_DEFAULT_LOGGER = fmi2CallbackLoggerTYPE(printLogMessage)
_PROXY_TARGET = fmi2CallbackFunctions()
_fmpy_simulate_fmu = fmpy.simulate_fmu


def _simulate_fmu_then_restore_the_logger_proxy(*args, **kwargs):
    try:
        return _fmpy_simulate_fmu(*args, **kwargs)
    finally:
        if kwargs.get("logger") is not None:
            _PROXY_TARGET.logger = _DEFAULT_LOGGER
            addLoggerProxy(byref(_PROXY_TARGET))


fmpy.simulate_fmu = _simulate_fmu_then_restore_the_logger_proxy


def run_checked(command: list, timeout: float = 600, cwd: Path | None = None) -> str:
    """stdout of ``command``; fails the test, with the command's stderr, if it exits non-zero."""
    proc = subprocess.run([str(part) for part in command], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, (
        f"{' '.join(map(str, command))} exited {proc.returncode}\n--- stderr ---\n{proc.stderr[-4000:]}"
    )
    return proc.stdout


def cargo(*args: str, timeout: float = 1800) -> str:
    """stdout of `cargo ARGS` run in the repository (``run_checked``). `$CARGO` overrides
    the cargo binary."""
    return run_checked([os.environ.get("CARGO", "cargo"), *args], timeout=timeout, cwd=REPO_ROOT)


# The tools and examples the tests run: cargo's dev builds with the workspace's features,
# the build the Rust tests of the test command make (scripts/test.sh builds these before
# pytest, so the calls below find them fresh); the FMUs they package or compare against are
# the shipped ones in fmus/. `cargo run` and builds without --workspace would compile the
# dependencies a second time for another feature set.
DEV_BUILD = REPO_ROOT / "target/debug"


def find_omsimulator() -> str | None:
    """OpenModelica's OMSimulator (on no package registry, README.md says how to build it):
    `$OMSIMULATOR`, else `OMSimulator` on PATH, else bin/OMSimulator under the prefix
    README's recipe installs to (/opt/oms) or /tmp/oms/install; None where there is none."""
    for candidate in (os.environ.get("OMSIMULATOR"), shutil.which("OMSimulator"), "/opt/oms/bin/OMSimulator", "/tmp/oms/install/bin/OMSimulator"):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


@cache
def example(name: str) -> Path:
    """target/debug/examples/NAME, built first (a no-op when it is up to date)."""
    cargo("build", "--quiet", "--workspace", "--example", name)
    return DEV_BUILD / "examples" / name


@cache
def robofmu_cli() -> Path:
    """target/debug/robofmu, built first (a no-op when it is up to date)."""
    cargo("build", "--quiet", "--workspace", "--bin", "robofmu")
    return DEV_BUILD / "robofmu"


# Filled by test modules: {section: {(row, column): text}}; printed after the run so CI
# logs show the measured agreement, not only pass/fail.
SUMMARIES: dict[str, dict[tuple[str, str], str]] = {}


def pytest_sessionfinish(session):
    """Under pytest-xdist (the test command runs `-n 2`) each worker hands its tables to the
    controller, which prints them."""
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:
        workeroutput["robofmu_summaries"] = [
            [title, [[row, column, text] for (row, column), text in cells.items()]] for title, cells in SUMMARIES.items()
        ]


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):  # noqa: ARG001 — xdist's hook, on the controller
    for title, cells in getattr(node, "workeroutput", {}).get("robofmu_summaries", []):
        table = SUMMARIES.setdefault(title, {})
        for row, column, text in cells:
            table[(row, column)] = text


def pytest_terminal_summary(terminalreporter, exitstatus, config):  # noqa: ARG001
    for title, cells in SUMMARIES.items():
        if not cells:
            continue
        rows = sorted({r for r, _ in cells})
        cols = list(dict.fromkeys(c for _, c in cells))
        terminalreporter.section(title)
        width = max(len(c) for c in cols) + 2
        terminalreporter.write_line("arm".ljust(8) + "".join(c.rjust(width) for c in cols))
        for r in rows:
            terminalreporter.write_line(
                r.ljust(8) + "".join(cells.get((r, c), "-").rjust(width) for c in cols)
            )
