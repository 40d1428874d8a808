"""A study's output folder: ``results.parquet`` rewritten atomically as rows come in,
``study.json`` and the FMUs used, the lock of one ``run`` at a time (``ResultsFile``,
``prepare_out``, ``folder_lock``, ``read_results``)."""

from __future__ import annotations

import json
import os
import shutil
import socket
import sys
import time
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows: no advisory file locks in the standard library's POSIX sense
    fcntl = None  # type: ignore[assignment]



from .studyfile import Study, StudyError, _digest

RESULTS = "results.parquet"
FLUSH_SECONDS = 1.0
# A flush rewrites the whole file: 28 ms for 1 000 rows, 1.2 s for 100 000. The next
# flush waits at least FLUSH_COST_FACTOR × the last one's time, so rewriting never takes
# more than ~5 % of the client's time, however large the study grows.
FLUSH_COST_FACTOR = 20.0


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
