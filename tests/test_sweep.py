"""Sweeps: grid syntax, one run directory per point, the results table, cache and resume,
failed points, locks, and the Dask path giving the same table as local processes.

Real Evolver runs at coarse numerics and t_max 0.05 (status t_max, a few seconds each).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pandas as pd
import pytest

from evolver_wrap.cli import main
from evolver_wrap.files import atomic_write_json, read_json
from evolver_wrap.run import Run, run
from evolver_wrap.scene import DEFAULT_SCENE, SceneError
from evolver_wrap.sweep import (
    Point,
    cached,
    grid_points,
    lock_path,
    parse_grid,
    parse_grids,
    point_lock,
    point_name,
    results_table,
    run_point,
    sweep,
)

CHEAP = {"numerics.preset": "paper", "numerics.segment_min": 0.01,
         "numerics.segment_max": 0.03, "numerics.dt": 2e-5,
         "numerics.t_max": 0.05}
BASE = DEFAULT_SCENE.with_overrides(CHEAP)
GRID = {"drive.velocity": [1.0, 2.0], "lens.area": [0.131, 0.205]}
#: columns that legitimately differ between two executions of the same points
VOLATILE = ["wall_s", "cpu_s", "run_dir", "cached"]


# ---------------------------------------------------------------------------- grid syntax
@pytest.mark.parametrize("text, key, values", [
    ("drive.velocity=1:4:0.5", "drive.velocity", [1, 1.5, 2, 2.5, 3, 3.5, 4]),
    ("drive.velocity=1:4.2:0.5", "drive.velocity", [1, 1.5, 2, 2.5, 3, 3.5, 4]),
    ("lens.area=0.1:0.3:0.1", "lens.area", [0.1, 0.2, 0.3]),  # no 0.30000000000000004 miss
    ("drive.velocity=2:2:1", "drive.velocity", [2]),
    ("lens.area=0.074,0.131,0.205,0.295", "lens.area", [0.074, 0.131, 0.205, 0.295]),
    ("drive.velocity = 3", "drive.velocity", [3]),
    ("numerics.precision=d,ld", "numerics.precision", ["d", "ld"]),
])
def test_parse_grid(text, key, values):
    k, v = parse_grid(text)
    assert k == key and v == values


@pytest.mark.parametrize("text", ["drive.velocity", "velocity=1,2", "drive.velocity=",
                                  "drive.velocity=1:2", "drive.velocity=1:2:0",
                                  "drive.velocity=2:1:0.5", "drive.velocity=a:2:1",
                                  "drive.velocity=1,1", "drive.velocity=1,,2"])
def test_parse_grid_refuses(text):
    with pytest.raises(SceneError, match="--grid"):
        parse_grid(text)


def test_parse_grids_key_once():
    assert parse_grids(["a.b=1,2", "c.d=3"]) == {"a.b": [1, 2], "c.d": [3]}
    with pytest.raises(SceneError, match="twice"):
        parse_grids(["a.b=1", "a.b=2"])


def test_grid_points_names_and_validation(tmp_path):
    pairs = grid_points(BASE, GRID, tmp_path)
    assert [p for p, _ in pairs] == [
        {"drive.velocity": 1.0, "lens.area": 0.131}, {"drive.velocity": 1.0, "lens.area": 0.205},
        {"drive.velocity": 2.0, "lens.area": 0.131}, {"drive.velocity": 2.0, "lens.area": 0.205}]
    params, point = pairs[1]
    assert point.scene.drive.velocity == 1.0 and point.scene.lens.area == 0.205
    assert point.out.name == f"drive.velocity=1,lens.area=0.205-{point.scene.hash()[:8]}"
    assert point_name(params, point.scene) == point.out.name
    with pytest.raises(SceneError, match="lens.area"):  # refused before anything runs
        grid_points(BASE, {"lens.area": [0.2, 5.0]}, tmp_path)
    assert not any(tmp_path.iterdir())


def test_results_table_flattens_and_orders():
    table = results_table(
        [{"drive.velocity": 2.0}, {"drive.velocity": 3.0}],
        [{"status": "steady", "height": 0.44, "steady_change": {"height": 1e-4, "phi": 2e-4},
          "run_dir": "a", "cached": True},
         {"status": "failed", "reason": "boom", "run_dir": "b", "cached": False}])
    assert list(table.columns) == ["drive.velocity", "status", "height", "steady_change.height",
                                   "steady_change.phi", "reason", "cached", "run_dir"]
    assert table["steady_change.height"].iloc[0] == 1e-4
    assert pd.isna(table["height"].iloc[1]) and table["reason"].iloc[1] == "boom"


# ---------------------------------------------------------------------------- a real sweep
@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "s"
    t0 = time.monotonic()
    table = sweep(BASE, GRID, out, workers=2, progress=False)
    return out, table, time.monotonic() - t0


@pytest.mark.evolver
def test_sweep_writes_one_directory_per_point_and_the_table(local_sweep):
    out, table, _ = local_sweep
    assert len(table) == 4
    assert (table["status"] == "t_max").all(), table[["status", "reason"]]
    assert not table["cached"].any()
    names = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert names == sorted(os.path.basename(d) for d in table["run_dir"])
    assert names[0].startswith("drive.velocity=1,lens.area=0.131-")
    csv = pd.read_csv(out / "results.csv")
    summary = read_json(out / names[0] / "summary.json")
    # the swept parameters first, then every summary.json field, then cached and run_dir
    assert list(csv.columns[:2]) == ["drive.velocity", "lens.area"]
    assert set(summary) <= set(csv.columns)
    assert list(csv.columns[-2:]) == ["cached", "run_dir"]
    assert csv["lens.area"].tolist() == [0.131, 0.205, 0.131, 0.205]
    row = csv.iloc[3]
    assert row["velocity"] == 2.0 and row["area"] == 0.205  # the run saw the swept values
    assert abs(row["t_end"] - 0.05) < 1e-9 and row["height"] > 0
    assert read_json(out / "sweep.json")["grid"] == GRID
    assert not list(out.glob(".results.csv*"))  # no temporary file left behind


@pytest.mark.evolver
def test_rerun_runs_nothing(local_sweep, capsys):
    out, first, _ = local_sweep
    manifests = {d: os.stat(os.path.join(d, "manifest.json")).st_mtime_ns
                 for d in first["run_dir"]}
    t0 = time.monotonic()
    again = sweep(BASE, GRID, out, workers=2, progress=True)
    assert time.monotonic() - t0 < 5
    assert again["cached"].all()
    assert "cached=4" in capsys.readouterr().err  # the bar counts them
    assert manifests == {d: os.stat(os.path.join(d, "manifest.json")).st_mtime_ns
                         for d in again["run_dir"]}
    pd.testing.assert_frame_equal(first.drop(columns=["cached"]),
                                  again.drop(columns=["cached"]))


@pytest.mark.evolver
def test_missing_summary_or_interrupted_run_reruns_only_that_point(local_sweep):
    out, first, _ = local_sweep
    gone, killed = first["run_dir"].iloc[1], first["run_dir"].iloc[2]
    os.remove(os.path.join(gone, "summary.json"))
    m = read_json(os.path.join(killed, "manifest.json"))
    # a wrapper that died while running: 'running' with a pid that is no longer alive
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    m.update({"status": "running", "wrapper_pid": proc.pid, "host": os.uname().nodename})
    atomic_write_json(os.path.join(killed, "manifest.json"), m)
    again = sweep(BASE, GRID, out, workers=2, progress=False)
    assert again["cached"].tolist() == [True, False, False, True]
    assert (again["status"] == "t_max").all()
    cols = ["drive.velocity", "lens.area", "status", "height", "drive_pressure", "t_end"]
    pd.testing.assert_frame_equal(first[cols], again[cols])


@pytest.mark.evolver
def test_cli_sweep_same_command_is_cached(local_sweep, capsys):
    out, _, _ = local_sweep
    sets = [a for k, v in CHEAP.items() for a in ("--set", f"{k}={v}")]
    rc = main(["sweep", *sets, "--grid", "drive.velocity=1:2:1",
               "--grid", "lens.area=0.131,0.205", "--out", str(out), "--quiet"])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report == {"points": 4, "status": {"t_max": 4}, "cached": 4,
                      "results": str(out / "results.csv")}


@pytest.mark.evolver
def test_failed_point_is_recorded_and_others_finish(tmp_path, capsys):
    out = tmp_path / "f"
    grid = {"numerics.timeout_s": [0.01, 600.0]}
    table = sweep(BASE, grid, out, workers=2, progress=False)
    assert table["status"].tolist() == ["failed", "t_max"]
    assert "wall-clock limit" in table["reason"].iloc[0]
    assert pd.read_csv(out / "results.csv")["status"].tolist() == ["failed", "t_max"]
    # a failed point is not cached: the same command tries it again, the other is cached
    sets = [a for k, v in CHEAP.items() for a in ("--set", f"{k}={v}")]
    rc = main(["sweep", *sets, "--grid", "numerics.timeout_s=0.01,600", "--out", str(out),
               "--workers", "1", "--quiet"])
    assert rc == 1
    assert json.loads(capsys.readouterr().out)["cached"] == 1


# ---------------------------------------------------------------------------- locks
_HOLDER = textwrap.dedent("""
    import sys, time
    from evolver_wrap.sweep import point_lock
    with point_lock(sys.argv[1]) as held:
        print("held" if held else "busy", flush=True)
        sys.stdin.readline()
""")


@pytest.mark.evolver
def test_lock_keeps_a_second_writer_out(tmp_path):
    point = Point(BASE.with_overrides({"numerics.t_max": 0.02}), tmp_path / "p")
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(point.out)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        res = run_point(point)
        assert res["status"] == "locked" and str(lock_path(point.out)) in res["reason"]
        assert not point.out.exists()  # nothing was written
        with point_lock(point.out) as held:  # in this process too
            assert not held
    finally:
        holder.communicate("\n", timeout=30)
    res = run_point(point)  # released when the holder ended
    assert res["status"] == "t_max" and not res["cached"]
    assert cached(point) is not None


@pytest.mark.evolver
def test_waiting_for_a_lock_takes_the_holders_result(tmp_path):
    point = Point(BASE.with_overrides({"numerics.t_max": 0.02}), tmp_path / "p",
                  on_locked="wait")
    results = []
    with point_lock(point.out) as held:
        assert held
        waiter = threading.Thread(target=lambda: results.append(run_point(point)))
        waiter.start()
        time.sleep(0.5)
        assert waiter.is_alive() and not results  # blocked on the lock
        run(point.scene, point.out, progress=False)  # the holder writes the run
    waiter.join(timeout=60)
    assert results and results[0]["cached"] and results[0]["status"] == "t_max"


# ---------------------------------------------------------------------------- Dask
@pytest.mark.evolver
def test_dask_local_cluster_gives_the_same_table(local_sweep, tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    out, local, _ = local_sweep
    # threads of this process, talking TCP on loopback only
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol="tcp://", host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0") as cluster:
        table = sweep(BASE, GRID, tmp_path / "d", cluster=cluster, progress=False)
        assert not table["cached"].any()
        pd.testing.assert_frame_equal(local.drop(columns=VOLATILE),
                                      table.drop(columns=VOLATILE))
        # the CLI with --scheduler: a new point runs there, the cached ones are reused
        sets = [a for k, v in CHEAP.items() for a in ("--set", f"{k}={v}")]
        rc = main(["sweep", *sets, "--grid", "drive.velocity=1,2,3", "--grid",
                   "lens.area=0.205", "--out", str(tmp_path / "d"), "--scheduler",
                   cluster.scheduler_address, "--quiet"])
        assert rc == 0
        assert json.loads(capsys.readouterr().out)["cached"] == 2


def test_velocity_chains_group_by_everything_but_the_velocity():
    from evolver_wrap.sweep import velocity_chains

    params = [{"lens.area": a, "drive.velocity": v} for a in (0.1, 0.2) for v in (3.0, 1.0)]
    assert velocity_chains(params) == [[1, 0], [3, 2]]


@pytest.mark.evolver
def test_continuation_sweep_gives_the_cold_steady_states_with_shorter_runs(tmp_path):
    # the default (fast) numerics: a few seconds per steady state
    grid = {"drive.velocity": [1.5, 2.0]}
    cold = sweep(DEFAULT_SCENE, grid, tmp_path / "cold", workers=1, progress=False)
    cont = sweep(DEFAULT_SCENE, grid, tmp_path / "cont", workers=1, progress=False,
                 continuation=True)
    assert list(cold["status"]) == list(cont["status"]) == ["steady", "steady"]
    for key in ("height", "drive_pressure", "phi"):
        assert np.allclose(cont[key], cold[key], rtol=5e-4), key
    second = Run(cont["run_dir"].iloc[1])
    assert second.manifest["warm_start"]["source"] == cont["run_dir"].iloc[0]
    assert cont["t_end"].iloc[1] < cold["t_end"].iloc[1]
