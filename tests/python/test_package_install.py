"""The Python package as a user installs it: the wheel of `python/` built here, installed
with its `study` extra (pinned like requirements.txt) into a fresh venv in a temporary folder
outside the repository, run with a PATH that has no cargo and from a folder that is not the
repository: the catalogue read from the FMUs, a study and its report through the
`robofmu-study` console script on a local cluster, and the same study on a real `dask
scheduler` and `dask worker` started from that venv. Nothing it prints is a traceback.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from robofmu.master import FMU_DIR

REPO_ROOT = Path(__file__).resolve().parents[2]
STUDY = """robot = "rr"
law = ["fbl", "arfbl"]
fmus = "{fmus}"
stop_time = 0.5
step = 0.001
[plant]
uncertainty = 0.2
[monte_carlo]
samples = 2
seed0 = 7
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A venv with the wheel installed (and the study extra), in a temporary folder."""
    root = tmp_path_factory.mktemp("installed")
    wheels = root / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels), str(REPO_ROOT / "python")],
        check=True, capture_output=True, timeout=300,
    )
    (wheel,) = wheels.glob("robofmu-*.whl")
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    proc = subprocess.run(
        [str(venv / "bin/python"), "-m", "pip", "install", "-q", "--disable-pip-version-check", "-c", str(REPO_ROOT / "requirements.txt"), f"{wheel}[study]"],
        capture_output=True, text=True, timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    return venv


def user_env(venv: Path) -> dict[str, str]:
    """The environment of a user without cargo: the venv first, then the system's bin
    folders only; no ROBOFMU_FMU_DIR, no PYTHONPATH."""
    env = {k: v for k, v in os.environ.items() if k not in ("ROBOFMU_FMU_DIR", "PYTHONPATH", "CARGO", "VIRTUAL_ENV")}
    env["PATH"] = os.pathsep.join([str(venv / "bin"), "/usr/bin", "/bin"])
    return env


def run(venv: Path, args: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    proc = subprocess.run(args, cwd=cwd, env=user_env(venv), capture_output=True, text=True, timeout=timeout)
    assert "Traceback" not in proc.stdout + proc.stderr, f"{args}: a traceback\n{proc.stdout}\n{proc.stderr}"
    return proc


def user_folder(tmp_path: Path) -> tuple[Path, Path]:
    """A folder of the user's with three FMUs copied from fmus/ and a study naming them by
    absolute path; (folder, study file)."""
    fmus = tmp_path / "my_fmus"
    fmus.mkdir()
    for name in ("rr_trajectory", "rr_fbl", "rr_arfbl", "rr_plant"):
        shutil.copy(FMU_DIR / f"{name}.fmu", fmus)
    study = tmp_path / "study.toml"
    study.write_text(STUDY.format(fmus=fmus))
    return tmp_path, study


def test_the_installed_package_has_no_repository_in_it(installed, tmp_path):
    assert shutil.which("cargo", path=user_env(installed)["PATH"]) is None, "the user's PATH must have no cargo"
    folder, _ = user_folder(tmp_path)
    code = (
        "import json, robofmu, robofmu.master as m\n"
        "c = m.catalogue('my_fmus')\n"
        "print(json.dumps({'file': robofmu.__file__, 'arms': c.arms, 'laws': c.laws, 'default': str(m.FMU_DIR)}))\n"
    )
    proc = run(installed, [str(installed / "bin/python"), "-c", code], folder)
    assert proc.returncode == 0, proc.stderr
    seen = json.loads(proc.stdout)
    assert Path(seen["file"]).is_relative_to(installed), seen["file"]
    assert seen["arms"] == {"rr": 2} and "fbl" in seen["laws"] and "arfbl" in seen["laws"], seen
    assert seen["default"] == "fmus", seen
    assert (installed / "bin/robofmu-study").is_file()
    assert list(installed.glob("lib/python3*/site-packages/robofmu/py.typed")), "py.typed"


def test_a_study_and_its_report_locally(installed, tmp_path):
    folder, study = user_folder(tmp_path)
    proc = run(installed, ["robofmu-study", "check", str(study)], folder)
    assert proc.returncode == 0 and "4" in proc.stdout, proc.stdout + proc.stderr
    proc = run(installed, ["robofmu-study", "run", str(study), "--out", "results", "--workers", "2", "--no-progress"], folder)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    proc = run(installed, ["robofmu-study", "report", "results"], folder)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for name in ("summary.md", "summary.csv", "rmse_box.png", "worst_run.png"):
        assert (folder / "results" / name).is_file(), name


def test_a_study_on_a_dask_scheduler(installed, tmp_path):
    from test_study import start_dask_scheduler, start_dask_worker, stop_processes

    folder, study = user_folder(tmp_path)
    procs: list[subprocess.Popen] = []
    env, bin_dir = user_env(installed), installed / "bin"
    try:
        address = start_dask_scheduler(tmp_path, procs, bin_dir=bin_dir, env=env)
        # The worker has only the installed package, in a home of its own.
        start_dask_worker(address, tmp_path / "worker", "installed", procs, env=env, bin_dir=bin_dir)
        proc = run(installed, ["robofmu-study", "run", str(study), "--out", "results", "--scheduler", address, "--no-progress"], folder)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        proc = run(installed, ["robofmu-study", "report", "results"], folder)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert (folder / "results" / "summary.md").is_file()
    finally:
        stop_processes(procs)
