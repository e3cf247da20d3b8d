"""A killed run resumes from its last dump and ends exactly as an uninterrupted one."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from evolver_wrap.evolver import EvolverRuntimeError
from evolver_wrap.run import Run, RunDirectoryError, resume, run
from evolver_wrap.scene import DEFAULT_SCENE, Scene

pytestmark = pytest.mark.evolver

SCENE = DEFAULT_SCENE.with_overrides({"numerics.preset": "paper", "numerics.segment_min": 0.01,
                                      "numerics.segment_max": 0.03, "numerics.dt": 2e-5,
                                      "numerics.t_max": 0.3, "numerics.dump_interval": 0.05})
#: The default (implicit) protocol carries more state from step to step (the ends' last
#: moves); its dumps must hold all of it.
FAST = DEFAULT_SCENE.with_overrides({"numerics.t_max": 0.6, "numerics.dump_interval": 0.1})


def _kill_when(out, t_kill):
    def killer():
        for _ in range(2000):
            time.sleep(0.02)
            try:
                m, ts = Run(out).manifest, Run(out).timeseries
            except (OSError, ValueError):
                continue
            if "evolver_pid" in m and not ts.empty and ts["t"].max() > t_kill:
                os.kill(m["evolver_pid"], signal.SIGKILL)
                return

    th = threading.Thread(target=killer)
    th.start()
    return th


@pytest.mark.parametrize("scene, t_kill", [(SCENE, 0.17), (FAST, 0.35)], ids=["paper", "fast"])
def test_resume_after_sigkill_equals_uninterrupted_run(tmp_path, scene, t_kill):
    ref = run(scene, tmp_path / "ref", progress=False)
    out = tmp_path / "killed"
    th = _kill_when(out, t_kill)
    with pytest.raises(EvolverRuntimeError):
        run(scene, out, progress=False)
    th.join()
    assert Run(out).status == "failed"
    assert Run(out).timeseries["t"].max() < scene.numerics.t_max
    res = resume(out, progress=False)
    assert res.summary["status"] == ref.summary["status"] == "t_max"
    assert res.summary["steps"] == ref.summary["steps"]
    a, b = ref.timeseries, res.timeseries
    assert len(a) == len(b) and np.allclose(a["t"], b["t"])
    for col in ("height", "phi", "drive_pressure", "lens_area"):
        assert np.max(np.abs(a[col] - b[col])) < 1e-9, col
    m = res.manifest
    assert m["status"] == "t_max" and m["resumes"][0]["previous_status"] == "failed"


def test_resume_extends_a_finished_run_and_refuses_nonsense(tmp_path):
    r = run(SCENE.with_overrides({"numerics.t_max": 0.1}), tmp_path / "r", progress=False)
    old_hash = r.scene.hash()
    longer = resume(r.path, t_max=0.15, progress=False)
    assert longer.summary["t_end"] == pytest.approx(0.15)
    # the directory now holds the longer scene, and says so (the sweep cache keys on it)
    assert longer.manifest["scene_hash"] == longer.scene.hash() != old_hash
    static = run(Scene(drive=None), tmp_path / "s",
                 progress=False)
    with pytest.raises(RunDirectoryError, match="static"):
        resume(static.path)
    with pytest.raises(RunDirectoryError, match="not a run directory"):
        resume(tmp_path)
