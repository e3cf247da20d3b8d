"""Critical driving velocity: the largest V_d with a steady lens, found by Evolver runs.

Each run of the search is the scene at one driving velocity, classified by how it ended:

* ``steady``   -> below the critical velocity (a steady travelling lens exists);
* ``detached`` -> above it (the leading lens film vanished, the spanning film left);
* ``t_max``    -> undecided. Near the critical velocity (a saddle-node fold of the steady
  branch) relaxation slows down, so a run can reach ``numerics.t_max`` before either test
  fires. Such a run is repeated once with ``t_max`` multiplied by ``extend`` (continuing from
  its end, see warm start below);
  if it is still undecided it stays undecided: at an end of the bracket the bracket is
  widened past it, inside the bracket the search stops (``converged`` False) and reports it.
* anything else (``failed``, ``static``, ``locked``) stops the search with the reason.

The bracket ``[v_lo, v_hi]`` (steady at v_lo, detached at v_hi) is seeded, for the dry
lens, from the dry-limit theory's critical velocity ``V_c`` (``v_lo, v_hi = V_c (1 -+
bracket)``) and widened geometrically until both ends are confirmed; it is then narrowed by
k-section (``workers`` interior points per round, run in parallel; k = 1 is bisection)
until ``(v_hi - v_lo) / v_hi < tol``. The result is the bracket's midpoint. Runs go through
:func:`evolver_wrap.sweep.run_points` (same cache, locks, local processes or Dask), so a
repeated search reuses every run it already has.

Warm start (``warm_start=True``, the default): a run starts from the final state of the
steady trial nearest in velocity (within WARM_START_RANGE), and the repeat of an undecided
run continues from where it stopped, instead of from the static lens
(:func:`evolver_wrap.run.run` with ``warm_start``); the steady state reached does not depend
on it, the transient is shorter. critical.json records the source of every run.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import theory
from .files import atomic_write_json
from .scene import Scene, SceneError, max_implicit_dt
from .sweep import Point, point_name, run_points

CRITICAL_FILE = "critical.json"
_DIGITS = 5  #: significant digits of the velocities tried (names and cache stay stable)


class CriticalSearchError(RuntimeError):
    """The search cannot start or go on (no bracket within range, ...)."""


@dataclass
class Trial:
    """One run of the search."""

    velocity: float
    t_max: float
    status: str
    run_dir: str
    round: int
    t_end: float | None = None
    height: float | None = None
    drive_pressure: float | None = None
    reason: str | None = None
    cached: bool = False
    extended: bool = False  #: True for the repeat of an undecided run with a longer t_max
    warm_from: str | None = None  #: the run it started from (None: a cold start)


@dataclass
class CriticalSearch:
    """Result of :func:`critical_velocity_search` (also written to critical.json)."""

    velocity: float | None  #: bracket midpoint; None when no bracket was found
    v_lo: float | None  #: largest velocity found steady
    v_hi: float | None  #: smallest velocity found detached
    tol: float
    converged: bool  #: (v_hi - v_lo) / v_hi < tol reached
    reason: str
    theory_velocity: float | None  #: dry-limit V_c for the scene's lens area and width
    trials: list[Trial] = field(default_factory=list)
    undecided: list[float] = field(default_factory=list)  #: still t_max after extension
    path: str | None = None

    @property
    def rel_width(self) -> float | None:
        if self.v_lo is None or self.v_hi is None:
            return None
        return (self.v_hi - self.v_lo) / self.v_hi

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["rel_width"] = self.rel_width
        if self.velocity is not None and self.theory_velocity:
            d["rel_diff_theory"] = self.velocity / self.theory_velocity - 1
        return d


def theory_seed(scene: Scene) -> float | None:
    """The dry-limit critical velocity for the scene's lens (None if the theory fails).

    Used to seed the bracket. For a wet lens it is only a starting point: Plateau borders
    lower the critical velocity (the paper's section "Critical driving velocity"), and the
    bracket widens downwards as needed.
    """
    try:
        return theory.critical_velocity(scene.lens.area, width=scene.channel.width).velocity
    except (ValueError, RuntimeError):
        return None


def wet_seed_factor(area_ratio: float) -> float:
    """Rough ratio of the wet to the dry critical velocity, to centre a wet bracket.

    1 - 3.4 sqrt(A_PB/A_b): 0.66 at 0.01, where runs put the wet V_c of A_b 0.205 at 2.63-2.75
    against the dry 4.05 (docs/stability.md). Only a seed: the bracket widens as needed."""
    return max(0.3, 1.0 - 3.4 * area_ratio**0.5)


#: A steady state this close in velocity (relative) is worth starting from.
WARM_START_RANGE = 0.25


def warm_start_source(scene: Scene, trials: Sequence[Trial], velocity: float) -> Path | None:
    """The run directory a run at ``velocity`` starts from, or None (a cold start).

    The repeat of an undecided run continues from where it stopped (its own final state);
    any other run starts from the steady trial nearest in velocity if it is within
    WARM_START_RANGE (relative), else cold. The steady state reached does not depend on the
    start (tests/test_critical.py); the transient is shorter.
    """
    same = [t for t in trials if t.velocity == velocity and t.status == "t_max"]
    if same:
        return Path(same[-1].run_dir)
    steady = [t for t in trials if t.status == "steady"
              and abs(t.velocity - velocity) <= WARM_START_RANGE * velocity]
    if not steady:
        return None
    return Path(min(steady, key=lambda t: abs(t.velocity - velocity)).run_dir)


def _round(v: float) -> float:
    return float(f"{v:.{_DIGITS}g}")


def _classify(status: str) -> str:
    return {"steady": "lo", "detached": "hi", "t_max": "undecided"}.get(status, "error")


class _Search:
    """State of one search: trials so far, and how to run a batch of velocities."""

    def __init__(self, scene: Scene, out: Path, extend: float, workers: int,
                 scheduler: str | None, cluster: Any, progress: bool | None,
                 warm_start: bool):
        self.scene, self.out, self.extend = scene, out, extend
        self.workers, self.scheduler, self.cluster = workers, scheduler, cluster
        self.progress, self.warm_start = progress, warm_start
        self.trials: list[Trial] = []
        self.verdict: dict[float, str] = {}  # velocity -> lo | hi | undecided | error
        self.round = 0

    def _points(self, vs: Sequence[float], t_max: float | None) -> list[Point]:
        pts = []
        for v in vs:
            params: dict[str, Any] = {"drive.velocity": v}
            if t_max is not None:
                params["numerics.t_max"] = t_max
            n = self.scene.numerics
            if n.method == "implicit" and n.dt > max_implicit_dt(n.segment_min, v):
                # fast lenses: the implicit step shrinks to its limit at this velocity
                params["numerics.dt"] = max_implicit_dt(n.segment_min, v)
            scene = self.scene.with_overrides(params)
            warm = warm_start_source(scene, self.trials, v) if self.warm_start else None
            pts.append(Point(scene, self.out / point_name(params, scene), warm_from=warm))
        return pts

    def _record(self, vs: Sequence[float], pts: Sequence[Point],
                results: Sequence[dict[str, Any]], extended: bool) -> None:
        for v, p, r in zip(vs, pts, results, strict=True):
            self.trials.append(Trial(
                velocity=v, t_max=p.scene.numerics.t_max, status=str(r.get("status")),
                run_dir=str(p.out), round=self.round, t_end=r.get("t_end"),
                height=r.get("height"), drive_pressure=r.get("drive_pressure"),
                reason=r.get("reason"), cached=bool(r.get("cached")), extended=extended,
                warm_from=str(p.warm_from) if p.warm_from is not None else None))
            self.verdict[v] = _classify(str(r.get("status")))

    def evaluate(self, vs: Sequence[float]) -> None:
        """Run the velocities not yet decided; repeat undecided ones once with a longer
        t_max."""
        vs = [v for v in dict.fromkeys(vs) if v not in self.verdict]
        if not vs:
            return
        self.round += 1
        label = f"critical round {self.round}"
        pts = self._points(vs, None)
        self._record(vs, pts, run_points(pts, self.workers, self.progress, label,
                                         scheduler=self.scheduler, cluster=self.cluster),
                     extended=False)
        again = [v for v in vs if self.verdict[v] == "undecided"]
        if again:
            t_long = self.scene.numerics.t_max * self.extend
            pts = self._points(again, t_long)
            self._record(again, pts,
                         run_points(pts, self.workers, self.progress, label + " (longer)",
                                    scheduler=self.scheduler, cluster=self.cluster),
                         extended=True)

    def errors(self) -> list[Trial]:
        """Trials that ended neither steady, detached nor t_max (failed, locked, ...)."""
        return [t for t in self.trials if _classify(t.status) == "error"]


def critical_velocity_search(scene: Scene, tol: float = 0.01,
                             out: str | Path = Path("runs/critical"),
                             v_lo: float | None = None, v_hi: float | None = None,
                             warm_start: bool = True, *, bracket: float = 0.05,
                             extend: float = 2.0, workers: int | None = None,
                             scheduler: str | None = None, cluster: Any = None,
                             max_expansions: int = 6, progress: bool | None = None
                             ) -> CriticalSearch:
    """Find the largest driving velocity with a steady lens (see the module docstring).

    ``scene`` is the driven scene (its ``drive.velocity`` is ignored); ``tol`` the relative
    bracket width to reach; ``v_lo``/``v_hi`` an initial bracket (default: the dry theory's
    ``V_c (1 -+ bracket)``); ``extend`` the t_max factor for an undecided run's one repeat;
    ``workers`` runs per round (default: the cores; also the k of k-section);
    ``scheduler``/``cluster`` send the runs to Dask. Writes ``critical.json`` in ``out``
    after every round and returns the :class:`CriticalSearch`.
    """
    if scene.drive is None:
        raise SceneError("critical search needs a driven scene ([drive] section)")
    if scene.kind != "lens":
        raise SceneError(f"critical search: foam.kind = {scene.kind!r} has no detachment "
                         "test (only a lens detaches; a foam's limit is a T1, issue #13)")
    if not 1e-4 <= tol <= 0.5:
        raise SceneError(f"tol = {tol!r} is out of range: allowed [1e-4, 0.5]")
    if not 0 < bracket < 0.5 or extend < 1:
        raise SceneError("bracket must be in (0, 0.5) and extend >= 1")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    workers = max(1, workers or os.cpu_count() or 1)
    vc = theory_seed(scene)
    if v_lo is None or v_hi is None:
        centre = vc if vc is not None else (v_lo or v_hi)
        if vc is not None and scene.wet:
            centre = vc * wet_seed_factor(scene.plateau_borders.area_ratio)
        if centre is None:
            raise CriticalSearchError("no theory seed for this scene: give v_lo and v_hi")
        v_lo = centre * (1 - bracket) if v_lo is None else v_lo
        v_hi = centre * (1 + bracket) if v_hi is None else v_hi
    if not 0 < v_lo < v_hi:
        raise SceneError(f"need 0 < v_lo < v_hi, got v_lo={v_lo!r}, v_hi={v_hi!r}")
    lo, hi = _round(v_lo), _round(v_hi)
    s = _Search(scene, out, extend, workers, scheduler, cluster, progress, warm_start)
    meta = {"scene": scene.to_dict(), "scene_hash": scene.hash(), "tol": tol,
            "seed": {"theory_velocity": vc, "source": "dry-limit theory (theory.critical_velocity)"
                     + (" x wet_seed_factor" if scene.wet else ""),
                     "wet_scene": bool(getattr(scene, "wet", False)), "v_lo": lo, "v_hi": hi,
                     "bracket": bracket},
            "extend": extend, "workers": workers,
            "warm_start": {"requested": warm_start, "used": False,
                           "note": "runs start from the nearest steady state within "
                                   f"{WARM_START_RANGE:g} in velocity; an undecided run's "
                                   "repeat continues from its end (warm_start_source)"}}

    def finish(converged: bool, reason: str, lo_: float | None,
               hi_: float | None) -> CriticalSearch:
        mid = None if lo_ is None or hi_ is None else _round((lo_ + hi_) / 2)
        meta["warm_start"]["used"] = any(t.warm_from for t in s.trials)
        res = CriticalSearch(velocity=mid, v_lo=lo_, v_hi=hi_, tol=tol, converged=converged,
                             reason=reason, theory_velocity=vc, trials=list(s.trials),
                             undecided=sorted(v for v, k in s.verdict.items()
                                              if k == "undecided"),
                             path=str(out / CRITICAL_FILE))
        _write(out, meta, res)
        return res

    _write(out, meta, _partial(s, tol, vc, lo, hi))
    # -- bracket: confirm steady at lo and detached at hi, widening geometrically
    step = bracket
    for _ in range(max_expansions + 1):
        s.evaluate([lo, hi])
        if s.errors():
            t = s.errors()[0]
            return finish(False, f"run at V_d={t.velocity:g} ended {t.status}: {t.reason}",
                          None, None)
        _write(out, meta, _partial(s, tol, vc, lo, hi))
        k_lo, k_hi = s.verdict[lo], s.verdict[hi]
        if k_lo == "lo" and k_hi == "hi":
            break
        step *= 2
        if k_lo == "hi":  # detached already: V_c is below lo
            lo, hi = _round(lo * (1 - step)), lo
        elif k_hi == "lo":  # steady still: V_c is above hi
            lo, hi = hi, _round(hi * (1 + step))
        else:  # an undecided end: move it outwards, keep the other
            if k_lo == "undecided":
                lo = _round(lo * (1 - step))
            if k_hi == "undecided":
                hi = _round(hi * (1 + step))
        if lo <= 0 or hi > 100:
            return finish(False, f"bracket left the allowed range (v_lo={lo:g}, "
                                 f"v_hi={hi:g})", None, None)
    else:
        return finish(False, f"no bracket after {max_expansions} expansions", None, None)

    # -- k-section
    while (hi - lo) / hi >= tol:
        inner = [_round(v) for v in np.linspace(lo, hi, workers + 2)[1:-1]]
        inner = [v for v in dict.fromkeys(inner) if lo < v < hi]
        if not inner:
            return finish(False, f"bracket [{lo:g}, {hi:g}] cannot be split at "
                                 f"{_DIGITS} significant digits", lo, hi)
        s.evaluate(inner)
        if s.errors():
            t = s.errors()[0]
            return finish(False, f"run at V_d={t.velocity:g} ended {t.status}: {t.reason}",
                          lo, hi)
        new_hi = min([v for v in inner if s.verdict[v] == "hi"] + [hi])
        new_lo = max([v for v in inner if s.verdict[v] == "lo" and v < new_hi] + [lo])
        stuck = [v for v in inner if s.verdict[v] == "undecided" and new_lo < v < new_hi]
        lo, hi = new_lo, new_hi
        if stuck:
            return finish(False, f"undecided at V_d={', '.join(f'{v:g}' for v in stuck)}: "
                                 f"still t_max after t_max x {extend:g} (slow relaxation "
                                 "near the critical velocity); raise numerics.t_max", lo, hi)
        _write(out, meta, _partial(s, tol, vc, lo, hi))
    inverted = sorted(v for v, k in s.verdict.items() if k == "lo" and v > hi)
    reason = "bracket narrower than tol"
    if inverted:
        reason += (f"; warning: steady above the detached V_d={hi:g} at "
                   f"{', '.join(f'{v:g}' for v in inverted)} (non-monotonic)")
    return finish(True, reason, lo, hi)


def _partial(s: _Search, tol: float, vc: float | None, lo: float,
                   hi: float) -> CriticalSearch:
    """The search so far, for critical.json between rounds."""
    return CriticalSearch(velocity=None, v_lo=lo, v_hi=hi, tol=tol, converged=False,
                          reason="in progress", theory_velocity=vc, trials=list(s.trials))


def _write(out: Path, meta: dict[str, Any], res: CriticalSearch) -> None:
    d = res.as_dict()
    trials = d.pop("trials")
    atomic_write_json(out / CRITICAL_FILE, {**meta, "bracket": [res.v_lo, res.v_hi],
                                            "result": d, "runs": trials})
