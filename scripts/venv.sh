#!/usr/bin/env bash
# Sourced by scripts/test.sh and scripts/demo.sh: makes .venv in the repo root with the
# pinned requirements installed: requirements.txt, or the file REQUIREMENTS names
# (scripts/demo.sh: requirements-demo.txt, a subset with the same pins). Re-installs only
# when that file (or the interpreter) changed since the last install; a .venv made from
# requirements.txt also serves the subset.
PYTHON="${PYTHON:-python3}"
VENV=.venv
STAMP="$VENV/.requirements.stamp"
REQUIREMENTS="${REQUIREMENTS:-requirements.txt}"

if ! "$VENV/bin/python" -c 'import sys' >/dev/null 2>&1; then
    printf '\n==> creating %s with %s\n' "$VENV" "$("$PYTHON" --version 2>&1)"
    rm -rf "$VENV"
    "$PYTHON" -m venv "$VENV"
fi
interpreter="$("$VENV/bin/python" -c 'import sys; print(sys.version)' | head -1)"
want="$(sha256sum "$REQUIREMENTS" | cut -d' ' -f1) $interpreter"
full="$(sha256sum requirements.txt | cut -d' ' -f1) $interpreter"
have="$(cat "$STAMP" 2>/dev/null || true)"
if [ "$have" != "$want" ] && [ "$have" != "$full" ]; then
    printf '\n==> installing %s into %s\n' "$REQUIREMENTS" "$VENV"
    "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input -q -r "$REQUIREMENTS"
    printf '%s\n' "$want" > "$STAMP"
else
    printf '\n==> %s is up to date with %s\n' "$VENV" "$REQUIREMENTS"
fi
# The repository's Python package (python/: robofmu.master, robofmu.study), editable so
# that the checkout's sources are what runs; its dependencies are the pins above.
if ! "$VENV/bin/python" -c 'import robofmu' >/dev/null 2>&1 || [ ! -x "$VENV/bin/robofmu-study" ] \
    || [ "$("$VENV/bin/python" -c 'import robofmu, pathlib; print(pathlib.Path(robofmu.__file__).resolve().parents[1])')" != "$(pwd)/python" ]; then
    printf '\n==> installing python/ (robofmu) into %s\n' "$VENV"
    "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input -q --no-deps --no-build-isolation -e python
fi
