"""The launcher: finding the binary, and every failure turned into a clear exception that
names its cause, while the run directory keeps its log, time series and status."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from evolver_wrap import evolver
from evolver_wrap.evolver import (
    EvolverNotFound,
    EvolverRuntimeError,
    EvolverScriptError,
    EvolverTimeout,
    find_binary,
    launch,
)
from evolver_wrap.run import Run, run
from evolver_wrap.scene import DEFAULT_SCENE, Numerics, Scene

TINY = """STRING
SPACE_DIMENSION 2
vertices
1 0 0 fixed
2 1 0
edges
1 1 2
"""


def test_finds_binary_per_precision(monkeypatch):
    monkeypatch.delenv("EVOLVER", raising=False)
    for p in ("d", "ld", "q"):
        assert find_binary(p).name == f"evolver-nox-{p}"


def test_missing_binary_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setenv("EVOLVER", str(tmp_path / "no-such-evolver"))
    with pytest.raises(EvolverNotFound, match="apt-get install evolver-nox"):
        find_binary("d")
    # and run() refuses before creating anything
    with pytest.raises(EvolverNotFound):
        run(DEFAULT_SCENE, tmp_path / "r")
    assert not (tmp_path / "r").exists()


def test_missing_precision_on_path(monkeypatch, tmp_path):
    monkeypatch.delenv("EVOLVER", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(EvolverNotFound, match="evolver-nox-q"):
        find_binary("q")


def test_broken_binary(monkeypatch, tmp_path):
    fake = tmp_path / "evolver"
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    monkeypatch.setenv("EVOLVER", str(fake))
    with pytest.raises(EvolverNotFound, match="printed nothing"):
        run(DEFAULT_SCENE, tmp_path / "r")


def _launch(tmp_path, script: str, timeout: float = 30.0):
    (tmp_path / "t.fe").write_text(TINY)
    (tmp_path / "t.cmd").write_text(script)
    return launch(find_binary("d"), "t.fe", "t.cmd", tmp_path, tmp_path / "log", timeout)


@pytest.mark.evolver
def test_syntax_error_is_a_script_error_with_line(tmp_path):
    with pytest.raises(EvolverScriptError, match=r"t\.cmd line \d+") as exc:
        _launch(tmp_path, "xx := 1\nyy := (1 +\nquit\n")
    assert exc.value.log == tmp_path / "log" and exc.value.log.exists()


@pytest.mark.evolver
def test_runtime_error(tmp_path):
    with pytest.raises(EvolverRuntimeError, match="exit code"):
        _launch(tmp_path, "xx := 1/0\nquit\n")


@pytest.mark.evolver
def test_timeout_kills_the_process(tmp_path):
    t0 = time.monotonic()
    with pytest.raises(EvolverTimeout, match="wall-clock limit"):
        _launch(tmp_path, "while 1 do { xx := 1 }\nquit\n", timeout=1.0)
    assert time.monotonic() - t0 < 10


@pytest.mark.evolver
def test_streams_lines_and_measures_cpu(tmp_path):
    lines = []
    (tmp_path / "t.fe").write_text(TINY)
    (tmp_path / "t.cmd").write_text('printf "HELLO %d\\n", 7\nquit\n')
    res = launch(find_binary("d"), "t.fe", "t.cmd", tmp_path, tmp_path / "log", 30,
                 on_line=lines.append)
    assert res.returncode == 0 and "HELLO 7" in lines
    assert res.cpu_s >= 0 and res.wall_s > 0


@pytest.mark.evolver
def test_timeout_of_a_run_keeps_directory_and_says_failed(tmp_path):
    scene = DEFAULT_SCENE.with_overrides({"numerics.timeout_s": 4.0, "numerics.t_max": 50.0,
                                         "numerics.dump_interval": 0.01,
                                         "numerics.minimise_steps": 50,
                                         "numerics.minimise_rounds": 2})
    with pytest.raises(EvolverTimeout):
        run(scene, tmp_path / "r", progress=False)
    r = Run(tmp_path / "r")
    assert r.status == "failed" and r.summary["status"] == "failed"
    assert "wall-clock" in r.summary["reason"]
    assert (r.path / "evolver.log").stat().st_size > 0
    assert len(r.timeseries) > 3
    assert r.dumps(), "the periodic dumps survive"


@pytest.mark.evolver
def test_evolver_killed_mid_run(tmp_path):
    """SIGKILL to Evolver: the directory keeps log, rows and dumps; status failed, reason."""
    scene = Scene(numerics=Numerics(t_max=50.0, dump_interval=0.01))
    out = tmp_path / "r"

    def killer():
        for _ in range(400):
            time.sleep(0.05)
            m = Run(out).manifest if (out / "manifest.json").exists() else {}
            if "evolver_pid" in m and len(Run(out).timeseries) > 20:
                os.kill(m["evolver_pid"], signal.SIGKILL)
                return

    th = threading.Thread(target=killer)
    th.start()
    with pytest.raises(EvolverRuntimeError, match="SIGKILL"):
        run(scene, out, progress=False)
    th.join()
    r = Run(out)
    assert r.status == "failed" and "SIGKILL" in r.summary["reason"]
    assert len(r.timeseries) > 20 and r.dumps()


def test_stale_running_manifest_reads_interrupted(tmp_path):
    from evolver_wrap.files import atomic_write_json

    (tmp_path / "r").mkdir()
    atomic_write_json(tmp_path / "r" / "manifest.json",
                      {"status": "running", "wrapper_pid": 2**22 + 12345,
                       "host": os.uname().nodename})
    assert Run(tmp_path / "r").status == "interrupted"


def test_classify_signal():
    err = evolver.classify_failure(-9, "", None)
    assert isinstance(err, EvolverRuntimeError) and "SIGKILL" in str(err)
