"""Many runs: local worker processes around the single-run path, with a result cache.

A point whose directory already holds a finished run of the same scene hash and template
digest is not run again; a failed point is recorded with its error and does not stop the
others.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .render import template_digest
from .run import Run, run
from .scene import Scene

FINISHED = {"static", "steady", "detached", "t_max"}


@dataclass(frozen=True)
class Point:
    scene: Scene
    out: Path


def cached(point: Point) -> dict[str, Any] | None:
    """The summary of a finished run of exactly this scene in ``point.out``, else None."""
    r = Run(point.out)
    m = r.manifest
    if (m.get("scene_hash") == point.scene.hash() and m.get("template_digest") == template_digest()
            and r.status in FINISHED and (r.path / "summary.json").exists()):
        return r.summary
    return None


def run_point(point: Point) -> dict[str, Any]:
    """Run one point (or take it from the cache); never raises for a failed run."""
    hit = cached(point)
    if hit is not None:
        return {**hit, "run_dir": str(point.out), "cached": True}
    try:
        summary = run(point.scene, point.out, overwrite=True, progress=False).summary
    except Exception as exc:  # noqa: BLE001 - a failed point is data, not a crash
        summary = Run(point.out).summary or {"status": "failed"}
        summary.setdefault("reason", f"{type(exc).__name__}: {exc}")
        summary["status"] = "failed"
    return {**summary, "run_dir": str(point.out), "cached": False}


def run_points(points: Iterable[Point], workers: int | None = None,
               progress: bool | None = None, label: str = "runs") -> list[dict[str, Any]]:
    """Run every point on ``workers`` local processes (default: the cores); results in the
    order of ``points``."""
    points = list(points)
    workers = max(1, min(workers or os.cpu_count() or 1, len(points) or 1))
    results: list[dict[str, Any] | None] = [None] * len(points)
    bar = None
    if progress or (progress is None and os.isatty(2)):
        from tqdm import tqdm

        bar = tqdm(total=len(points), desc=label, unit="run")
    if workers == 1:
        for i, p in enumerate(points):
            results[i] = run_point(p)
            bar.update() if bar else None
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run_point, p): i for i, p in enumerate(points)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                bar.update() if bar else None
    if bar:
        bar.close()
    return [r for r in results if r is not None]
