"""Where a branch of steady states ends in a saddle-node fold, from points below it.

Near a fold at ``(V_c, h_c)`` the steady branch is ``V = V_c - c (h - h_c)^2 + ...``: the
height changes ever faster with the velocity (dh/dV diverges), and the slowest relaxation
rate vanishes as ``sqrt(V_c - V)``. Three estimators use points ``(V, h, rate)`` of steady
runs below the fold:

* ``cubic``: ``V(h)`` fitted by a cubic through the points nearest the fold, its maximum;
* ``sqrt``: ``h = h_c + A sqrt(V_c - V) + B (V_c - V)`` (the normal form and its first
  correction) fitted to the same points;
* ``rate``: ``rate^2`` linear in ``V`` through the two fastest-converging points nearest
  the fold, its zero.

On the dry-limit theory's own branch (``bench/critical_cost.py``), points at 0.9, 0.95,
0.975 and 0.99 V_c give the fold to 0.01-0.08 % (cubic, sqrt); a quadratic ``V(h)`` would
be 0.4 % high (the branch is not symmetric about its fold), which is why it is not used.
:func:`fold_estimate` combines them into an interval that holds every estimate.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

#: Points used by the branch fits (the nearest to the fold) ...
FIT_POINTS = 5
#: ... among those within this relative distance below the fastest steady point.
NEAR = 0.15


@dataclass(frozen=True)
class FoldEstimate:
    """The fold from the points so far; ``velocity`` None when nothing can be said yet."""

    velocity: float | None
    uncertainty: float | None  #: half-width of the interval holding every estimate
    estimates: dict[str, float] = field(default_factory=dict)  #: by estimator
    fold_height: float | None = None
    n_points: int = 0
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def fold_from_cubic(v: np.ndarray, h: np.ndarray) -> tuple[float, float] | None:
    """Maximum of the cubic ``V(h)`` through the points, beyond the fastest point:
    ``(V_c, h_c)``, or None if the cubic has no such maximum."""
    if len(v) < 4:
        return None
    c = np.polyfit(h, v, 3)
    crit = np.roots(np.polyder(c))
    i = int(np.argmax(v))
    span = float(np.ptp(h))
    # the fold lies beyond the fastest point, on the side the branch is heading to
    heading = np.sign(h[i] - h[int(np.argmin(v))])
    best = None
    for r in crit:
        if abs(r.imag) > 1e-12:
            continue
        x = float(r.real)
        if np.polyval(np.polyder(c, 2), x) >= 0:
            continue  # a minimum
        if (x - h[i]) * heading < -0.25 * span or abs(x - h[i]) > 2 * span:
            continue
        best = (float(np.polyval(c, x)), x)
    return best


def fold_from_sqrt(v: np.ndarray, h: np.ndarray) -> tuple[float, float] | None:
    """``h = h_c + A sqrt(V_c - V) + B (V_c - V)`` fitted to the points: ``(V_c, h_c)``."""
    if len(v) < 4:
        return None
    from scipy.optimize import least_squares

    vmax = float(v.max())
    span = float(np.ptp(v))

    def resid(p: np.ndarray) -> np.ndarray:
        vc, hc, a, b = p
        return hc + a * np.sqrt(np.clip(vc - v, 0.0, None)) + b * (vc - v) - h

    best = None
    for gap in (0.02, 0.1, 0.5):  # a few starts: the fit is nonlinear in V_c
        vc0 = vmax + gap * span
        i = int(np.argmax(v))
        j = int(np.argmin(v))
        a0 = (h[j] - h[i]) / (math.sqrt(vc0 - v[j]) - math.sqrt(vc0 - v[i]))
        p0 = np.array([vc0, h[i] - a0 * math.sqrt(vc0 - v[i]), a0, 0.0])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                r = least_squares(resid, p0, bounds=([vmax, -np.inf, -np.inf, -np.inf],
                                                     [vmax + 2 * span, np.inf, np.inf,
                                                      np.inf]))
            except ValueError:
                continue
        if r.success and (best is None or r.cost < best.cost):
            best = r
    if best is None or best.x[0] >= vmax + 1.99 * span:
        return None
    return float(best.x[0]), float(best.x[1])


def fold_from_rates(v: np.ndarray, rate: np.ndarray) -> float | None:
    """Zero of ``rate^2`` linear in ``V`` through the two points nearest the fold."""
    ok = np.isfinite(rate) & (rate > 0)
    v, rate = v[ok], rate[ok]
    if len(v) < 2:
        return None
    order = np.argsort(v)[-2:]
    v2, r2 = v[order], rate[order] ** 2
    if not r2[1] < r2[0]:
        return None  # not slowing down yet
    return float(v2[1] + r2[1] * (v2[1] - v2[0]) / (r2[0] - r2[1]))


def fold_estimate(v: Sequence[float], h: Sequence[float], rate: Sequence[float | None],
                  v_lo: float | None = None, v_hi: float | None = None) -> FoldEstimate:
    """Combine the estimators over steady points ``(v, h, rate)`` (see the module docstring)
    and the bracket: ``v_lo`` the fastest steady run, ``v_hi`` the slowest run that left the
    branch. The branch fits use the points within NEAR of ``v_lo``; an estimate outside
    ``[v_lo, v_hi]`` is rejected (listed in ``note``). The interval holds every accepted
    estimate, the rate's zero with an error as large as its extrapolation (``V_c - v_lo``),
    cut to the bracket; ``uncertainty`` is its larger half about ``velocity``."""
    va = np.asarray(v, float)
    ha = np.asarray(h, float)
    ra = np.asarray([np.nan if x is None else x for x in rate], float)
    order = np.argsort(va)
    va, ha, ra = va[order], ha[order], ra[order]
    lo = v_lo if v_lo is not None else (float(va.max()) if len(va) else None)
    hi = v_hi
    if lo is None:
        return FoldEstimate(None, None, {}, None, 0, "no steady points")
    near = va >= (1 - NEAR) * lo
    vn, hn = va[near][-FIT_POINTS:], ha[near][-FIT_POINTS:]
    est: dict[str, float] = {}
    heights = {}
    for name, fun in (("cubic", fold_from_cubic), ("sqrt", fold_from_sqrt)):
        got = fun(vn, hn)
        if got is not None:
            est[name], heights[name] = got
    r = fold_from_rates(va, ra)
    if r is not None:
        est["rate"] = r
    ok = {k: x for k, x in est.items() if x >= lo and (hi is None or x <= hi)}
    rejected = sorted(set(est) - set(ok))
    note = f"outside [v_lo, v_hi]: {', '.join(rejected)}" if rejected else ""
    if not ok:
        return FoldEstimate(None, None, est, None, int(near.sum()), note or "no estimate yet")
    # the branch fits are the more accurate; the rate's zero is a check
    branch = [ok[k] for k in ("cubic", "sqrt") if k in ok]
    centre = float(np.mean(branch)) if branch else ok["rate"]
    # every estimate's interval: a point for the branch fits; the rate's zero, a secant
    # extrapolation, is given an error as large as the distance it extrapolates
    a, b = min(ok.values()), max(ok.values())
    if "rate" in ok:
        a, b = min(a, lo), max(b, 2 * ok["rate"] - lo)
    if hi is not None:
        b = min(b, hi)
    hc = [heights[k] for k in heights if k in ok]
    return FoldEstimate(centre, float(max(centre - a, b - centre)), est,
                        float(np.mean(hc)) if hc else None, int(near.sum()), note)


#: Passages used: the runs within this relative distance above the slowest-passing one.
PASSAGE_NEAR = 0.12
#: ... at most this many (the nearest to the fold).
PASSAGE_POINTS = 3
#: Smallest relative uncertainty claimed for a fold from passages.
PASSAGE_FLOOR = 1e-3
#: A line through two passages: its uncertainty, as a fraction of its extrapolation.
PASSAGE_LINE_ERROR = 0.1


@dataclass(frozen=True)
class PassageEstimate:
    """The fold from runs above it: each crosses the ghost of the steady state at a
    slowest speed ``|a| (V - V_c)`` (:class:`evolver_wrap.relaxation.Passage`)."""

    velocity: float
    uncertainty: float  #: largest distance of the other fits' zeros from ``velocity``
    estimates: dict[str, float]  #: zero of each fit
    velocities: list[float]  #: the passages used
    speeds: list[float]

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _zero_of_line(v: np.ndarray, s: np.ndarray) -> float | None:
    c = np.polyfit(v, s, 1)
    return float(-c[1] / c[0]) if c[0] > 0 else None


def passage_line(v: Sequence[float], speed: Sequence[float]) -> float | None:
    """The zero of the line through the two passages nearest the fold, however far they are
    (to steer a search; :func:`fold_from_passages` for the estimate)."""
    if len(v) < 2:
        return None
    order = np.argsort(np.asarray(v, float))[:2]
    va, sa = np.asarray(v, float)[order], np.asarray(speed, float)[order]
    return _zero_of_line(va, sa) if sa[1] > sa[0] else None


def fold_from_passages(v: Sequence[float], speed: Sequence[float],
                       v_lo: float | None = None) -> PassageEstimate | None:
    """The zero of the slowest passage speed against V (linear, with its curvature measured
    when three runs are near enough): None with fewer than two interior passages within
    PASSAGE_NEAR of the nearest, or when the speeds do not fall towards the fold.

    With three points the estimate is the zero of the least-squares line through them; the
    uncertainty is the largest distance from it of the other fits' zeros (the lines through
    the nearest and the farther pair, the quadratic through all three: the curvature's
    effect, measured), and at least PASSAGE_LINE_ERROR of the extrapolation from the
    nearest passage (the dry A_b 0.074 through passages 8-15 % past its fold: lines within
    0.05 % of each other, 0.18 % below the theory's). (The quadratic is not the estimate:
    8-14 % past the fold of the dry A_b 0.131 it put it 0.29 % low where the lines were
    within -0.05 … +0.1 % of the theory; the speed is that close to linear there, and a
    parabola through three such points extrapolates their scatter.) With two points:
    the line's zero, its uncertainty PASSAGE_LINE_ERROR of its extrapolation (on the dry
    lenses the line's error is 1-3 % of extrapolations of 1.3-14 %, docs/sweeps.md). Every
    uncertainty is at least
    PASSAGE_FLOOR of the estimate: the lines' zeros scatter by 0.03-0.05 % about the
    theory's fold even when the nearest run is within 0.5 % of it (the simulation's own
    resolution)."""
    va, sa = np.asarray(v, float), np.asarray(speed, float)
    order = np.argsort(va)
    va, sa = va[order], sa[order]
    if len(va) < 2:
        return None
    near = va <= va[0] * (1 + PASSAGE_NEAR)
    va, sa = va[near][:PASSAGE_POINTS], sa[near][:PASSAGE_POINTS]
    if len(va) < 2 or not np.all(np.diff(sa) > 0):
        return None
    est: dict[str, float] = {}
    z12 = _zero_of_line(va[:2], sa[:2])
    if z12 is None:
        return None
    est["line_nearest"] = z12
    if len(va) == 3:
        z23 = _zero_of_line(va[1:], sa[1:])
        z123 = _zero_of_line(va, sa)
        if z23 is not None:
            est["line_farther"] = z23
        if z123 is not None:
            est["line_all"] = z123
        c = np.polyfit(va, sa, 2)
        roots = [float(r.real) for r in np.roots(c) if abs(r.imag) < 1e-12 and r.real < va[0]]
        if roots:
            est["quadratic"] = max(roots)
    centre = est.get("line_all", z12)
    if not centre < va[0] or (v_lo is not None and centre < v_lo):
        return None
    u = max(PASSAGE_LINE_ERROR * (va[0] - centre), PASSAGE_FLOOR * centre)
    if len(va) == 3:
        u = max(u, *(abs(x - centre) for x in est.values()))
    return PassageEstimate(float(centre), float(u), est, [float(x) for x in va],
                           [float(x) for x in sa])
