"""Replays of recorded runs through the launch interface (launcher.py).

A *recording* is what a real Evolver run left: its ``evolver.log`` and (some of) its
``dumps/``, with ``recording.json`` naming the scene it was made from. :class:`Replay`
plays it back as the launcher would play Evolver: every line of the log to the run's
stream and log file, each dump copied into the run directory when its ``DUMP`` line
passes; a resume (the datafile one of the run's dumps) plays what followed that dump. It can
stop part-way, as a crash or an interruption would, so that the resume and failure paths are
tested in seconds without the binary.

A folder of recordings holds one sub-folder per scene hash; a replay picks the one of the
run directory's ``scene.toml`` (a folder that is itself a recording serves every scene).
Recordings are made from real runs with :func:`record` (tests/fixtures/replays/record.py).
"""

from __future__ import annotations

import gzip
import json
import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import protocol
from .evolver import EvolverNotFound, EvolverRuntimeError, LaunchResult, command_line
from .rundir import DUMP_DIR, LOG_FILE, SCENE_FILE, WARM_DATAFILE
from .scene import Scene

RECORDING_FILE = "recording.json"


class Replay:
    """A launcher that plays recorded runs back.

    ``stop_at``: end the replay at the first report past this time, as ``how`` says:
    ``"crash"`` (Evolver dies: an :class:`EvolverRuntimeError`) or ``"interrupt"`` (a
    KeyboardInterrupt, as SIGINT gives).
    """

    def __init__(self, recordings: Path, *, stop_at: float | None = None,
                 how: str = "crash"):
        self.recordings = Path(recordings)
        self.stop_at = stop_at
        self.how = how
        self.launches: list[dict[str, Any]] = []  #: what was played, for tests

    # ------------------------------------------------------------------ the launcher
    def find_binary(self, precision: str = "d") -> Path:
        return Path(f"replay-evolver-nox-{precision}")

    def version_banner(self, binary: Path) -> str:
        return f"replay of recorded runs in {self.recordings}"

    def recording_for(self, cwd: Path, datafile: str = "") -> Path:
        if _has_log(self.recordings):
            return self.recordings
        key = recording_key(Scene.from_toml(cwd / SCENE_FILE), datafile == WARM_DATAFILE)
        rec = self.recordings / key
        if not _has_log(rec):
            known = sorted(p.name for p in self.recordings.iterdir() if p.is_dir()) \
                if self.recordings.is_dir() else []
            raise EvolverNotFound(f"replay: no recording of scene {key} in "
                                  f"{self.recordings} (recorded: {known})")
        return rec

    def launch(self, binary: Path, datafile: str, script: str, cwd: Path, log_path: Path,
               timeout_s: float, on_line: Callable[[str], None] | None = None,
               on_start: Callable[[int], None] | None = None, append: bool = False,
               keep_fds: tuple[int, ...] = ()) -> LaunchResult:
        start = time.monotonic()
        rec = self.recording_for(cwd, datafile)
        lines = _read(rec / LOG_FILE).decode(errors="replace").splitlines()
        lines = _from_dump(lines, datafile) if datafile.startswith(DUMP_DIR + "/") else lines
        self.launches.append({"recording": rec, "datafile": datafile, "script": script,
                              "lines": len(lines)})
        if on_start is not None:
            on_start(os.getpid())
        with open(log_path, "a" if append else "w") as log:
            for line in lines:
                rec_line = protocol.parse(line)
                if (self.stop_at is not None and rec_line is not None
                        and rec_line.tag == "TS" and float(rec_line.items[0]) > self.stop_at):
                    log.write(f"replay: stopped at t = {self.stop_at:g} ({self.how})\n")
                    if self.how == "interrupt":
                        raise KeyboardInterrupt("replay interrupted")
                    raise EvolverRuntimeError(
                        f"Evolver exited with code -9 (replay stopped at t = "
                        f"{self.stop_at:g})", log_path)
                log.write(line + "\n")
                log.flush()
                if rec_line is not None and rec_line.tag == "DUMP":
                    _copy_dump(rec, cwd, rec_line["file"])
                if on_line is not None:
                    on_line(line)
        meta = _meta(rec)
        return LaunchResult(0, time.monotonic() - start, float(meta.get("cpu_s", 0.0)),
                            command_line(binary, script, datafile))


def _from_dump(lines: list[str], datafile: str) -> list[str]:
    """What a run resumed from ``datafile`` prints: the time-series header, then every
    line after that dump's DUMP line."""
    header = [ln for ln in lines if ln.startswith("HEADER ")][:1]
    for i, ln in enumerate(lines):
        r = protocol.parse(ln)
        if r is not None and r.tag == "DUMP" and r["file"] == datafile:
            return header + lines[i + 1:]
    raise EvolverRuntimeError(f"replay: the recording has no dump {datafile}")


def recording_key(scene: Scene, warm: bool) -> str:
    """A recording's folder name: the scene's hash (``-warm`` for a warm-started run, whose
    log differs from a run from rest of the same scene)."""
    return scene.hash() + ("-warm" if warm else "")


def _has_log(rec: Path) -> bool:
    return (rec / LOG_FILE).exists() or (rec / (LOG_FILE + ".gz")).exists()


def _read(path: Path) -> bytes:
    """A recorded file, plain or gzip-compressed (``<name>.gz``)."""
    if path.exists():
        return path.read_bytes()
    return gzip.decompress(path.with_name(path.name + ".gz").read_bytes())


def _copy_dump(rec: Path, cwd: Path, name: str) -> None:
    src = rec / name
    if src.exists() or src.with_name(src.name + ".gz").exists():
        (cwd / name).parent.mkdir(parents=True, exist_ok=True)
        (cwd / name).write_bytes(_read(src))


def _meta(rec: Path) -> dict[str, Any]:
    p = rec / RECORDING_FILE
    return json.loads(p.read_text()) if p.exists() else {}


def record(run_dir: Path, recordings: Path, *, keep_dumps: Callable[[str], bool] | None = None
           ) -> Path:
    """Make a recording of the finished real run in ``run_dir`` under ``recordings``
    (``<scene hash>/``): its log and the dumps ``keep_dumps(name)`` keeps (default all)."""
    from .rundir import MANIFEST_FILE, Run

    r = Run(run_dir)
    m = json.loads((r.path / MANIFEST_FILE).read_text())
    key = recording_key(r.scene, "warm_start" in m)
    dest = recordings / key
    if dest.exists():
        shutil.rmtree(dest)
    (dest / DUMP_DIR).mkdir(parents=True)
    shutil.copyfile(r.path / LOG_FILE, dest / LOG_FILE)
    for _, p in r.dumps():
        if keep_dumps is None or keep_dumps(p.name):
            shutil.copyfile(p, dest / DUMP_DIR / p.name)
    s = r.summary
    (dest / RECORDING_FILE).write_text(json.dumps({
        "scene_hash": key, "status": s.get("status"), "cpu_s": s.get("cpu_s"),
        "evolver_banner": m.get("evolver_banner"), "template_digest": m.get("template_digest"),
        "scene": r.scene.to_dict()}, indent=1) + "\n")
    return dest
