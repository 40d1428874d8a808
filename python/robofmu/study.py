"""Batch studies of robofmu closed loops: Monte Carlo over plant seeds and sweeps of start
values, serial in-process or on a Dask cluster, resumable, one Parquet row per run.

    python -m robofmu.study run STUDY.toml --out DIR [--scheduler ADDRESS] [--workers N]
    python -m robofmu.study report DIR
    python -m robofmu.study check STUDY.toml          # validate and count the runs only

A study file (TOML)::

    robot = "rr"            # <robot>_trajectory, <robot>_<law>, <robot>_plant from `fmus`
    law = "fbl"             # or a list of laws, e.g. ["fbl", "rfbl"]: one run set per law
    fmus = "fmus"           # folder of the .fmu files (relative to the study file)
    stop_time = 2.0
    step = 0.001
    schedule = "spec"       # optional: "spec" (default) or "libcosim"
    max_error = 10.0        # optional: a run with max |q_ref - q| above this is "failed"
    [plant]                 # start values for every run; keys are variable names
    uncertainty = 0.2
    [controller]
    kd = 15.0               # kd[1] … kd[n] = 15
    [controller.rfbl]       # with a list of laws: start values of that law only
    epsilon = 1e-3
    [trajectory]
    [sweep]                 # one run per combination: "plant." / "controller." /
    "controller.kp" = [60.0, 120.0, 240.0]   # "trajectory." + name, or "law"
    [monte_carlo]           # `samples` runs per sweep point, plant seed = seed0, seed0 + 1, ...
    samples = 5
    seed0 = 100

An SSP study names a package instead of robot/law/fmus (see robofmu.ssp)::

    ssp = "fmus/ssp/rr_fbl.ssp"     # relative to the study file; or a list ("ssp" column)
    parameter_set = "perturbed"     # optional; default: the SSD's own bindings
    [plant]                         # tables by the SSD's component names, over the set

The package's components are coupled by ``robofmu.master.System`` ("spec" schedule only),
its SSD's connections checked to be the by-name ones; the set's values are the start
values the study's tables override.

A key that is the base name of a vector parameter (``kd`` for ``kd[1]`` … ``kd[n]``)
sets every element to the value. Everything is checked against the FMUs'
modelDescriptions before anything runs: a key that names no parameter, a value of the wrong type, an empty sweep or an unknown key is a
``StudyError`` naming the culprit.

Results: ``DIR/results.parquet``, rewritten atomically (temporary file + rename) with the
new rows every ``FLUSH_SECONDS`` (or 20 × the last rewrite's time, whichever is longer) and
at the end, so it is always a valid file; a run is
one row, its ``run`` column a hash of everything that defines the run (robot, law, times,
schedule, every start value). A run that fails (FMI error, discarded step, divergence,
a worker that died under it ``allowed-failures`` times) is a row with status "failed" and
its message. Started again with the same ``--out``, a study runs only the runs whose id is
not in the file yet. ``DIR`` also holds ``study.json`` (the resolved study) and
``fmus/`` (copies of the FMUs used, what ``report`` reruns the worst run with); a study
may grow into its DIR (more samples, more sweep values), and a DIR made of another study
(``FOLDER_IDENTITY``: other FMUs, start values, swept keys, …) is refused. One ``run`` at a
time in a DIR (``folder_lock``).

``robot`` may also name an arm of ``robofmu build --arm FILE --name NAME``, with ``fmus``
its folder: its joint count is its plant FMU's.

On Dask, the FMUs travel to the workers through a worker plugin (no shared file
system); every worker needs this package and fmpy installed (asked before the first
task: ``_workers_without_robofmu``). A run on a worker executes
``execute_run`` exactly as the serial path does, so rows are bit-identical whatever the
number of workers. A Dask task carries a batch of runs (``--batch``, the largest; default
``batch_size``: about 40 000 closed-loop steps, at most 8 runs, at least 4 tasks per
worker thread; the last batches shrink to single runs, ``batch_sizes``), its rows recorded
when it ends; a batch whose workers died is run again one run per task, so that a run that
crashes its worker fails alone.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import os
import shutil
import signal
import socket
import sys
import time
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows: no advisory file locks in the standard library's POSIX sense
    fcntl = None

import numpy as np
from distributed import WorkerPlugin

from .master import ARMS, BUILD_HINT, ClosedLoop, System, metrics, read_model_description
from .ssp import SspError, SspSystem, read_ssp

SECTIONS = ("plant", "controller", "trajectory")
TOP_KEYS = {
    "robot",
    "law",
    "fmus",
    "stop_time",
    "step",
    "schedule",
    "max_error",
    "plant",
    "controller",
    "trajectory",
    "sweep",
    "monte_carlo",
    "name",
    "description",
    "ssp",
    "parameter_set",
}
SSP_KEYS = TOP_KEYS - {"robot", "law", "fmus"}
SCHEDULES = ("spec", "libcosim")
RESULTS = "results.parquet"
FLUSH_SECONDS = 1.0
# A flush rewrites the whole file: 28 ms for 1 000 rows, 1.2 s for 100 000. The next
# flush waits at least FLUSH_COST_FACTOR × the last one's time, so rewriting never takes
# more than ~5 % of the client's time, however large the study grows.
FLUSH_COST_FACTOR = 20.0


class StudyError(ValueError):
    """A study file that cannot run; the message names the file and the culprit."""


# --- Study files ----------------------------------------------------------------------


@dataclass(frozen=True)
class Run:
    """One closed loop of a study: what ``execute_run`` needs, as plain data."""

    run: str
    law: str
    seed: int | None
    point: tuple[tuple[str, object], ...]
    start: dict = field(hash=False, compare=False)

    def spec(self, study: "Study") -> dict:
        ssp = {}
        if study.systems:
            ssp = {"ssp": self.law, "signals": study.signals[self.law]}
        return {
            **ssp,
            "joints": study.joints,
            "run": self.run,
            "robot": study.robot,
            "law": study.law_of.get(self.law, self.law),
            "stop_time": study.stop_time,
            "step": study.step,
            "schedule": study.schedule,
            "max_error": study.max_error,
            "start": self.start,
            "seed": self.seed,
            "point": dict(self.point),
            "fmus": {role: study.digests[model] for role, model in study.models(self.law).items()},
        }


def _type_name(value) -> str:
    return type(value).__name__


def coerce(where: str, variable, value):
    """``value`` as the declared type of ``variable``, or a StudyError."""
    kind = variable.type
    if kind == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise StudyError(f"{where}: {variable.name} is Real, got {_type_name(value)} {value!r}")
        if not math.isfinite(value):
            raise StudyError(f"{where}: {variable.name} must be finite, got {value!r}")
        return float(value)
    if kind in ("Integer", "Enumeration"):
        if isinstance(value, bool) or not isinstance(value, int):
            raise StudyError(f"{where}: {variable.name} is {kind}, got {_type_name(value)} {value!r}")
        if not -(2**31) <= value < 2**31:
            raise StudyError(f"{where}: {variable.name} = {value} does not fit a 32-bit Integer")
        return int(value)
    if kind == "Boolean":
        if not isinstance(value, bool):
            raise StudyError(f"{where}: {variable.name} is Boolean, got {_type_name(value)} {value!r}")
        return value
    if not isinstance(value, str):
        raise StudyError(f"{where}: {variable.name} is String, got {_type_name(value)} {value!r}")
    return value


def _settable(md) -> dict:
    """Variables a study may give start values: parameters (fixed or tunable)."""
    return {v.name: v for v in md.modelVariables if v.causality == "parameter" and v.variability in ("fixed", "tunable")}


@dataclass
class Study:
    path: Path
    robot: str
    laws: list[str]
    fmu_dir: Path
    stop_time: float
    step: float
    schedule: str
    max_error: float | None
    base: dict[str, dict]
    sweep: dict[str, list]
    samples: int | None
    seed0: int | None
    digests: dict[str, str]
    targets: dict[str, list[str]]
    per_law: dict[str, dict]
    name: str = ""
    # An SSP study (``ssp = ...``): ``laws`` are then the packages' labels (file stems),
    # swept as "ssp"; ``sections`` the SSD's component names.
    systems: dict[str, SspSystem] = field(default_factory=dict)
    sections: tuple[str, ...] = SECTIONS
    system_start: dict[str, dict] = field(default_factory=dict)  # label → section → values
    law_of: dict[str, str] = field(default_factory=dict)  # label → the controller's law
    signals: dict[str, dict] = field(default_factory=dict)  # label → {q, q_ref, tau: component}
    n_joints: int | None = None

    @property
    def dimension(self) -> str:
        """The swept key that picks the system: "law", or "ssp" in an SSP study."""
        return "ssp" if self.systems else "law"

    def models(self, law: str) -> dict[str, str]:
        if self.systems:
            return {c: f"{law}.{c}" for c in self.systems[law].components}
        return {"trajectory": f"{self.robot}_trajectory", "controller": f"{self.robot}_{law}", "plant": f"{self.robot}_plant"}

    def fmu_file(self, model: str) -> Path:
        if self.systems:
            label, _, component = model.rpartition(".")
            return self.systems[label].fmu_file(component)
        return self.fmu_dir / f"{model}.fmu"

    @property
    def swept_keys(self) -> list[str]:
        return list(self.sweep)

    @property
    def joints(self) -> int:
        return self.n_joints if self.n_joints is not None else ARMS[self.robot]

    def runs(self) -> list[Run]:
        """Every run, in a fixed order: sweep points (the sweep's key order, last key
        fastest), then seeds."""
        runs, seen = [], set()
        keys = self.swept_keys
        seeds = [self.seed0 + i for i in range(self.samples)] if self.samples else [None]
        for values in itertools.product(*(self.sweep[k] for k in keys)):
            point = tuple(zip(keys, values))
            law = dict(point).get(self.dimension, self.laws[0])
            for seed in seeds:
                start = {section: {**self.system_start.get(law, {}).get(section, {}), **self.base[section]} for section in self.sections}
                start["controller"].update(self.per_law[law])
                for key, value in point:
                    if key != self.dimension:
                        for name in self.targets[key]:
                            start[key.split(".", 1)[0]][name] = value
                if seed is not None:
                    start["plant"]["seed"] = seed
                run_id = run_identifier(self, law, start)
                if run_id in seen:
                    raise StudyError(f"{self.path}: two runs with the same parameters ({dict(point)}, seed {seed}): a sweep list repeats a value")
                seen.add(run_id)
                effective_seed = seed if seed is not None else start["plant"].get("seed")
                runs.append(Run(run_id, law, effective_seed, point, start))
        return runs

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "path": str(self.path),
            "robot": self.robot,
            "laws": self.laws,
            "stop_time": self.stop_time,
            "step": self.step,
            "schedule": self.schedule,
            "max_error": self.max_error,
            "base": self.base,
            "sweep": self.sweep,
            "samples": self.samples,
            "seed0": self.seed0,
            "digests": self.digests,
            "targets": self.targets,
            "per_law": self.per_law,
            "sections": list(self.sections),
            "ssp": {
                label: {"path": str(s.path), "ssd": s.ssd, "parameter_set": s.parameter_set, "digest": s.digest, "law": self.law_of[label]}
                for label, s in self.systems.items()
            },
            "system_start": self.system_start,
            "signals": self.signals,
            "n_joints": self.n_joints,
        }


def run_identifier(study: Study, law: str, start: dict) -> str:
    """A stable id from what defines a run (not from the FMU files' bytes: DIR pins
    those, see ``prepare_out``)."""
    ssp = {"ssp": law} if study.systems else {}
    canonical = json.dumps(
        {
            **ssp,
            "robot": study.robot,
            "law": law,
            "stop_time": study.stop_time,
            "step": study.step,
            "schedule": study.schedule,
            "max_error": study.max_error,
            "start": {s: sorted(start[s].items()) for s in study.sections},
        },
        sort_keys=True,
    )
    return hashlib.sha256(canonical.encode()).hexdigest()[:16]


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _number(where: str, value, *, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudyError(f"{where} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise StudyError(f"{where} must be > 0, got {value!r}")
    return float(value)


def load_study(path: Path | str, fmu_dir: Path | None = None) -> Study:
    """Parse and check a study file against the FMUs' modelDescriptions."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise StudyError(f"{path}: no such study file") from None
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{path}: not valid TOML: {e}") from None
    except UnicodeDecodeError as e:
        raise StudyError(f"{path}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
    except OSError as e:  # a folder, no permission, ...
        raise StudyError(f"{path}: cannot read the study file: {e.strerror or e}") from None
    return study_from_dict(raw, path, fmu_dir)


def study_from_dict(raw: dict, path: Path, fmu_dir: Path | None = None) -> Study:
    where = str(path)
    ssp_mode = "ssp" in raw
    allowed = SSP_KEYS if ssp_mode else TOP_KEYS - {"ssp", "parameter_set"}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        if ssp_mode and set(unknown) & {"robot", "law", "fmus"}:
            raise StudyError(f"{where}: {unknown} given with ssp: an SSP study takes its system (FMUs, law) from the package")
        if not ssp_mode and "parameter_set" in unknown:
            raise StudyError(f"{where}: parameter_set needs ssp = \"<package>.ssp\"")
        raise StudyError(f"{where}: unknown key(s) {unknown} (known: {sorted(allowed)})")
    for key in ("stop_time", "step") if ssp_mode else ("robot", "law", "stop_time", "step"):
        if key not in raw:
            raise StudyError(f"{where}: missing key {key!r}")
    stop_time = _number(f"{where}: stop_time", raw["stop_time"])
    step = _number(f"{where}: step", raw["step"])
    steps = round(stop_time / step)
    if steps < 1 or abs(steps * step - stop_time) > 1e-9 * stop_time:
        raise StudyError(f"{where}: stop_time = {stop_time} is not a whole number of steps of {step}")
    schedule = raw.get("schedule", "spec")
    if schedule not in SCHEDULES:
        raise StudyError(f"{where}: schedule = {schedule!r} is not one of {SCHEDULES}")
    if ssp_mode and schedule != "spec":
        raise StudyError(f"{where}: schedule = {schedule!r}: an SSP study runs the \"spec\" schedule only (robofmu.master.System)")
    max_error = raw.get("max_error")
    if max_error is not None:
        max_error = _number(f"{where}: max_error", max_error)

    ssp_fields: dict = {}
    if ssp_mode:
        ssp_fields = _load_systems(raw, path)
        laws = list(ssp_fields["systems"])
        robot = ssp_fields.pop("robot")
        digests = {f"{label}.{c}": comp.digest for label, sys_ in ssp_fields["systems"].items() for c, comp in sys_.components.items()}
        fmu_dir = path.parent
        sections = ssp_fields["sections"]

        def variables(section: str, law: str) -> dict:
            return _settable(ssp_fields["systems"][law].components[section].md)

        def model_name(section: str, law: str) -> str:
            system = ssp_fields["systems"][law]
            return f"{system.path.name} component {section} ({system.components[section].source})"

        def laws_to_check(section: str) -> list[str]:
            return laws  # each package has its own FMUs

    else:
        robot = raw["robot"]
        if not isinstance(robot, str) or not robot:
            raise StudyError(f"{where}: robot must be an arm's name, got {robot!r}")
        laws = raw["law"] if isinstance(raw["law"], list) else [raw["law"]]
        if not laws or not all(isinstance(law, str) for law in laws):
            raise StudyError(f"{where}: law must be a law name or a non-empty list of names, got {raw['law']!r}")
        if len(set(laws)) != len(laws):
            raise StudyError(f"{where}: law lists {laws} with a repeat")
        sections = SECTIONS
        if fmu_dir is None:
            fmus = raw.get("fmus", "fmus")
            if not isinstance(fmus, str):
                raise StudyError(f"{where}: fmus must be a folder name, got {fmus!r}")
            fmu_dir = (path.parent / fmus).resolve()
        fmu_dir = Path(fmu_dir)
        if robot not in ARMS and not (fmu_dir / f"{robot}_plant.fmu").is_file():
            raise StudyError(
                f"{where}: robot = {robot!r} is not one of the catalogue's {sorted(ARMS)}, and {fmu_dir} has no "
                f"{robot}_plant.fmu of an arm of yours (`robofmu build --arm FILE --name {robot} --out DIR`, then fmus = \"DIR\")"
            )

        # The FMUs: every law's controller, the trajectory and the plant.
        descriptions, digests = {}, {}
        models = {f"{robot}_trajectory", f"{robot}_plant", *(f"{robot}_{law}" for law in laws)}
        for model in sorted(models):
            file = fmu_dir / f"{model}.fmu"
            if not file.is_file():
                raise StudyError(f"{where}: {file} does not exist (robot {robot!r}, laws {laws}); {BUILD_HINT}")
            md = read_model_description(str(file))
            descriptions[model] = _settable(md)
            digests[model] = _digest(file)
            if model == f"{robot}_plant" and robot not in ARMS:
                # An arm of `robofmu build --arm`: its joint count is its plant's (one tau[i] each).
                ssp_fields = {"n_joints": sum(v.causality == "input" and v.name.startswith("tau[") for v in md.modelVariables)}

        def variables(section: str, law: str) -> dict:
            model = {"plant": f"{robot}_plant", "trajectory": f"{robot}_trajectory", "controller": f"{robot}_{law}"}[section]
            return descriptions[model]

        def model_name(section: str, law: str) -> str:
            return f"{robot}_{law}" if section == "controller" else f"{robot}_{section}"

        def laws_to_check(section: str) -> list[str]:
            return laws if section == "controller" else laws[:1]

    def elements(section: str, name: str, law: str | None = None) -> list[str]:
        """``name`` itself, or, for the base name of a vector (``kd`` of ``kd[1]``,
        ``kd[2]``), every element: one value for all joints."""
        table = variables(section, law or laws[0])
        if name not in table and f"{name}[1]" in table:
            return [v for v in table if v.startswith(f"{name}[") and v.endswith("]")]
        return [name]

    def check(section: str, name: str, value, context: str, only_law: str | None = None):
        """The value coerced to the variable's type for every law of the study (or
        ``only_law``)."""
        coerced = None
        for element in elements(section, name, only_law):
            coerced = check_one(section, element, value, context, only_law)
        return coerced

    def check_one(section: str, name: str, value, context: str, only_law: str | None = None):
        coerced = None
        for law in [only_law] if only_law else laws_to_check(section):
            table = variables(section, law)
            if name not in table:
                model = model_name(section, law)
                close = [v for v in table if v.split("[")[0] == name.split("[")[0]][:6]
                hint = f" (did you mean {close}?)" if close else f" (its parameters: {sorted(table)[:12]}{' …' if len(table) > 12 else ''})"
                raise StudyError(f"{context}: {model} declares no parameter {name!r}{hint}")
            coerced = coerce(context, table[name], value)
        return coerced

    base = {}
    per_law: dict[str, dict] = {law: {} for law in laws}  # [controller.<law>] tables
    unknown_sections = sorted(set(raw) & set(SECTIONS) - set(sections))
    if unknown_sections:
        raise StudyError(f"{where}: [{unknown_sections[0]}] names no component of the SSD (its components: {list(sections)})")
    for section in sections:
        values = raw.get(section, {})
        if not isinstance(values, dict):
            raise StudyError(f"{where}: [{section}] must be a table of start values")
        base[section] = {}
        for name, value in values.items():
            if isinstance(value, dict):
                if section != "controller" or name not in laws:
                    what = "package (file stem)" if ssp_mode else "law"
                    raise StudyError(
                        f"{where}: [{section}.{name}]: only [controller.<{what}>] tables, for a {what} of the study {laws}, hold start values of one {what}"
                    )
                for key, v in value.items():
                    coerced = check(section, key, v, f"{where}: [controller.{name}] {key}", only_law=name)
                    for element in elements(section, key, name):
                        per_law[name][element] = coerced
                continue
            coerced = check(section, name, value, f"{where}: [{section}] {name}")
            for element in elements(section, name):
                if element in base[section]:
                    raise StudyError(f"{where}: [{section}] sets {element} twice ({name} and {element})")
                base[section][element] = coerced

    for law, values in per_law.items():
        twice = sorted(set(values) & set(base["controller"]))
        if twice:
            raise StudyError(f"{where}: {twice} set both in [controller] and [controller.{law}]")

    sweep_raw = raw.get("sweep", {})
    if not isinstance(sweep_raw, dict):
        raise StudyError(f"{where}: [sweep] must be a table of lists")
    sweep: dict[str, list] = {}
    targets: dict[str, list[str]] = {}  # swept key → the variables it sets
    if ssp_mode:
        sweep["ssp"] = list(laws)  # always: the row's "ssp" column names the package
    elif len(laws) > 1:
        sweep["law"] = list(laws)
    for key, values in sweep_raw.items():
        context = f"{where}: [sweep] {key!r}"
        if not isinstance(values, list):
            raise StudyError(f"{context} must be a list of values, got {values!r}")
        if not values:
            raise StudyError(f"{context} is an empty list: nothing to run")
        if key in ("law", "ssp") and ssp_mode:
            raise StudyError(f"{context}: list the packages in `ssp = [...]`")
        if key == "law":
            if len(laws) > 1:
                raise StudyError(f"{context}: the laws are already listed in `law`")
            raise StudyError(f"{context}: list the laws in `law = [...]` (their FMUs are checked from there)")
        section, _, name = key.partition(".")
        if section not in sections or not name:
            names = [f"{c}.NAME" for c in sections]
            raise StudyError(f"{context}: a swept key is {', '.join(names[:-1])} or {names[-1]}" if len(names) > 1 else f"{context}: a swept key is {names[0]}")
        targets[key] = elements(section, name)
        if set(targets[key]) & (set(base[section]) | (set().union(*per_law.values()) if section == "controller" else set())) or any(
            set(targets[key]) & set(t) for k, t in targets.items() if k != key and k.startswith(f"{section}.")
        ):
            raise StudyError(f"{context}: {name} is also set in [{section}] or another swept key; set it in one place")
        coerced = [check(section, name, v, f"{context}[{i}]") for i, v in enumerate(values)]
        if len(set(coerced)) != len(coerced):
            raise StudyError(f"{context}: the list {values} repeats a value")
        sweep[key] = coerced

    samples = seed0 = None
    if "monte_carlo" in raw:
        mc = raw["monte_carlo"]
        if not isinstance(mc, dict) or set(mc) - {"samples", "seed0"}:
            raise StudyError(f"{where}: [monte_carlo] takes samples and seed0 only, got {mc!r}")
        samples, seed0 = mc.get("samples"), mc.get("seed0", 0)
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise StudyError(f"{where}: [monte_carlo] samples must be an integer ≥ 1, got {samples!r}")
        if isinstance(seed0, bool) or not isinstance(seed0, int) or seed0 < 0:
            raise StudyError(f"{where}: [monte_carlo] seed0 must be an integer ≥ 0, got {seed0!r}")
        for law in laws_to_check("plant"):
            seed_var = variables("plant", law).get("seed") if "plant" in sections else None
            if seed_var is None:
                raise StudyError(f"{where}: [monte_carlo] needs a plant parameter `seed`, which {model_name('plant', law) if 'plant' in sections else 'no component plant'} declares not")
            coerce(f"{where}: [monte_carlo] seed0 + samples - 1", seed_var, seed0 + samples - 1)
        if "seed" in base["plant"] or "plant.seed" in sweep:
            raise StudyError(f"{where}: plant seed is set by [monte_carlo]; remove it from [plant] / [sweep]")

    study = Study(
        path=path,
        robot=robot,
        laws=laws,
        fmu_dir=fmu_dir,
        stop_time=stop_time,
        step=step,
        schedule=schedule,
        max_error=max_error,
        base=base,
        sweep=sweep,
        samples=samples,
        seed0=seed0,
        digests=digests,
        targets=targets,
        per_law=per_law,
        name=str(raw.get("name", path.stem)),
        **ssp_fields,
    )
    return study


def _load_systems(raw: dict, path: Path) -> dict:
    """The packages of an SSP study, read and checked (robofmu.ssp), and what the runner
    needs of them: the components (the study's sections), the parameter set's start
    values, the law and the components producing q, q_ref and tau (the metrics)."""
    where = str(path)
    given = raw["ssp"] if isinstance(raw["ssp"], list) else [raw["ssp"]]
    if not given or not all(isinstance(g, str) for g in given):
        raise StudyError(f"{where}: ssp must be a package path or a non-empty list of paths, got {raw['ssp']!r}")
    parameter_set = raw.get("parameter_set")
    if parameter_set is not None and not isinstance(parameter_set, str):
        raise StudyError(f"{where}: parameter_set must be a name, got {parameter_set!r}")
    systems: dict[str, SspSystem] = {}
    for item in given:
        label = Path(item).stem
        if label in systems:
            raise StudyError(f"{where}: ssp lists two packages named {label!r}")
        try:
            systems[label] = read_ssp((path.parent / item).resolve(), parameter_set)
        except SspError as e:
            raise StudyError(f"{where}: ssp {item!r}: {e}") from None
    first = next(iter(systems.values()))
    sections = tuple(first.components)
    law_of, signals, joints = {}, {}, None
    for label, system in systems.items():
        if tuple(system.components) != sections:
            raise StudyError(f"{where}: ssp {label!r} has components {list(system.components)}, {first.path.name} {list(sections)}: the study's tables need the same")
        for needed in ("plant", "controller"):
            if needed not in system.components:
                raise StudyError(f"{where}: ssp {label!r} has no component {needed!r} (its components: {list(system.components)})")
        outputs = {c: {v.name for v in comp.md.modelVariables if v.causality == "output"} for c, comp in system.components.items()}
        n = 0
        while any(f"q[{n + 1}]" in o for o in outputs.values()):
            n += 1
        found = {}
        for quantity in ("q", "q_ref", "tau"):
            owner = [c for c, o in outputs.items() if all(f"{quantity}[{i}]" in o for i in range(1, n + 1))]
            if n == 0 or not owner:
                raise StudyError(f"{where}: ssp {label!r}: no component has the outputs {quantity}[1] … {quantity}[{max(n, 1)}] the study's metrics need")
            found[quantity] = owner[0]
        if joints is not None and n != joints:
            raise StudyError(f"{where}: ssp {label!r} has {n} joints, another package {joints}")
        joints = n
        signals[label] = found
        model = system.components["controller"].model
        plant_model = system.components["plant"].model
        arm = plant_model.removesuffix("_plant")
        law_of[label] = model.removeprefix(f"{arm}_") if model.startswith(f"{arm}_") else model
    arm = first.components["plant"].model.removesuffix("_plant")
    return {
        "robot": arm,
        "systems": systems,
        "sections": sections,
        "system_start": {label: {c: dict(comp.start) for c, comp in s.components.items()} for label, s in systems.items()},
        "law_of": law_of,
        "signals": signals,
        "n_joints": joints,
    }


def start_values(study: dict, row: dict) -> dict:
    """The start values {plant, controller, trajectory} of the run behind a results row,
    from ``study`` as saved in DIR/study.json (base, the law's table, the sweep point,
    the seed)."""
    label = row.get("ssp", row["law"])
    system_start = study.get("system_start", {}).get(label, {})
    start = {s: {**system_start.get(s, {}), **study["base"][s]} for s in study.get("sections", SECTIONS)}
    start["controller"].update(study["per_law"][label])
    for key in study["sweep"]:
        if key not in ("law", "ssp"):
            for name in study["targets"][key]:
                start[key.split(".", 1)[0]][name] = row[key]
    if study["samples"]:
        start["plant"]["seed"] = row["seed"]
    return start


# --- One run --------------------------------------------------------------------------


def result_columns(joints: int, swept: list[str]) -> list[str]:
    return [
        "run",
        "law",
        *[k for k in swept if k != "law"],
        "seed",
        "status",
        "message",
        "rmse",
        *[f"rmse_{i}" for i in range(1, joints + 1)],
        "max_abs_tau",
        "chattering",
        "max_abs_error",
        "wall_s",
        "worker",
    ]


def execute_run(spec: dict, paths: dict[str, Path]) -> dict:
    """Run one closed loop (fresh instances) and reduce it to its row. Never raises for
    a failing run: the exception and the FMUs' log become the row's message."""
    n = spec.get("joints") or ARMS[spec["robot"]]
    row = {"run": spec["run"], "law": spec["law"], **{k: v for k, v in spec["point"].items() if k != "law"}}
    row["seed"] = spec["seed"]
    nan = float("nan")
    row.update({"rmse": nan, **{f"rmse_{i}": nan for i in range(1, n + 1)}, "max_abs_tau": nan, "chattering": nan, "max_abs_error": nan})
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    log: list[str] = []
    started = time.perf_counter()
    try:
        if "ssp" in spec:
            q_ref, q, tau = run_system(spec, paths, log)
        else:
            loop = ClosedLoop(spec["robot"], spec["law"], paths=paths, log=log)
            try:
                result = loop.run(
                    spec["stop_time"],
                    spec["step"],
                    spec["start"]["plant"],
                    spec["start"]["controller"],
                    spec["start"]["trajectory"],
                    spec["schedule"],
                )
            finally:
                loop.close()
            q_ref, q, tau = result.q_ref, result.q, result.tau
        m = metrics(q_ref, q, tau)
        row["rmse"] = m["rmse"]
        for i in range(n):
            row[f"rmse_{i + 1}"] = float(m["rmse_joint"][i])
        row["max_abs_tau"] = m["max_abs_tau"]
        row["chattering"] = m["chattering"]
        row["max_abs_error"] = float(np.max(np.abs(q_ref - q)))
        values = [row["rmse"], row["max_abs_tau"], row["chattering"], row["max_abs_error"]]
        if not all(math.isfinite(v) for v in values):
            row["status"], row["message"] = "failed", "diverged: a metric is not finite"
        elif spec["max_error"] is not None and row["max_abs_error"] > spec["max_error"]:
            row["status"] = "failed"
            row["message"] = f"diverged: max |q_ref - q| = {row['max_abs_error']:.6g} > max_error = {spec['max_error']:g}"
        else:
            row["status"], row["message"] = "ok", ""
    except Exception as e:  # an FMI error or a discarded step: a row, not a stop
        row["status"] = "failed"
        row["message"] = f"{type(e).__name__}: {e}"
    if row["status"] == "failed" and log:
        row["message"] += " | FMU log: " + " ".join(log[-5:])
    row["wall_s"] = time.perf_counter() - started
    return row


def run_system(spec: dict, paths: dict[str, Path], log: list[str] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An SSP study's run: the package's components (``paths``, in SSD order) coupled by
    ``robofmu.master.System`` (the "spec" schedule; the SSD's connections were checked
    to be its by-name connections at load), start values per component; (q_ref, q, tau)
    over the communication points."""
    system = System(paths, log=log)
    try:
        out = system.run(spec["stop_time"], spec["step"], spec["start"])
    finally:
        system.close()
    n, where = spec["joints"], spec["signals"]
    column = lambda signal: np.column_stack([out[where[signal]][f"{signal}[{i}]"] for i in range(1, n + 1)])  # noqa: E731
    return column("q_ref"), column("q"), column("tau")


def failed_row(spec: dict, message: str) -> dict:
    n = spec.get("joints") or ARMS[spec["robot"]]
    nan = float("nan")
    row = {"run": spec["run"], "law": spec["law"], **{k: v for k, v in spec["point"].items() if k != "law"}, "seed": spec["seed"]}
    row.update({"status": "failed", "message": message, "rmse": nan, **{f"rmse_{i}": nan for i in range(1, n + 1)}})
    row.update({"max_abs_tau": nan, "chattering": nan, "max_abs_error": nan, "wall_s": nan, "worker": ""})
    return row


def run_serial(study: Study, runs: list[Run] | None = None) -> list[dict]:
    """Every run of ``study`` one by one in this process (the reference of the tests)."""
    rows = []
    for run in study.runs() if runs is None else runs:
        spec = run.spec(study)
        paths = {role: study.fmu_file(model) for role, model in study.models(run.law).items()}
        rows.append(execute_run(spec, paths))
    return rows


# --- On Dask workers ------------------------------------------------------------------

_WORKER_FMUS: dict[str, Path] = {}


class FmuPlugin(WorkerPlugin):
    """A Dask worker plugin carrying the study's FMU files: each worker (also one that
    joins later or replaces a killed one) writes them into its own local directory."""

    name = "robofmu-fmus"
    # Registered under a name derived from the files' digests: the same name carries the
    # same files, so the scheduler need not broadcast them again (Dask's `idempotent`).
    idempotent = True

    def __init__(self, files: dict[str, bytes]):
        self.files = files  # sha256 → bytes

    def setup(self, worker):
        folder = Path(worker.local_directory) / "robofmu-fmus"
        for digest, data in self.files.items():
            target = folder / digest
            if not (target / "done").exists():
                target.mkdir(parents=True, exist_ok=True)
                (target / "model.fmu").write_bytes(data)
                (target / "done").touch()
            _WORKER_FMUS[digest] = target / "model.fmu"

    def teardown(self, worker):  # noqa: ARG002
        pass


def _scheduler_has_plugin(client, name: str) -> bool:
    """Whether the scheduler already holds the worker plugin ``name`` (an earlier study, or
    an earlier part of this one, with the same FMUs): it has handed it to every worker and
    hands it to every worker that joins, so the FMUs need not travel again (~0.3 s for
    the 22 MB of a UR10 loop's three FMUs to two local workers, at every resume or step of a
    grown study). A lambda, sent by value: the scheduler needs no robofmu to run it."""
    try:
        return bool(client.run_on_scheduler(lambda dask_scheduler: name in dask_scheduler.worker_plugins))
    except Exception:  # noqa: BLE001 - an older or restricted scheduler: send the FMUs
        return False


def _workers_without_robofmu(client) -> dict[str, str]:
    """The workers that cannot import robofmu.study and fmpy, with the error of each. A
    worker without them cannot unpickle the study's tasks, and Dask then ends that worker
    (its stream handler fails), so a study would wait for workers forever; asked first.
    The probe is a closure, sent by value: its imports run on the worker."""

    def probe() -> str:
        import importlib

        try:
            for module in ("fmpy", "robofmu.study"):
                importlib.import_module(module)
        except Exception as e:  # noqa: BLE001 - whatever the worker's environment raises
            return f"{type(e).__name__}: {e}"
        return ""

    return {worker: error for worker, error in client.run(probe).items() if error}


class Batch:
    """The specs of one Dask task: an opaque object, so that Dask does not walk the nested
    start values of every spec looking for keys when the task is submitted."""

    def __init__(self, specs: list[dict]):
        self.specs = specs

    def __len__(self):
        return len(self.specs)


def execute_on_worker(batch: Batch) -> list[dict]:
    rows = []
    for spec in batch.specs:
        missing = [d for d in spec["fmus"].values() if d not in _WORKER_FMUS]
        if missing:
            raise RuntimeError(f"worker {socket.gethostname()}:{os.getpid()} has no FMU {missing[0][:12]}… (plugin not set up)")
        rows.append(execute_run(spec, {role: _WORKER_FMUS[d] for role, d in spec["fmus"].items()}))
    return rows


# --- Output folder --------------------------------------------------------------------


def read_results(out: Path):
    """The rows of ``out/results.parquet`` as a pyarrow Table (None if absent)."""
    import pyarrow.parquet as pq

    file = Path(out) / RESULTS
    if not file.exists():
        return None
    return pq.read_table(file)


class ResultsFile:
    """``DIR/results.parquet``, appended by atomic rewrites (temporary file + rename):
    always a complete Parquet file, whatever kills the process."""

    def __init__(self, out: Path, columns: list[str]):
        import pyarrow as pa

        self.file = Path(out) / RESULTS
        self.columns = columns
        self.pa = pa
        existing = read_results(out)
        self.rows: list[dict] = existing.to_pylist() if existing is not None else []
        self.done = {r["run"] for r in self.rows}
        self.pending = 0
        self.last_flush = time.monotonic()
        self.flush_interval = FLUSH_SECONDS

    def add(self, row: dict) -> bool:
        if row["run"] in self.done:
            return False
        self.done.add(row["run"])
        self.rows.append({c: row.get(c) for c in self.columns})
        self.pending += 1
        if time.monotonic() - self.last_flush >= self.flush_interval:
            self.flush()
        return True

    def flush(self):
        import pyarrow.parquet as pq

        if not self.pending and self.file.exists():
            return
        started = time.monotonic()
        table = self.pa.Table.from_pylist([{c: r.get(c) for c in self.columns} for r in self.rows], schema=self._schema())
        tmp = self.file.with_suffix(f".tmp{os.getpid()}")
        pq.write_table(table, tmp)
        os.replace(tmp, self.file)
        self.pending = 0
        self.last_flush = time.monotonic()
        self.flush_interval = max(FLUSH_SECONDS, FLUSH_COST_FACTOR * (self.last_flush - started))

    def _schema(self):
        pa = self.pa
        fields = []
        for c in self.columns:
            if c in ("run", "law", "status", "message", "worker"):
                fields.append(pa.field(c, pa.string()))
            elif c == "seed":
                fields.append(pa.field(c, pa.int64()))
            else:
                sample = next((r[c] for r in self.rows if r.get(c) is not None), 0.0)
                if isinstance(sample, bool):
                    fields.append(pa.field(c, pa.bool_()))
                elif isinstance(sample, int):
                    fields.append(pa.field(c, pa.int64()))
                elif isinstance(sample, str):
                    fields.append(pa.field(c, pa.string()))
                else:
                    fields.append(pa.field(c, pa.float64()))
        return pa.schema(fields)


# What a study's output folder is bound to (study.json's), by the name an error gives it.
# Sweeps and samples may grow: the runs already made keep their ids, and every row of the
# folder is a run of the same study. A change of anything below would put rows of another
# study beside them (the report would pool a start value of 15 with one of 16 under one
# sweep point), so it needs a new folder.
FOLDER_IDENTITY = {
    "robot": lambda j: j.get("robot"),
    "laws": lambda j: j.get("laws"),
    "stop_time": lambda j: j.get("stop_time"),
    "step": lambda j: j.get("step"),
    "schedule": lambda j: j.get("schedule"),
    "max_error": lambda j: j.get("max_error"),
    "digests": lambda j: j.get("digests"),
    "start values": lambda j: (j.get("base"), j.get("per_law"), j.get("system_start")),
    "swept keys": lambda j: sorted(j.get("sweep") or {}),
    "SSP packages": lambda j: {label: (s.get("digest"), s.get("ssd"), s.get("parameter_set")) for label, s in (j.get("ssp") or {}).items()},
}


def prepare_out(study: Study, out: Path):
    """Make ``out`` (study.json, fmus/) or check that it belongs to this study."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = out / "study.json"
    current = study.to_json()
    if manifest.exists():
        previous = json.loads(manifest.read_text())
        changed = [label for label, key in FOLDER_IDENTITY.items() if key(previous) != key(current)]
        if changed:
            raise StudyError(
                f"{out} holds a study made with other {', '.join(changed)} than {study.path}: use a new --out (or delete {out})"
            )
    fmus = out / "fmus"
    fmus.mkdir(exist_ok=True)
    for model, digest in study.digests.items():
        target = fmus / f"{model}.fmu"
        if not target.exists() or _digest(target) != digest:
            shutil.copyfile(study.fmu_file(model), target)
    for label, system in study.systems.items():  # an SSP study: the packages as well
        (out / "ssp").mkdir(exist_ok=True)
        target = out / "ssp" / f"{label}.ssp"
        if not target.exists() or _digest(target) != system.digest:
            shutil.copyfile(system.path, target)
    tmp = manifest.with_suffix(".tmp")
    tmp.write_text(json.dumps(current, indent=1, sort_keys=True))
    os.replace(tmp, manifest)


# --- The runner -----------------------------------------------------------------------


def progress(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    # Into a log file (a batch job's, a CI's) a line every 30 s, not ten a second.
    interval = 0.1 if sys.stderr.isatty() else 30.0
    return tqdm(total=total, initial=initial, unit="run", disable=not enabled, dynamic_ncols=True, file=sys.stderr, mininterval=interval)


LOCK = ".lock"


@contextmanager
def folder_lock(out: Path):
    """One ``run`` at a time in ``out``: two at once would each rewrite results.parquet with
    its own rows, the other's lost, and make runs twice. An advisory lock (flock) on
    ``out/.lock``, which names its holder; the system drops it when the process ends, even
    by SIGKILL, so a killed study restarts at once. Where there is no fcntl (Windows), no
    lock."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:  # a file of that name, no permission, ...
        raise StudyError(f"--out {out}: cannot make the output folder: {e.strerror or e}") from None
    with open(out / LOCK, "a+") as handle:
        if fcntl is not None:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.seek(0)
                holder = handle.read().strip() or "another process"
                raise StudyError(f"{out} is in use by another run of robofmu.study ({holder}): wait for it to end, or use another --out") from None
            handle.seek(0)
            handle.truncate()
            handle.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
            handle.flush()
        yield


def run_study(
    study: Study,
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    show_progress: bool = True,
    client=None,
    batch: int | None = None,
) -> dict:
    """Run every missing run of ``study`` into ``out``; returns a tally. ``workers = 0``
    runs them serially in this process (no Dask). On Dask, ``batch`` runs make one task
    (default: ``batch_size``); rows are recorded run by run either way."""
    if batch is not None and batch < 1:
        raise StudyError("--batch must be ≥ 1")
    out = Path(out)
    with folder_lock(out):
        return _run_study_locked(study, out, scheduler, workers, show_progress, client, batch)


def _run_study_locked(study: Study, out: Path, scheduler, workers, show_progress, client, batch) -> dict:
    prepare_out(study, out)
    runs = study.runs()
    results = ResultsFile(out, result_columns(study.joints, study.swept_keys))
    todo = [r for r in runs if r.run not in results.done]
    tally = {"runs": len(runs), "already": len(runs) - len(todo), "ok": 0, "failed": 0}
    bar = progress(len(runs), tally["already"], show_progress)

    def record(row):
        if results.add(row):
            tally["ok" if row["status"] == "ok" else "failed"] += 1
            bar.update(1)
            bar.set_postfix(failed=tally["failed"], refresh=False)

    try:
        if not todo:
            pass
        elif workers == 0 and scheduler is None and client is None:
            for run in todo:
                spec = run.spec(study)
                paths = {role: study.fmu_file(model) for role, model in study.models(run.law).items()}
                record(execute_run(spec, paths))
        else:
            _run_dask(study, todo, record, scheduler, workers, client, show_progress, batch)
    finally:
        results.flush()
        bar.close()
    return tally


# Dask's housekeeping intervals for the local cluster of a study. The defaults (event-loop
# tick check every 20 ms, system monitor every 0.5 s, memory monitor every 0.1 s, the
# statistical profiler sampling every 10 ms) cost ~5 % of a core in the client's process
# (which runs the scheduler and the nannies of a LocalCluster) and ~4 % in each idle worker;
# on a machine with one worker per core that time is taken from the runs. With these: ~0.9 %
# and ~0.3 % (scripts/bench_dask_idle.py; scripts/bench_study.py measures the study). A study's
# tasks are seconds long: one-second ticks lose nothing a user sees.
QUIET_DASK = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.worker.profile.enabled": False,
}


# Dask's nannies start workers with MALLOC_TRIM_THRESHOLD_=65536 (glibc then hands freed
# memory back to the system at every large free, against the fragmentation of long-lived
# dataframe workers). A closed loop allocates and frees its arrays at every run: with it a
# 10 s UR10 loop took 10× the page faults and ~5 ms more system time (scripts/bench_batch.py --bare).
# glibc's own dynamic threshold for the runner's own workers; an exported
# MALLOC_TRIM_THRESHOLD_ still reaches them (they inherit the environment).
GLIBC_DEFAULT_MALLOC = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}


def local_cluster(workers: int):
    """A Dask LocalCluster of ``workers`` single-threaded worker processes with the quieter
    housekeeping of QUIET_DASK (the nannies hand the configuration to their workers) and
    glibc's own malloc trimming (GLIBC_DEFAULT_MALLOC)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set({**QUIET_DASK, **GLIBC_DEFAULT_MALLOC}):
        # ":0": the dashboard on a free port (8787 may be taken), its link printed.
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")


# Runs per Dask task. Each task costs the client's process (scheduler, nannies, client)
# ~6–10 ms of CPU here, taken from the runs when every core runs a worker; a batch of runs
# shares it (measured with 10 s UR10 loops on 2 workers: 11 → 5 ms per run with 4 per task).
# A task of about BATCH_STEPS closed-loop steps (~1 s here) amortizes it; MAX_BATCH and
# MIN_TASKS_PER_THREAD keep the progress bar, the tail and a lost worker's redo short.
BATCH_STEPS = 40_000
MAX_BATCH = 8
MIN_TASKS_PER_THREAD = 4


def _spread_cap(runs: int, threads: int) -> int:
    """The largest batch that still leaves MIN_TASKS_PER_THREAD tasks per thread for ``runs``."""
    return max(1, -(-runs // (MIN_TASKS_PER_THREAD * max(1, threads))))


def batch_size(specs: list[dict], threads: int) -> int:
    """Runs per task: ~BATCH_STEPS steps, at most MAX_BATCH runs, and at least
    MIN_TASKS_PER_THREAD tasks for each of the cluster's ``threads``."""
    if not specs:
        return 1
    steps = max(1, max(round(s["stop_time"] / s["step"]) for s in specs))
    return min(MAX_BATCH, max(1, BATCH_STEPS // steps), _spread_cap(len(specs), threads))


def batch_sizes(runs: int, largest: int, threads: int) -> list[int]:
    """The sizes of the batches of ``runs`` runs in queue order: ``largest`` while the queue
    is long, then shrinking (a batch is at most 1/(MIN_TASKS_PER_THREAD × threads) of the
    runs still to hand out) down to single runs, so that the workers finish together instead
    of one waiting for another's last large batch."""
    sizes = []
    left = runs
    while left > 0:
        size = max(1, min(largest, _spread_cap(left, threads)))
        sizes.append(size)
        left -= size
    return sizes


def _run_dask(study: Study, todo: list[Run], record, scheduler, workers, client, show_progress=False, batch=None):
    from distributed import Client, as_completed
    from distributed.scheduler import KilledWorker

    own_cluster = own_client = None
    if client is None:
        if scheduler is None:
            n = workers or os.cpu_count() or 1
            own_cluster = local_cluster(n)
            client = own_client = Client(own_cluster)
            if show_progress:
                print(f"robofmu.study: {n} local workers, dashboard {client.dashboard_link}", file=sys.stderr)
        else:
            # Dask's connect timeout (distributed.comm.timeouts.connect, 30 s unless set, e.g.
            # DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=5s); a wrong or silent address is the
            # user's error, not a traceback: Dask raises ValueError for a malformed address
            # and OSError once nothing answered in time.
            try:
                client = own_client = Client(scheduler)
            except (OSError, ValueError) as e:
                raise StudyError(f"--scheduler {scheduler}: no Dask scheduler to connect to ({e}); the results so far are kept") from None
            if not client.nthreads():
                print(f"robofmu.study: the scheduler at {scheduler} has no workers yet; the runs start when one joins", file=sys.stderr)
    try:
        unable = _workers_without_robofmu(client)
        if unable:
            worker, error = next(iter(unable.items()))
            raise StudyError(
                f"{len(unable)} of the cluster's workers cannot run the study ({worker}: {error}); each worker needs "
                "robofmu and fmpy installed, as in this environment. The results so far are kept"
            )
        digests = sorted(set(study.digests.values()))
        plugin_name = f"robofmu-fmus-{hashlib.sha256(''.join(digests).encode()).hexdigest()[:12]}"
        if not _scheduler_has_plugin(client, plugin_name):
            files = {study.digests[m]: study.fmu_file(m).read_bytes() for m in study.digests}
            try:
                client.register_plugin(FmuPlugin(files), name=plugin_name)
            except Exception as e:  # noqa: BLE001 - raised on a worker, re-raised here as Dask got it
                raise StudyError(
                    f"the cluster's workers could not take the FMUs: {e} (each worker needs robofmu and fmpy installed, "
                    "as in this environment); the results so far are kept"
                ) from None
        specs = [run.spec(study) for run in todo]
        threads = max(1, sum(client.nthreads().values()))
        sizes = batch_sizes(len(specs), batch or batch_size(specs, threads), threads)
        starts = [0, *itertools.accumulate(sizes)][:-1]
        batches: dict[str, Batch] = {}

        def submit(group: list[dict], suffix: str = "", priority: int = 0):
            key = f"robofmu-runs-{group[0]['run']}-{len(group)}{suffix}"
            batches[key] = Batch(group)
            return client.submit(execute_on_worker, batches[key], key=key, pure=False, retries=0, priority=priority)

        completed = as_completed([submit(specs[i : i + n]) for i, n in zip(starts, sizes)], with_results=True, raise_errors=False)
        for future, result in completed:
            batch_of = batches.pop(future.key)
            if future.status == "finished":
                rows = result
            else:  # the task raised, or every worker that ran it died: rows, not a stop
                error = result[1] if isinstance(result, tuple) else result
                if isinstance(error, KilledWorker) and len(batch_of) > 1:
                    # One run may have killed its workers: each run of the batch alone
                    # (first, while the queue is long), so that only that one becomes a
                    # failed row.
                    for spec in batch_of.specs:
                        completed.add(submit([spec], "-alone", priority=1))
                    future.release()
                    continue
                if isinstance(error, KilledWorker):
                    message = f"KilledWorker: every worker that ran it died ({error})"
                else:
                    message = f"{type(error).__name__}: {error}"
                rows = [failed_row(spec, message) for spec in batch_of.specs]
            for row in rows:
                record(row)
            future.release()
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


# --- Command line ---------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m robofmu.study", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    run_p = sub.add_parser("run", help="run the missing runs of a study into DIR")
    run_p.add_argument("study", type=Path)
    run_p.add_argument("--out", type=Path, required=True, help="output folder (resumed if it exists)")
    run_p.add_argument("--scheduler", help="address of a running `dask scheduler` (default: a local cluster)")
    run_p.add_argument("--workers", type=int, help="local worker processes (default: CPU count; 0: serial in this process)")
    run_p.add_argument("--fmus", type=Path, help="FMU folder (overrides the study's `fmus`)")
    run_p.add_argument("--batch", type=int, help="most runs per Dask task (default: about 40 000 steps' worth, at most 8, ≥ 4 tasks per worker thread); the last tasks shrink to single runs")
    run_p.add_argument("--no-progress", action="store_true")
    check_p = sub.add_parser("check", help="validate a study file and list its runs' count")
    check_p.add_argument("study", type=Path)
    check_p.add_argument("--fmus", type=Path)
    report_p = sub.add_parser("report", help="summary (Markdown, CSV) and PNG plots of DIR")
    report_p.add_argument("dir", type=Path)
    report_p.add_argument("--no-replay", action="store_true", help="skip rerunning the worst run for its tracking plot")
    args = parser.parse_args(argv)

    def stop(signum, _frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, stop)  # like Ctrl-C: flush the finished rows, then exit
    try:
        if args.command == "report":
            from .report import report

            for line in report(args.dir, replay=not args.no_replay):
                print(line)
            return 0
        study = load_study(args.study, args.fmus)
        runs = study.runs()
        if args.command == "check":
            print(f"{args.study}: {len(runs)} runs of {study.robot} × {study.laws}, swept {study.swept_keys or 'nothing'}, seeds {study.samples or 1}")
            return 0
        if args.workers is not None and args.workers < 0:
            raise StudyError("--workers must be ≥ 0")
        if args.scheduler and args.workers:
            raise StudyError("--workers starts a local cluster; with --scheduler the cluster's workers run the study")
        t0 = time.perf_counter()
        tally = run_study(study, args.out, args.scheduler, args.workers, show_progress=not args.no_progress, batch=args.batch)
        print(
            f"{args.out / RESULTS}: {tally['runs']} runs, {tally['already']} already there, "
            f"{tally['ok']} ok and {tally['failed']} failed now, {time.perf_counter() - t0:.1f} s"
        )
        return 0
    except StudyError as e:
        print(f"robofmu.study: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("robofmu.study: interrupted; the finished runs are in the results, run again to continue", file=sys.stderr)
        return 130


if __name__ == "__main__":
    # Run the imported module's main, not this __main__ copy: Dask pickles functions of
    # __main__ by value, and the workers' FMU table must be robofmu.study's.
    from robofmu.study import main as _main

    raise SystemExit(_main())
