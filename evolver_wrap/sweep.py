"""Many runs: a grid of scenes around the single-run path, with a result cache and locks.

One function runs one point, :func:`run_point`; local worker processes
(:class:`~concurrent.futures.ProcessPoolExecutor`) and a Dask distributed cluster are two
ways of calling it (both through the :class:`concurrent.futures.Executor` interface), not
two code paths.

Cache rules
-----------
* A point whose directory holds a finished run (status static, steady, detached or t_max)
  of the same scene hash and template digest, with its ``summary.json``, is not run again.
* Anything else (no directory, failed, interrupted, missing summary, another scene or
  template) is run from scratch, replacing the directory.
* A failed point is recorded with status ``failed`` and its ``reason``; the others go on.
* While a point runs, its worker holds an exclusive ``fcntl.flock`` on ``.<dir>.lock`` next
  to the run directory, so two processes never write the same directory at once. A sweep
  that meets a point locked by another process either skips it (status ``locked``, the
  default; re-run the sweep later to collect it) or waits for the lock and then takes the
  other process's result from the cache (``on_locked="wait"``).

A user's own model (:class:`~evolver_wrap.model.Model`, docs/models.md) sweeps the same way,
over ``model.parameters.NAME`` axes; its points are cached on the model's hash and digest.

A sweep directory holds one run directory per point, named by a readable key and the
scene hash (``drive.velocity=1.5,lens.area=0.205-<hash8>``), the table ``results.csv``
(and ``results.parquet`` when pyarrow is importable), and ``sweep.json`` (the grid).
"""

from __future__ import annotations

import fcntl
import itertools
import json
import math
import os
import re
import signal
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import pandas as pd

from .evolver import STOP_CHECK
from .files import atomic_write_json, atomic_write_text
from .model import Model
from .ownership import (
    RunDirectoryBusy,
    RunDirectoryError,
    raise_interrupted,
    set_parent_death_signal,
)
from .render import template_digest
from .run import Run, run
from .scene import Scene, SceneError, parse_override

FINISHED = {"static", "steady", "detached", "t_max", "done"}  # done: a model's run
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
SWEEP_FILE = "sweep.json"

OnLocked = Literal["skip", "wait"]


@dataclass(frozen=True)
class Point:
    """One scene (or model, :mod:`evolver_wrap.model`) and the run directory it goes to."""

    scene: Scene | Model
    out: Path
    on_locked: OnLocked = "skip"
    #: a finished run to start from instead of the static lens (run(warm_start=...)); a
    #: source that does not fit is ignored and the point starts cold
    warm_from: Path | None = None


# ---------------------------------------------------------------------------- grids
def parse_grid(text: str) -> tuple[str, list[Any]]:
    """Parse one ``--grid`` argument: ``KEY=START:STOP:STEP`` or ``KEY=V1,V2,...``.

    A range runs from START in steps of STEP and includes STOP when it lands on it (to
    1e-9 of a step); values are rounded to 12 significant digits so that ``0.1:0.3:0.1``
    gives ``[0.1, 0.2, 0.3]``. List items are TOML values (numbers, or bare strings such
    as ``numerics.precision=d,ld``). A single value is a one-point axis. Raises
    :class:`~evolver_wrap.scene.SceneError` naming the argument.
    """
    if "=" not in text:
        raise SceneError(f"--grid {text!r}: expected SECTION.KEY=START:STOP:STEP or "
                         "SECTION.KEY=V1,V2,...")
    key, spec = (s.strip() for s in text.split("=", 1))
    if key.count(".") != 1 and not key.startswith("model."):  # model.parameters.NAME
        raise SceneError(f"--grid {text!r}: expected SECTION.KEY before '='")
    if not spec:
        raise SceneError(f"--grid {text!r}: no values after '='")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise SceneError(f"--grid {text!r}: a range is START:STOP:STEP")
        try:
            start, stop, step = (float(p) for p in parts)
        except ValueError as exc:
            raise SceneError(f"--grid {text!r}: START, STOP, STEP must be numbers") from exc
        if not all(math.isfinite(x) for x in (start, stop, step)) or step <= 0:
            raise SceneError(f"--grid {text!r}: STEP must be > 0 and all finite")
        if stop < start:
            raise SceneError(f"--grid {text!r}: STOP must be >= START")
        n = math.floor((stop - start) / step + 1e-9)
        if n > 100000:
            raise SceneError(f"--grid {text!r}: {n + 1} values is too many")
        values: list[Any] = [float(f"{start + i * step:.12g}") for i in range(n + 1)]
    else:
        values = [parse_override(f"{key}={item}")[1] for item in spec.split(",")]
        if any(isinstance(v, str) and not v for v in values):
            raise SceneError(f"--grid {text!r}: empty item in the list")
    if len(set(map(repr, values))) != len(values):
        raise SceneError(f"--grid {text!r}: repeated values")
    return key, values


def parse_grids(texts: Sequence[str]) -> dict[str, list[Any]]:
    """Parse several ``--grid`` arguments into ``{key: values}``; a key may appear once."""
    grid: dict[str, list[Any]] = {}
    for text in texts:
        key, values = parse_grid(text)
        if key in grid:
            raise SceneError(f"--grid {key}: given twice")
        grid[key] = values
    return grid


def _format_value(value: Any) -> str:
    text = format(value, ".12g") if isinstance(value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9._+-]", "_", text)


def point_name(params: Mapping[str, Any], scene: Scene | Model) -> str:
    """Run-directory name of a point: ``key=value,...-<first 8 hex of the scene hash>``."""
    key = ",".join(f"{k.removeprefix('model.parameters.')}={_format_value(v)}"
                   for k, v in params.items())
    return f"{key}-{scene.hash()[:8]}" if key else scene.hash()


def grid_points(base: Scene | Model, grid: Mapping[str, Sequence[Any]], out: str | Path,
                on_locked: OnLocked = "skip") -> list[tuple[dict[str, Any], Point]]:
    """Every point of the Cartesian product of ``grid`` (first key slowest), as
    ``(params, Point)``. All scenes are built and validated before anything runs."""
    out = Path(out)
    keys = list(grid)
    for k in keys:
        if not len(grid[k]):
            raise SceneError(f"grid {k}: no values")
    points = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        params = dict(zip(keys, combo, strict=True))
        scene = base.with_overrides(params)
        points.append((params, Point(scene, out / point_name(params, scene), on_locked)))
    return points


# ---------------------------------------------------------------------------- one point
def cached(point: Point) -> dict[str, Any] | None:
    """The summary of a finished run of exactly this scene in ``point.out``, else None."""
    r = Run(point.out)
    m = r.manifest
    if (m.get("scene_hash") == point.scene.hash() and m.get("template_digest") == _digest(point)
            and r.status in FINISHED and (r.path / "summary.json").exists()):
        return r.summary
    return None


def _digest(point: Point) -> str:
    """The template digest a cached run of this point must carry."""
    if isinstance(point.scene, Model):
        from .model_render import model_digest

        return model_digest(point.scene)
    return template_digest()


def lock_path(out: Path) -> Path:
    """The lock file of run directory ``out``: ``.<name>.lock`` beside it (kept after use;
    removing it could let two processes lock two different files)."""
    out = Path(out)
    return out.parent / f".{out.name}.lock"


@contextmanager
def point_lock(out: Path, wait: bool = False) -> Iterator[bool]:
    """Hold an exclusive ``flock`` on :func:`lock_path` of ``out``.

    Yields True when held; with ``wait=False`` yields False at once if another process
    holds it. The lock is released when the block ends or the process dies.
    """
    path = lock_path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.uname().nodename} {os.getpid()}\n".encode())
            yield True
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def run_point(point: Point) -> dict[str, Any]:
    """Run one point (or take it from the cache); never raises for a failed run.

    Returns the summary.json fields plus ``run_dir`` and ``cached``. A point locked by
    another process is skipped (status ``locked``) or waited for, per ``point.on_locked``.
    """
    hit = cached(point)
    if hit is not None:
        return {**hit, "run_dir": str(point.out), "cached": True}
    with point_lock(point.out, wait=point.on_locked == "wait") as held:
        if not held:
            return {"status": "locked", "reason": f"{lock_path(point.out)} is held by "
                    "another process (skipped; run the sweep again to collect it)",
                    "scene_hash": point.scene.hash(), "run_dir": str(point.out),
                    "cached": False}
        hit = cached(point)  # the lock holder may have just finished it
        if hit is not None:
            return {**hit, "run_dir": str(point.out), "cached": True}
        try:
            summary = _run_owned(point)
        except RunDirectoryBusy as exc:  # a process of an older run of this point still lives
            return {"status": "locked", "reason": str(exc), "scene_hash": point.scene.hash(),
                    "run_dir": str(point.out), "cached": False}
        except Exception as exc:  # noqa: BLE001 - a failed point is data, not a crash
            summary = Run(point.out).summary or {"status": "failed",
                                                 "scene_hash": point.scene.hash()}
            summary.setdefault("reason", f"{type(exc).__name__}: {exc}")
            summary["status"] = "failed"
    return {**summary, "run_dir": str(point.out), "cached": False}


def _run_owned(point: Point) -> dict[str, Any]:
    """:func:`_run_warm_or_cold`, waiting (``on_locked="wait"``) for the run directory's
    owner to be gone, and stopping Evolver when this task is cancelled on a Dask worker."""
    token = STOP_CHECK.set(_dask_cancelled_check())
    try:
        while True:
            try:
                return _run_warm_or_cold(point)
            except RunDirectoryBusy:
                if point.on_locked != "wait":
                    raise
                time.sleep(0.5)
    finally:
        STOP_CHECK.reset(token)


def _dask_cancelled_check():
    """On a Dask worker: a check that is True once this task has been cancelled (Dask cannot
    stop a running thread; the launcher polls this and ends Evolver). None elsewhere."""
    try:
        from distributed.worker import get_worker, thread_state
        worker = get_worker()
        key = thread_state.key
    except (ImportError, ValueError, AttributeError):
        return None

    def cancelled() -> bool:
        ts = worker.state.tasks.get(key)
        return ts is None or ts.state == "cancelled"

    return cancelled


def _run_warm_or_cold(point: Point) -> dict[str, Any]:
    if isinstance(point.scene, Model):
        from .model_run import run_model

        return run_model(point.scene, point.out, overwrite=True, progress=False).summary
    if point.warm_from is not None:
        try:
            return run(point.scene, point.out, overwrite=True, progress=False,
                       warm_start=point.warm_from).summary
        except RunDirectoryBusy:
            raise
        except RunDirectoryError:
            pass  # the source does not fit this scene: a cold start
    return run(point.scene, point.out, overwrite=True, progress=False).summary


# ---------------------------------------------------------------------------- many points
@contextmanager
def _executor(workers: int, scheduler: str | None, cluster: Any) -> Iterator[Executor | None]:
    """A concurrent.futures executor: Dask (``scheduler`` address or ``cluster`` object),
    else local processes; None means run in this process (one worker)."""
    if scheduler is not None or cluster is not None:
        if scheduler is not None and cluster is not None:
            raise ValueError("give scheduler or cluster, not both")
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise RuntimeError("a Dask scheduler needs dask[distributed]: "
                               "pip install 'evolver_wrap[dask]'") from exc
        with Client(scheduler if scheduler is not None else cluster) as client:
            # pure=False: a point is a side effect on disk, never deduplicated by Dask
            with client.get_executor(pure=False) as pool:
                yield pool
    elif workers == 1:
        yield None
    else:
        with local_pool(workers) as pool:
            yield pool


#: In a local worker process: the pid of the sweep that started it (None elsewhere).
_SWEEP_PID: int | None = None


def _worker_init(parent: int) -> None:
    """A local worker dies with the sweep (SIGTERM when its parent goes, even by SIGKILL),
    and SIGTERM ends its run cleanly (Evolver ended, the point recorded interrupted)."""
    global _SWEEP_PID
    _SWEEP_PID = parent
    set_parent_death_signal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, raise_interrupted)
    if os.getppid() != parent:  # the sweep died before prctl
        os._exit(1)


@contextmanager
def local_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """Local worker processes that never outlive the sweep: when the sweep stops early
    (Ctrl-C, SIGTERM, an error) the workers are terminated, not waited for."""
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init,
                               initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        procs = list((getattr(pool, "_processes", None) or {}).values())
        for p in procs:
            if p.is_alive():
                p.terminate()  # SIGTERM: the worker ends its Evolver and records the point
        pool.shutdown(wait=False, cancel_futures=True)
        deadline = time.monotonic() + 10
        for p in procs:
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
        raise
    pool.shutdown(wait=True)


class _Progress:
    """tqdm bar over points: done / failed / cached / locked counts and time left."""

    def __init__(self, total: int, n_cached: int, show: bool, label: str):
        self.counts = {"ok": 0, "failed": 0, "cached": n_cached, "locked": 0}
        self.bar = None
        if show:
            from tqdm import tqdm

            # initial=n_cached: the rate, hence the time left, counts only real runs
            self.bar = tqdm(total=total, initial=n_cached, desc=label, unit="run",
                            dynamic_ncols=True)
            self._postfix()

    def _postfix(self) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(" ".join(f"{k}={v}" for k, v in self.counts.items()))

    def add(self, result: dict[str, Any]) -> None:
        status = result.get("status")
        key = ("cached" if result.get("cached") else "failed" if status == "failed"
               else "locked" if status == "locked" else "ok")
        self.counts[key] += 1
        if self.bar is not None:
            self.bar.update()
            self._postfix()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _chain_task(points: Sequence[Point]) -> list[dict[str, Any]]:
    """:func:`run_chain` as a worker's task. A local worker whose sweep is gone (it was
    interrupted because its parent died) exits once its run has been recorded: there is no
    one left to report to, and it must not linger."""
    try:
        return run_chain(points)
    except KeyboardInterrupt:
        if _SWEEP_PID is not None and os.getppid() != _SWEEP_PID:
            os._exit(1)
        raise


def run_chain(points: Sequence[Point]) -> list[dict[str, Any]]:
    """Run points in order, each starting from the previous one's final state when that ended
    steady (continuation along a parameter, e.g. increasing V_d); the first starts cold."""
    results: list[dict[str, Any]] = []
    prev: Path | None = None
    for p in points:
        r = run_point(replace(p, warm_from=prev) if prev is not None else p)
        results.append(r)
        prev = p.out if r.get("status") == "steady" else None
    return results


def run_points(points: Iterable[Point], workers: int | None = None,
               progress: bool | None = None, label: str = "runs", *,
               scheduler: str | None = None, cluster: Any = None,
               chains: Sequence[Sequence[int]] | None = None) -> list[dict[str, Any]]:
    """Run every point with :func:`run_point`; results in the order of ``points``.

    Local processes by default (``workers``, default the cores; 1 = in this process), or a
    Dask distributed cluster: ``scheduler`` is its address (``tcp://host:port``) or
    ``cluster`` a cluster object (``distributed.LocalCluster``, dask-jobqueue
    ``SLURMCluster``, ...). Cached points are found here first and never submitted.
    ``chains`` (lists of indices into ``points``): each chain runs in order in one worker
    (:func:`run_chain`, continuation); by default every point is its own chain.
    ``progress=None`` shows the bar only on a terminal.
    """
    points = list(points)
    results: list[dict[str, Any] | None] = [None] * len(points)
    for i, p in enumerate(points):
        hit = cached(p)
        if hit is not None:
            results[i] = {**hit, "run_dir": str(p.out), "cached": True}
    if chains is None:
        chains = [[i] for i in range(len(points))]
    # a chain whose points are all cached is done; otherwise it runs (run_point takes the
    # cached ones from the cache again, so continuation still starts from them)
    todo = [list(c) for c in chains if any(results[i] is None for i in c)]
    show = os.isatty(2) if progress is None else progress
    n_todo = sum(1 for c in todo for i in c if results[i] is None)
    bar = _Progress(len(points), len(points) - n_todo, show, label)
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo) or 1))
    try:
        if not todo:  # all cached: no processes, no connection to a scheduler
            return [r for r in results if r is not None]
        with _executor(workers, scheduler, cluster) as pool:
            if pool is None:
                for c in todo:
                    _collect(c, run_chain([points[i] for i in c]), results, bar)
            else:
                futures = {pool.submit(_chain_task, [points[i] for i in c]): c for c in todo}
                for fut in as_completed(futures):
                    _collect(futures[fut], fut.result(), results, bar)
    finally:
        bar.close()
    return [r for r in results if r is not None]


def _collect(chain: Sequence[int], got: Sequence[dict[str, Any]],
             results: list[dict[str, Any] | None], bar: _Progress) -> None:
    for i, r in zip(chain, got, strict=True):
        if results[i] is None:
            bar.add(r)
        results[i] = r


def velocity_chains(params: Sequence[Mapping[str, Any]]) -> list[list[int]]:
    """Continuation chains of a grid: the points that differ only in drive.velocity, in
    increasing velocity."""
    groups: dict[str, list[int]] = {}
    for i, p in enumerate(params):
        key = json.dumps({k: v for k, v in p.items() if k != "drive.velocity"},
                         sort_keys=True, default=str)
        groups.setdefault(key, []).append(i)
    return [sorted(g, key=lambda i: params[i].get("drive.velocity", 0.0))
            for g in groups.values()]


# ---------------------------------------------------------------------------- the table
def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def results_table(params: Sequence[Mapping[str, Any]],
                  results: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """One row per point: the swept parameters (dotted keys), every summary.json field
    (nested dicts flattened: ``steady_change.height``), ``cached`` and ``run_dir`` last."""
    rows = []
    for p, r in zip(params, results, strict=True):
        row = dict(p)
        flat = _flatten({k: v for k, v in r.items() if k not in ("run_dir", "cached")})
        row.update({k: v for k, v in flat.items() if k not in p})
        row["cached"] = bool(r.get("cached"))
        row["run_dir"] = r.get("run_dir")
        rows.append(row)
    table = pd.DataFrame(rows)
    if not table.empty:
        tail = ["cached", "run_dir"]
        table = table[[c for c in table.columns if c not in tail] + tail]
    return table


def write_table(table: pd.DataFrame, out: Path) -> list[Path]:
    """Write ``results.csv`` (and ``results.parquet`` if pyarrow imports) atomically."""
    written = [out / RESULTS_CSV]
    atomic_write_text(out / RESULTS_CSV, table.to_csv(index=False))
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return written
    tmp = out / f".{RESULTS_PARQUET}.{os.getpid()}.tmp"
    try:
        table.to_parquet(tmp, index=False)
        os.replace(tmp, out / RESULTS_PARQUET)
    finally:
        tmp.unlink(missing_ok=True)
    written.append(out / RESULTS_PARQUET)
    return written


def execution_record(workers: int | None, scheduler: str | None,
                     cluster: Any) -> dict[str, Any]:
    """Where a sweep's points run: local processes, a Dask scheduler's address, or a cluster
    object (with its job script when it has one, as dask-jobqueue clusters do)."""
    if cluster is not None:
        rec: dict[str, Any] = {"kind": "dask", "cluster": type(cluster).__name__}
        if callable(getattr(cluster, "job_script", None)):
            rec["job_script"] = cluster.job_script()
        return rec
    if scheduler is not None:
        return {"kind": "dask", "scheduler": scheduler}
    return {"kind": "local", "workers": workers or os.cpu_count() or 1}


def sweep(scene: Scene | Model, grid: Mapping[str, Sequence[Any]], out: str | Path,
          workers: int | None = None, scheduler: str | None = None, cluster: Any = None,
          *, progress: bool | None = None, on_locked: OnLocked = "skip",
          continuation: bool = False,
          execution: Mapping[str, Any] | None = None) -> pd.DataFrame:
    """Run ``scene`` at every point of ``grid`` (``{"drive.velocity": [1, 2], ...}``).

    ``continuation``: points that differ only in ``drive.velocity`` run one after the other
    in increasing velocity, each from the previous steady state (:func:`run_chain`); the
    steady states are the same, the transients shorter; chains run in parallel.

    Writes one run directory per point under ``out``, ``sweep.json`` and the results table
    (see the module docstring for the cache and lock rules), and returns the table. Runs go
    to local processes, or to Dask with ``scheduler``/``cluster`` (see :func:`run_points`).
    ``sweep.json["execution"]`` records where they ran: ``execution`` if given (the CLI's
    ``--slurm`` settings), else what :func:`execution_record` finds.
    """
    out = Path(out)
    if continuation and isinstance(scene, Model):
        raise SceneError("--continuation follows drive.velocity of a scene; a model has none")
    pairs = grid_points(scene, grid, out, on_locked)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / SWEEP_FILE, {
        "base_scene": scene.to_dict(), "base_scene_hash": scene.hash(),
        "grid": {k: list(v) for k, v in grid.items()},
        "points": [p.out.name for _, p in pairs],
        "execution": dict(execution) if execution is not None
        else execution_record(workers, scheduler, cluster),
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    })
    chains = velocity_chains([params for params, _ in pairs]) if continuation else None
    results = run_points([p for _, p in pairs], workers=workers, progress=progress,
                         label=out.name, scheduler=scheduler, cluster=cluster, chains=chains)
    table = results_table([params for params, _ in pairs], results)
    write_table(table, out)
    return table
