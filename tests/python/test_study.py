"""Batch studies (python/robofmu/study.py): study files, the serial runner, a local Dask
cluster of 2 worker processes, a real `dask scheduler` with two `dask worker` processes
(one SIGKILLed mid-study), a client stopped mid-study and restarted, failing runs, bad
study files, the report. Every time the rows must equal the serial in-process runs bit
for bit (every metric column; `wall_s` and `worker` excepted).

Budget: about a minute and a half on 2 cores (short RR loops; the cluster start-ups
dominate).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from robofmu.master import FMU_DIR, metrics, run_closed_loop
from robofmu.study import RESULTS, StudyError, load_study, run_serial, run_study
from thesis_scenarios import REPO_ROOT

VENV_BIN = Path(sys.executable).parent
# The study of the issue, verbatim but for the FMU folder.
ISSUE_STUDY = """\
robot = "rr"            # <robot>_trajectory, <robot>_<law>, <robot>_plant from `fmus`
law = "fbl"
fmus = "{fmus}"         # folder of the .fmu files (relative to the study file)
stop_time = 2.0
step = 0.001
[plant]                 # start values for every run; keys are variable names
uncertainty = 0.2
payload_mass = 0.3
[controller]
kd = 15.0
[trajectory]
[sweep]                 # one run per combination of these lists ("plant." /
"controller.kp" = [60.0, 120.0, 240.0]   # "controller." / "trajectory." + name)
[monte_carlo]           # `samples` runs per sweep point, plant seed = seed0, seed0 + 1, ...
samples = 5
seed0 = 100
"""
# Longer: so that a worker or the client can be stopped while runs are still pending. Rows
# reach results.parquet at most once a second, and 28 runs of this study once took only about
# that long on 2 workers: the client's SIGTERM then came after the study had ended, during
# the interpreter's exit (signal handlers already reset: exit -15, not 130). 80 runs last
# several flushes.
LONG_STUDY = """\
robot = "rr"
law = ["fbl", "smc"]
fmus = "{fmus}"
stop_time = 4.0
step = 0.001
[plant]
uncertainty = 0.2
disturbance_kind = 2
"disturbance_amplitude[1]" = -3.0
"disturbance_omega[1]" = 5.0
[monte_carlo]
samples = 40
seed0 = 7
"""
COMPARED = ("status", "message", "rmse", "rmse_1", "rmse_2", "max_abs_tau", "chattering", "max_abs_error", "seed", "law")


def write_study(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text.format(fmus=FMU_DIR))
    return path


def rows_by_run(rows: list[dict]) -> dict[str, dict]:
    by_run = {r["run"]: r for r in rows}
    assert len(by_run) == len(rows), "a run appears twice"
    return by_run


def assert_rows_equal(got: list[dict], expected: list[dict]):
    """Same runs, none missing, none twice, every compared column equal (floats by bits)."""
    got, expected = rows_by_run(got), rows_by_run(expected)
    assert set(got) == set(expected), f"missing {set(expected) - set(got)}, extra {set(got) - set(expected)}"
    for run, want in expected.items():
        have = got[run]
        for column in [*COMPARED, *(k for k in want if "." in k)]:
            a, b = have[column], want[column]
            if isinstance(b, float):
                assert np.float64(a).tobytes() == np.float64(b).tobytes(), f"run {run} {column}: {a!r} vs serial {b!r}"
            else:
                assert a == b, f"run {run} {column}: {a!r} vs serial {b!r}"


def results(out: Path) -> list[dict]:
    return pq.read_table(out / RESULTS).to_pylist()


@pytest.fixture(scope="module")
def issue_study(tmp_path_factory):
    path = write_study(tmp_path_factory.mktemp("issue"), ISSUE_STUDY)
    study = load_study(path)
    return study, run_serial(study)


@pytest.fixture(scope="module")
def long_study(tmp_path_factory):
    path = write_study(tmp_path_factory.mktemp("long"), LONG_STUDY)
    study = load_study(path)
    return path, study, run_serial(study)


def test_issue_study_file(issue_study):
    study, serial = issue_study
    runs = study.runs()
    assert len(runs) == 15 and len({r.run for r in runs}) == 15
    assert [r["controller.kp"] for r in serial] == [60.0] * 5 + [120.0] * 5 + [240.0] * 5
    assert [r["seed"] for r in serial] == [100, 101, 102, 103, 104] * 3
    assert all(r["status"] == "ok" for r in serial), [r["message"] for r in serial]
    # A row is the bare closed loop's metrics, same bits.
    first = serial[0]
    bare = run_closed_loop(
        "rr",
        "fbl",
        2.0,
        plant_params={"uncertainty": 0.2, "payload_mass": 0.3, "seed": 100},
        controller_params={"kd[1]": 15.0, "kd[2]": 15.0, "kp[1]": 60.0, "kp[2]": 60.0},
    ).metrics
    assert first["rmse"] == bare["rmse"] and first["chattering"] == bare["chattering"]
    assert [first["rmse_1"], first["rmse_2"]] == list(bare["rmse_joint"])
    # Higher K_P tracks better on every seed.
    for seed in range(100, 105):
        by_kp = [r["rmse"] for r in serial if r["seed"] == seed]
        assert by_kp[0] > by_kp[1] > by_kp[2], by_kp
    # Ids come from the parameters only: stable across loads.
    assert [r.run for r in load_study(study.path).runs()] == [r.run for r in runs]


def test_metrics_sum_in_order_like_the_native_accumulator():
    """master.metrics (cumsum) equals the element-by-element loop it replaced, bit for bit."""
    rng = np.random.default_rng(5)
    q_ref, q, tau = rng.normal(size=(1001, 3)), rng.normal(size=(1001, 3)), rng.normal(size=(1001, 3)) * 50
    e = q_ref - q
    squared = np.zeros(3)
    for row in e:
        squared += row * row
    mean_square = 0.0
    for s in squared:
        mean_square += s / len(e)
    change = np.zeros(3)
    for k in range(1, len(tau)):
        change += np.abs(tau[k] - tau[k - 1])
    chattering = 0.0
    for c in change / (len(e) - 1):
        chattering += c
    m = metrics(q_ref, q, tau)
    assert m["rmse"] == np.sqrt(mean_square / 3)
    assert m["rmse_joint"].tobytes() == np.sqrt(squared / len(e)).tobytes()
    assert m["chattering"] == chattering / 3
    assert m["chattering_worst_joint"] == float(np.max(change / (len(e) - 1)))


def test_local_cluster_of_two_workers(issue_study, tmp_path):
    study, serial = issue_study
    tally = run_study(study, tmp_path / "out", workers=2, show_progress=False)
    assert tally == {"runs": 15, "already": 0, "ok": 15, "failed": 0}
    rows = results(tmp_path / "out")
    assert_rows_equal(rows, serial)
    assert len({r["worker"] for r in rows}) == 2, "both workers ran"
    # Started again: nothing to do.
    assert run_study(study, tmp_path / "out", workers=0, show_progress=False)["already"] == 15


def test_an_output_folder_grows_only_its_own_study(tmp_path):
    """Samples and sweep values may grow into the same --out (only the new runs run);
    another start value, another swept key or other FMUs are another study: refused before
    anything runs, the folder's rows and study.json untouched."""
    short = ISSUE_STUDY.replace("stop_time = 2.0", "stop_time = 0.2").replace("[60.0, 120.0, 240.0]", "[60.0, 120.0]").replace("samples = 5", "samples = 2")
    out = tmp_path / "out"
    assert run_study(load_study(write_study(tmp_path, short, "first.toml")), out, workers=0, show_progress=False)["ok"] == 4
    manifest = (out / "study.json").read_text()
    others = {
        "start values": short.replace("kd = 15.0", "kd = 16.0"),
        # kd from the start values into the sweep: the same runs' values, another study.
        "start values, swept keys": short.replace("kd = 15.0\n", "").replace('"controller.kp" = [60.0, 120.0]', '"controller.kp" = [60.0, 120.0]\n"controller.kd" = [15.0]'),
        "stop_time": short.replace("stop_time = 0.2", "stop_time = 0.3"),
        "laws, digests, start values": short.replace('law = "fbl"', 'law = "rfbl"'),  # its FMU, its [controller.rfbl]
    }
    for culprit, text in others.items():
        with pytest.raises(StudyError) as error:
            run_study(load_study(write_study(tmp_path, text, "other.toml")), out, workers=0, show_progress=False)
        assert f"holds a study made with other {culprit} than" in str(error.value), (culprit, str(error.value))
    assert len(results(out)) == 4 and (out / "study.json").read_text() == manifest
    grown = short.replace("[60.0, 120.0]", "[60.0, 120.0, 240.0]").replace("samples = 2", "samples = 3")
    tally = run_study(load_study(write_study(tmp_path, grown, "grown.toml")), out, workers=0, show_progress=False)
    assert tally == {"runs": 9, "already": 4, "ok": 5, "failed": 0}
    assert_rows_equal(results(out), run_serial(load_study(tmp_path / "grown.toml")))


def test_fmus_travel_to_a_cluster_once(issue_study, tmp_path, monkeypatch):
    """Two studies with the same FMUs on one cluster (a resume, a step of a grown study, a
    second study against the same scheduler): the second sends no FMU, and a worker that
    joined in between gets them from the scheduler (its runs would fail without them)."""
    from distributed import Client
    from robofmu.study import local_cluster

    study, serial = issue_study
    with local_cluster(1) as cluster, Client(cluster) as client:
        sent = []
        register = client.register_plugin

        def counted(plugin, name=None, **kwargs):
            sent.append(name)
            return register(plugin, name=name, **kwargs)

        monkeypatch.setattr(client, "register_plugin", counted)
        run_study(study, tmp_path / "first", client=client, show_progress=False)
        assert len(sent) == 1
        cluster.scale(2)
        client.wait_for_workers(2)
        assert run_study(study, tmp_path / "second", client=client, show_progress=False)["ok"] == 15
        assert len(sent) == 1, "the FMUs were sent again"
        rows = results(tmp_path / "second")
        assert_rows_equal(rows, serial)
        assert len({r["worker"] for r in rows}) == 2, "the worker that joined ran some"


def test_batches_of_runs_and_a_run_that_kills_its_worker(tmp_path):
    """Runs travel in batches (Dask tasks of several runs); a run that kills its worker
    process takes only itself down: its batch is split into single runs, the others of
    the batch finish normally and the culprit alone is a failed row."""
    import cloudpickle
    import dask
    from distributed import Client, WorkerPlugin
    from robofmu.study import batch_size, batch_sizes, local_cluster

    # The issue's study with 20 seeds: 60 runs, 15 batches of 4, more than twice as many as
    # the cluster's threads, so Dask queues them (one task at a time on each worker).
    path = write_study(tmp_path, ISSUE_STUDY.replace("samples = 5", "samples = 20"))
    study = load_study(path)
    serial = run_serial(study)
    culprit = next(r for r in serial if r["seed"] == 105 and r["controller.kp"] == 120.0)

    class ExitOnRun(WorkerPlugin):
        """In the worker process: running the culprit's spec ends the process, as a crash would."""

        def __init__(self, run: str):
            self.run = run

        def setup(self, worker):  # noqa: ARG002
            # The module whose execute_run a Dask task calls (execute_on_worker's).
            import robofmu.cluster as module

            original, run = module.execute_run, self.run

            def execute_run(spec, paths):
                if spec["run"] == run:
                    os._exit(13)
                return original(spec, paths)

            module.execute_run = execute_run

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import tests/
    # No retry of a dying task, and one task per worker thread at a time: no innocent task
    # shares the dying worker.
    config = {"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0}
    try:
        with dask.config.set(config), local_cluster(2) as cluster, Client(cluster) as client:
            client.register_plugin(ExitOnRun(culprit["run"]), name="exit-on-run")
            tally = run_study(study, tmp_path / "out", client=client, show_progress=False, batch=4)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert tally == {"runs": 60, "already": 0, "ok": 59, "failed": 1}
    rows = rows_by_run(results(tmp_path / "out"))
    failed = rows.pop(culprit["run"])
    assert failed["status"] == "failed" and failed["message"].startswith("KilledWorker"), failed
    assert_rows_equal(list(rows.values()), [r for r in serial if r["run"] != culprit["run"]])
    # The default batch: ~40 000 steps, at most 8 runs, at least 4 tasks per worker thread.
    spec = {"stop_time": 10.0, "step": 0.001}
    assert batch_size([spec] * 1000, 2) == 4
    assert batch_size([{"stop_time": 2.0, "step": 0.001}] * 1000, 2) == 8
    assert batch_size([spec] * 15, 2) == 2
    assert batch_size([{"stop_time": 100.0, "step": 0.001}] * 1000, 2) == 1
    # The queue's last batches shrink to single runs: the workers end together.
    sizes = batch_sizes(100, 4, 2)
    assert sum(sizes) == 100 and sizes == sorted(sizes, reverse=True) and sizes[0] == 4
    assert sizes[-7:] == [1] * 7 and sizes.count(4) == 19, sizes
    assert batch_sizes(15, 2, 2) == [2] * 4 + [1] * 7
    with pytest.raises(StudyError, match="--batch"):
        run_study(study, tmp_path / "out2", workers=2, batch=0, show_progress=False)


def test_local_cluster_workers_have_the_quiet_housekeeping():
    """The runner's own cluster: its scheduler and every worker process use QUIET_DASK's
    intervals (a worker gets its configuration from its nanny) and glibc's malloc trimming,
    the caller's configuration is left as it was."""
    import dask
    from distributed import Client
    from robofmu.study import QUIET_DASK, local_cluster

    before = {key: dask.config.get(key) for key in QUIET_DASK}
    exported = os.environ.get("MALLOC_TRIM_THRESHOLD_")  # before a nanny sets it here too
    with local_cluster(2) as cluster, Client(cluster) as client:
        seen = client.run(lambda: {key: dask.config.get(key) for key in QUIET_DASK})
        assert len(seen) == 2
        for worker, config in seen.items():
            assert config == QUIET_DASK, worker
        # glibc's own malloc trimming, not Dask's MALLOC_TRIM_THRESHOLD_=65536 (unless exported).
        trim = client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
        assert set(trim.values()) == {exported}, trim
        callbacks = cluster.scheduler.periodic_callbacks  # ms; the defaults are 500 and 20
        assert callbacks["monitor"].callback_time == 5000 and callbacks["tick"].callback_time == 1000
    assert {key: dask.config.get(key) for key in QUIET_DASK} == before


def test_failing_runs_are_rows(tmp_path):
    """An fmi2Error at initialization, a discarded step and a divergence each give a
    failed row with its message; the other runs go on."""
    path = write_study(
        tmp_path,
        """\
robot = "rr"
law = "fbl"
fmus = "{fmus}"
stop_time = 0.5
step = 0.001
max_error = 1.0
[plant]
disturbance_kind = 1
[sweep]
"plant.internal_step" = [1e-3, 1e-12]
"plant.disturbance_amplitude[2]" = [0.0, 1e300, 400.0]
""",
    )
    study = load_study(path)
    serial = run_serial(study)
    by_point = {(r["plant.internal_step"], r["plant.disturbance_amplitude[2]"]): r for r in serial}
    assert by_point[(1e-3, 0.0)]["status"] == "ok"
    refused = by_point[(1e-12, 0.0)]
    assert refused["status"] == "failed" and "internal_step" in refused["message"], refused["message"]
    discarded = by_point[(1e-3, 1e300)]
    assert discarded["status"] == "failed" and "discard" in discarded["message"].lower(), discarded["message"]
    diverged = by_point[(1e-3, 400.0)]
    assert diverged["status"] == "failed" and diverged["message"].startswith("diverged"), diverged["message"]
    run_study(study, tmp_path / "out", workers=0, show_progress=False)
    assert_rows_equal(results(tmp_path / "out"), serial)
    # The report of sweep points whose every run failed: no box, "all failed" cells, "–".
    from robofmu.report import report

    report(tmp_path / "out", replay=False)
    for name in ("rmse_box.png", "rmse_heatmap.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0, name
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "| fbl | 0 | 1e-12 | 1 | 1 | – |" in summary and "None" not in summary, summary


def test_imperfection_parameters_sweep_through_a_study(tmp_path):
    """The plant's torque limit and noise and the controller's delay are study keys like
    any parameter: each switched on changes the result, a bad value fails its row only."""
    path = write_study(
        tmp_path,
        """\
robot = "rr"
law = "fbl"
fmus = "{fmus}"
stop_time = 0.5
step = 0.001
[plant]
noise_seed = 3
[sweep]
"plant.torque_limit[1]" = [0.0, 5.0, -1.0]
"plant.noise_q_std[2]" = [0.0, 1e-3]
"controller.delay_steps" = [0, 4]
""",
    )
    rows = run_serial(load_study(path))
    by_point = {(r["plant.torque_limit[1]"], r["plant.noise_q_std[2]"], r["controller.delay_steps"]): r for r in rows}
    plain = by_point[(0.0, 0.0, 0)]
    assert plain["status"] == "ok"
    for point in [(5.0, 0.0, 0), (0.0, 1e-3, 0), (0.0, 0.0, 4)]:
        assert by_point[point]["status"] == "ok", by_point[point]["message"]
        assert by_point[point]["rmse"] != plain["rmse"], point
    refused = by_point[(-1.0, 0.0, 0)]
    assert refused["status"] == "failed" and "torque_limit[1]" in refused["message"], refused["message"]


BAD_STUDIES = [
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[plant]\nuncertainity = 0.2\n', "rr_plant declares no parameter 'uncertainity'"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[controller]\nkp = "high"\n', "kp[1] is Real, got str 'high'"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[plant]\nseed = 1.5\n', "seed is Integer, got float"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[sweep]\n"controller.kp" = []\n', "empty list"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[sweep]\nkp = [1.0]\n', "plant.NAME, controller.NAME or trajectory.NAME"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[sweep]\n"controller.rho" = [1.0]\n', "rr_fbl declares no parameter 'rho'"),
    ('robot = "rr"\nlaw = ["fbl", "smc"]\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[controller]\nkp = 100.0\n', "rr_smc declares no parameter 'kp[1]'"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[monte_carlo]\nsamples = 0\n', "samples must be an integer ≥ 1"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[plant]\nseed = 3\n[monte_carlo]\nsamples = 2\n', "plant seed is set by [monte_carlo]"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.003\n', "not a whole number of steps"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\nstoptime = 2.0\n', "unknown key(s) ['stoptime']"),
    ('robot = "rr"\nlaw = "fbi"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n', "rr_fbi.fmu does not exist"),
    ('robot = "puma"\nlaw = "fbl"\nstop_time = 1.0\nstep = 0.001\n', "robot = 'puma' is not one of"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[plant]\n"q0[3]" = 0.1\n', "rr_plant declares no parameter 'q0[3]'"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[plant]\n"tau[1]" = 0.1\n', "declares no parameter 'tau[1]'"),
    ('robot = "rr"\nlaw = "fbl"\nfmus = "{fmus}"\nstop_time = 1.0\nstep = 0.001\n[sweep]\n"plant.uncertainty" = [0.1, 0.1]\n', "repeats a value"),
    ('robot = "rr"\nlaw = "fbl"\nstop_time = 1.0\nstep = \n', "not valid TOML"),
]


@pytest.mark.parametrize("text,culprit", BAD_STUDIES, ids=[c for _, c in BAD_STUDIES])
def test_bad_study_files_fail_before_anything_runs(tmp_path, text, culprit):
    path = write_study(tmp_path, text)
    with pytest.raises(StudyError) as error:
        load_study(path)
    assert culprit in str(error.value)
    assert str(path) in str(error.value)


@pytest.mark.parametrize("index", [0, 3])
def test_bad_study_file_on_the_command_line(tmp_path, index):
    """The CLI: exit 2, the message on stderr, no output folder made."""
    text, culprit = BAD_STUDIES[index]
    path = write_study(tmp_path, text)
    proc = subprocess.run(
        [sys.executable, "-m", "robofmu.study", "run", str(path), "--out", str(tmp_path / "out"), "--workers", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and culprit in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_progress_into_a_log_file_is_sparse(tmp_path):
    """With stderr not a terminal (a batch job's log) the bar is drawn at the start, at most
    every 30 s and at the end, not ten times a second: 15 runs, at most three bars."""
    path = write_study(tmp_path, ISSUE_STUDY)
    proc = subprocess.run(
        [sys.executable, "-m", "robofmu.study", "run", str(path), "--out", str(tmp_path / "out"), "--workers", "0"],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    bars = [line for line in proc.stderr.replace("\r", "\n").splitlines() if "run/s" in line]
    assert 1 <= len(bars) <= 3 and "15/15" in bars[-1], bars


def test_unusable_paths_are_study_errors(tmp_path):
    """A folder or a binary file given as the study, an --out that cannot be a folder: a
    StudyError naming the path (exit 2 on the command line), not an OSError's traceback."""
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b'robot = "rr"\xff\n')
    for path, culprit in ((tmp_path, "cannot read the study file"), (binary, "not a UTF-8 text file")):
        with pytest.raises(StudyError, match=culprit):
            load_study(path)
    study = load_study(write_study(tmp_path, ISSUE_STUDY))
    (tmp_path / "a_file").write_text("")
    for out in (tmp_path / "a_file", tmp_path / "a_file" / "below"):
        with pytest.raises(StudyError, match="cannot make the output folder"):
            run_study(study, out, workers=0, show_progress=False)


def wait_for_rows(out: Path, count: int, proc: subprocess.Popen, timeout: float = 120, workers: int = 1) -> int:
    """Wait until results.parquet holds ``count`` rows, made by ``workers`` distinct workers."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"the study ended before {count} rows: {proc.communicate()}"
        try:
            table = pq.read_table(out / RESULTS, columns=["worker"])
        except (FileNotFoundError, OSError):
            table = None
        n = 0 if table is None else table.num_rows
        if n >= count and len(set(table.column("worker").to_pylist())) >= workers:
            return n
        time.sleep(0.05)
    raise AssertionError(f"no {count} rows in {timeout} s")


def study_cli(path: Path, out: Path, *extra: str, env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "robofmu.study", "run", str(path), "--out", str(out), "--no-progress", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def test_client_stopped_mid_study_and_restarted(long_study, tmp_path):
    """Local cluster: SIGTERM (as Ctrl-C) to the client mid-study, then the same command
    again: it runs only what is missing, and the rows equal the serial runs."""
    path, study, serial = long_study
    out = tmp_path / "out"
    proc = study_cli(path, out, "--workers", "2")
    wait_for_rows(out, 4, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    first = len(results(out))
    assert 4 <= first < len(serial), first
    again = study_cli(path, out, "--workers", "2")
    stdout, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert f"{first} already there" in stdout, stdout
    assert_rows_equal(results(out), serial)


def test_one_run_at_a_time_in_an_output_folder(long_study, tmp_path):
    """A second `run` into a DIR whose study is running is exit 2 naming the holder, and
    the first goes on undisturbed; a SIGKILLed run leaves no lock behind."""
    path, _, serial = long_study
    out = tmp_path / "out"
    first = study_cli(path, out, "--workers", "2")
    deadline = time.monotonic() + 60
    while not (out / ".lock").is_file() or not (out / ".lock").read_text().startswith("pid"):
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.05)
    second = study_cli(path, out, "--workers", "0")
    _, err = second.communicate(timeout=120)
    assert second.returncode == 2 and f"is in use by another run of robofmu.study (pid {first.pid} on" in err, err
    wait_for_rows(out, 4, first)
    first.send_signal(signal.SIGKILL)
    first.wait(timeout=30)
    again = study_cli(path, out, "--workers", "2")
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert_rows_equal(results(out), serial)


def test_dask_scheduler_two_workers_one_killed_client_killed(long_study, tmp_path):
    """A real `dask scheduler` and two `dask worker` processes on 127.0.0.1, each in its
    own working folder (the FMUs reach them through the study's worker plugin). One
    worker is SIGKILLed mid-study and its runs are redone by the other; the client is
    SIGKILLed too and restarted; in the end every run is there once, equal to serial."""
    path, study, serial = long_study
    procs = []
    try:
        address = start_dask_scheduler(tmp_path, procs)
        workers = [start_dask_worker(address, tmp_path / f"worker{i}", f"w{i}", procs) for i in range(2)]
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)

        out = tmp_path / "out"
        client_proc = study_cli(path, out, "--scheduler", address)
        wait_for_rows(out, 3, client_proc, workers=2)  # rows come a batch at a time
        victim = workers[0]
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=30)
        wait_for_rows(out, 10, client_proc)
        client_proc.send_signal(signal.SIGKILL)
        client_proc.wait(timeout=30)
        partial = len(results(out))
        assert partial < len(serial), "the client was killed after the end"
        again = study_cli(path, out, "--scheduler", address)
        stdout, err = again.communicate(timeout=300)
        assert again.returncode == 0, err
        rows = results(out)
        assert_rows_equal(rows, serial)
        pids = {r["worker"].rsplit(":", 1)[1] for r in rows}
        assert str(victim.pid) in pids, "the killed worker had finished runs before it died"
        assert str(workers[1].pid) in pids
        # The FMUs travelled: the survivor holds them in its own scratch folder.
        shipped = list((tmp_path / "worker1/scratch").rglob("robofmu-fmus/*/model.fmu"))
        assert len(shipped) == len(study.digests), shipped
    finally:
        stop_processes(procs)


def test_scheduler_out_of_reach_and_workers_that_join_late(tmp_path):
    """--scheduler: an address where nothing answers is exit 2 naming it, no traceback, and
    harms nothing (the same folder then runs); a worker without robofmu is exit 2 naming
    it, and that worker lives on; a scheduler without workers yet makes the study wait,
    say so, and run on the worker that joins later."""
    path = write_study(tmp_path, ISSUE_STUDY)
    serial = run_serial(load_study(path))
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        silent = f"tcp://127.0.0.1:{probe.getsockname()[1]}"
    out = tmp_path / "out"
    proc = study_cli(path, out, "--scheduler", silent, env={**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"})
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    assert f"--scheduler {silent}: no Dask scheduler to connect to" in err and "Traceback" not in err, err
    procs = []
    try:
        address = start_dask_scheduler(tmp_path, procs)
        from distributed import Client

        # A worker whose environment has no robofmu (a stand-in package that fails to
        # import first on its path): the study is refused before any task reaches it.
        stand_in = tmp_path / "no_robofmu" / "robofmu"
        stand_in.mkdir(parents=True)
        (stand_in / "__init__.py").write_text('raise ModuleNotFoundError("No module named robofmu here", name="robofmu")\n')
        lacking = start_dask_worker(address, tmp_path / "lacking", "lacking", procs, env={**os.environ, "PYTHONPATH": str(stand_in.parent)})
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        refused = study_cli(path, out, "--scheduler", address)
        _, err = refused.communicate(timeout=120)
        assert refused.returncode == 2 and "1 of the cluster's workers cannot run the study" in err and "No module named robofmu here" in err, err
        assert lacking.poll() is None, "the worker without robofmu was ended"
        lacking.terminate()
        lacking.wait(timeout=30)

        with Client(address, timeout="30s") as client:
            deadline = time.monotonic() + 60
            while client.nthreads():
                assert time.monotonic() < deadline, "the scheduler still counts the ended worker"
                time.sleep(0.1)
        late = study_cli(path, out, "--scheduler", address)
        with Client(address, timeout="30s") as client:
            deadline = time.monotonic() + 60
            while not client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)):
                assert late.poll() is None and time.monotonic() < deadline, late.communicate()
                time.sleep(0.1)
        start_dask_worker(address, tmp_path / "worker", "late", procs)
        _, err = late.communicate(timeout=300)
        assert late.returncode == 0, err
        assert f"the scheduler at {address} has no workers yet" in err, err
        assert_rows_equal(results(out), serial)
    finally:
        stop_processes(procs)


def start_dask_scheduler(folder: Path, procs: list, bin_dir: Path = VENV_BIN, env: dict | None = None) -> str:
    """A `dask scheduler` process on 127.0.0.1 (a free port, working in ``folder``), added to
    ``procs``; its address. ``bin_dir``: where its `dask` is (default this venv's)."""
    import json

    scheduler_file = folder / "scheduler.json"
    procs.append(
        subprocess.Popen(
            [str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(scheduler_file)],
            cwd=folder,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    )
    deadline = time.monotonic() + 60
    while not scheduler_file.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    return json.loads(scheduler_file.read_text())["address"]


def start_dask_worker(address: str, home: Path, name: str, procs: list, env: dict | None = None, bin_dir: Path = VENV_BIN) -> subprocess.Popen:
    """A single-threaded `dask worker` process without nanny, working in its own ``home``
    (no file shared with the client), added to ``procs``."""
    home.mkdir()
    worker = subprocess.Popen(
        [
            str(bin_dir / "dask"), "worker", address, "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1",
            "--no-dashboard", "--local-directory", str(home / "scratch"), "--name", name,
        ],
        cwd=home,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    procs.append(worker)
    return worker


def stop_processes(procs: list) -> None:
    for p in reversed(procs):
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()


def test_report(issue_study, tmp_path):
    study, serial = issue_study
    out = tmp_path / "out"
    run_study(study, out, workers=0, show_progress=False)
    proc = subprocess.run([sys.executable, "-m", "robofmu.study", "report", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    for name in ("summary.md", "summary.csv", "rmse_box.png", "worst_run.png"):
        assert (out / name).stat().st_size > 0, name
    lines = (out / "summary.csv").read_text().splitlines()
    assert len(lines) == 1 + 3  # header + one per K_P
    kp60 = [r["rmse"] for r in serial if r["controller.kp"] == 60.0]
    header = lines[0].split(",")
    first = dict(zip(header, lines[1].split(",")))
    assert float(first["rmse_mean"]) == pytest.approx(np.mean(kp60), rel=1e-12)
    # 95 % interval with t(0.975, 4) = 2.776445.
    half = 2.7764451051977987 * np.std(kp60, ddof=1) / np.sqrt(5)
    assert float(first["rmse_ci95_high"]) == pytest.approx(np.mean(kp60) + half, rel=1e-9)
    assert int(first["worst_seed"]) == 100 + int(np.argmax(kp60))
    assert "| fbl | 60 |" in (out / "summary.md").read_text()
    # Without the study's FMUs in DIR/fmus the replay is a clear error, the rest written.
    shutil.rmtree(out / "fmus")
    for name in ("summary.md", "worst_run.png"):
        (out / name).unlink()
    proc = subprocess.run([sys.executable, "-m", "robofmu.study", "report", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "worst_run.png needs the study's FMUs, missing" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert (out / "summary.md").is_file() and not (out / "worst_run.png").exists()


@pytest.mark.parametrize("table", ["table_5_3", "table_5_6", "table_5_9", "table_5_10"])
def test_thesis_table_study_agrees_with_the_native_simulator(tmp_path, table):
    """examples/studies/<table>.toml (as written from robofmu::scenarios), cut to one seed
    and 1 s, run by the study runner and checked run for run against closed_loop_dump by
    examples/studies/check_native.py: every run bit-identical."""
    import importlib.util
    import tomllib

    from robofmu.study import study_from_dict

    source = REPO_ROOT / "examples/studies" / f"{table}.toml"
    raw = tomllib.loads(source.read_text())
    raw["stop_time"] = 1.0
    raw["monte_carlo"]["samples"] = 1
    raw["fmus"] = str(FMU_DIR)
    study = study_from_dict(raw, tmp_path / f"{table}.toml")
    tally = run_study(study, tmp_path / "out", workers=0, show_progress=False)
    assert tally["failed"] == 0 and tally["ok"] == len(study.runs())
    spec = importlib.util.spec_from_file_location("check_native", REPO_ROOT / "examples/studies/check_native.py")
    check_native = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(check_native)
    total, identical, problems = check_native.check_dir(tmp_path / "out", jobs=2)
    assert problems == [] and identical == total == tally["ok"], (identical, total, problems)


def test_system_of_fmus_connected_by_name_is_the_closed_loop():
    """robofmu.master.System (any FMUs, wired by name, evaluation order from the
    feedthrough declared in <ModelStructure>) gives ClosedLoop's bits on RR ARFBL."""
    from robofmu.master import System, fmu_path
    from thesis_scenarios import plant_params

    plant = plant_params("rr", 2)
    system = System({"plant": fmu_path("rr_plant"), "trajectory": fmu_path("rr_trajectory"), "controller": fmu_path("rr_arfbl")})
    try:
        assert system.order == ["plant", "trajectory", "controller"]
        got = system.run(1.0, 1e-3, {"plant": plant})
    finally:
        system.close()
    want = run_closed_loop("rr", "arfbl", 1.0, plant_params=plant)
    assert got["time"].tobytes() == want.time.tobytes()
    for i in range(2):
        assert got["plant"][f"q[{i + 1}]"].tobytes() == want.q[:, i].tobytes()
        assert got["controller"][f"tau[{i + 1}]"].tobytes() == want.tau[:, i].tobytes()
    assert got["controller"]["rho"].tobytes() == want.diagnostics["rho"].tobytes()
