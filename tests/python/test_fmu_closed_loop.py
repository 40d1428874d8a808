"""Every arm × law closed loop of FMUs under the fmpy master reproduces the native simulator.

The FMU side is `robofmu.master.run_closed_loop` (docs/interface.md schedule, fmpy's FMU2Slave); the
native side is `examples/closed_loop_dump.rs`, i.e. `robofmu::simulate::simulate` with the
same law, gains, uncertainty and disturbance. Both receive the same parameter dictionary:
as start values on the FMUs, as `--param plant.NAME=VALUE` / `--param controller.NAME=VALUE`
on the dump.

Agreement: τ and q histories and the RMSE equal to ≤ 1e-9 relative. "Relative"
is per signal and run: max_k,i |fmu − native| ≤ 1e-9 · max_k,i |native| (element-wise
relative error is meaningless at zero crossings); the aggregate RMSE compares directly.

Budget: the full matrix (27 loops, nominal and perturbed + sinusoidal disturbance) over
2 s, one 10 s run per arm with a constant disturbance; a few seconds each.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import SUMMARIES, example
from robofmu.master import ARMS, LAWS, ClosedLoop, Unit, fmu_path, run_closed_loop
from thesis_scenarios import REPO_ROOT, plant_params

TOL = 1e-9

def dump_binary() -> str:
    return str(example("closed_loop_dump"))


def native(arm, law, duration, plant=None, controller=None) -> dict:
    args = [dump_binary(), "--arm", arm, "--law", law, "--duration", repr(duration)]
    for prefix, params in (("plant", plant or {}), ("controller", controller or {})):
        for name, value in params.items():
            args += ["--param", f"{prefix}.{name}={value!r}"]
    out = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"closed_loop_dump failed: {out.stderr}"
    return json.loads(out.stdout)


def assert_close(name, fmu, ref):
    fmu, ref = np.asarray(fmu, float), np.asarray(ref, float)
    assert fmu.shape == ref.shape, f"{name}: shape {fmu.shape} vs native {ref.shape}"
    scale = max(float(np.max(np.abs(ref))), 1e-300)
    worst = float(np.max(np.abs(fmu - ref)))
    assert worst <= TOL * scale, f"{name}: max |fmu - native| = {worst:.3e} > {TOL} * {scale:.3e}"
    return worst / scale


def compare(arm, law, duration, plant=None, controller=None, label="nominal"):
    fmu = run_closed_loop(arm, law, duration, plant_params=plant, controller_params=controller)
    ref = native(arm, law, duration, plant, controller)
    np.testing.assert_array_equal(fmu.time, np.asarray(ref["time"]))
    worst = max(
        assert_close("q", fmu.q, ref["q"]),
        assert_close("qd", fmu.qd, ref["qd"]),
        assert_close("q_ref", fmu.q_ref, ref["q_ref"]),
        assert_close("tau", fmu.tau, ref["tau"]),
    )
    m = fmu.metrics
    assert abs(m["rmse"] - ref["rmse"]) <= TOL * ref["rmse"], f"RMSE {m['rmse']!r} vs native {ref['rmse']!r}"
    np.testing.assert_allclose(m["rmse_joint"], ref["rmse_joint"], rtol=TOL, atol=0)
    assert abs(m["max_abs_tau"] - ref["max_abs_tau"]) <= TOL * ref["max_abs_tau"]
    assert abs(m["chattering"] - ref["chattering"]) <= TOL * max(ref["chattering"], 1e-300)
    # Diagnostics the controller FMU declares under the native names must agree too.
    for fmu_name, native_name in (("rho", "rho"), ("V", "V"), ("Vdot", "Vdot")):
        if fmu_name in fmu.diagnostics:
            scale = max(float(np.max(np.abs(ref[native_name]))), 1.0)
            diff = float(np.max(np.abs(fmu.diagnostics[fmu_name] - np.asarray(ref[native_name]))))
            assert diff <= TOL * scale, f"diagnostic {fmu_name}: {diff:.3e}"
    SUMMARIES.setdefault(f"FMU vs native, worst relative difference ({label})", {})[(arm, law)] = f"{worst:.1e}"
    return fmu, ref


MATRIX = [(arm, law) for arm in ARMS for law in LAWS]


@pytest.mark.parametrize("arm,law", MATRIX)
def test_nominal_closed_loop_matches_native(arm, law):
    compare(arm, law, 2.0)


@pytest.mark.parametrize("arm,law", MATRIX)
def test_uncertain_disturbed_closed_loop_matches_native(arm, law):
    compare(arm, law, 2.0, plant=plant_params(arm, 2), label="perturbed, sinusoidal d")


@pytest.mark.parametrize(
    "arm,law,controller",
    [("rr", "rfbl", None), ("scara", "smc", None), ("ur10", "smc_erl", None), ("rr", "fbl", {"kp[1]": 200.0})],
)
def test_full_ten_second_run_matches_native(arm, law, controller):
    """One thesis-length run per arm (constant disturbance), and one with a gain override."""
    compare(arm, law, 10.0, plant=plant_params(arm, 1), controller=controller, label="10 s, constant d")


def test_start_values_reach_the_plant():
    """q0 set through a start value is where the FMU plant starts (and a perturbed plant
    moves differently from the nominal one under the same law)."""
    q0 = {"q0[1]": 0.1, "q0[2]": -0.2}
    res = run_closed_loop("rr", "fbl", 0.01, plant_params=q0)
    np.testing.assert_array_equal(res.q[0], [0.1, -0.2])
    nominal = run_closed_loop("rr", "fbl", 0.5)
    perturbed = run_closed_loop("rr", "fbl", 0.5, plant_params=plant_params("rr", 2))
    assert np.max(np.abs(nominal.q - perturbed.q)) > 1e-6


def test_torque_limit_noise_and_delay_parameters_act_through_fmpy():
    """The imperfection parameters (docs/interface.md) set as start values: noise shows on
    the read q from t = 0 on the joints with σ > 0 only, reproducibly by seed; a torque
    limit below the commanded effort changes the motion (τ as read stays the commanded
    one); a delay holds the law at the first measurement for k ≤ d."""
    base = run_closed_loop("rr", "fbl", 0.3)
    noise = {"noise_q_std[1]": 1e-3, "noise_seed": 3}
    noisy = run_closed_loop("rr", "fbl", 0.3, plant_params=noise)
    assert noisy.q[0][0] != 0.0 and noisy.q[0][1] == 0.0
    np.testing.assert_array_equal(run_closed_loop("rr", "fbl", 0.3, plant_params=noise).q, noisy.q)
    other_seed = run_closed_loop("rr", "fbl", 0.3, plant_params={**noise, "noise_seed": 4})
    assert np.any(other_seed.q[:, 0] != noisy.q[:, 0])
    limit = 0.5 * np.max(np.abs(base.tau[:, 0]))
    limited = run_closed_loop("rr", "fbl", 0.3, plant_params={"torque_limit[1]": limit})
    assert np.max(np.abs(limited.tau[:, 0])) > limit
    assert np.max(np.abs(limited.q - base.q)) > 1e-6
    delayed = run_closed_loop("rr", "fbl", 0.3, controller_params={"delay_steps": 5})
    np.testing.assert_array_equal(delayed.tau[0], base.tau[0])
    assert np.max(np.abs(delayed.q - base.q)) > 1e-6


def _run_unit(unit: Unit, start: dict, inputs: list[str], signal, steps: int, h: float, outputs: list[str]):
    """A generator stepping one instance: set inputs signal(k), read outputs, doStep."""
    unit.instantiate(start)
    unit.enter_initialization()
    unit.exit_initialization()
    in_vrs = [unit.vr(v) for v in inputs]
    out_vrs = [unit.vr(v) for v in outputs]
    for k in range(steps):
        if in_vrs:
            unit.slave.setReal(in_vrs, list(signal(k)))
        yield unit.slave.getReal(out_vrs)
        unit.slave.doStep(k * h, h)
    yield unit.slave.getReal(out_vrs)


@pytest.mark.parametrize("name", ["rr_plant", "ur10_plant", "scara_trajectory", "rr_asmc", "ur10_marfbl"])
def test_two_instances_do_not_interfere(name):
    """Two instances of one FMU in one process, stepped alternately with different start
    values and inputs, give exactly what each gives alone (no shared mutable state)."""
    arm = name.split("_", 1)[0]
    n = ARMS[arm]
    probe = Unit(fmu_path(name), "probe")
    inputs = [v.name for v in probe.md.modelVariables if v.causality == "input"]
    outputs = [v.name for v in probe.md.modelVariables if v.causality == "output" and v.type == "Real"]
    starts = [{}, {}]
    if name.endswith("_plant"):
        starts = [{"q0[1]": 0.1}, {"q0[1]": -0.3, f"qd0[{n}]": 0.5}]
    elif name.endswith("_trajectory"):
        starts = [{}, {"omega[1]": 3.0}]

    def signal(which):
        def at(k):
            t = k * 1e-3
            return [(0.5 + which) * np.sin((j + 1) * t + which) for j in range(len(inputs))]

        return at

    steps, h = 300, 1e-3

    def alone(which):
        unit = Unit(fmu_path(name), f"alone{which}")
        try:
            return list(_run_unit(unit, starts[which], inputs, signal(which), steps, h, outputs))
        finally:
            unit.close()

    separate = [alone(0), alone(1)]
    a, b = Unit(fmu_path(name), "a"), Unit(fmu_path(name), "b")
    try:
        ga = _run_unit(a, starts[0], inputs, signal(0), steps, h, outputs)
        gb = _run_unit(b, starts[1], inputs, signal(1), steps, h, outputs)
        together = [[], []]
        for ya, yb in zip(ga, gb):
            together[0].append(ya)
            together[1].append(yb)
    finally:
        a.close()
        b.close()
    assert together[0] == separate[0]
    assert together[1] == separate[1]
    assert separate[0] != separate[1], "the two runs must differ for this test to mean anything"


def test_two_closed_loops_alive_at_once_equal_separate_runs():
    """Two whole closed loops (same three FMUs twice) alive at once in one process."""
    first = ClosedLoop("ur10", "asmc", suffix="_1")
    second = ClosedLoop("ur10", "asmc", suffix="_2")
    try:
        r1 = first.run(0.5, plant_params=plant_params("ur10", 2))
        r2 = second.run(0.5)
    finally:
        first.close()
        second.close()
    alone1 = run_closed_loop("ur10", "asmc", 0.5, plant_params=plant_params("ur10", 2))
    alone2 = run_closed_loop("ur10", "asmc", 0.5)
    np.testing.assert_array_equal(r1.tau, alone1.tau)
    np.testing.assert_array_equal(r2.tau, alone2.tau)


def test_a_failed_initialization_is_the_error_the_caller_sees():
    """Closing a loop whose start failed must not call fmi2Terminate on an instance that
    was never initialized (the FMU refuses it, which used to replace the real error)."""
    with pytest.raises(KeyError, match="no_such_gain"):
        run_closed_loop("rr", "fbl", 0.01, controller_params={"no_such_gain": 1.0})
    with pytest.raises(Exception, match="(?i)exitInitializationMode") as failed:
        run_closed_loop("rr", "smc", 0.01, controller_params={"epsilon": -1.0})
    assert "terminate" not in str(failed.value).lower()


@pytest.mark.parametrize(
    "duration, step, culprit",
    [(0.1, 0.0, "step must be"), (0.1, float("nan"), "step must be"), (-1.0, 1e-3, "duration must be"), (float("inf"), 1e-3, "duration must be"), (0.1005, 1e-3, "whole number of steps")],
)
def test_a_bad_duration_or_step_is_a_value_error_naming_it(duration, step, culprit):
    """Not a ZeroDivisionError or a NaN-to-integer error from inside the master."""
    with pytest.raises(ValueError, match=culprit):
        run_closed_loop("rr", "fbl", duration, step)


# Run in a fresh interpreter: fmpy's native logger proxy keeps one process-wide pointer to
# the Python logger of the latest proxied callbacks, so after `simulate_fmu(logger=f)` has
# returned it names a freed ctypes thunk. An FMU instantiated with fmpy's default callbacks
# that then logs crashes the process (SIGSEGV); robofmu.master must not depend on them.
FAILED_START_AFTER_A_LOGGED_SIMULATION = """
import gc
from fmpy import simulate_fmu
from robofmu.master import fmu_path, run_closed_loop
simulate_fmu(str(fmu_path("rr_plant")), stop_time=0.01, logger=lambda *message: None)
gc.collect()
try:
    run_closed_loop("rr", "smc", 0.01, controller_params={"epsilon": -1.0})
except Exception as error:
    print("refused:", error)
"""


def test_a_failed_start_is_reported_after_fmpy_logged_elsewhere():
    proc = subprocess.run(
        [sys.executable, "-c", FAILED_START_AFTER_A_LOGGED_SIMULATION],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(REPO_ROOT / "python")},
    )
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr[-2000:]}"
    # The FMU's own message reached the (robofmu) logger, with the value it refused.
    assert "epsilon" in proc.stdout and "refused:" in proc.stdout, proc.stdout


def test_extract_folders_of_killed_processes_are_swept(tmp_path):
    """A process ended by a signal skips atexit, so its unzipped FMUs stay in the temp folder
    (Dask workers closed by their nanny left gigabytes); the next process that unzips FMUs
    removes the folders of processes that are gone, and only those."""
    import signal

    env = {**os.environ, "TMPDIR": str(tmp_path)}
    unzip_then_die = (
        "import os, signal\n"
        "from robofmu.master import fmu_path, unpacked\n"
        "unpacked(fmu_path('rr_plant'))\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    killed = subprocess.run([sys.executable, "-c", unzip_then_die], env=env, capture_output=True, text=True, timeout=120)
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    left = sorted(tmp_path.glob("robofmu_fmus_*"))
    assert len(left) == 1 and any(left[0].rglob("*.so")), left
    # A folder of a live process (the pytest worker's own), one of a dead PID on another host
    # (a temp folder shared across machines or PID namespaces) and a folder that is not an
    # extract root stay.
    dead_pid, host_tag = left[0].name.removeprefix("robofmu_fmus_").split("_", 1)[0].split(".")
    alive = tmp_path / f"robofmu_fmus_{os.getpid()}.{host_tag}_keep"
    alive.mkdir()
    other_host = tmp_path / f"robofmu_fmus_{dead_pid}.otherhst_keep"  # not hex: never a host tag
    other_host.mkdir()
    other = tmp_path / "robofmu_fmus_notapid"
    other.mkdir()
    unzip_and_exit = "from robofmu.master import fmu_path, unpacked, extract_root\nunpacked(fmu_path('rr_plant'))\nprint(extract_root())\n"
    second = subprocess.run([sys.executable, "-c", unzip_and_exit], env=env, capture_output=True, text=True, timeout=120)
    assert second.returncode == 0, second.stderr
    assert not left[0].exists(), "the killed process' folder was not swept"
    assert alive.is_dir() and other_host.is_dir() and other.is_dir()
    assert not os.path.exists(second.stdout.strip()), "a normal exit removes its own folder"
