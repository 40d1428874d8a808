"""Both builds of the hot dynamics give the same bits.

Forward dynamics, inverse dynamics and n(q, q̇) are compiled for baseline x86-64 and for
AVX2 and picked at run time (``src/dynamics/mod.rs``). On this machine the native run takes
the AVX2 path, so the baseline path would go untested; QEMU's user-mode emulator runs the
same binary on an emulated CPU without AVX (``-cpu Westmere``, where any AVX instruction
is an illegal-instruction crash) and with AVX2 (``-cpu Haswell``). Each binary prints which
path it took (``--cpu-path``), and the dynamics dumps and closed loops of every path must be
byte-identical: numbers print in Rust's shortest round-trip form, so equal text is equal
f64 bits.

``qemu-x86_64`` comes from Debian's qemu-user, which ``scripts/test.sh`` installs.
"""

from __future__ import annotations

import platform
import shutil
import subprocess

import pytest
from conftest import example
from robofmu.master import ARMS

pytestmark = pytest.mark.skipif(
    platform.machine() not in ("x86_64", "AMD64"), reason="the dispatch exists on x86-64 only"
)

# Emulated CPUs: Westmere (2010) has SSE4.2 and no AVX; Haswell (2013) has AVX2.
EMULATED = {"Westmere": "baseline", "Haswell": "avx2"}


def run(args: list[str], cpu: str | None) -> str:
    """stdout of an example, natively (`cpu` None) or under QEMU emulating `cpu`."""
    command = [str(example(args[0])), *args[1:]]
    if cpu is not None:
        qemu = shutil.which("qemu-x86_64")
        assert qemu, "qemu-x86_64 not found: scripts/test.sh installs Debian's qemu-user"
        command = [qemu, "-cpu", cpu, *command]
    out = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"{' '.join(command)} failed (rc {out.returncode}): {out.stderr}"
    return out.stdout


@pytest.mark.parametrize("cpu", EMULATED)
def test_emulated_cpu_takes_the_expected_path(cpu):
    assert run(["dynamics_dump", "--cpu-path"], cpu).strip() == EMULATED[cpu]


@pytest.mark.parametrize("arm", list(ARMS))
def test_dynamics_are_bit_identical_on_both_paths(arm):
    args = ["dynamics_dump", "--arm", arm, "--count", "50", "--seed", "11"]
    native = run(args, None)
    assert native.count("\n") == 50
    for cpu in EMULATED:
        assert run(args, cpu) == native, f"{arm}: the {EMULATED[cpu]} path (QEMU {cpu}) differs from the native run"


@pytest.mark.parametrize(
    "arm, law",
    [("rr", "arfbl"), ("scara", "smc_erl"), ("ur10", "asmc"), ("ur10", "inverse_dynamics")],
)
def test_closed_loops_are_bit_identical_on_both_paths(arm, law):
    # A perturbed plant, so that the controller's nominal model and the plant differ.
    args = ["closed_loop_dump", "--arm", arm, "--law", law, "--duration", "1", "--param", "plant.uncertainty=0.2"]
    native = run(args, None)
    for cpu in EMULATED:
        assert run(args, cpu) == native, f"{arm}/{law}: the {EMULATED[cpu]} path (QEMU {cpu}) differs"
