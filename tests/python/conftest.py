"""Shared pytest setup for the Python-side checks of robofmu."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))


def cargo(*args: str, timeout: float = 1800) -> str:
    """stdout of `cargo ARGS` run in the repository; fails the test, with cargo's stderr,
    if it exits non-zero. `$CARGO` overrides the cargo binary."""
    command = [os.environ.get("CARGO", "cargo"), *args]
    proc = subprocess.run(command, cwd=REPO_ROOT, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, (
        f"{' '.join(command)} exited {proc.returncode}\n--- stderr ---\n{proc.stderr[-4000:]}"
    )
    return proc.stdout

# Filled by test modules: {section: {(row, column): text}}; printed after the run so CI
# logs show the measured agreement, not only pass/fail.
SUMMARIES: dict[str, dict[tuple[str, str], str]] = {}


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
