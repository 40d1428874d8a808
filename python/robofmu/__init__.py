"""robofmu from Python: closed loops of robofmu FMUs (or any FMUs that connect by name)
through fmpy, and batch studies of them.

- ``robofmu.master``: ``run_closed_loop``, ``ClosedLoop``, ``System``, ``metrics``.
- ``robofmu.study``: study files (TOML), the runner (serial or Dask), ``python -m
  robofmu.study run|report``.
"""

from .master import ARMS, LAWS, ClosedLoop, ClosedLoopResult, System, metrics, run_closed_loop

__all__ = ["ARMS", "LAWS", "ClosedLoop", "ClosedLoopResult", "System", "metrics", "run_closed_loop"]
