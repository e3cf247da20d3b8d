"""A run directory: its layout, and :class:`Run`, the typed handle that reads it.

A run directory holds everything needed to understand and repeat the run::

    scene.toml       the resolved scene
    foam.fe, run.cmd the rendered Evolver datafile and command script (lens.fe in run
                     directories written before the datafile had a name for every foam)
    evolver.log      everything Evolver printed
    topology.json    the foam's regions, films, corners, boundaries and observables, by name
    timeseries.csv   one row per report interval (written as the run goes)
    bubbles.csv      per bubble and report: t, bubble, area, pressure, centroid_x,
                     centroid_y, n_sides, perimeter
    films.csv        per film and report: t, film, length (long form: a T1 that adds or
                     frees a film slot loses no row)
    t1.csv           the T1 log of a foam that can rearrange
    dumps/           periodic and final Evolver dumps
    summary.json     the results (status, height, phi, drive_pressure, ...)
    manifest.json    provenance: scene hash, binary and banner, versions, command, times,
                     status

Every file the wrapper writes is written atomically, except the streamed tables and
``evolver.log``, which are appended line by line so a killed run keeps its history.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from .dump import Dump, parse_dump
from .files import read_json
from .ownership import LOCK_FILE, RunDirectoryError, owned
from .scene import Scene
from .topology import Topology

SCENE_FILE = "scene.toml"
DATAFILE = "foam.fe"
#: the datafile's name in run directories written before it had a name for every foam
OLD_DATAFILE = "lens.fe"
SCRIPT = "run.cmd"
RESUME_SCRIPT = "resume.cmd"
WARM_DATAFILE = "start.dmp"
TOPOLOGY_FILE = "topology.json"
LOG_FILE = "evolver.log"
TIMESERIES_FILE = "timeseries.csv"
BUBBLES_FILE = "bubbles.csv"
FILMS_FILE = "films.csv"
BUBBLE_COLUMNS = ["t", "bubble", "area", "pressure", "centroid_x", "centroid_y", "n_sides",
                  "perimeter"]
FILM_COLUMNS = ["t", "film", "length"]
SUMMARY_FILE = "summary.json"
MANIFEST_FILE = "manifest.json"
DUMP_DIR = "dumps"


def default_run_dir(scene: Scene) -> Path:
    """``runs/<foam kind>-<scene hash>``: the directory a run goes to when none is given."""
    return Path("runs") / f"{scene.kind}-{scene.hash()}"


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
    def datafile(self) -> Path:
        """The rendered datafile (``foam.fe``; ``lens.fe`` in older run directories)."""
        new = self.path / DATAFILE
        return new if new.exists() or not (self.path / OLD_DATAFILE).exists() else \
            self.path / OLD_DATAFILE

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
        """Per film and report: ``t, film, length`` (``film`` its name in topology.json,
        ``film_<id>`` for a slot a T1 added). Run directories written before the long form
        (one column per film) read the same."""
        return read_films(self.path / FILMS_FILE)

    def film_lengths(self) -> pd.DataFrame:
        """The films' lengths as a table: one row per report (index ``t``), one column per
        film (NaN where a film did not exist at that report)."""
        f = self.films
        if f.empty:
            return pd.DataFrame()
        wide = f.pivot_table(index="t", columns="film", values="length", sort=False)
        order = list(dict.fromkeys(f["film"]))
        return wide[order]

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


def read_films(path: Path) -> pd.DataFrame:
    """films.csv in long form (``t, film, length``), whichever form it was written in."""
    if not path.exists() or path.stat().st_size == 0:
        return pd.DataFrame(columns=FILM_COLUMNS)
    df = pd.read_csv(path)
    if list(df.columns) == FILM_COLUMNS:
        return df.dropna(how="any").reset_index(drop=True)
    wide = df.dropna(how="any")  # the older wide form: t and one column per film
    long = wide.melt(id_vars="t", var_name="film", value_name="length")
    order = {name: i for i, name in enumerate(wide.columns[1:])}
    long["_order"] = long["film"].map(order)
    long = long.sort_values(["t", "_order"], kind="stable").drop(columns="_order")
    return long.reset_index(drop=True)[FILM_COLUMNS]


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


def topology_of(out: Path) -> Topology | None:
    p = out / TOPOLOGY_FILE
    return Topology.read(p) if p.exists() else None
