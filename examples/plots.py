"""The figures of docs/controllers.md, "Plots", written into docs/img/.

    source scripts/venv.sh && python examples/plots.py

Runs `cargo run --release --example plot_data` (the native simulator: the disturbance tables'
30-seed interval study and one RR run per law, as CSV in target/plot_data), then draws:

- rmse_<arm>.png (rr, scara, ur10): aggregate RMSE per law and disturbance row, mean over the
  plant seeds 1001-1030 with the 95 % interval of the mean (Student's t, 29 degrees of
  freedom), the same numbers as the 30-seed section of docs/thesis_tables.md;
- family_fbl.png, family_smc.png, family_inverse_dynamics.png: the RR arm on the
  time-varying-disturbance row of table 5.3: q vs q_ref, error, tau and rho per law;
- fig_5_6.png: rho of ARFBL and MARFBL (free to adapt) and the bound-derived rho over 20 s,
  on the table's plant (bold) and ten more (thin), as docs/thesis_tables.md tabulates.

`--no-run` reuses the CSVs already in target/plot_data.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "target" / "plot_data"
IMG = ROOT / "docs" / "img"
T_975_29 = 2.045

LABEL = {
    "inverse_dynamics": "ID",
    "fbl": "FBL",
    "rfbl": "RFBL",
    "arfbl": "ARFBL",
    "marfbl": "MARFBL",
    "smc": "SMC",
    "smc_erl": "SMC-ERL",
    "smc_merl": "SMC-MERL",
    "asmc": "ASMC",
}
ARMS = {
    "rr": ("RR", "table 5.3", ["fbl", "rfbl", "arfbl", "marfbl", "smc", "asmc"]),
    "scara": ("SCARA", "table 5.6", ["fbl", "rfbl", "arfbl", "marfbl"]),
    "ur10": ("UR10", "table 5.10", ["rfbl", "smc_erl", "asmc"]),
}
ROWS = ["Nominal (plant = model)", "No Error", "Constant Error", "Time-varying Error"]
ROW_LABEL = {
    "Nominal (plant = model)": "nominal (plant = model, 1 run)",
    "No Error": "no disturbance",
    "Constant Error": "constant disturbance",
    "Time-varying Error": "time-varying disturbance",
}
FAMILIES = {
    "fbl": ("Feedback-linearization family", ["fbl", "rfbl", "arfbl", "marfbl"]),
    "smc": ("Sliding-mode family", ["smc", "smc_erl", "smc_merl", "asmc"]),
}
COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red"]


def interval(values: list[float]) -> tuple[float, float]:
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, 0.0
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    return mean, T_975_29 * math.sqrt(var / n)


def rmse_charts() -> None:
    cells: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    with open(DATA / "rmse_seeds.csv") as f:
        for r in csv.DictReader(f):
            cells[(r["arm"], r["row"], r["law"])].append(float(r["rmse"]))
    for arm, (name, table, laws) in ARMS.items():
        fig, ax = plt.subplots(figsize=(8, 4.4))
        width = 0.8 / len(ROWS)
        for j, row in enumerate(ROWS):
            stats = [interval(cells[(arm, row, law)]) for law in laws]
            xs = [i + (j - (len(ROWS) - 1) / 2) * width for i in range(len(laws))]
            ax.bar(
                xs,
                [m for m, _ in stats],
                width,
                yerr=[h for _, h in stats],
                capsize=3,
                color=COLORS[j],
                label=ROW_LABEL[row],
                error_kw={"elinewidth": 1},
            )
        ax.set_xticks(range(len(laws)), [LABEL[law] for law in laws])
        ax.set_ylabel("aggregate RMSE (rad)" + (", joint 3 in m" if arm == "scara" else ""))
        ax.set_title(f"{name} ({table}): RMSE, mean ± 95 % interval over 30 plant seeds")
        ax.grid(axis="y", alpha=0.3)
        ax.set_axisbelow(True)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=len(ROWS), frameon=False)
        fig.tight_layout()
        fig.savefig(IMG / f"rmse_{arm}.png", dpi=110)
        plt.close(fig)


def read_trace(name: str) -> dict[str, list[float]]:
    with open(DATA / f"trace_{name}.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def family_figure(file: str, title: str, runs: list[tuple[str, str]], tmax: float | None = None) -> None:
    """runs: (label, trace name). Panels: q and q_ref per joint, error, tau, rho (if any);
    only t <= tmax when given."""
    traces = [(label, read_trace(name)) for label, name in runs]
    if tmax is not None:
        traces = [(label, {k: [v for v, t in zip(col, tr["t"]) if t <= tmax] for k, col in tr.items()}) for label, tr in traces]
    has_rho = any(max(abs(v) for v in tr["rho1"] + tr["rho2"]) > 0 for _, tr in traces)
    nrows = 4 if has_rho else 3
    fig, axes = plt.subplots(nrows, 2, figsize=(11, 2.5 * nrows + 0.6), sharex=True)
    for j in range(2):
        ref = traces[0][1]
        axes[0][j].plot(ref["t"], ref[f"q_ref{j + 1}"], "k--", lw=1.2, label="$q_{ref}$", zorder=5)
        for c, (label, tr) in enumerate(traces):
            t = tr["t"]
            q = tr[f"q{j + 1}"]
            e = [a - b for a, b in zip(tr[f"q_ref{j + 1}"], q)]
            axes[0][j].plot(t, q, color=COLORS[c], lw=1, label=label)
            axes[1][j].plot(t, e, color=COLORS[c], lw=1, label=label)
            axes[2][j].plot(t, tr[f"tau{j + 1}"], color=COLORS[c], lw=0.8, label=label)
            if has_rho and max(abs(v) for v in tr[f"rho{j + 1}"]) > 0:
                axes[3][j].plot(t, tr[f"rho{j + 1}"], color=COLORS[c], lw=1, label=label)
        axes[0][j].set_title(f"joint {j + 1}")
        axes[0][j].set_ylabel(f"$q_{j + 1}$ (rad)")
        axes[1][j].set_ylabel(f"$e_{j + 1} = q_{{ref}} - q$ (rad)")
        axes[2][j].set_ylabel(f"$\\tau_{j + 1}$ (N·m)")
        if has_rho:
            axes[3][j].set_ylabel(f"$\\rho_{j + 1}$ (robust gain)")
        axes[-1][j].set_xlabel("t (s)")
    for row in axes:
        for ax in row:
            ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.suptitle(title, fontsize=11, y=0.995)
    below_title = 0.985 - 0.028 * (title.count("\n") + 1)
    fig.tight_layout(rect=(0, 0, 1, below_title - 0.03))
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, below_title), ncol=len(labels), fontsize=9, frameon=False)
    fig.savefig(IMG / file, dpi=100)
    plt.close(fig)


def fig_5_6() -> None:
    with open(DATA / "rho_fig_5_6.csv") as f:
        ceiling = float(f.readline().split(",")[1])
        rows = list(csv.DictReader(f))
    series: dict[tuple[str, str], tuple[list[float], list[float]]] = defaultdict(lambda: ([], []))
    for r in rows:
        t, rho = series[(r["seed"], r["law"])]
        t.append(float(r["t"]))
        rho.append(float(r["rho"]))
    fig, ax = plt.subplots(figsize=(8, 4.2))
    styles = {"arfbl": ("ARFBL", "tab:blue"), "marfbl": ("MARFBL", "tab:red"), "rfbl_bound": ("bound-derived (eq. 4.28)", "tab:gray")}
    for (seed, law), (t, rho) in sorted(series.items()):
        label, color = styles[law]
        bold = seed == "1"
        ax.plot(t, rho, color=color, lw=1.6 if bold else 0.5, alpha=1.0 if bold else 0.45, label=label if bold else None)
    ax.axhline(ceiling, color="k", ls="--", lw=0.8, label="$\\rho_{max}$ (ARFBL, MARFBL)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$\\rho$ (rad/s²)")
    ax.set_title("Fig. 5.6 again: RR, table 5.3 time-varying disturbance, plant seed 1 (bold) and 2-11", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(IMG / "fig_5_6.png", dpi=110)
    plt.close(fig)


def main() -> None:
    if "--no-run" not in sys.argv:
        subprocess.run(
            ["cargo", "run", "--release", "--quiet", "--example", "plot_data", "--", str(DATA)],
            cwd=ROOT,
            check=True,
        )
    IMG.mkdir(parents=True, exist_ok=True)
    rmse_charts()
    fig_5_6()
    scenario = "RR, table 5.3 time-varying disturbance, plant seed 1"
    for key, (name, laws) in FAMILIES.items():
        family_figure(f"family_{key}.png", f"{name}: {scenario}", [(LABEL[law], law) for law in laws])
    family_figure(
        "family_inverse_dynamics.png",
        "Inverse dynamics (open loop, q(0) ≠ $q_{ref}$(0)): RR, plant = model and table 5.3 time-varying\n"
        "disturbance (seed 1); first 3 s shown: both drift away after that (RMSE over 10 s: hundreds of rad)",
        [("ID, plant = model", "inverse_dynamics_nominal"), ("ID, time-varying disturbance", "inverse_dynamics")],
        tmax=3.0,
    )
    for p in sorted(IMG.glob("*.png")):
        print(p.relative_to(ROOT))


if __name__ == "__main__":
    main()
