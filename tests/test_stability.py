"""A time step above the explicit stability limit is refused before running; if one gets
to Evolver anyway, the running script ends the run 'failed' instead of returning garbage."""

from __future__ import annotations

import pytest

from evolver_wrap import protocol
from evolver_wrap.evolver import find_binary, launch
from evolver_wrap.render import DATAFILE, SCRIPT, render
from evolver_wrap.scene import DEFAULT_SCENE, PRESETS, Numerics, Scene, SceneError

#: The explicit scheme's limit is what these tests are about: the paper's protocol.
PAPER = DEFAULT_SCENE.with_overrides({"numerics.preset": "paper"})
ZIGZAG = Numerics(**{**PRESETS["paper"], "segment_min": 0.01, "segment_max": 0.03, "dt": 1.2e-4,
                     "t_max": 0.4, "preset": "paper"})


def test_step_above_stability_limit_is_refused_with_the_limit():
    with pytest.raises(SceneError, match=r"numerics\.dt.*stability limit.*1\.25e-05"):
        PAPER.with_overrides({"numerics.dt": 2e-5})
    # the paper's protocol sits inside the limit
    PAPER.with_overrides({"numerics.dt": 1e-5}).validate()


@pytest.mark.evolver
def test_running_script_detects_the_zig_zag(tmp_path):
    # dt = 1.2 segment_min^2: built without validation, rendered and launched directly
    scene = Scene(numerics=ZIGZAG)
    with pytest.raises(SceneError):
        scene.validate()
    render(scene).write(tmp_path)
    (tmp_path / "dumps").mkdir()
    lines: list[str] = []
    launch(find_binary("d"), DATAFILE, SCRIPT, tmp_path, tmp_path / "log", 300,
           on_line=lines.append)
    status = [(r["status"], r["reason"]) for r in protocol.parse_lines(lines, "STATUS")]
    assert status == [("failed", "mesh_oscillation")], status


@pytest.mark.evolver
def test_a_run_that_stops_itself_raises_with_the_reason_and_keeps_its_files(tmp_path):
    from evolver_wrap.evolver import SimulationFailed
    from evolver_wrap.run import Run, _execute, prepare_directory

    scene = Scene(numerics=ZIGZAG)
    out = tmp_path / "r"
    prepare_directory(out, overwrite=False)
    (out / "scene.toml").write_text(scene.to_toml())
    render(scene).write(out)
    with pytest.raises(SimulationFailed, match="mesh_oscillation") as exc:
        _execute(out, scene, {"status": "running"}, find_binary("d"), DATAFILE, SCRIPT, False)
    assert exc.value.log == out / "evolver.log"
    r = Run(out)
    assert r.summary["status"] == "failed" and r.summary["reason"] == "mesh_oscillation"
    assert r.status == "failed" and len(r.timeseries) > 0 and r.dumps()
