#!/usr/bin/env bash
# Sourced by scripts/test.sh and scripts/demo.sh: makes .venv in the repo root with the
# pinned requirements.txt installed. Re-installs only when requirements.txt (or the
# interpreter) changed since the last install.
PYTHON="${PYTHON:-python3}"
VENV=.venv
STAMP="$VENV/.requirements.stamp"

if ! "$VENV/bin/python" -c 'import sys' >/dev/null 2>&1; then
    printf '\n==> creating %s with %s\n' "$VENV" "$("$PYTHON" --version 2>&1)"
    rm -rf "$VENV"
    "$PYTHON" -m venv "$VENV"
fi
want="$(sha256sum requirements.txt | cut -d' ' -f1) $("$VENV/bin/python" -c 'import sys; print(sys.version)' | head -1)"
if [ "$(cat "$STAMP" 2>/dev/null || true)" != "$want" ]; then
    printf '\n==> installing requirements.txt into %s\n' "$VENV"
    "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input -q -r requirements.txt
    printf '%s\n' "$want" > "$STAMP"
else
    printf '\n==> %s is up to date with requirements.txt\n' "$VENV"
fi
# The repository's Python package (python/: robofmu.master, robofmu.study), editable so
# that the checkout's sources are what runs; its dependencies are the pins above.
if ! "$VENV/bin/python" -c 'import robofmu.study' >/dev/null 2>&1 \
    || [ "$("$VENV/bin/python" -c 'import robofmu, pathlib; print(pathlib.Path(robofmu.__file__).resolve().parents[1])')" != "$(pwd)/python" ]; then
    printf '\n==> installing python/ (robofmu) into %s\n' "$VENV"
    "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input -q --no-deps --no-build-isolation -e python
fi
