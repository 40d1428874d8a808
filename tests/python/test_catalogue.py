"""The Python package's arms and laws are read from the FMUs themselves (each carries
`resources/robofmu.json`, src/fmu/package.rs), and they are the catalogue that
`robofmu list --json` prints from the registries of src/arms.rs and src/control/mod.rs."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile

from conftest import robofmu_cli
from robofmu import master


def test_the_fmus_catalogue_is_the_cli_catalogue():
    out = subprocess.run([str(robofmu_cli()), "list", "--json"], capture_output=True, text=True, check=True, timeout=120)
    cli = json.loads(out.stdout)
    arms = {arm["name"]: arm["joints"] for arm in cli["arms"]}
    laws = tuple(law["name"] for law in cli["laws"])
    found = master.catalogue(master.FMU_DIR)
    assert (found.arms, found.laws) == (arms, laws)
    assert (master.ARMS, master.LAWS) == (arms, laws)
    expected = [f"{arm}_{kind}" for arm in arms for kind in ("plant", "trajectory", *laws)]
    assert [fmu["model_identifier"] for fmu in cli["fmus"]] == expected
    # Every FMU says what it is.
    feedback = {law["name"]: law["feedback"] for law in cli["laws"]}
    for fmu in cli["fmus"]:
        identifier, arm = fmu["model_identifier"], fmu["arm"]
        with zipfile.ZipFile(master.FMU_DIR / f"{identifier}.fmu") as archive:
            entry = json.loads(archive.read("resources/robofmu.json"))
        law = identifier[len(arm) + 1 :]
        kind = law if law in ("plant", "trajectory") else "controller"
        assert entry["kind"] == kind and entry["arm"] == arm and entry["builtin"] is True, identifier
        assert entry["joints"] == arms[arm] and tuple(entry["laws"]) == laws, identifier
        assert entry["law"] == (law if kind == "controller" else None), identifier
        assert entry["feedback"] == (feedback[law] if kind == "controller" else None), identifier


def test_importing_the_package_reads_nothing_and_runs_nothing(tmp_path):
    """`import robofmu.master` neither starts a program nor reads the FMUs (its
    dependencies imported before); an empty folder is an empty catalogue."""
    code = (
        # fmpy itself asks ldconfig for libraries when it is imported: imported first.
        "import fmpy, fmpy.fmi2, numpy\n"
        "import subprocess, zipfile\n"
        "def refuse(*a, **k): raise AssertionError('a subprocess or an FMU read at import')\n"
        "subprocess.Popen = refuse\n"
        "zipfile.ZipFile = refuse\n"
        "import robofmu, robofmu.master\n"
        "print('imported')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0 and "imported" in proc.stdout, proc.stderr
    empty = master.catalogue(tmp_path)
    assert (empty.arms, empty.laws) == ({}, ())
