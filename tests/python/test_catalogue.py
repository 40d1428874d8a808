"""The Python package's arm and law lists are the catalogue's: what `robofmu list --json`
prints (from the registries of src/arms.rs and src/control/mod.rs) and the one fallback of
python/robofmu/master.py agree, and the FMU identifiers follow from them."""

from __future__ import annotations

from conftest import robofmu_cli
from robofmu import master


def test_fallback_lists_are_the_cli_catalogue(monkeypatch):
    # The package's own lookup (master.robofmu_executable, the latest of the release and dev
    # builds) pointed at the build the tests use, so that a stale release build cannot answer.
    cli = robofmu_cli()
    monkeypatch.setattr(master, "robofmu_executable", lambda: cli)
    catalogue = master.cli_catalogue()
    assert catalogue is not None, "robofmu list --json printed nothing readable"
    arms = {arm["name"]: arm["joints"] for arm in catalogue["arms"]}
    laws = tuple(law["name"] for law in catalogue["laws"])
    assert arms == master.FALLBACK_ARMS
    assert laws == master.FALLBACK_LAWS
    assert (master.ARMS, master.LAWS) == (arms, laws)
    expected = [f"{arm}_{kind}" for arm in arms for kind in ("plant", "trajectory", *laws)]
    assert [fmu["model_identifier"] for fmu in catalogue["fmus"]] == expected
