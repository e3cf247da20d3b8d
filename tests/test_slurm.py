"""Sweeps on a real SLURM queue through dask-jobqueue (``evolver_wrap.slurm``).

A one-node queue (munged, slurmctld, slurmd; tests/slurm_queue.py) starts once per session;
the Dask workers run in real sbatch jobs with the python of a fresh virtual environment that
holds a wheel of this source tree (the fixture ``installed``, not the editable install),
started in a directory where the source tree cannot be imported. Real Evolver runs, at the
coarse numerics of test_sweep.
"""

from __future__ import annotations

import json
import os
import subprocess
import threading
import time
from datetime import datetime
from pathlib import Path

import pandas as pd
import pytest
from slurm_queue import KILL_WAIT_S
from test_sweep import BASE, CHEAP, VOLATILE

from evolver_wrap.files import read_json
from evolver_wrap.run import Run, run
from evolver_wrap.slurm import SlurmSettings, keep_jobs, make_cluster
from evolver_wrap.sweep import Point, cached, lock_path, run_point, sweep

pytestmark = [pytest.mark.slurm, pytest.mark.evolver]
jobqueue = pytest.importorskip("dask_jobqueue", reason="dask-jobqueue is not installed "
                               "(pip install 'evolver_wrap[test]')")
distributed = pytest.importorskip("distributed")

SOURCE = Path(__file__).resolve().parent.parent
GRID = {"drive.velocity": [1.0, 2.0]}
#: the point whose job is cancelled mid-run (~3 CPU s; it is caught as soon as Evolver runs)
CANCELLED = BASE.with_overrides({"drive.velocity": 2.5})


@pytest.fixture(scope="module")
def slurm_cluster(slurm_queue, installed, tmp_path_factory):
    """Two one-core SLURM jobs (kept: a lost one is replaced), one Dask worker each, running
    the wheel's python."""
    jobs_dir = tmp_path_factory.mktemp("jobs")
    settings = SlurmSettings(queue=slurm_queue.partition, memory="1GB", walltime="00:10:00",
                             jobs=2, python=str(installed), interface="lo",
                             log_directory=str(jobs_dir),
                             directives=(f"--chdir={jobs_dir}",))
    with make_cluster(settings, scheduler_options={"dashboard_address": "127.0.0.1:0"}) \
            as cluster, keep_jobs(cluster, 2, every_s=2), distributed.Client(cluster) as client:
        client.wait_for_workers(2, timeout=120)
        yield cluster, client


def _worker_functions():
    """Functions to run in the workers. Local functions, so that Dask ships them by value
    (cloudpickle): the workers cannot import this test module."""

    def worker_facts() -> dict:
        import evolver_wrap
        from evolver_wrap import render

        return {"job": os.environ.get("SLURM_JOB_ID"), "pid": os.getpid(),
                "cwd": os.getcwd(), "package": evolver_wrap.__file__,
                "templates": [str(d) for d in render.TEMPLATE_DIRS]}

    def in_job(point: Point) -> dict:
        return {"job": os.environ.get("SLURM_JOB_ID"), "pid": os.getpid(), **run_point(point)}

    return worker_facts, in_job


_worker_facts, _in_job = _worker_functions()
#: seconds to wait for a result from the workers before calling the test failed
RESULT_TIMEOUT = 180


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


def _evolvers_under(path: Path) -> list[int]:
    """Pids of Evolver processes whose working directory is under ``path``."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and "evolver" in (proc / "comm").read_text() \
                    and Path(os.readlink(proc / "cwd")).is_relative_to(path):
                found.append(int(proc.name))
        except OSError:
            continue
    return found


@pytest.fixture(scope="module")
def slurm_sweep(slurm_cluster, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "sw"
    return out, sweep(BASE, GRID, out, cluster=slurm_cluster[0], progress=False)


@pytest.fixture(scope="module")
def cli_sweep(slurm_queue, installed, tmp_path_factory):
    """``evolver-wrap sweep --slurm`` of the wheel's install, run from a directory without the
    source tree: two points, at most 3 jobs of two cores (so one job, two workers). Runs
    before the module's cluster exists (the one-node queue has two cores)."""
    tmp = tmp_path_factory.mktemp("cli")
    out = tmp / "cli"
    sets = [a for k, v in {**CHEAP, "numerics.timeout_s": 300}.items()
            for a in ("--set", f"{k}={v}")]
    cmd = [str(installed.parent / "evolver-wrap"), "sweep", *sets,
           "--grid", "drive.velocity=1,2", "--out", str(out), "--quiet",
           "--slurm", "--slurm-queue", slurm_queue.partition, "--slurm-cores", "2",
           "--slurm-jobs", "3", "--slurm-memory", "1GB", "--slurm-walltime", "00:10:00",
           "--slurm-interface", "lo", "--slurm-prologue", "echo prologue ran"]
    before = {j for j, _ in slurm_queue.jobs()}
    proc = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=300,
                          env=slurm_queue.env())
    end = time.monotonic() + 20  # its job is cancelled when it closes its cluster
    while time.monotonic() < end and {j for j, _ in slurm_queue.jobs()} - before:
        time.sleep(0.5)
    return out, proc, {j for j, _ in slurm_queue.jobs()} - before


def test_cli_slurm_sweep(cli_sweep, installed):
    out, proc, left = cli_sweep
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout)["status"] == {"t_max": 2}
    ex = read_json(out / "sweep.json")["execution"]
    assert ex["kind"] == "slurm" and ex["cores"] == 2 and ex["jobs"] == 3
    assert ex["jobs_submitted"] == 1 and ex["python"] == str(installed)
    for line in ("#SBATCH -p debug", "#SBATCH --cpus-per-task=2", "#SBATCH -t 00:10:00",
                 "echo prologue ran", f"{installed} -m distributed.cli.dask_worker"):
        assert line in ex["job_script"], line
    logs = list((out / "slurm-logs").glob("*.out"))
    assert len(logs) == 1 and "prologue ran" in logs[0].read_text()
    assert not left, f"jobs left in the queue: {left}"


def test_workers_import_the_wheel(slurm_cluster, installed):
    facts = list(slurm_cluster[1].run(_worker_facts).values())
    venv = installed.parent.parent
    assert len({f["job"] for f in facts}) == 2 and None not in {f["job"] for f in facts}
    for f in facts:
        assert Path(f["package"]).is_relative_to(venv), f
        assert all(Path(d).is_relative_to(venv) and Path(d).is_dir() for d in f["templates"])
        assert not Path(f["cwd"]).is_relative_to(SOURCE)


def test_sweep_in_slurm_jobs(cli_sweep, slurm_cluster, slurm_sweep, tmp_path):
    _, client = slurm_cluster
    out, table = slurm_sweep
    facts = list(client.run(_worker_facts).values())
    assert list(table["status"]) == ["t_max", "t_max"] and not table["cached"].any()
    for run_dir in table["run_dir"]:  # run by the workers in the jobs
        manifest = Run(run_dir).manifest
        assert manifest["wrapper_pid"] in {f["pid"] for f in facts}
        assert manifest["slurm_job_id"] in {f["job"] for f in facts}  # which job ran it
    assert read_json(out / "sweep.json")["execution"]["cluster"] == "SLURMCluster"
    # the same numbers as a run in this process
    ref = run(BASE.with_overrides({"drive.velocity": 1.0}), tmp_path / "ref",
              progress=False).summary
    row = table.iloc[0]
    for key in ("t_end", "steps", "height", "phi", "drive_pressure", "lens_area"):
        assert row[key] == ref[key], key
    # and as the same points run by the CLI in another job (results.csv: 17 digits)
    cli = pd.read_csv(cli_sweep[0] / "results.csv")
    for key in ("t_end", "steps", "height", "phi", "drive_pressure"):
        assert list(cli[key]) == list(table[key]), key


def test_cache_and_locks_across_jobs(slurm_cluster, slurm_sweep, tmp_path):
    _, client = slurm_cluster
    out, table = slurm_sweep
    workers = {f["job"]: w for w, f in client.run(_worker_facts).items()}
    (w1, w2) = workers.values()
    # the same new point sent to both jobs at once: one runs it, the other waits for its
    # lock and takes the result from the cache
    point = Point(BASE.with_overrides({"drive.velocity": 1.5}), tmp_path / "p", "wait")
    futures = [client.submit(_in_job, point, workers=[w], pure=False) for w in (w1, w2)]
    distributed.wait(futures, timeout=RESULT_TIMEOUT)
    got = sorted(client.gather(futures), key=lambda r: r["cached"])
    assert [r["cached"] for r in got] == [False, True]
    assert got[0]["job"] != got[1]["job"]
    assert {k: v for k, v in got[0].items() if k not in VOLATILE + ["job", "pid"]} == \
        {k: v for k, v in got[1].items() if k not in VOLATILE + ["job", "pid"]}
    # the waiter took the lock after the runner released it (it holds it last)
    assert lock_path(point.out).read_text().split() == [os.uname().nodename,
                                                        str(got[1]["pid"])]
    # a point run in one job is a cached result in the other
    first = Path(table["run_dir"].iloc[0])
    ran_in = Run(first).manifest["wrapper_pid"]
    other = next(w for w, f in client.run(_worker_facts).items() if f["pid"] != ran_in)
    p0 = Point(BASE.with_overrides({"drive.velocity": 1.0}), first)
    hit = client.submit(_in_job, p0, workers=[other], pure=False).result(RESULT_TIMEOUT)
    assert hit["cached"] and hit["height"] == table["height"].iloc[0]


def test_scancel_mid_point_reruns_it(slurm_queue, slurm_cluster, tmp_path):
    """A job cancelled while its worker runs a point: the point runs again in another job,
    from scratch; the cancelled Evolver process is gone; a new job replaces the lost one."""
    cluster, _ = slurm_cluster
    out = tmp_path / "sw"
    result: dict = {}
    thread = threading.Thread(target=lambda: result.update(table=sweep(
        CANCELLED, {"lens.area": [0.205]}, out, cluster=cluster, progress=False)))
    thread.start()
    end = time.monotonic() + 120
    manifest = {}
    while time.monotonic() < end and "evolver_pid" not in manifest:
        time.sleep(0.2)
        dirs = [d for d in out.glob("lens.area=*") if d.is_dir()]
        manifest = read_json(dirs[0] / "manifest.json") if dirs and \
            (dirs[0] / "manifest.json").exists() else {}
    assert "evolver_pid" in manifest, "the point never started"
    run_dir = dirs[0]
    old_wrapper, old_evolver = manifest["wrapper_pid"], manifest["evolver_pid"]
    job = _job_of(old_wrapper)
    assert job is not None
    jobs_before = {j for j, _ in slurm_queue.jobs()}
    cancelled_at = time.time()
    slurm_queue.cmd("scancel", job)
    end = time.monotonic() + KILL_WAIT_S + 30
    while time.monotonic() < end and job in dict(slurm_queue.jobs()):
        time.sleep(0.2)
    assert job not in dict(slurm_queue.jobs())
    assert not _alive(old_evolver) and not _alive(old_wrapper)
    point = Point(CANCELLED.with_overrides({"lens.area": 0.205}), run_dir)
    assert cached(point) is None  # the half-written directory is not a result
    thread.join(timeout=180)
    assert not thread.is_alive(), "the sweep did not finish after the cancel"
    row = result["table"].iloc[0]
    assert row["status"] == "t_max" and not row["cached"]
    assert row["t_end"] == pytest.approx(CANCELLED.numerics.t_max)
    m = Run(run_dir).manifest
    assert m["wrapper_pid"] != old_wrapper and m["evolver_pid"] != old_evolver
    assert datetime.fromisoformat(m["start"]).timestamp() >= int(cancelled_at)
    assert _job_of(m["wrapper_pid"]) not in (job, None)
    assert _evolvers_under(tmp_path) == []
    end = time.monotonic() + 60  # keep_jobs (every 2 s here) submits a new job
    while time.monotonic() < end and not _replaced(slurm_queue, jobs_before - {job}):
        time.sleep(0.5)
    assert _replaced(slurm_queue, jobs_before - {job}), slurm_queue.jobs()


def _job_of(pid: int) -> str | None:
    """The SLURM job of a running process (None if it is gone or not in a job)."""
    try:
        env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    except OSError:
        return None
    return next((e.split(b"=", 1)[1].decode() for e in env
                 if e.startswith(b"SLURM_JOB_ID=")), None)


def _replaced(queue, kept: set[str]) -> bool:
    """Two jobs running again: the kept ones and a new one."""
    running = {j for j, state in queue.jobs() if state == "RUNNING"}
    return len(running) == 2 and kept <= running
