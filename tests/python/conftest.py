"""Shared pytest setup for the Python-side checks of robofmu."""

from __future__ import annotations

import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))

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
