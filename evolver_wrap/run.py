"""A run directory and the single-run path: scene -> render -> launch -> parse -> summary.

A run directory holds everything needed to understand and repeat the run::

    scene.toml       the resolved scene
    lens.fe, run.cmd the rendered Evolver datafile and command script
    evolver.log      everything Evolver printed
    timeseries.csv   one row per report interval (written as the run goes)
    dumps/           periodic and final Evolver dumps
    summary.json     the results (status, height, phi, drive_pressure, ...)
    manifest.json    provenance: scene hash, binary and banner, versions, command, times,
                     status

Every file the wrapper writes is written atomically, except the streamed ``timeseries.csv``
and ``evolver.log``, which are appended line by line so a killed run keeps its history.
"""

from __future__ import annotations

import csv
import datetime as _dt
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from . import __version__
from .analysis import summarise
from .dump import Dump, parse_dump
from .evolver import EvolverError, SimulationFailed, find_binary, launch, version_banner
from .files import atomic_write_json, atomic_write_text, read_json
from .render import DATAFILE, RESUME_SCRIPT, SCRIPT, render, render_resume, template_digest
from .scene import Scene

SCENE_FILE = "scene.toml"
LOG_FILE = "evolver.log"
TIMESERIES_FILE = "timeseries.csv"
SUMMARY_FILE = "summary.json"
MANIFEST_FILE = "manifest.json"
DUMP_DIR = "dumps"


class RunDirectoryError(RuntimeError):
    """The run directory cannot be used (exists with another run in it, ...)."""


@dataclass
class Run:
    """Typed handle to a run directory."""

    path: Path

    def __post_init__(self) -> None:
        self.path = Path(self.path)

    @property
    def manifest(self) -> dict[str, Any]:
        p = self.path / MANIFEST_FILE
        return read_json(p) if p.exists() else {}

    @property
    def summary(self) -> dict[str, Any]:
        p = self.path / SUMMARY_FILE
        return read_json(p) if p.exists() else {}

    @property
    def scene(self) -> Scene:
        return Scene.from_toml(self.path / SCENE_FILE)

    @property
    def status(self) -> str:
        """Run status; a 'running' run whose wrapper process is gone is 'interrupted'."""
        m = self.manifest
        status = m.get("status", "missing")
        if status == "running" and not _alive(m.get("wrapper_pid"), m.get("host")):
            return "interrupted"
        return status

    @property
    def timeseries(self) -> pd.DataFrame:
        return read_timeseries(self.path / TIMESERIES_FILE)

    def dumps(self) -> list[tuple[float, Path]]:
        """(time, path) of every dump, in time order."""
        out = []
        for p in sorted((self.path / DUMP_DIR).glob("*.dmp")):
            try:
                t = float(p.stem.rsplit("_t", 1)[1])
            except (IndexError, ValueError):
                continue
            out.append((t, p))
        return sorted(out, key=lambda tp: (tp[0], "final" in tp[1].name))

    def geometry(self, t: float | None = None) -> Dump:
        """The parsed dump at time ``t`` (nearest), or the final/last one."""
        dumps = self.dumps()
        if not dumps:
            raise FileNotFoundError(f"{self.path}: no dumps in {DUMP_DIR}/")
        if t is None:
            return parse_dump(dumps[-1][1])
        return parse_dump(min(dumps, key=lambda tp: abs(tp[0] - t))[1])

    def __repr__(self) -> str:
        return f"Run({str(self.path)!r}, status={self.status!r})"


def read_timeseries(path: Path) -> pd.DataFrame:
    if not path.exists() or path.stat().st_size == 0:
        return pd.DataFrame()
    df = pd.read_csv(path)
    return df.dropna(how="any").reset_index(drop=True)


def _alive(pid: Any, host: Any) -> bool:
    if not isinstance(pid, int) or host != os.uname().nodename:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _git_commit() -> str | None:
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


class _Stream:
    """Consumes Evolver's output lines: time-series rows to CSV, status, dumps, progress."""

    def __init__(self, path: Path, t_max: float, progress: Callable[[float], None] | None,
                 append: bool = False):
        self.columns: list[str] | None = None
        if append and path.exists() and path.stat().st_size > 0:
            with open(path) as fh:
                self.columns = fh.readline().strip().split(",")
        self.csv_file = open(path, "a" if append else "w", newline="")  # noqa: SIM115
        self.writer = csv.writer(self.csv_file)
        self.status = "failed"
        self.reason = "no STATUS line from Evolver"
        self.steps = 0
        self.windows: list[dict[str, float]] = []
        self.t = 0.0
        self.t_max = t_max
        self.progress = progress

    def __call__(self, line: str) -> None:
        if line.startswith("TS ") and self.columns:
            fields = line.split()[1:]
            if len(fields) == len(self.columns):
                self.writer.writerow(fields)
                self.csv_file.flush()
                self.t = float(fields[0])
                if self.progress:
                    self.progress(self.t)
        elif line.startswith("HEADER ") and self.columns is None:
            self.columns = line.split()[1:]
            self.writer.writerow(self.columns)
        elif line.startswith("STATUS "):
            parts = line.split(maxsplit=2)
            self.status = parts[1]
            self.reason = parts[2] if len(parts) > 2 else ""
        elif line.startswith("WINDOW "):
            f = line.split()[1:]
            self.windows.append({"t": float(f[0]), "height": float(f[1]), "phi": float(f[2]),
                                 "drive_pressure": float(f[3]), "dh": float(f[4]),
                                 "dphi": float(f[5]), "dp": float(f[6])})
        elif line.startswith("STEPS "):
            self.steps = int(line.split()[1])

    def close(self) -> None:
        self.csv_file.close()


def _tqdm_progress(t_max: float, label: str) -> tuple[Callable[[float], None], Callable[[], None]]:
    from tqdm import tqdm

    bar = tqdm(total=t_max, unit="t", desc=label, leave=True, dynamic_ncols=True,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.3f}/{total:g} "
                          "[{elapsed}<{remaining}]")

    def update(t: float) -> None:
        bar.n = min(t, t_max)
        bar.refresh() if bar.n - bar.last_print_n > 0.005 * t_max else None

    return update, bar.close


def prepare_directory(out: Path, overwrite: bool) -> None:
    if out.exists() and any(out.iterdir()):
        if not overwrite:
            raise RunDirectoryError(
                f"{out} already holds files; choose another --out or pass --force to replace it")
        if Run(out).status == "running":
            raise RunDirectoryError(f"{out} belongs to a run that is still going")
        shutil.rmtree(out)
    (out / DUMP_DIR).mkdir(parents=True, exist_ok=True)


def run(scene: Scene, out: str | Path, *, overwrite: bool = False, progress: bool | None = None,
        command: list[str] | None = None) -> Run:
    """Run one scene in directory ``out`` and return its :class:`Run`.

    Raises :class:`~evolver_wrap.evolver.EvolverError` subclasses when Evolver fails; the
    directory then keeps its log, time series and dumps, with status ``failed`` in both
    manifest.json and summary.json. ``progress=None`` shows a bar only on a terminal.
    """
    scene.validate()
    out = Path(out)
    binary = find_binary(scene.numerics.precision)  # fail before touching anything
    banner = version_banner(binary)
    prepare_directory(out, overwrite)
    atomic_write_text(out / SCENE_FILE, scene.to_toml())
    render(scene).write(out)
    manifest: dict[str, Any] = {
        "scene_hash": scene.hash(),
        "template_digest": template_digest(),
        "evolver_binary": str(binary),
        "evolver_banner": banner,
        "package_version": __version__,
        "git_commit": _git_commit(),
        "python": sys.version.split()[0],
        "command_line": command if command is not None else sys.argv,
        "evolver_command": [binary.name, "-x", "-f", SCRIPT, DATAFILE],
        "host": os.uname().nodename,
        "wrapper_pid": os.getpid(),
        "start": _now(),
        "end": None,
        "status": "running",
    }
    atomic_write_json(out / MANIFEST_FILE, manifest)

    return _execute(out, scene, manifest, binary, DATAFILE, SCRIPT, progress)


def _execute(out: Path, scene: Scene, manifest: dict[str, Any], binary: Path, datafile: str,
             script: str, progress: bool | None, *, append: bool = False,
             wall_before: float = 0.0, cpu_before: float = 0.0) -> Run:
    """Launch Evolver on rendered files in ``out``, stream, summarise, record the status."""
    t_total = scene.numerics.t_max if scene.dynamic else 0.0
    show = sys.stderr.isatty() if progress is None else progress
    update, close_bar = (_tqdm_progress(t_total, out.name) if show and scene.dynamic
                         else (None, lambda: None))
    stream = _Stream(out / TIMESERIES_FILE, t_total, update, append=append)
    wall = cpu = float("nan")
    error: BaseException | None = None
    try:
        result = launch(binary, datafile, script, out, out / LOG_FILE,
                        scene.numerics.timeout_s, on_line=stream,
                        on_start=lambda pid: _record_pid(out, manifest, pid), append=append)
        wall, cpu = result.wall_s + wall_before, result.cpu_s + cpu_before
    except KeyboardInterrupt as exc:
        error = exc
        stream.status, stream.reason = "interrupted", "KeyboardInterrupt"
    except EvolverError as exc:
        error = exc
        stream.status, stream.reason = "failed", str(exc)
    finally:
        stream.close()
        close_bar()
    ts = read_timeseries(out / TIMESERIES_FILE)
    summary = summarise(ts, scene, stream.status, stream.reason, steps=stream.steps,
                        wall_s=wall, cpu_s=cpu, windows=stream.windows)
    atomic_write_json(out / SUMMARY_FILE, summary)
    manifest.update({"end": _now(), "status": stream.status, "reason": stream.reason})
    atomic_write_json(out / MANIFEST_FILE, manifest)
    if error is not None:
        raise error
    if stream.status == "failed":
        raise SimulationFailed(f"the simulation stopped itself at t = {stream.t:g}: "
                               f"{stream.reason}", out / LOG_FILE)
    return Run(out)


def resume(run_dir: str | Path, *, t_max: float | None = None, progress: bool | None = None,
           command: list[str] | None = None) -> Run:
    """Continue a dynamic run from its last periodic dump (after a kill, a timeout, an
    interruption, or with a larger ``t_max``). The dump carries the whole state of the
    Evolver script, so the result is that of an uninterrupted run. Time-series rows after
    the dump are dropped and written again."""
    r = Run(Path(run_dir))
    if not (r.path / MANIFEST_FILE).exists():
        raise RunDirectoryError(f"{r.path} is not a run directory (no manifest.json)")
    scene = r.scene
    if not scene.dynamic:
        raise RunDirectoryError(f"{r.path} is a static run: nothing to resume")
    status = r.status
    if status == "running":
        raise RunDirectoryError(f"{r.path} belongs to a run that is still going")
    if status in ("steady", "detached") and t_max is None:
        raise RunDirectoryError(f"{r.path} finished ({status}); nothing to resume")
    if t_max is not None:
        scene = scene.with_overrides({"numerics.t_max": t_max})
        atomic_write_text(r.path / SCENE_FILE, scene.to_toml())
    dumps = [(t, p) for t, p in r.dumps() if not p.name.startswith("final")]
    if not dumps:
        raise RunDirectoryError(f"{r.path}: no dump to resume from (the run died before its "
                                "first one); run it again instead")
    t_dump, dump = dumps[-1]
    binary = find_binary(scene.numerics.precision)
    ts_path = r.path / TIMESERIES_FILE
    ts = read_timeseries(ts_path)
    if not ts.empty:
        atomic_write_text(ts_path, ts[ts["t"] <= t_dump + 1e-12].to_csv(index=False))
    for p in (r.path / DUMP_DIR).glob("final_*.dmp"):
        p.unlink()
    (r.path / RESUME_SCRIPT).write_text(render_resume(scene, dump.relative_to(r.path),
                                                      t_dump, list(ts.columns)))
    manifest = r.manifest
    prev = r.summary
    manifest.setdefault("resumes", []).append(
        {"from_dump": str(dump.relative_to(r.path)), "t": t_dump, "previous_status": status,
         "start": _now(), "command_line": command if command is not None else sys.argv})
    manifest.update({"status": "running", "wrapper_pid": os.getpid(),
                     "host": os.uname().nodename, "end": None, "scene_hash": scene.hash()})
    atomic_write_json(r.path / MANIFEST_FILE, manifest)
    return _execute(r.path, scene, manifest, binary, str(dump.relative_to(r.path)),
                    RESUME_SCRIPT, progress, append=True,
                    wall_before=prev.get("wall_s") or 0.0, cpu_before=prev.get("cpu_s") or 0.0)


def _record_pid(out: Path, manifest: dict[str, Any], pid: int) -> None:
    manifest["evolver_pid"] = pid
    atomic_write_json(out / MANIFEST_FILE, manifest)
