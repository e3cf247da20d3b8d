"""A user's own Surface Evolver model through the toolkit (evolver_wrap.model, model_render,
model_run): Evolver's shipped catenoid and cube against their exact answers, parameters
refused before Evolver starts, a script that never ends, sweeps on the local pool and on the
one-node SLURM queue, a killed sweep and a killed run resumed."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from evolver_wrap import Model, ModelError, run, run_model
from evolver_wrap.evolver import EvolverStalled, EvolverTimeout
from evolver_wrap.exact_surfaces import catenoid_area, catenoid_neck, sphere_area
from evolver_wrap.model_render import render_datafile, render_script
from evolver_wrap.model_run import ModelRun
from evolver_wrap.sweep import parse_grid, sweep

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "models"
CATENOID = EXAMPLES / "catenoid.toml"
SPHERE = EXAMPLES / "sphere.toml"
GRID = {"model.parameters.ZMAX": [0.3, 0.5, 0.6]}
#: a catenoid whose every step also spins Evolver's interpreter (~25 ns an iteration): the
#: same geometry, slow enough to be killed mid-run
SPIN_SCRIPT = """spin := 0
model_step := { r; u; g 5; hessian; hessian; hessian;
                spin := 0; while spin < {{ spin }} do spin += 1 }
"""


def _spin_model(tmp: Path, spin: int) -> Model:
    (tmp / "cat.fe").write_text((EXAMPLES / "cat.fe").read_text())
    (tmp / "spin.cmd.j2").write_text(SPIN_SCRIPT)
    toml = CATENOID.read_text().replace('script = "catenoid.cmd"', 'script = "spin.cmd.j2"')
    toml = toml.replace("ZMAX = 0.5\n", f"ZMAX = 0.5\nspin = {spin}\n")
    (tmp / "spin.toml").write_text(toml)
    return Model.from_toml(tmp / "spin.toml")


def _never_ending(tmp: Path, reports: int, timeout_s: float) -> Model:
    (tmp / "cat.fe").write_text((EXAMPLES / "cat.fe").read_text())
    (tmp / "forever.cmd").write_text("spin := 0\n" + "report\n" * reports
                                     + "while 1 do spin += 1\n")
    (tmp / "forever.toml").write_text(
        f'[model]\ndatafile = "cat.fe"\nscript = "forever.cmd"\ntimeout_s = {timeout_s}\n'
        '[model.report]\narea = "total_area"\n')
    return Model.from_toml(tmp / "forever.toml")


# ------------------------------------------------------------------ no Evolver needed
def test_parameters_set_the_datafile_and_templates(tmp_path):
    cat = Model.from_toml(CATENOID).with_overrides({"model.parameters.ZMAX": 0.3})
    fe = render_datafile(cat)
    assert "PARAMETER  ZMAX = 0.29999999999999999" in fe and "RMAX = 1  //" in fe
    assert "report := {" in render_script(cat) and "model_step" in render_script(cat)
    sphere = Model.from_toml(SPHERE).with_overrides({"model.parameters.volume": 2.5})
    assert "volume 2.5" in render_datafile(sphere)
    # a model written into a run directory reads back as the same model
    sphere.write_sources(tmp_path)
    (tmp_path / "m.toml").write_text(sphere.to_toml())
    assert Model.from_toml(tmp_path / "m.toml").hash() == sphere.hash() != \
        Model.from_toml(SPHERE).hash()


@pytest.mark.parametrize("override, words", [
    ({"model.parameters.ZMAX": 0.7}, ["model.parameters.ZMAX", "[0.05, 0.66]"]),
    ({"model.parameters.ZMAX": "high"}, ["model.parameters.ZMAX", "float"]),
    ({"model.parameters.RMAXX": 1.0}, ["model.parameters.RMAXX", "not a PARAMETER",
                                       "RMAX", "ZMAX"]),
    ({"model.steps": 0}, ["model.steps", ">= 1"]),
])
def test_bad_parameter_refused_before_evolver_starts(override, words, tmp_path, monkeypatch):
    monkeypatch.setenv("EVOLVER", str(tmp_path / "no-such-evolver"))  # never reached
    with pytest.raises(ModelError) as err:
        run_model(Model.from_toml(CATENOID).with_overrides(override), tmp_path / "run")
    for w in words:
        assert w in str(err.value)
    assert not (tmp_path / "run").exists()


def test_cli_refuses_a_bad_parameter_naming_it(tmp_path):
    cli = Path(sys.executable).parent / "evolver-wrap"
    proc = subprocess.run([str(cli), "run", str(CATENOID), "--set", "model.parameters.ZMAX=0.9",
                           "--out", str(tmp_path / "r")], capture_output=True, text=True,
                          env={**os.environ, "EVOLVER": str(tmp_path / "none")}, timeout=60)
    assert proc.returncode == 2
    assert "model.parameters.ZMAX = 0.9: out of range; must be a float in [0.05, 0.66]" \
        in proc.stderr
    assert parse_grid("model.parameters.ZMAX=0.3:0.5:0.1") == (
        "model.parameters.ZMAX", [0.3, 0.4, 0.5])


# ------------------------------------------------------------------ real Evolver
@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The catenoid at three ring separations on the local pool (two worker processes)."""
    out = tmp_path_factory.mktemp("local") / "cat"
    return out, sweep(Model.from_toml(CATENOID), GRID, out, workers=2, progress=False)


@pytest.mark.evolver
def test_catenoid_area_to_the_mesh_accuracy_second_order(local_sweep):
    """Film area against the analytic catenoid, refinement levels 1..4 (edges halve at
    each): the error falls as h^2, and Richardson's extrapolation of the last two levels
    lands far closer than the finest mesh."""
    _, table = local_sweep
    assert list(table["status"]) == ["done"] * 3
    for _, row in table.iterrows():
        zmax = row["model.parameters.ZMAX"]
        exact = catenoid_area(1.0, zmax)
        ts = ModelRun(row["run_dir"]).timeseries
        assert list(ts["step"]) == [1, 2, 3, 4] and row["area"] == ts["area"].iloc[-1]
        err = (ts["area"] - exact).abs()
        assert err.iloc[-1] / exact < 3e-4, zmax
        orders = [math.log2(err.iloc[k] / err.iloc[k + 1]) for k in (1, 2)]
        assert all(1.8 < p < 2.2 for p in orders), (zmax, orders)
        richardson = ts["area"].iloc[-1] + (ts["area"].iloc[-1] - ts["area"].iloc[-2]) / 3
        assert abs(richardson - exact) < err.iloc[-1] / 5, zmax
        assert abs(row["neck"] - catenoid_neck(1.0, zmax)) < 1e-3


@pytest.mark.evolver
def test_cube_relaxes_to_sphere(tmp_path):
    model = Model.from_toml(SPHERE).with_overrides({"model.parameters.volume": 2.0})
    r = run(model, tmp_path / "sphere", progress=False)  # run() takes a model too
    s, ts = r.summary, r.timeseries
    exact = sphere_area(2.0)
    assert s["status"] == "done" and abs(s["volume"] - 2.0) < 1e-9
    assert s["sphere_area"] == pytest.approx(exact, rel=1e-12)
    err = ts["area"] - exact
    assert (err > 0).all()  # an inscribed polyhedron at fixed volume has more area
    assert err.iloc[-1] / exact < 5e-4
    orders = [math.log2(err.iloc[k] / err.iloc[k + 1]) for k in (1, 2)]
    assert all(1.8 < p < 2.2 for p in orders), orders
    g = r.geometry()  # the final dump, parsed by dump.py
    assert len(g.facets) == 6144 and len(g.bodies) == 1
    m = r.manifest
    assert m["kind"] == "model" and m["parameters"] == {"volume": 2.0}
    assert m["evolver_command"][-2:] == ["run.cmd", "cube.fe"]
    assert m["template_digest"] and m["status"] == "done"


@pytest.mark.evolver
def test_stalled_script_is_ended_with_its_log(tmp_path, monkeypatch):
    monkeypatch.setenv("EVOLVER_WRAP_STALL_MIN_S", "1")
    start = time.monotonic()
    with pytest.raises(EvolverStalled):
        run_model(_never_ending(tmp_path, reports=6, timeout_s=60), tmp_path / "run")
    assert time.monotonic() - start < 20
    r = ModelRun(tmp_path / "run")
    assert r.status == "failed" and r.summary["reason"].startswith("stalled")
    assert len(r.timeseries) == 6 and "while 1 do spin" in (r.path / "evolver.log").read_text()


@pytest.mark.evolver
def test_never_ending_script_is_ended_by_its_timeout(tmp_path):
    start = time.monotonic()
    with pytest.raises(EvolverTimeout):
        run_model(_never_ending(tmp_path, reports=0, timeout_s=2), tmp_path / "run")
    assert time.monotonic() - start < 15
    r = ModelRun(tmp_path / "run")
    assert r.status == "failed" and "wall-clock limit of 2 s" in r.summary["reason"]
    assert (r.path / "evolver.log").stat().st_size > 0


def _cli(*args: str) -> list[str]:
    return [str(Path(sys.executable).parent / "evolver-wrap"), *args]


def _kill_when(proc: subprocess.Popen, ready, timeout: float = 60) -> None:
    end = time.monotonic() + timeout
    while not ready() and time.monotonic() < end and proc.poll() is None:
        time.sleep(0.05)
    assert ready(), "the run never got there"
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)


@pytest.mark.evolver
def test_killed_run_resumes_from_its_step_dump(tmp_path, local_sweep):
    model = _spin_model(tmp_path, spin=30_000_000)  # ~0.8 s a step
    out = tmp_path / "run"
    proc = subprocess.Popen(_cli("run", str(tmp_path / "spin.toml"), "--out", str(out)),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _kill_when(proc, lambda: (out / "dumps" / "step_t2.dmp").exists()
               and len(ModelRun(out).timeseries) >= 2)
    assert ModelRun(out).status == "interrupted"
    proc = subprocess.run(_cli("resume", str(out)), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    r = ModelRun(out)
    assert json.loads(proc.stdout)["area"] == r.summary["area"]
    assert r.status == "done" and r.manifest["resumes"][0]["step"] >= 2
    assert list(r.timeseries["step"]) == [1, 2, 3, 4]
    ref = ModelRun(local_sweep[1].set_index("model.parameters.ZMAX").loc[0.5, "run_dir"])
    assert r.summary["area"] == pytest.approx(ref.summary["area"], rel=1e-10)
    assert model.hash() == r.model.hash()


@pytest.mark.evolver
def test_killed_sweep_resumes(tmp_path, local_sweep):
    _spin_model(tmp_path, spin=15_000_000)  # ~0.4 s a step, ~1.7 s a point
    out = tmp_path / "sw"
    cmd = _cli("sweep", str(tmp_path / "spin.toml"), "--grid",
               "model.parameters.ZMAX=0.3,0.5,0.6", "--out", str(out), "--workers", "1",
               "--quiet")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _kill_when(proc, lambda: len(list(out.glob("*/summary.json"))) >= 1
               and any(d.is_dir() and not (d / "summary.json").exists()
                       and (d / "evolver.log").exists() for d in out.glob("ZMAX=*")))
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["status"] == {"done": 3}
    table = pd.read_csv(out / "results.csv")
    assert table["cached"].sum() >= 1 and not table["cached"].all()
    ref = local_sweep[1]
    for key in ("area", "neck", "facets", "rows"):  # the spin does not touch the geometry
        assert list(table[key]) == list(ref[key]), key


# ------------------------------------------------------------------ SLURM
@pytest.mark.slurm
@pytest.mark.evolver
def test_sweep_on_slurm_equals_local_pool(slurm_queue, installed, local_sweep,
                                          tmp_path_factory):
    pytest.importorskip("dask_jobqueue", reason="dask-jobqueue is not installed")
    distributed = pytest.importorskip("distributed")
    from evolver_wrap.slurm import SlurmSettings, keep_jobs, make_cluster

    jobs_dir = tmp_path_factory.mktemp("model-jobs")
    settings = SlurmSettings(queue=slurm_queue.partition, memory="1GB", walltime="00:10:00",
                             jobs=1, python=str(installed), interface="lo",
                             log_directory=str(jobs_dir), directives=(f"--chdir={jobs_dir}",))
    out = tmp_path_factory.mktemp("slurm-model") / "cat"
    with make_cluster(settings, scheduler_options={"dashboard_address": "127.0.0.1:0"}) \
            as cluster, keep_jobs(cluster, 1, every_s=2), distributed.Client(cluster) as client:
        client.wait_for_workers(1, timeout=120)
        table = sweep(Model.from_toml(CATENOID), GRID, out, cluster=cluster, progress=False)
    ref = local_sweep[1]
    assert list(table["status"]) == ["done"] * 3 and not table["cached"].any()
    for key in ("area", "neck", "facets", "rows"):
        assert list(table[key]) == list(ref[key]), key
    for run_dir in table["run_dir"]:
        m = ModelRun(run_dir).manifest
        assert m.get("slurm_job_id") and m["evolver_binary"]
