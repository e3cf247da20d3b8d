"""A new run: scene -> render -> launch -> parse -> summary, in a run directory.

The run directory's layout and :class:`Run` are rundir.py's; the launch and what follows it
execute.py's (the same for a resumed run, resume.py); warm starts warm.py's; the disk
reserve disk.py's. This module sets a new run up and records its provenance.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .disk import RESERVE_BYTES, RESERVE_FILE, reserve_space, setting_up
from .execute import execute
from .files import atomic_write_json, atomic_write_text
from .launcher import current_launcher
from .ownership import LOCK_FILE, RunDirectoryBusy, RunDirectoryError, RunLock
from .provenance import provenance
from .render import render, template_digest
from .resume import resume
from .rundir import (
    BUBBLE_COLUMNS,
    BUBBLES_FILE,
    DATAFILE,
    DUMP_DIR,
    FILMS_FILE,
    LOG_FILE,
    MANIFEST_FILE,
    SCENE_FILE,
    SCRIPT,
    SUMMARY_FILE,
    TIMESERIES_FILE,
    Run,
    prepare_directory,
    read_timeseries,
)
from .scene import Scene
from .warm import WARM_START_FREE, warm_start_source, write_warm_start

__all__ = ["BUBBLE_COLUMNS", "BUBBLES_FILE", "DUMP_DIR", "FILMS_FILE", "LOG_FILE",
           "MANIFEST_FILE", "RESERVE_BYTES", "RESERVE_FILE", "SCENE_FILE", "SUMMARY_FILE",
           "TIMESERIES_FILE", "WARM_START_FREE", "Run", "RunDirectoryBusy", "RunDirectoryError",
           "execute", "prepare_directory", "read_timeseries", "resume", "run"]

#: the launch of a prepared run directory (execute.py), under its older name
_execute = execute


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
    launcher = current_launcher()
    binary = launcher.find_binary(scene.numerics.precision)  # fail before touching anything
    banner = launcher.version_banner(binary)
    manifest: dict[str, Any] = {"scene_hash": scene.hash(),
                                "template_digest": template_digest(),
                                **provenance(binary, banner, command, SCRIPT, DATAFILE)}
    source = warm_start_source(scene, Path(warm_start)) if warm_start is not None else None
    if out.exists() and any(p.name != LOCK_FILE for p in out.iterdir()) and not overwrite:
        prepare_directory(out, overwrite)  # refuses, before taking anything
    with RunLock(out) as lock:  # one owner: refused while any process of an old run lives
        prepare_directory(out, overwrite)
        with setting_up(out, manifest):
            reserve_space(out)
            atomic_write_text(out / SCENE_FILE, scene.to_toml())
            datafile = DATAFILE
            if source is None:
                render(scene).write(out)
            else:
                datafile = write_warm_start(out, scene, source, manifest)
            atomic_write_json(out / MANIFEST_FILE, manifest)
        return execute(out, scene, manifest, binary, datafile, SCRIPT, progress, lock=lock)
