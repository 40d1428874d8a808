"""robofmu from Python: closed loops of robofmu FMUs (or any FMUs that connect by name)
through fmpy, and batch studies of them.

- ``robofmu.master``: ``run_closed_loop``, ``ClosedLoop``, ``System``, ``metrics``,
  ``catalogue`` (the arms and laws of a folder of FMUs, read from the FMUs).
- ``robofmu.study``: study files (TOML), the runner (serial or Dask), ``robofmu-study
  run|report|check`` (or ``python -m robofmu.study``; needs the ``study`` extra).
"""

from .master import Catalogue, ClosedLoop, ClosedLoopResult, System, catalogue, metrics, run_closed_loop

__all__ = ["Catalogue", "ClosedLoop", "ClosedLoopResult", "System", "catalogue", "metrics", "run_closed_loop"]
