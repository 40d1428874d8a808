"""One closed loop of robofmu FMUs through fmpy, plotted like the thesis' figures.

    .venv/bin/python examples/fmpy_closed_loop.py                       # UR10 + SMC-ERL, 10 s
    .venv/bin/python examples/fmpy_closed_loop.py --arm rr --law rfbl --uncertain

Couples <arm>_trajectory → <arm>_<law> → <arm>_plant from fmus/ with the docs/interface.md master
of robofmu.master (python/robofmu/master.py) and saves docs/img/<arm>_<law>[_uncertain].png: joint
tracking (q and q_ref), tracking error, torque τ and the robust gain ρ (or, for a law
without ρ, its Lyapunov function V). Build the FMUs first:
`cargo run --release --bin robofmu -- build`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
from robofmu.master import ARMS, LAWS, run_closed_loop, step_count  # noqa: E402
from thesis_scenarios import plant_params  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arm", default="ur10", choices=sorted(ARMS))
    parser.add_argument("--law", default="smc_erl", choices=LAWS)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--uncertain", action="store_true", help="the tables' uncertain plant (src/scenarios.rs), sinusoidal disturbance")
    parser.add_argument("--out", type=Path, default=None, help="PNG path (default docs/img/<arm>_<law>.png)")
    args = parser.parse_args()
    try:
        step_count(args.duration, 1e-3)  # the loop's step
    except ValueError as wrong:
        parser.error(f"--duration: {wrong}")

    plant = plant_params(args.arm, 2) if args.uncertain else None
    try:
        res = run_closed_loop(args.arm, args.law, args.duration, plant_params=plant)
    except FileNotFoundError as missing:
        print(f"fmpy_closed_loop: {missing}", file=sys.stderr)
        return 1
    name = f"{args.arm}_{args.law}{'_uncertain' if args.uncertain else ''}"
    out = args.out or REPO / "docs/img" / f"{name}.png"
    out.parent.mkdir(parents=True, exist_ok=True)

    m = res.metrics
    n = res.q.shape[1]
    t = res.time
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    colors = plt.cm.tab10(np.arange(n))
    for i in range(n):
        axes[0].plot(t, res.q_ref[:, i], "--", color=colors[i], lw=1.0)
        axes[0].plot(t, res.q[:, i], color=colors[i], lw=1.2, label=f"joint {i + 1}")
        axes[1].plot(t, res.q_ref[:, i] - res.q[:, i], color=colors[i], lw=1.0)
        axes[2].plot(t, res.tau[:, i], color=colors[i], lw=0.8)
    axes[0].set_ylabel("q (solid), q_ref (dashed)\nrad | m")
    axes[0].legend(ncol=min(n, 6), fontsize=8, loc="upper right")
    axes[1].set_ylabel("e = q_ref − q\nrad | m")
    axes[2].set_ylabel("τ\nN·m | N")
    diag = "rho" if "rho" in res.diagnostics else ("V" if "V" in res.diagnostics else None)
    if diag:
        axes[3].plot(t, res.diagnostics[diag], color="k", lw=1.0)
        axes[3].set_ylabel({"rho": "ρ", "V": "V"}[diag])
    else:
        axes[3].text(0.5, 0.5, "no ρ or V output", transform=axes[3].transAxes, ha="center")
    axes[3].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(
        f"{args.arm.upper()} + {args.law.upper().replace('_', '-')}"
        f"{' (perturbed plant, sinusoidal disturbance)' if args.uncertain else ''} through fmpy — "
        f"RMSE {m['rmse']:.4g} (aggregate), max |τ| {m['max_abs_tau']:.4g}"
    )
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"{out}: RMSE {m['rmse']:.6g} (aggregate), per joint {np.array2string(m['rmse_joint'], precision=4)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
