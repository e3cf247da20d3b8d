"""A full disk during a run, for real: the run directory keeps its log, time series and last
complete dump, manifest.json and summary.json say "failed" with a "disk full: ..." reason
(no traceback from inside the wrapper), Evolver is stopped, and `resume` finishes the run
once there is room again.

How the disk fills: a small tmpfs mounted over the run directory (needs root, which this
machine's test runner is; the test is skipped where mounting is not allowed). That is a real
full filesystem (ENOSPC for the wrapper's writes *and* Evolver's dumps), unlike a file-size
limit (RLIMIT_FSIZE), which is per file, gives EFBIG, and kills Evolver with SIGXFSZ; the
file-size limit is tested too, as the portable stand-in that needs no root.
"""

from __future__ import annotations

import contextlib
import os
import resource
import subprocess

import numpy as np
import pytest

from evolver_wrap.cli import main
from evolver_wrap.dump import parse_dump
from evolver_wrap.evolver import OutputWriteError, classify_failure
from evolver_wrap.run import RESERVE_BYTES, RESERVE_FILE, Run, RunDirectoryError, resume, run
from evolver_wrap.scene import DEFAULT_SCENE

#: Cheap numerics and a dump every 0.02: the directory grows by ~60 kB per dump.
SCENE = DEFAULT_SCENE.with_overrides({
    "numerics.preset": "paper", "numerics.segment_min": 0.01, "numerics.segment_max": 0.03,
    "numerics.dt": 4e-5,
    "numerics.dump_interval": 0.02, "numerics.minimise_steps": 50,
    "numerics.minimise_rounds": 2})
T_REF, T_MAX = 0.1, 0.4


def _du(path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


@contextlib.contextmanager
def _tmpfs(path, size_bytes: int):
    path.mkdir(parents=True, exist_ok=True)
    kib = -(-size_bytes // 1024)
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(path)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({res.stderr.strip()}); "
                    "test_file_size_limit covers the same path without root")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def _evolver_gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    # a zombie of another parent would still answer; ours are reaped by launch()
    return False


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The same scene to T_REF on a roomy disk: how many bytes a run directory needs."""
    out = tmp_path_factory.mktemp("ref") / "r"
    r = run(SCENE.with_overrides({"numerics.t_max": T_REF}), out, progress=False)
    assert r.summary["status"] == "t_max"
    return r


@pytest.mark.evolver
@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root")
def test_disk_full_mid_run_keeps_log_last_dump_and_says_so_then_resumes(reference, tmp_path):
    # room for the reserve and the run to about T_REF, not for T_MAX
    size = _du(reference.path) + RESERVE_BYTES + 64 * 1024
    with _tmpfs(tmp_path / "disk", size) as disk:
        out = disk / "r"
        scene = SCENE.with_overrides({"numerics.t_max": T_MAX})
        with pytest.raises(OutputWriteError, match="disk full") as exc:
            run(scene, out, progress=False)
        assert exc.value.disk_full and exc.value.log == out / "evolver.log"
        r = Run(out)
        m, s = r.manifest, r.summary
        assert m["status"] == "failed" and m["reason"].startswith("disk full:"), m
        assert s["status"] == "failed" and s["reason"] == m["reason"]
        assert "resume" in m["reason"] and m["end"] is not None
        assert _evolver_gone(m["evolver_pid"]), "Evolver was left running"
        assert not list(out.glob(RESERVE_FILE + "*"))
        # it stopped because of the disk, well before t_max, and kept what it had
        assert 0.02 < s["t_end"] < T_MAX
        assert (out / "evolver.log").stat().st_size > 10_000
        ts = r.timeseries
        assert len(ts) > 20 and ts["t"].is_monotonic_increasing
        # the last dump listed is complete (a dump cut short is set aside as .partial)
        t_last, last = r.dumps()[-1]
        assert 0.0 < t_last <= s["t_end"] + 1e-9
        assert last.read_bytes()[-512:] == r.dumps()[0][1].read_bytes()[-512:]
        g = parse_dump(last)
        assert len(g.vertices) > 50
        for p in (out / "dumps").glob("*.partial"):
            assert p.stat().st_size < last.stat().st_size
        # resuming while the disk is still full: a clear error, nothing lost
        with pytest.raises(RunDirectoryError, match="disk full"):
            resume(out, progress=False)
        assert Run(out).dumps()[-1][1] == last
        subprocess.run(["mount", "-o", f"remount,size={size // 1024 + 8192}k", str(disk)],
                       check=True)
        r2 = resume(out, progress=False)
        assert r2.summary["status"] == "t_max" and r2.summary["t_end"] == pytest.approx(T_MAX)
        t = r2.timeseries["t"].to_numpy()
        assert np.allclose(np.diff(t), 1e-3, atol=1e-6), "rows lost or doubled by the resume"
        assert abs(r2.summary["lens_area_drift"]) < 1e-4
        assert r2.manifest["resumes"][-1]["previous_status"] == "failed"
        # the resumed run matches the uninterrupted one where both exist (0 <= t <= T_REF)
        ref = reference.timeseries
        got = r2.timeseries.iloc[: len(ref)]
        assert np.allclose(got["height"], ref["height"], rtol=1e-12, atol=0)


@pytest.mark.evolver
@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root")
def test_no_room_to_start_is_a_clear_error(tmp_path, capsys):
    with _tmpfs(tmp_path / "disk", 64 * 1024) as disk:
        with pytest.raises(RunDirectoryError, match=r"disk full: cannot set up"):
            run(SCENE, disk / "r", progress=False)
        code = main(["run", "--out", str(disk / "r2"), "--set", "numerics.t_max=0.1"])
        err = capsys.readouterr().err
        assert code == 2 and "disk full" in err and "Traceback" not in err


@pytest.mark.evolver
def test_file_size_limit_stops_the_run_with_a_clear_status(tmp_path):
    # RLIMIT_FSIZE below the size the log reaches: the wrapper's write fails with EFBIG
    # (Python ignores SIGXFSZ); Evolver inherits the limit but its files stay below it
    out = tmp_path / "r"
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    limit = 100_000
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
    try:
        with pytest.raises(OutputWriteError, match="disk full: File too large") as exc:
            run(SCENE.with_overrides({"numerics.t_max": 5.0}), out, progress=False)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert exc.value.disk_full
    r = Run(out)
    assert r.status == "failed" and r.summary["reason"].startswith("disk full: File too large")
    assert (out / "evolver.log").stat().st_size == pytest.approx(limit, rel=0.01)
    assert _evolver_gone(r.manifest["evolver_pid"])


def test_sigxfsz_is_reported_as_a_full_disk():
    err = classify_failure(-25, "", None)
    assert isinstance(err, OutputWriteError) and err.disk_full and "RLIMIT_FSIZE" in str(err)
