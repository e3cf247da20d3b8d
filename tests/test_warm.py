"""Warm starts: a run that starts from another run's steady state reaches the same steady
state as a cold start, sooner (run(..., warm_start=RUN_DIR); critical searches use it)."""

from __future__ import annotations

import pytest

from evolver_wrap.run import RunDirectoryError, run
from evolver_wrap.scene import DEFAULT_SCENE


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    root = tmp_path_factory.mktemp("warm")
    return run(DEFAULT_SCENE.with_overrides({"drive.velocity": 1.5}), root / "v1.5",
               progress=False)


@pytest.mark.evolver
def test_warm_start_reaches_the_cold_steady_state_sooner(source, tmp_path):
    v2 = DEFAULT_SCENE.with_overrides({"drive.velocity": 2.0})
    cold = run(v2, tmp_path / "cold", progress=False)
    warm = run(v2, tmp_path / "warm", progress=False, warm_start=source.path)
    assert source.summary["status"] == cold.summary["status"] == warm.summary["status"] \
        == "steady"
    # measured: h, P_d, phi within 7e-5, 2e-5, 1.3e-4 of the cold run (steady_tol 2e-3)
    for key in ("height", "drive_pressure", "phi"):
        assert warm.summary[key] == pytest.approx(cold.summary[key], rel=5e-4), key
    assert warm.summary["t_end"] < cold.summary["t_end"]
    assert abs(warm.summary["lens_area_drift"]) < 1e-5
    # the clock starts again; the run records where it came from
    ts = warm.timeseries
    assert ts["t"].iloc[0] == 0 and ts["height"].iloc[0] == pytest.approx(
        source.summary["height_last"], rel=1e-3)
    assert warm.manifest["warm_start"]["source"] == str(source.path)
    assert warm.scene.hash() == cold.scene.hash()


@pytest.mark.evolver
def test_warm_start_refuses_a_source_that_does_not_fit(source, tmp_path):
    other = DEFAULT_SCENE.with_overrides({"drive.velocity": 2.0, "lens.area": 0.131})
    with pytest.raises(RunDirectoryError, match="lens.area"):
        run(other, tmp_path / "a", progress=False, warm_start=source.path)
    paper = DEFAULT_SCENE.with_overrides({"numerics.preset": "paper"})
    with pytest.raises(RunDirectoryError, match="numerics.method"):
        run(paper, tmp_path / "b", progress=False, warm_start=source.path)
    with pytest.raises(RunDirectoryError, match="not a run directory"):
        run(DEFAULT_SCENE, tmp_path / "c", progress=False, warm_start=tmp_path)


@pytest.mark.evolver
def test_a_warm_start_from_a_run_with_other_templates_runs_and_says_so(source, tmp_path):
    """An older run directory (other templates) still serves as a warm start: the run
    uses the source's procedures (its dump carries them), and its manifest names the
    source's template digest, not today's."""
    import shutil

    from evolver_wrap.files import atomic_write_json, read_json

    stale = tmp_path / "stale"
    shutil.copytree(source.path, stale)
    manifest = read_json(stale / "manifest.json")
    manifest["template_digest"] = "0000000000000000"
    atomic_write_json(stale / "manifest.json", manifest)
    w = run(DEFAULT_SCENE, tmp_path / "w", progress=False, warm_start=stale)
    assert w.status == "steady"
    assert w.manifest["template_digest"] == "0000000000000000"
    assert w.manifest["warm_start"]["procedures"] == "the source run's (other templates)"
    assert w.manifest["warm_start"]["templates_now"] == source.manifest["template_digest"]
