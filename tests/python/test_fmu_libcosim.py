"""The closed loops under a second importer: OSP libcosim through libcosimpy 0.0.6.

How libcosim exchanges values (libcosim's `fixed_step_algorithm` and `slave_simulator`):

* Every slave keeps a cache of its connected outputs, refreshed after each call phase
  (after entering initialization mode, after each initialization iteration, after
  exiting initialization mode, after each `fmi2DoStep`). Inputs set by a connection are
  queued and written with `fmi2SetReal` right before the slave's next phase.
* Initialization: enter initialization mode; N iterations (N = number of slaves) of
  set inputs / get outputs on every slave followed by a transfer of every connection; exit
  initialization mode, get outputs, transfer. With no algebraic loop this settles to the
  docs/interface.md values at t = 0: the controller sees q(0) and q_ref(0), the plant gets τ(0).
* Each step: every slave (in parallel) sets its queued inputs and steps [t_k, t_k+1];
  only *after all steps* are outputs transferred to the connected inputs.

So, unlike docs/interface.md's schedule (read plant → set controller → read τ → set plant τ →
step), the controller's τ is read after its own step, from the inputs it held over the
previous interval: the plant integrates [t_k, t_k+1] with τ evaluated from the plant
outputs at t_k−1 (a one-step measurement delay; zero delay for the first step thanks to the
initialization iterations). Times are integer nanoseconds: t_k = k·h_ns/1e9 and the step
passed to fmi2DoStep is t_k+1 − t_k in double, which can differ from h by an ulp.

Like with like: `robofmu.master.ClosedLoop(..., schedule="libcosim")` reproduces that call
sequence with fmpy, and the libcosim run must agree with it to ≤ 1e-9 relative (τ, q, RMSE).
The fmpy docs/interface.md schedule is tied to the native simulator in test_fmu_closed_loop.py.
We also check that libcosim's result differs measurably from the docs/interface.md schedule,
so this comparison would catch a master that silently ignored the delay.

libcosimpy 0.0.6 API used: `CosimExecution.from_step_size(ns)`, `CosimLocalSlave`,
`add_local_slave`, `connect_real_variables`, `real_initial_value`/`integer_initial_value`
for start values, a time-series `CosimObserver` to read q, q_ref and τ at every step
(step 0 is the state after initialization). Its time series returns the samples of all but
the latest step, so we run one step past T and keep steps 0 … n.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SUMMARIES
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
from robofmu.master import ARMS, LAWS, ClosedLoop, metrics, run_closed_loop
from test_fmu_closed_loop import assert_close
from thesis_scenarios import plant_params

TOL = 1e-9
H_NS = 1_000_000  # 1 ms

log_output_level(CosimLogLevel.ERROR)


def run_libcosim(arm: str, law: str, duration: float, plant: dict | None = None, controller: dict | None = None):
    n = ARMS[arm]
    steps = round(duration * 1e9) // H_NS
    # Variable references by name from our own master's reading of each modelDescription
    # (the probe's fmpy instances are never instantiated).
    probe = ClosedLoop(arm, law)
    execution = CosimExecution.from_step_size(H_NS)
    index = {}
    for role, unit in (("plant", probe.plant), ("trajectory", probe.trajectory), ("controller", probe.controller)):
        index[role] = execution.add_local_slave(CosimLocalSlave(fmu_path=str(unit.path), instance_name=role))
    units = {"plant": probe.plant, "trajectory": probe.trajectory, "controller": probe.controller}

    def connect(src, out, dst, inp):
        status = execution.connect_real_variables(index[src], units[src].vr(out), index[dst], units[dst].vr(inp))
        assert status == 0, f"libcosim refused the connection {src}.{out} -> {dst}.{inp}"

    for i in range(1, n + 1):
        connect("plant", f"q[{i}]", "controller", f"q[{i}]")
        connect("plant", f"qd[{i}]", "controller", f"qd[{i}]")
        for name in ("q_ref", "qd_ref", "qdd_ref"):
            connect("trajectory", f"{name}[{i}]", "controller", f"{name}[{i}]")
        connect("controller", f"tau[{i}]", "plant", f"tau[{i}]")
    for role, params in (("plant", plant or {}), ("controller", controller or {})):
        for name, value in params.items():
            var = units[role].variables[name]
            if var.type == "Real":
                ok = execution.real_initial_value(index[role], var.valueReference, float(value))
            else:
                ok = execution.integer_initial_value(index[role], var.valueReference, int(value))
            assert ok, f"libcosim refused the start value {role}.{name}"
    observer = CosimObserver.create_time_series(buffer_size=steps + 10)
    execution.add_observer(observer)
    watched = {
        "q": ("plant", [f"q[{i}]" for i in range(1, n + 1)]),
        "q_ref": ("trajectory", [f"q_ref[{i}]" for i in range(1, n + 1)]),
        "tau": ("controller", [f"tau[{i}]" for i in range(1, n + 1)]),
    }
    for role, names in watched.values():
        for name in names:
            observer.start_time_series(index[role], units[role].vr(name), CosimVariableType.REAL)
    # The observer lags the execution by one step: run one step past T so that sample `steps` exists.
    assert execution.simulate_until((steps + 1) * H_NS), f"libcosim failed: {execution.status()}"
    out = {}
    for key, (role, names) in watched.items():
        columns = []
        for name in names:
            # Ask for one sample more than needed: libcosimpy 0.0.6 returns one fewer than
            # requested; keep the first steps + 1.
            times, step_numbers, values = observer.time_series_real_samples(
                index[role], units[role].vr(name), 0, steps + 2
            )
            times, step_numbers, values = list(times)[: steps + 1], list(step_numbers)[: steps + 1], list(values)[: steps + 1]
            assert list(step_numbers) == list(range(steps + 1)), f"{name}: steps {step_numbers[:3]}…{step_numbers[-3:]}"
            assert list(times) == [k * H_NS for k in range(steps + 1)]
            columns.append(values)
        out[key] = np.array(columns).T
    return out


def compare(arm, law, duration, plant=None, label="nominal"):
    lc = run_libcosim(arm, law, duration, plant)
    emulated = run_closed_loop(arm, law, duration, plant_params=plant, schedule="libcosim")
    worst = max(
        assert_close("q", lc["q"], emulated.q),
        assert_close("q_ref", lc["q_ref"], emulated.q_ref),
        assert_close("tau", lc["tau"], emulated.tau),
    )
    m_lc, m_em = metrics(lc["q_ref"], lc["q"], lc["tau"]), emulated.metrics
    assert abs(m_lc["rmse"] - m_em["rmse"]) <= TOL * m_em["rmse"]
    SUMMARIES.setdefault(f"libcosim vs fmpy (libcosim schedule), worst relative difference ({label})", {})[
        (arm, law)
    ] = f"{worst:.1e}"
    return lc, emulated


@pytest.mark.parametrize("arm,law", [(arm, law) for arm in ARMS for law in LAWS])
def test_libcosim_matches_fmpy_under_libcosim_schedule(arm, law):
    compare(arm, law, 1.0)


@pytest.mark.parametrize("arm,law", [("rr", "arfbl"), ("scara", "asmc"), ("ur10", "smc_merl")])
def test_libcosim_with_uncertainty_and_disturbance(arm, law):
    compare(arm, law, 2.0, plant=plant_params(arm, 2), label="perturbed, sinusoidal d")


def test_libcosim_schedule_is_not_the_spec_schedule():
    """The one-step delay is real: the docs/interface.md loop differs from libcosim's (and both
    track: the delay costs little at 1 ms)."""
    lc = run_libcosim("ur10", "fbl", 1.0)
    spec = run_closed_loop("ur10", "fbl", 1.0)
    assert np.max(np.abs(lc["tau"] - spec.tau)) > 1e-9 * np.max(np.abs(spec.tau))
    np.testing.assert_array_equal(lc["tau"][0], spec.tau[0])  # same τ(0): initialization settles
    assert metrics(lc["q_ref"], lc["q"], lc["tau"])["rmse"] < 10 * spec.metrics["rmse"] + 1e-3
