"""A run directory and the single-run path: scene -> render -> launch -> parse -> summary.

A run directory holds everything needed to understand and repeat the run::

    scene.toml       the resolved scene
    lens.fe, run.cmd the rendered Evolver datafile and command script
    evolver.log      everything Evolver printed
    topology.json    the foam's regions, films, corners and observables, by name
    timeseries.csv   one row per report interval (written as the run goes)
    bubbles.csv      per bubble and report: t, bubble, area, pressure, centroid_x,
                     centroid_y, n_sides, perimeter
    films.csv        per report: t and the length of every film (columns: film names)
    dumps/           periodic and final Evolver dumps
    summary.json     the results (status, height, phi, drive_pressure, ...)
    manifest.json    provenance: scene hash, binary and banner, versions, command, times,
                     status

Every file the wrapper writes is written atomically, except the streamed ``timeseries.csv``
and ``evolver.log``, which are appended line by line so a killed run keeps its history.
"""

from __future__ import annotations

import contextlib
import csv
import datetime as _dt
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from .analysis import summarise
from .dump import Dump, DumpParseError, parse_dump
from .evolver import (
    NO_ROOM,
    EvolverError,
    EvolverRuntimeError,
    OutputWriteError,
    SimulationFailed,
    find_binary,
    launch,
    output_error,
    version_banner,
)
from .files import atomic_write_json, atomic_write_text, read_json
from .obstacle import drag_fields
from .ownership import (
    LOCK_FILE,
    Interrupted,
    RunDirectoryBusy,
    RunDirectoryError,
    RunLock,
    interrupting_signals,
    owned,
)
from .render import (
    DATAFILE,
    RESUME_SCRIPT,
    SCRIPT,
    TOPOLOGY_FILE,
    WARM_DATAFILE,
    rearranges,
    render,
    render_resume,
    render_warm_start,
    template_digest,
)
from .scene import Scene
from .t1 import write_t1_log
from .topology import Topology
from .version import __version__

SCENE_FILE = "scene.toml"
LOG_FILE = "evolver.log"
TIMESERIES_FILE = "timeseries.csv"
BUBBLES_FILE = "bubbles.csv"
FILMS_FILE = "films.csv"
BUBBLE_COLUMNS = ["t", "bubble", "area", "pressure", "centroid_x", "centroid_y", "n_sides",
                  "perimeter"]
SUMMARY_FILE = "summary.json"
MANIFEST_FILE = "manifest.json"
DUMP_DIR = "dumps"


__all__ = ["Run", "RunDirectoryBusy", "RunDirectoryError", "resume", "run"]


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
        """Run status; a 'running' run of which no process is left (its lock is free and
        its wrapper is gone) is 'interrupted'."""
        m = self.manifest
        status = m.get("status", "missing")
        if status == "running" and not (owned(self.path)
                                        or _alive(m.get("wrapper_pid"), m.get("host"))):
            return "interrupted"
        return status

    @property
    def timeseries(self) -> pd.DataFrame:
        return read_timeseries(self.path / TIMESERIES_FILE)

    @property
    def topology(self) -> Topology:
        """The foam's regions, films and corners by name (topology.json)."""
        return Topology.read(self.path / TOPOLOGY_FILE)

    def film(self, name: str, t: float | None = None) -> Any:
        """The (N, 2) points of the film called ``name`` (topology.json) in the dump at
        time ``t`` (nearest; default the last), e.g. ``run.film("spanning")``."""
        from .dump import film_polylines

        fid = self.topology.film(name).id
        return film_polylines(self.geometry(t), by="film", values=[fid])[fid]

    @property
    def bubbles(self) -> pd.DataFrame:
        """Per bubble and report: t, bubble, area, pressure, centroid, sides, perimeter."""
        return read_timeseries(self.path / BUBBLES_FILE)

    @property
    def films(self) -> pd.DataFrame:
        """Per report: t and every film's length (columns named as the films)."""
        return read_timeseries(self.path / FILMS_FILE)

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


class _Table:
    """A CSV file written row by row (appended to on a resume, keeping its header)."""

    def __init__(self, path: Path, append: bool, columns: list[str] | None = None):
        self.columns = columns
        if append and path.exists() and path.stat().st_size > 0:
            with open(path) as fh:
                self.columns = fh.readline().strip().split(",")
            self.header_written = True
        else:
            append = False
            self.header_written = False
        self.file = open(path, "a" if append else "w", newline="")  # noqa: SIM115
        self.writer = csv.writer(self.file)

    def header(self, columns: list[str]) -> None:
        if not self.header_written:
            self.columns = columns
            self.writer.writerow(columns)
            self.header_written = True

    def row(self, fields: list[str]) -> bool:
        if not self.columns or len(fields) != len(self.columns):
            return False
        if not self.header_written:
            self.header(self.columns)
        self.writer.writerow(fields)
        self.file.flush()
        return True

    def close(self) -> None:
        try:
            self.file.close()
        except OSError:  # its last flush failed too: already reported by the first one
            pass


class _Stream:
    """Consumes Evolver's output lines: time-series rows, bubble rows and film lengths to
    CSV, status, steady windows, detachment, progress."""

    def __init__(self, out: Path, topology: Topology | None, t_max: float,
                 progress: Callable[[float], None] | None, append: bool = False):
        self.ts = _Table(out / TIMESERIES_FILE, append)
        self.bubbles = _Table(out / BUBBLES_FILE, append, BUBBLE_COLUMNS)
        films = ["t", *(f.name for f in topology.films)] if topology else None
        self.films = _Table(out / FILMS_FILE, append, films)
        self.window_names = ([o.name for o in topology.observables if o.steady] if topology
                             else ["height", "phi", "drive_pressure"])
        self.status = "failed"
        self.reason = "no STATUS line from Evolver"
        self.steps = 0
        self.windows: list[dict[str, Any]] = []
        self.t = 0.0
        self.t_max = t_max
        self.progress = progress
        self.detach: dict[str, Any] | None = None

    @property
    def columns(self) -> list[str] | None:
        return self.ts.columns

    def __call__(self, line: str) -> None:
        try:
            self._consume(line)
        except OSError as exc:
            raise output_error(exc, TIMESERIES_FILE) from exc

    def _consume(self, line: str) -> None:
        if line.startswith("TS "):
            fields = line.split()[1:]
            if self.ts.row(fields):
                self.t = float(fields[0])
                if self.progress:
                    self.progress(self.t)
        elif line.startswith("BUBBLE "):
            self.bubbles.row(line.split()[1:])
        elif line.startswith("FILMS "):
            self.films.row(line.split()[1:])
        elif line.startswith("HEADER ") and self.ts.columns is None:
            self.ts.header(line.split()[1:])
        elif line.startswith("FILMHEADER "):
            self.films.header(["t", *line.split()[1:]])
        elif line.startswith("STATUS "):
            parts = line.split(maxsplit=2)
            self.status = parts[1]
            self.reason = parts[2] if len(parts) > 2 else ""
        elif line.startswith("WINDOW "):
            f = [float(x) for x in line.split()[1:]]
            names = self.window_names
            if len(f) == 1 + 2 * len(names):
                means = dict(zip(names, f[1:1 + len(names)], strict=True))
                changes = dict(zip(names, f[1 + len(names):], strict=True))
                self.windows.append({"t": f[0], **means, "changes": changes})
        elif line.startswith("STEPS "):
            self.steps = int(line.split()[1])
        elif line.startswith("DETACH "):
            f = line.split()[1:]
            self.detach = {"t": float(f[0]), "test": f[1], "gap": float(f[2]),
                           "leading_film_length": float(f[3])}

    def close(self) -> None:
        for table in (self.ts, self.bubbles, self.films):
            table.close()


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
    """Empty ``out`` for a new run (the caller holds its lock, whose file stays)."""
    entries = [p for p in out.iterdir() if p.name != LOCK_FILE] if out.exists() else []
    if entries:
        if not overwrite:
            raise RunDirectoryError(
                f"{out} already holds files; choose another --out or pass --force to replace it")
        for p in entries:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
    (out / DUMP_DIR).mkdir(parents=True, exist_ok=True)


def run(scene: Scene, out: str | Path, *, overwrite: bool = False, progress: bool | None = None,
        command: list[str] | None = None, warm_start: str | Path | None = None) -> Run:
    """Run one scene in directory ``out`` and return its :class:`Run`.

    ``warm_start``: a finished run directory (steady or t_max) of the same scene up to the
    driving velocity, time step and stop rule (:data:`WARM_START_FREE`); the run starts from
    its final state instead of the static lens, with the clock at 0. The steady state it
    reaches is the same (tested); the transient is shorter when the velocities are close.

    Raises :class:`~evolver_wrap.evolver.EvolverError` subclasses when Evolver fails; the
    directory then keeps its log, time series and dumps, with status ``failed`` in both
    manifest.json and summary.json (a full disk: :class:`~evolver_wrap.evolver.
    OutputWriteError`, reason "disk full: ..."). ``progress=None`` shows a bar only on a
    terminal.
    """
    scene.validate()
    out = Path(out)
    binary = find_binary(scene.numerics.precision)  # fail before touching anything
    banner = version_banner(binary)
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
    if os.environ.get("SLURM_JOB_ID"):  # run inside a SLURM job (sweep --slurm): which one
        manifest["slurm_job_id"] = os.environ["SLURM_JOB_ID"]
    source = _warm_start_source(scene, Path(warm_start)) if warm_start is not None else None
    if out.exists() and any(p.name != LOCK_FILE for p in out.iterdir()) and not overwrite:
        prepare_directory(out, overwrite)  # refuses, before taking anything
    with RunLock(out) as lock:  # one owner: refused while any process of an old run lives
        prepare_directory(out, overwrite)
        with _setting_up(out, manifest):
            reserve_space(out)
            atomic_write_text(out / SCENE_FILE, scene.to_toml())
            datafile = DATAFILE
            if source is None:
                render(scene).write(out)
            else:
                datafile = _write_warm_start(out, scene, source, manifest)
            atomic_write_json(out / MANIFEST_FILE, manifest)
        return _execute(out, scene, manifest, binary, datafile, SCRIPT, progress, lock=lock)


#: Scene keys a warm start may change; everything else must equal the source run's.
WARM_START_FREE = ("drive.velocity", "numerics.dt", "numerics.t_max", "numerics.steady_tol",
                   "numerics.steady_window", "numerics.report_interval",
                   "numerics.dump_interval", "numerics.timeout_s")


def _flat(scene: Scene) -> dict[str, Any]:
    return {f"{sec}.{k}": v for sec, vals in scene.to_dict().items() for k, v in vals.items()}


def _warm_start_source(scene: Scene, path: Path) -> Run:
    src = Run(path)
    if not (src.path / MANIFEST_FILE).exists():
        raise RunDirectoryError(f"warm start: {path} is not a run directory")
    if not scene.dynamic or src.status not in ("steady", "t_max"):
        raise RunDirectoryError(f"warm start: {path} is {src.status}; a driven scene can start "
                                "only from a steady or t_max run")
    # the source's dump carries its procedures: they must be this package's
    if src.manifest.get("template_digest") != template_digest():
        raise RunDirectoryError(f"warm start: {path} was run with other templates "
                                f"(digest {src.manifest.get('template_digest')}, now "
                                f"{template_digest()}); run it again first")
    a, b = _flat(src.scene), _flat(scene)
    differ = sorted(k for k in set(a) | set(b)
                    if a.get(k) != b.get(k) and k not in WARM_START_FREE)
    if differ:
        raise RunDirectoryError(f"warm start: {path} differs from this scene in {differ}; only "
                                f"{list(WARM_START_FREE)} may differ")
    if not any(p.name.startswith("final") for _, p in src.dumps()):
        raise RunDirectoryError(f"warm start: {path} has no final dump")
    return src


def _write_warm_start(out: Path, scene: Scene, src: Run, manifest: dict[str, Any]) -> str:
    t_src, dump = [(t, p) for t, p in src.dumps() if p.name.startswith("final")][-1]
    shutil.copyfile(dump, out / WARM_DATAFILE)
    if (src.path / TOPOLOGY_FILE).exists():
        shutil.copyfile(src.path / TOPOLOGY_FILE, out / TOPOLOGY_FILE)
    columns = list(read_timeseries(src.path / TIMESERIES_FILE).columns)
    v_src = src.scene.drive.velocity if src.scene.drive else 0.0
    atomic_write_text(out / SCRIPT, render_warm_start(scene, src.path, t_src, v_src, columns))
    manifest["warm_start"] = {"source": str(src.path), "dump": str(dump), "t": t_src,
                              "velocity": v_src}
    manifest["evolver_command"][-1] = WARM_DATAFILE
    return WARM_DATAFILE


# ------------------------------------------------------------------ a full disk
#: Bytes set aside in the run directory while Evolver runs, given back before the final
#: summary.json and manifest.json are written, so that a full disk can still be recorded.
RESERVE_FILE = ".space_reserve"
RESERVE_BYTES = 256 * 1024
PARTIAL_SUFFIX = ".partial"


def reserve_space(out: Path) -> None:
    """Set RESERVE_BYTES aside (in pieces of 64 kB, below any sane file-size limit)."""
    chunk = 64 * 1024
    for i in range(-(-RESERVE_BYTES // chunk)):
        with open(out / f"{RESERVE_FILE}.{i}", "wb") as fh:
            fh.write(b"\0" * chunk)
            fh.flush()
            os.fsync(fh.fileno())


def release_space(out: Path) -> None:
    for p in out.glob(f"{RESERVE_FILE}.*"):
        p.unlink(missing_ok=True)


@contextlib.contextmanager
def _setting_up(out: Path, manifest: dict[str, Any]) -> Iterator[None]:
    """Turn an OSError while the run directory is set up into a RunDirectoryError (and
    record it in the manifest if there is room)."""
    try:
        yield
    except OSError as exc:
        release_space(out)
        where = f" ({Path(exc.filename).name})" if exc.filename else ""
        reason = f"cannot set up {out}: {exc.strerror or exc}{where}"
        if exc.errno in NO_ROOM:
            reason = f"disk full: {reason}"
        manifest.update({"end": _now(), "status": "failed", "reason": reason})
        with contextlib.suppress(OSError):
            atomic_write_json(out / MANIFEST_FILE, manifest)
        raise RunDirectoryError(reason) from exc


def set_aside_partial_dumps(out: Path) -> list[Path]:
    """Rename dumps that were cut short (a full disk, a kill during a dump) to
    ``*.dmp.partial``, so the last dump listed is a complete one. Every complete dump of a
    run ends with the same text (the script's procedures) as its initial dump."""
    dumps = sorted((out / DUMP_DIR).glob("*.dmp"))
    initial = [p for p in dumps if p.name.startswith("initial_")]
    tail = _tail(initial[0]) if initial and _complete_dump(initial[0], None) else None
    bad = []
    for p in dumps:
        if (p in initial and tail is not None) or _complete_dump(p, tail):
            continue
        p.rename(p.with_name(p.name + PARTIAL_SUFFIX))
        bad.append(p)
    return bad


def _tail(path: Path, n: int = 512) -> bytes:
    with open(path, "rb") as fh:
        fh.seek(0, os.SEEK_END)
        fh.seek(max(0, fh.tell() - n))
        return fh.read()


def _complete_dump(path: Path, tail: bytes | None) -> bool:
    if tail is not None:
        return _tail(path) == tail
    try:
        parse_dump(path)
    except (DumpParseError, OSError):
        return False
    return True


def _execute(out: Path, scene: Scene, manifest: dict[str, Any], binary: Path, datafile: str,
             script: str, progress: bool | None, *, lock: RunLock | None = None,
             append: bool = False,
             wall_before: float = 0.0, cpu_before: float = 0.0) -> Run:
    """Launch Evolver on rendered files in ``out``, stream, summarise, record the status.
    SIGTERM and SIGHUP end the run as SIGINT does: Evolver is ended, the run is recorded
    ``interrupted`` and stays resumable. Evolver inherits ``lock`` (one owner)."""
    t_total = scene.numerics.t_max if scene.dynamic else 0.0
    show = sys.stderr.isatty() if progress is None else progress
    update, close_bar = (_tqdm_progress(t_total, out.name) if show and scene.dynamic
                         else (None, lambda: None))
    wall = cpu = float("nan")
    error: BaseException | None = None
    stream: _Stream | None = None
    status, reason = "failed", "no STATUS line from Evolver"
    try:
        with interrupting_signals():
            stream = _Stream(out, _topology_of(out), t_total, update, append=append)
            result = launch(binary, datafile, script, out, out / LOG_FILE,
                            scene.numerics.timeout_s, on_line=stream,
                            on_start=lambda pid: _record_pid(out, manifest, pid, lock),
                            append=append,
                            keep_fds=(lock.fd,) if lock and lock.fd is not None else ())
        wall, cpu = result.wall_s + wall_before, result.cpu_s + cpu_before
        status, reason = stream.status, stream.reason
    except KeyboardInterrupt as exc:
        error = exc
        status = "interrupted"
        reason = str(exc) if isinstance(exc, Interrupted) else "KeyboardInterrupt"
    except OSError as exc:  # timeseries.csv could not even be opened
        error = output_error(exc, TIMESERIES_FILE, out / LOG_FILE)
        reason = str(error)
    except EvolverError as exc:
        error = _disk_full_if_no_room(exc, out)
        reason = str(error)
    finally:
        if stream is not None:
            stream.close()
        close_bar()
    release_space(out)
    if status in ("failed", "interrupted"):
        set_aside_partial_dumps(out)
    summary = summarise(read_timeseries(out / TIMESERIES_FILE), scene, status, reason,
                        steps=stream.steps if stream else 0, wall_s=wall, cpu_s=cpu,
                        windows=stream.windows if stream else None,
                        bubbles=read_timeseries(out / BUBBLES_FILE))
    summary.update(_detach_fields(status, summary, stream))
    if rearranges(scene):  # the T1 log (t1.csv) of a foam that can rearrange
        summary.update(write_t1_log(out, out / LOG_FILE, _topology_of(out)))
    if scene.obstacle is not None:  # obstacle_drag (evolver_wrap/obstacle.py)
        summary.update(drag_fields(read_timeseries(out / TIMESERIES_FILE), scene))
    manifest.update({"end": _now(), "status": status, "reason": reason})
    _record_end(out, summary, manifest, error)
    if error is not None:
        raise error
    if status == "failed":
        raise SimulationFailed(f"the simulation stopped itself at t = {stream.t:g}: "
                               f"{reason}", out / LOG_FILE)
    return Run(out)


def _topology_of(out: Path) -> Topology | None:
    p = out / TOPOLOGY_FILE
    return Topology.read(p) if p.exists() else None


def _disk_full_if_no_room(exc: EvolverError, out: Path) -> EvolverError:
    """Evolver's own failure on a full disk (it could not write a dump) says so."""
    if not isinstance(exc, EvolverRuntimeError) or not _no_room(out):
        return exc
    err = OutputWriteError(f"disk full: no space left in {out} and Evolver stopped ({exc}); "
                           "free space, then `evolver-wrap resume RUN_DIR` continues from the "
                           "last complete dump", exc.log, disk_full=True)
    err.__cause__ = exc
    return err


def _no_room(out: Path) -> bool:
    """Less free space than a dump needs (the reserve is still held)."""
    try:
        st = os.statvfs(out)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < 64 * 1024


def _detach_fields(status: str, summary: dict[str, Any],
                   stream: _Stream | None) -> dict[str, Any]:
    """``t_detached`` (and how) for a detached run: the time the detachment test fired
    (also for a lens that went on past it, ``numerics.on_detach = "continue"``)."""
    d = stream.detach if stream else None
    if status != "detached" and d is None:
        return {}
    if d is None:  # a script without DETACH lines: the run stops at the test's report
        return {"t_detached": summary.get("t_end"), "detach_test": "leading_film_vanished"}
    return {"t_detached": d["t"], "detach_test": d["test"], "detach_gap": d["gap"],
            "leading_film_length": d["leading_film_length"]}


def _record_end(out: Path, summary: dict[str, Any], manifest: dict[str, Any],
                error: BaseException | None) -> None:
    """Write summary.json and manifest.json (the reserve has been given back)."""
    try:
        atomic_write_json(out / SUMMARY_FILE, summary)
        atomic_write_json(out / MANIFEST_FILE, manifest)
    except OSError as exc:
        raise RunDirectoryError(
            f"{out}: the run ended ({manifest['status']}: {manifest['reason']}) but its end "
            f"could not be recorded ({exc.strerror or exc}); manifest.json still says "
            "'running' and reads 'interrupted'") from (error or exc)


def resume(run_dir: str | Path, *, t_max: float | None = None, progress: bool | None = None,
           command: list[str] | None = None) -> Run:
    """Continue a dynamic run from its last periodic dump (after a kill, a timeout, an
    interruption, a full disk, or with a larger ``t_max``). The dump carries the whole state
    of the Evolver script, so the result is that of an uninterrupted run. Time-series rows
    after the dump are dropped and written again."""
    r = Run(Path(run_dir))
    if not (r.path / MANIFEST_FILE).exists():
        raise RunDirectoryError(f"{r.path} is not a run directory (no manifest.json)")
    scene = r.scene
    if not scene.dynamic:
        raise RunDirectoryError(f"{r.path} is a static run: nothing to resume")
    with RunLock(r.path) as lock:  # refused while any process of the old run lives
        # we hold the lock, so no process of the old run is left: 'running' was interrupted
        status = r.manifest.get("status", "missing")
        status = "interrupted" if status == "running" else status
        if status in ("steady", "detached") and t_max is None:
            raise RunDirectoryError(f"{r.path} finished ({status}); nothing to resume")
        manifest = r.manifest
        with _setting_up(r.path, manifest):
            reserve_space(r.path)
            set_aside_partial_dumps(r.path)
            scene, dump, t_dump, prev = _prepare_resume(r, scene, t_max, status, manifest,
                                                        command)
        binary = find_binary(scene.numerics.precision)
        return _execute(r.path, scene, manifest, binary, str(dump.relative_to(r.path)),
                        RESUME_SCRIPT, progress, lock=lock, append=True,
                        wall_before=prev.get("wall_s") or 0.0,
                        cpu_before=prev.get("cpu_s") or 0.0)


def _prepare_resume(r: Run, scene: Scene, t_max: float | None, status: str,
                    manifest: dict[str, Any], command: list[str] | None
                    ) -> tuple[Scene, Path, float, dict[str, Any]]:
    """Rewrite the run directory for a resume: scene (new t_max), time series cut at the
    dump, resume.cmd, manifest. Returns the scene, the dump, its time, the old summary."""
    dumps = [(t, p) for t, p in r.dumps() if not p.name.startswith("final")]
    if not dumps:
        release_space(r.path)
        raise RunDirectoryError(f"{r.path}: no dump to resume from (the run died before its "
                                "first one); run it again instead")
    if t_max is not None:
        scene = scene.with_overrides({"numerics.t_max": t_max})
        atomic_write_text(r.path / SCENE_FILE, scene.to_toml())
    t_dump, dump = dumps[-1]
    ts_path = r.path / TIMESERIES_FILE
    ts = read_timeseries(ts_path)
    if not ts.empty:
        atomic_write_text(ts_path, ts[ts["t"] <= t_dump + 1e-12].to_csv(index=False))
    for name in (BUBBLES_FILE, FILMS_FILE):  # the per-bubble and film tables likewise
        table = read_timeseries(r.path / name)
        if not table.empty:
            atomic_write_text(r.path / name,
                              table[table["t"] <= t_dump + 1e-12].to_csv(index=False))
    for p in (r.path / DUMP_DIR).glob("final_*.dmp"):
        p.unlink()
    atomic_write_text(r.path / RESUME_SCRIPT, render_resume(scene, dump.relative_to(r.path),
                                                            t_dump, list(ts.columns)))
    prev = r.summary
    manifest.setdefault("resumes", []).append(
        {"from_dump": str(dump.relative_to(r.path)), "t": t_dump, "previous_status": status,
         "start": _now(), "command_line": command if command is not None else sys.argv})
    manifest.update({"status": "running", "wrapper_pid": os.getpid(),
                     "host": os.uname().nodename, "end": None, "scene_hash": scene.hash()})
    atomic_write_json(r.path / MANIFEST_FILE, manifest)
    return scene, dump, t_dump, prev


def _record_pid(out: Path, manifest: dict[str, Any], pid: int, lock: RunLock | None) -> None:
    if lock is not None:
        lock.note_child(pid)
    manifest["evolver_pid"] = pid
    atomic_write_json(out / MANIFEST_FILE, manifest)
