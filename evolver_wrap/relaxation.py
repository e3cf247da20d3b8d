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
