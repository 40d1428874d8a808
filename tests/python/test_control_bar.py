"""The bar of docs/control.md on FMU defaults, through fmpy: a few 10 s loops on plant
seeds the tables do not use (tests/control_bar.rs covers every law and arm natively; the
FMUs reproduce the native simulator bit for bit, test_fmu_closed_loop.py).

Each loop: `<arm>_trajectory` → `<arm>_<law>` (no start value: the gain rule's defaults)
→ `<arm>_plant` with the start values of a scenario of src/scenarios.rs re-drawn on a
new seed."""

from __future__ import annotations

import pytest
from conftest import SUMMARIES
from robofmu.master import run_closed_loop
from thesis_scenarios import scenario

RMSE_BAR = 0.5
CHATTERING_BAR = 1.0  # N·m per 1 ms step on every joint: the worst joint's mean |Δτ|


def loop(name: str, seed: int, law: str | None = None, controller: dict | None = None) -> dict:
    """The plant of scenario `name` on `seed`, under `law` (default: the scenario's)."""
    s = scenario(name, seed)
    arm, law = name.split(".")[0], law or s["law"]
    result = run_closed_loop(arm, law, 10.0, plant_params=s["plant"], controller_params=controller)
    m = result.metrics
    chattering = m["chattering_worst_joint"]
    SUMMARIES.setdefault("control bar (fmpy, 10 s)", {})[(f"{name} {law} seed {seed} {controller or ''}", "rmse / worst joint's chattering")] = (
        f"{m['rmse']:.4f} / {chattering:.4f}"
    )
    return {"rmse": m["rmse"], "chattering": chattering}


@pytest.mark.parametrize("arm,table,row,seed", [("rr", "5_3", "constant", 41), ("ur10", "5_10", "sinusoidal", 42)])
def test_robust_fbl_beats_fbl_by_20_percent(arm, table, row, seed):
    fbl = loop(f"{arm}.{table}.{row}.rfbl", seed, law="fbl")
    rfbl = loop(f"{arm}.{table}.{row}.rfbl", seed)
    assert fbl["rmse"] <= RMSE_BAR and rfbl["rmse"] <= RMSE_BAR
    assert rfbl["rmse"] <= 0.8 * fbl["rmse"], (fbl, rfbl)
    assert rfbl["chattering"] <= CHATTERING_BAR, rfbl


@pytest.mark.parametrize("epsilon", [0.5, 5.0])
def test_ur10_asmc_holds_at_small_and_large_epsilon(epsilon):
    run = loop("ur10.5_10.constant.asmc", 43, controller={"epsilon": epsilon})
    assert run["rmse"] <= 0.15 and run["chattering"] <= CHATTERING_BAR, run


def test_scara_smc_merl_does_not_chatter():
    run = loop("scara.5_6.sinusoidal.fbl", 44, law="smc_merl")
    assert run["rmse"] <= RMSE_BAR and run["chattering"] <= CHATTERING_BAR, run
