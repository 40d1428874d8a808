"""``python -m robofmu.study report DIR``: the summary of a study's results.

Writes into DIR:

- ``summary.md`` and ``summary.csv``: one line per sweep point (law and every swept
  key): runs, failed, mean, standard deviation and 95 % confidence interval of the mean
  of the aggregate RMSE (Student t, n − 1 degrees of freedom), min, max, the worst seed
  and its run id; the mean max |τ| and chattering beside;
- ``rmse_box.png``: the RMSE distribution per sweep point (box plot, seeds as dots);
- ``rmse_heatmap[_<law>].png``: mean RMSE over two swept keys, when exactly two are swept
  besides the law;
- ``worst_run.png``: the tracking (q, q_ref, e, τ) of the run with the largest RMSE,
  rerun in-process from ``DIR/fmus`` (bit-identical to its row: the row's RMSE is checked).

Returns the printed lines (the Markdown table).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .master import ClosedLoop, ClosedLoopResult, metrics
from .study import RESULTS, StudyError, read_results, run_system, start_values


def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the regularized incomplete beta (modified Lentz)."""
    tiny, qab, qap, qam = 1e-300, a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def _betainc(a: float, b: float, x: float) -> float:
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def student_t_cdf(t: float, dof: int) -> float:
    x = dof / (dof + t * t)
    tail = 0.5 * _betainc(dof / 2.0, 0.5, x)
    return 1.0 - tail if t > 0 else tail


def student_t_quantile(p: float, dof: int) -> float:
    """t with P(T ≤ t) = p, by bisection on the CDF (p in (0.5, 1))."""
    lo, hi = 0.0, 1e3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if student_t_cdf(mid, dof) < p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def interval95(values: np.ndarray) -> tuple[float, float, float, float]:
    """(mean, std, low, high): the 95 % confidence interval of the mean."""
    n = len(values)
    if n == 0:
        return (math.nan,) * 4
    mean = float(np.mean(values))
    if n == 1:
        return mean, math.nan, math.nan, math.nan
    std = float(np.std(values, ddof=1))
    half = student_t_quantile(0.975, n - 1) * std / math.sqrt(n)
    return mean, std, mean - half, mean + half


def _fmt(v) -> str:
    if v is None:  # e.g. the worst seed of a sweep point without an ok run
        return "–"
    if isinstance(v, float):
        return "–" if math.isnan(v) else f"{v:.5g}"
    return str(v)


def summarize(rows: list[dict], keys: list[str]) -> list[dict]:
    """One summary per sweep point, in the order the points first appear."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault(tuple(row[k] for k in keys), []).append(row)
    lines = []
    for point, members in groups.items():
        ok = [r for r in members if r["status"] == "ok"]
        rmse = np.array([r["rmse"] for r in ok], float)
        mean, std, low, high = interval95(rmse)
        worst = max(ok, key=lambda r: r["rmse"]) if ok else None
        lines.append(
            {
                **dict(zip(keys, point)),
                "runs": len(members),
                "failed": len(members) - len(ok),
                "rmse_mean": mean,
                "rmse_std": std,
                "rmse_ci95_low": low,
                "rmse_ci95_high": high,
                "rmse_min": float(rmse.min()) if len(rmse) else math.nan,
                "rmse_max": float(rmse.max()) if len(rmse) else math.nan,
                "worst_seed": worst["seed"] if worst else None,
                "worst_run": worst["run"] if worst else None,
                "max_abs_tau_mean": float(np.mean([r["max_abs_tau"] for r in ok])) if ok else math.nan,
                "chattering_mean": float(np.mean([r["chattering"] for r in ok])) if ok else math.nan,
            }
        )
    return lines


def report(out: Path, replay: bool = True) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    table = read_results(out)
    manifest = out / "study.json"
    if table is None or not manifest.exists():
        raise StudyError(f"{out}: no {RESULTS} / study.json: run a study into it first")
    study = json.loads(manifest.read_text())
    rows = table.to_pylist()
    swept = list(study["sweep"])
    keys = ["law", *[k for k in swept if k != "law"]]
    summary = summarize(rows, keys)
    columns = list(summary[0]) if summary else keys

    with open(out / "summary.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(summary)
    failed = [r for r in rows if r["status"] != "ok"]
    head = [
        f"# {study['name']}: {study['robot']} × {', '.join(study['laws'])}",
        "",
        f"{len(rows)} runs ({len(failed)} failed), {study['stop_time']:g} s at h = {study['step']:g} s, "
        f"schedule {study['schedule']}; seeds {study['seed0']}…{study['seed0'] + study['samples'] - 1}"
        if study["samples"]
        else f"{len(rows)} runs ({len(failed)} failed), {study['stop_time']:g} s at h = {study['step']:g} s",
        "",
        "RMSE is the aggregate RMSE of docs/conventions.md; the interval is the 95 % confidence "
        "interval of the mean (Student t).",
        "",
    ]
    shown = [*keys, "runs", "failed", "rmse_mean", "rmse_std", "rmse_ci95_low", "rmse_ci95_high", "rmse_max", "worst_seed", "max_abs_tau_mean", "chattering_mean"]
    md = ["| " + " | ".join(shown) + " |", "|" + "---|" * len(shown)]
    for line in summary:
        md.append("| " + " | ".join(_fmt(line[c]) for c in shown) + " |")
    if failed:
        md += ["", "Failed runs:", ""]
        for r in failed[:20]:
            seed = "" if r["seed"] is None else f", seed {r['seed']}"
            md.append(f"- `{r['run']}` ({', '.join(f'{k}={r[k]}' for k in keys)}{seed}): {r['message'][:300]}")
        if len(failed) > 20:
            md.append(f"- … and {len(failed) - 20} more (summary.csv, {RESULTS})")
    text = head + md
    (out / "summary.md").write_text("\n".join(text) + "\n")

    # RMSE distribution per sweep point.
    labels, data = [], []
    for line in summary:
        point = tuple(line[k] for k in keys)
        values = [r["rmse"] for r in rows if r["status"] == "ok" and tuple(r[k] for k in keys) == point]
        labels.append("\n".join(f"{k.split('.')[-1]}={_fmt(v)}" for k, v in zip(keys, point)))
        data.append(values)
    fig, ax = plt.subplots(figsize=(max(6, 0.9 * len(labels) + 2), 4.5))
    ax.boxplot(data, showfliers=False)
    ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
    for i, values in enumerate(data, start=1):
        if not values:  # every run of the point failed: an empty box, no dots
            continue
        jitter = np.linspace(-0.15, 0.15, len(values)) if len(values) > 1 else [0.0]
        ax.plot(i + np.asarray(jitter), values, ".", color="tab:blue", alpha=0.5, ms=4)
    ax.set_ylabel("aggregate RMSE [rad | m]")
    ax.set_title(f"{study['name']}: RMSE per sweep point ({len(rows)} runs)")
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "rmse_box.png", dpi=100)
    plt.close(fig)
    text.append(f"\n{out / 'rmse_box.png'}")

    numeric = [k for k in keys if k not in ("law", "ssp")]
    if len(numeric) == 2:
        kx, ky = numeric
        for law in dict.fromkeys(line["law"] for line in summary):
            xs = sorted({line[kx] for line in summary if line["law"] == law})
            ys = sorted({line[ky] for line in summary if line["law"] == law})
            grid = np.full((len(ys), len(xs)), np.nan)
            all_failed = np.zeros(grid.shape, dtype=bool)
            for line in summary:
                if line["law"] == law:
                    cell = ys.index(line[ky]), xs.index(line[kx])
                    grid[cell] = line["rmse_mean"]
                    all_failed[cell] = line["failed"] == line["runs"]
            fig, ax = plt.subplots(figsize=(1.1 * len(xs) + 3, 0.8 * len(ys) + 2))
            image = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
            ax.set_xticks(range(len(xs)), [_fmt(x) for x in xs])
            ax.set_yticks(range(len(ys)), [_fmt(y) for y in ys])
            ax.set_xlabel(kx)
            ax.set_ylabel(ky)
            for (j, i), v in np.ndenumerate(grid):
                if all_failed[j, i]:
                    ax.text(i, j, "all failed", ha="center", va="center", color="tab:red", fontsize=8)
                else:
                    ax.text(i, j, _fmt(float(v)), ha="center", va="center", color="w", fontsize=8)
            fig.colorbar(image, label="mean RMSE")
            ax.set_title(f"{study['robot']} {law}: mean RMSE")
            fig.tight_layout()
            name = "rmse_heatmap.png" if len(study["laws"]) == 1 else f"rmse_heatmap_{law}.png"
            fig.savefig(out / name, dpi=100)
            plt.close(fig)
            text.append(str(out / name))

    ok = [r for r in rows if r["status"] == "ok"]
    if replay and ok:
        worst = max(ok, key=lambda r: r["rmse"])
        start = start_values(study, worst)
        # The FMUs of the worst run in DIR/fmus, by role: the package's components for an
        # SSP study, <robot>_trajectory / _<law> / _plant otherwise.
        if study.get("ssp"):
            paths = {c: out / "fmus" / f"{worst['ssp']}.{c}.fmu" for c in study["sections"]}
        else:
            models = {"trajectory": "trajectory", "controller": worst["law"], "plant": "plant"}
            paths = {role: out / "fmus" / f"{study['robot']}_{model}.fmu" for role, model in models.items()}
        missing = [str(path) for path in paths.values() if not path.is_file()]
        if missing:
            # The rest of the report is written by now; the replay needs the study's own
            # FMUs (DIR/fmus, copied by `run`), not whatever a build put in fmus/ since.
            raise StudyError(
                f"{out}: worst_run.png needs the study's FMUs, missing {', '.join(missing)}; "
                "the summary and the other plots are written (`report --no-replay` skips the replay)"
            )
        if study.get("ssp"):  # an SSP study: the package's components from DIR/fmus
            label = worst["ssp"]
            spec = {"stop_time": study["stop_time"], "step": study["step"], "start": start, "joints": study["n_joints"], "signals": study["signals"][label]}
            q_ref, q, tau = run_system(spec, paths)
            steps = round(study["stop_time"] / study["step"])
            res: SimpleNamespace | ClosedLoopResult = SimpleNamespace(time=np.arange(steps + 1) * study["step"], q_ref=q_ref, q=q, tau=tau, metrics=metrics(q_ref, q, tau))
        else:
            loop = ClosedLoop(study["robot"], worst["law"], paths=paths)
            try:
                res = loop.run(study["stop_time"], study["step"], start["plant"], start["controller"], start["trajectory"], study["schedule"])
            finally:
                loop.close()
        if res.metrics["rmse"] != worst["rmse"]:
            raise StudyError(f"replay of run {worst['run']} gave RMSE {res.metrics['rmse']!r}, its row says {worst['rmse']!r}")
        n = res.q.shape[1]
        fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
        colors = plt.cm.tab10(np.arange(n))
        for i in range(n):
            axes[0].plot(res.time, res.q_ref[:, i], "--", color=colors[i], lw=1)
            axes[0].plot(res.time, res.q[:, i], color=colors[i], lw=1.2, label=f"joint {i + 1}")
            axes[1].plot(res.time, res.q_ref[:, i] - res.q[:, i], color=colors[i], lw=1)
            axes[2].plot(res.time, res.tau[:, i], color=colors[i], lw=0.8)
        axes[0].set_ylabel("q, q_ref (dashed)")
        axes[0].legend(ncol=min(n, 6), fontsize=8)
        axes[1].set_ylabel("e = q_ref − q")
        axes[2].set_ylabel("τ")
        axes[2].set_xlabel("t [s]")
        for ax in axes:
            ax.grid(True, alpha=0.3)
        where = ", ".join(f"{k}={worst[k]}" for k in keys)
        fig.suptitle(f"worst run {worst['run']} ({where}, seed {worst['seed']}): RMSE {worst['rmse']:.5g}")
        fig.tight_layout()
        fig.savefig(out / "worst_run.png", dpi=100)
        plt.close(fig)
        text.append(str(out / "worst_run.png"))
    return text
