"""What a run's time series says about its approach to a steady state.

Near a stable steady state the slowest mode decays as ``exp(-rate t)``, so the changes of
the height between equal time bins form a geometric sequence ``d_k ~ C r^k`` with
``r = exp(-rate w)``. Fitting ``log |d_k|`` on the run's tail gives

* ``rate``: the slowest relaxation rate. At a saddle-node fold of the steady branch it
  vanishes as ``sqrt(V_c - V)`` (critical slowing down), so ``rate**2`` is linear in ``V``
  near the fold (:func:`evolver_wrap.fold.fold_from_rates`);
* ``limit``: the steady value the run is heading for (the tail's geometric sum), which a
  run stopped by the window rule has not quite reached;
* ``trend``: ``converging`` (``|d_k|`` shrinks), ``diverging`` (``|d_k|`` grows after a
  minimum of the same sign: a run past the fold leaving the ghost of the steady state) or
  ``unclear``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

#: Width of the time bins whose mean heights are compared.
BIN = 0.05
#: Bins of the tail used for the fit (at most; at least MIN_TAIL).
TAIL = 12
MIN_TAIL = 4
#: |d| at the end this many times its minimum over the run (same sign): diverging.
DIVERGING = 1.5


@dataclass(frozen=True)
class Relaxation:
    """The tail of one time series (see the module docstring); ``None``: not measurable."""

    trend: str  #: converging | diverging | unclear
    rate: float | None  #: slowest relaxation rate (1/time), converging tails only
    limit: float | None  #: the value the series is heading for, converging tails only
    last: float | None  #: the last bin's mean
    slope: float | None  #: the last bins' d(value)/dt
    n_bins: int  #: bins in the fit
    scatter: float | None  #: rms residual of log|d_k| about the fit

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _bins(t: np.ndarray, y: np.ndarray, width: float) -> np.ndarray:
    """Means of ``y`` over consecutive bins of ``width`` in ``t`` (complete bins only)."""
    k = np.floor((t - t[0]) / width + 1e-6).astype(int)
    n = int(k[-1])  # the last bin may be incomplete: left out
    if n < 1:
        return np.asarray([])
    sums = np.bincount(k, weights=y, minlength=n + 1)[:n]
    counts = np.bincount(k, minlength=n + 1)[:n]
    return sums[counts > 0] / counts[counts > 0]


def relaxation(ts: pd.DataFrame, column: str = "height", width: float = BIN) -> Relaxation:
    """Fit the geometric tail of ``ts[column]`` (time column ``t``)."""
    none = Relaxation("unclear", None, None, None, None, 0, None)
    if ts.empty or column not in ts or len(ts) < 4:
        return none
    t, y = ts["t"].to_numpy(float), ts[column].to_numpy(float)
    hb = _bins(t, y, width)
    d = np.diff(hb)
    if len(d) < MIN_TAIL:
        return Relaxation("unclear", None, None, float(hb[-1]) if len(hb) else None, None,
                          0, None)
    last, slope = float(hb[-1]), float(d[-1] / width)
    # the tail: the last run of changes of one sign, at most TAIL bins
    sign = np.sign(d[-1])
    k = len(d) - 1
    while k > 0 and np.sign(d[k - 1]) == sign and d[k - 1] != 0:
        k -= 1
    tail = d[max(k, len(d) - TAIL):]
    same = np.abs(d[k:])
    if sign != 0 and len(same) >= 3 and same[-1] > DIVERGING * same.min() \
            and same[-1] >= same[-2] >= same[-3]:
        return Relaxation("diverging", None, None, last, slope, len(same), None)
    if len(tail) < MIN_TAIL or sign == 0:
        return Relaxation("unclear", None, None, last, slope, len(tail), None)
    x = np.arange(len(tail), dtype=float)
    logd = np.log(np.abs(tail))
    b, a = np.polyfit(x, logd, 1)
    scatter = float(np.sqrt(np.mean((logd - (a + b * x)) ** 2)))
    r = math.exp(b)
    if not r < 1:
        return Relaxation("unclear", None, None, last, slope, len(tail), scatter)
    # the rest of the geometric sequence after the last change (fitted, not raw, d_k)
    d_last = sign * math.exp(a + b * x[-1])
    limit = last + d_last * r / (1 - r)
    return Relaxation("converging", -b / width, float(limit), last, slope, len(tail),
                      scatter)


@dataclass(frozen=True)
class Passage:
    """A run past a saddle-node fold crossing the ghost of its steady state.

    Near the fold the height obeys the normal form ``dh/dt = a (V - V_c) + b (h - h_c)^2``:
    a run above the fold slows down as it passes ``h_c`` and speeds up again, and its
    slowest ``|dh/dt|`` there is ``|a| (V - V_c)``, linear in ``V`` and zero at the fold
    (:func:`evolver_wrap.fold.fold_from_passages`). Started from a steady state just below
    the fold, or far above it, the run's speed hardly changes before it speeds up
    (``interior`` False: less than PASSAGE_CONTRAST between its slowest point and its
    start, or less than PASSAGE_END to its end); its slowest speed is then the start's (or
    the cut end's), not the normal form's, and it only steers a search."""

    speed: float  #: the slowest |d(value)/dt| between the run's ends
    t: float  #: when (centre of the bin pair)
    value: float  #: the series' value there (h near h_c)
    interior: bool  #: a true minimum: both ends at least PASSAGE_CONTRAST times faster

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


#: A passage's slowest point counts as interior when the speed at the run's start is at least
#: this many times larger ...
PASSAGE_CONTRAST = 1.5
#: ... and at its end this many (a wet lens detaches, its bulk border meeting the wall's,
#: soon after the ghost, before it has sped up much: A_b 0.131, A_PB/A_b 0.01, 8-12 % past
#: the fold, ends at 1.3-1.4 times its slowest speed).
PASSAGE_END = 1.1


def passage(ts: pd.DataFrame, column: str = "height", width: float = BIN) -> Passage | None:
    """The slowest point of ``ts[column]`` over bins of ``width`` (see :class:`Passage`);
    None when the series is too short (fewer than four bins)."""
    if ts.empty or column not in ts or len(ts) < 4:
        return None
    t, y = ts["t"].to_numpy(float), ts[column].to_numpy(float)
    hb = _bins(t, y, width)
    if len(hb) < 4:
        return None
    speed = np.abs(np.diff(hb)) / width
    # the first change carries the start's own transient, the last the detachment
    i = 1 + int(np.argmin(speed[1:-1])) if len(speed) > 2 else int(np.argmin(speed))
    s = float(speed[i])
    interior = bool(speed[0] >= PASSAGE_CONTRAST * s and speed[-1] >= PASSAGE_END * s)
    return Passage(s, float(t[0] + (i + 1) * width), float((hb[i] + hb[i + 1]) / 2),
                   interior)
