"""The pinned Python environment (requirements.txt) is complete and works on this machine."""

from __future__ import annotations


def test_scientific_stack_imports():
    import fmpy
    import matplotlib
    import numpy
    import pinocchio

    matplotlib.use("Agg")
    assert numpy.__version__ and fmpy.__version__ and pinocchio.__version__


def test_libcosimpy_loads_its_native_library():
    """libcosimpy ships libcosimc; creating an execution proves the shared library loads."""
    from libcosimpy.CosimExecution import CosimExecution

    execution = CosimExecution.from_step_size(step_size=int(1e-3 * 1e9))  # 1 ms, in ns
    assert execution is not None
    assert execution.status().current_time == 0
