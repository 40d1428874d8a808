"""Study files: the TOML (or SSP) description of a study, checked against the FMUs'
modelDescriptions, and the runs it makes (``load_study``, ``Study``, ``Run``)."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .master import BUILD_HINT, catalogue, read_model_description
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

    def spec(self, study: Study) -> dict:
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
        return self.n_joints if self.n_joints is not None else catalogue(self.fmu_dir).arms[self.robot]

    def runs(self) -> list[Run]:
        """Every run, in a fixed order: sweep points (the sweep's key order, last key
        fastest), then seeds."""
        runs, seen = [], set()
        keys = self.swept_keys
        seed0 = self.seed0 or 0  # set whenever samples is (load_study: 0 by default)
        seeds: list[int | None] = [seed0 + i for i in range(self.samples)] if self.samples else [None]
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
        known = catalogue(fmu_dir).arms
        if not (fmu_dir / f"{robot}_plant.fmu").is_file():
            raise StudyError(
                f"{where}: robot = {robot!r} is not one of the arms of {fmu_dir} ({sorted(known)}): it has no "
                f"{robot}_plant.fmu (an arm of yours: `robofmu build --arm FILE --name {robot} --out DIR`, then fmus = \"DIR\")"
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
            if model == f"{robot}_plant" and robot not in known:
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

    base: dict[str, dict] = {}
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
