"""The package installed like any other: a wheel, installed without ``-e`` into a fresh
virtual environment, runs a static and a driven scene from a folder that is not the source
tree, and serves a Dask LocalCluster whose worker processes import that installation.

The wheel and its venv are the session fixture ``installed`` (conftest.py, shared with
test_slurm). The fresh venv borrows the test environment's third-party packages (numpy,
pandas, dask...) through a ``.pth`` path line (which adds their folder but runs none of its
``.pth`` hooks, so the editable install of the source tree is *not* visible there);
evolver_wrap itself comes only from the wheel.
"""

from __future__ import annotations

import json
import subprocess
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.evolver

SOURCE = Path(__file__).resolve().parent.parent


def _run(python: Path, code: str, cwd: Path, timeout: float = 600) -> dict:
    out = subprocess.run([str(python), "-c", textwrap.dedent(code)], cwd=cwd,
                         capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_wheel_runs_static_and_driven_scenes_outside_the_source_tree(installed, tmp_path):
    res = _run(installed, """
        import json, evolver_wrap
        from evolver_wrap import Scene, run
        from evolver_wrap.render import TEMPLATE_DIRS
        from evolver_wrap.scene import Drive, Numerics
        static = run(Scene(drive=None), "static", progress=False)
        driven = run(Scene(drive=Drive(velocity=2.0), numerics=Numerics(t_max=0.3)),
                     "driven", progress=False)
        print(json.dumps({"file": evolver_wrap.__file__,
                          "templates": [str(d) for d in TEMPLATE_DIRS],
                          "static": static.summary, "driven": driven.summary}))
    """, cwd=tmp_path)
    for where in [res["file"], *res["templates"]]:
        assert not Path(where).is_relative_to(SOURCE), where
        assert Path(where).is_relative_to(installed.parent.parent), where
    assert res["static"]["status"] == "static"
    assert res["static"]["height"] == pytest.approx(0.50034, abs=2e-4)
    assert res["driven"]["status"] == "t_max"  # ran to its end time
    assert res["driven"]["t_end"] == pytest.approx(0.3, abs=0.05)
    assert res["driven"]["phi"] > 0  # the lens tilts downstream when pushed


def test_cli_of_the_wheel_runs_a_scene_file(installed, tmp_path):
    cli = installed.parent / "evolver-wrap"
    scene = tmp_path / "static.toml"
    scene.write_text((SOURCE / "scenes" / "static_wet.toml").read_text())
    out = subprocess.run([str(cli), "run", str(scene), "--out", "r", "--no-plot", "--quiet"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    summary = json.loads(out.stdout)
    assert summary["status"] == "static" and summary["height"] > 0.50034  # wet is higher


def test_dask_local_cluster_workers_import_the_installed_package(installed, tmp_path):
    res = _run(installed, """
        import json
        import distributed
        import evolver_wrap
        from evolver_wrap import Scene
        from evolver_wrap.scene import Numerics
        from evolver_wrap.sweep import sweep

        def where():
            import evolver_wrap
            return evolver_wrap.__file__

        scene = Scene(numerics=Numerics(t_max=0.2))
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster:
            with distributed.Client(cluster) as client:
                files = sorted(set(client.run(where).values()))
            table = sweep(scene, {"drive.velocity": [1.0, 2.0]}, "sweep",
                          scheduler=cluster.scheduler_address, progress=False)
        print(json.dumps({"workers": files, "status": list(table["status"]),
                          "phi": list(table["phi"])}))
    """, cwd=tmp_path)
    assert len(res["workers"]) == 1
    assert not Path(res["workers"][0]).is_relative_to(SOURCE)
    assert Path(res["workers"][0]).is_relative_to(installed.parent.parent)
    assert res["status"] == ["t_max", "t_max"]
    assert res["phi"][1] > res["phi"][0] > 0  # faster: more tilt
