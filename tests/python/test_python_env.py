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


def test_the_demo_requirements_are_a_subset_with_the_same_pins():
    """scripts/demo.sh installs requirements-demo.txt into .venv; requirements.txt must
    hold every one of its pins, and the demo's imports must be among them."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]

    def pins(name: str) -> dict[str, str]:
        lines = (root / name).read_text(encoding="utf-8").splitlines()
        pairs = (line.split("==") for line in lines if line.strip() and not line.startswith("#"))
        return {package.strip().lower().replace("_", "-"): version.strip() for package, version in pairs}

    demo, full = pins("requirements-demo.txt"), pins("requirements.txt")
    assert {k: full.get(k) for k in demo} == demo
    assert {"fmpy", "numpy", "matplotlib", "flit-core"} <= demo.keys()
