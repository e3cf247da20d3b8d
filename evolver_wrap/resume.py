"""Resume: continue a dynamic run from its last periodic dump (after a kill, a timeout, an
interruption, a full disk, or with a larger t_max)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from .disk import release_space, reserve_space, set_aside_partial_dumps, setting_up
from .execute import execute
from .files import atomic_write_json, atomic_write_text
from .launcher import current_launcher
from .ownership import RunDirectoryError, RunLock
from .render import render_resume
from .rundir import (
    BUBBLES_FILE,
    DUMP_DIR,
    FILM_COLUMNS,
    FILMS_FILE,
    MANIFEST_FILE,
    RESUME_SCRIPT,
    SCENE_FILE,
    TIMESERIES_FILE,
    Run,
    read_films,
    read_timeseries,
)
from .scene import Scene
from .timestamps import now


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
        with setting_up(r.path, manifest):
            reserve_space(r.path)
            set_aside_partial_dumps(r.path)
            scene, dump, t_dump, prev = _prepare_resume(r, scene, t_max, status, manifest,
                                                        command)
        binary = current_launcher().find_binary(scene.numerics.precision)
        return execute(r.path, scene, manifest, binary, str(dump.relative_to(r.path)),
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
    bubbles = read_timeseries(r.path / BUBBLES_FILE)  # the per-bubble table likewise
    if not bubbles.empty:
        atomic_write_text(r.path / BUBBLES_FILE,
                          bubbles[bubbles["t"] <= t_dump + 1e-12].to_csv(index=False))
    films = read_films(r.path / FILMS_FILE)  # and the films' (in long form, whatever it was)
    if (r.path / FILMS_FILE).exists():
        atomic_write_text(r.path / FILMS_FILE, films[films["t"] <= t_dump + 1e-12]
                          .to_csv(index=False, columns=FILM_COLUMNS))
    for p in (r.path / DUMP_DIR).glob("final_*.dmp"):
        p.unlink()
    atomic_write_text(r.path / RESUME_SCRIPT, render_resume(scene, dump.relative_to(r.path),
                                                            t_dump, list(ts.columns)))
    prev = r.summary
    manifest.setdefault("resumes", []).append(
        {"from_dump": str(dump.relative_to(r.path)), "t": t_dump, "previous_status": status,
         "start": now(), "command_line": command if command is not None else sys.argv})
    manifest.update({"status": "running", "wrapper_pid": os.getpid(),
                     "host": os.uname().nodename, "end": None, "scene_hash": scene.hash()})
    atomic_write_json(r.path / MANIFEST_FILE, manifest)
    return scene, dump, t_dump, prev


