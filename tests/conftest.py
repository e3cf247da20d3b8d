"""Shared fixtures. Physics tests run the real Surface Evolver (Debian package evolver-nox);
they carry the marker ``evolver`` and are skipped, saying why, where no binary is found.
``pytest -m "not evolver"`` runs the rest (theory, scene, dumps, rendering, bookkeeping)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import sysconfig
import time
import uuid
import venv
from pathlib import Path

import pytest

from evolver_wrap.evolver import EvolverNotFound, find_binary
from evolver_wrap.scene import PRESETS, Numerics, Scene

FIXTURES = Path(__file__).parent / "fixtures"
SOURCE = Path(__file__).resolve().parent.parent

#: Fixtures that start Evolver: a test using one needs the binary whatever its own marks.
EVOLVER_FIXTURES = {"static_run", "steady_run"}


def _missing_evolver() -> str | None:
    try:
        find_binary("d")
    except EvolverNotFound as exc:
        return str(exc)
    return None


#: Every process the tests start inherits this marker; at the end of the session no Evolver
#: carrying it may be alive (a leaked process fails the run).
SESSION_MARK = "EVOLVER_WRAP_TEST_SESSION"


def pytest_configure(config):
    os.environ.setdefault(SESSION_MARK, uuid.uuid4().hex)


def evolvers_of_this_session() -> list[int]:
    """Pids of live (not zombie) Evolver processes started by this test session."""
    mark = f"{SESSION_MARK}={os.environ.get(SESSION_MARK, '')}".encode()
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if not (d / "comm").read_text().startswith("evolver"):
                continue
            if (d / "stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
                continue
            if mark in (d / "environ").read_bytes().split(b"\0"):
                pids.append(int(d.name))
        except OSError:
            continue
    return pids


def pytest_sessionfinish(session, exitstatus):
    left = evolvers_of_this_session()
    deadline = time.monotonic() + 2  # a process being ended right now gets its second
    while left and time.monotonic() < deadline:
        time.sleep(0.1)
        left = evolvers_of_this_session()
    if left:
        for pid in left:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        print(f"\nFAILED: the tests left {len(left)} Evolver process(es) running: {left} "
              "(killed now)")
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_collection_modifyitems(config, items):
    if "slow" not in (config.option.markexpr or ""):
        slow = pytest.mark.skip(reason="slow: run with -m slow")
        for item in items:
            if item.get_closest_marker("slow"):
                item.add_marker(slow)
    for item in items:
        if EVOLVER_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.evolver)
    missing = _missing_evolver()
    if missing is None:
        return
    skip = pytest.mark.skip(reason=f"needs the Surface Evolver binary, not found: {missing}")
    for item in items:
        if item.get_closest_marker("evolver"):
            item.add_marker(skip)


@pytest.fixture(scope="session")
def static_run(tmp_path_factory):
    """The static dry lens of the paper, A_b = 0.205 (run once per session)."""
    from evolver_wrap.run import run

    return run(Scene(drive=None), tmp_path_factory.mktemp("static") / "run", progress=False)


# the paper's protocol (explicit, fine: about a minute) only with -m slow; the default
# suite checks the default protocol
@pytest.fixture(scope="session", params=[pytest.param("paper", marks=pytest.mark.slow), "fast"])
def steady_run(request, tmp_path_factory):
    """The paper's dry lens driven at V_d = 2 from rest to its steady state, once with the
    paper's protocol and once with the default (fast) one: every test of it checks both."""
    from evolver_wrap.run import run

    numerics = Numerics(**{**PRESETS[request.param], "t_max": 3.0, "preset": request.param})
    return run(Scene(numerics=numerics), tmp_path_factory.mktemp("steady") / "run",
               progress=False)


@pytest.fixture(scope="session")
def installed(tmp_path_factory) -> Path:
    """The python of a fresh venv holding the wheel built from the source tree (no ``-e``);
    it borrows this environment's third-party packages through a ``.pth`` path line, which
    runs none of their ``.pth`` hooks, so the editable install is not visible there
    (test_install, test_slurm)."""
    root = tmp_path_factory.mktemp("install")
    wheels = root / "wheels"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
         "-w", str(wheels), str(SOURCE)], capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr[-2000:]
    (wheel,) = wheels.glob("evolver_wrap-*.whl")
    env = root / "venv"
    venv.EnvBuilder(with_pip=False).create(env)
    python = env / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()"
                           "['purelib'])"], capture_output=True, text=True, check=True)
    ours = Path(site.stdout.strip())
    (ours / "_borrowed_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    inst = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
         str(wheel)], capture_output=True, text=True, timeout=300)
    if inst.returncode != 0 and "no such option: --python" in inst.stderr:
        inst = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                               "--target", str(ours), str(wheel)],
                              capture_output=True, text=True, timeout=300)
    assert inst.returncode == 0, inst.stderr[-2000:]
    return python


@pytest.fixture(scope="session")
def slurm_queue(tmp_path_factory):
    """A one-node SLURM queue (private config, socket and ports), stopped by pid at the end;
    one per session, shared by test_slurm and test_model."""
    from slurm_queue import QueueUnavailable, start_queue

    try:
        queue = start_queue(tmp_path_factory.mktemp("slurm"))
    except QueueUnavailable as exc:
        pytest.skip(f"no one-node SLURM queue here: {exc}")
    before = os.environ.get("SLURM_CONF")
    os.environ["SLURM_CONF"] = str(queue.conf)  # for sbatch/squeue/scancel of dask-jobqueue
    yield queue
    queue.stop()
    if before is None:
        os.environ.pop("SLURM_CONF", None)
    else:
        os.environ["SLURM_CONF"] = before
    assert not [n for n, p in queue.procs.items() if p.poll() is None]
