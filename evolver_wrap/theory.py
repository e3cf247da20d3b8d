"""Steady-state theory of a dry lens bubble on a channel wall in a 2D viscous froth.

Pure numpy/scipy (no Surface Evolver). Used to check and interpret the simulations.

Conventions (dimensionless: film tension 1, drag coefficient 1)
---------------------------------------------------------------
* Channel ``0 < y < H`` (``H = width``, default 1); the lens sits on the wall ``y = 0``;
  the flow, and the steady translation at speed ``V``, are in ``+x``.
* Three films meet at the triple junction ``J = (0, h)`` (the frame of all returned
  shapes has ``x_J = 0``):

  ==========  ==========================  ==============  ==============
  film        traversed                   left region     right region
  ==========  ==========================  ==============  ==============
  spanning    J -> top wall ``y = H``     driving (P_d)   downstream (0)
  upstream    upstream foot -> J          driving (P_d)   lens (P_l)
  downstream  J -> downstream foot        downstream (0)  lens (P_l)
  ==========  ==========================  ==============  ==============

* Every film point obeys the viscous froth law ``dP - C = v_n``. With the tangent angle
  ``psi(s)`` (measured counter-clockwise from ``+x``) along the traversal direction and the
  left normal ``m = (-sin psi, cos psi)``, a film translating at ``V`` in ``+x`` satisfies

      d psi / d s = (P_left - P_right) - V sin(psi)

  (pressure pushes towards the lower pressure, tension towards the centre of curvature,
  drag ``-v_n n`` per unit length with ``v_n = V n_x``). ``psi' `` depends on ``psi`` only,
  so ``psi`` is monotone on every film.
* Boundary conditions: the films meet both walls at 90 degrees; the three films meet at J
  at 120 degrees (equal tensions), so with ``theta`` the spanning-film angle at J the
  upstream film arrives at J with angle ``theta - pi/3`` and the downstream film leaves J
  with angle ``theta - 2 pi/3``; the lens area is ``area``.
* ``phi = pi/2 - theta`` is the turning angle of the spanning film (angle between its end
  tangents), positive when the junction lags behind (is upstream of) the film's top.
* Global x-force balance (a consequence of the equations, tested): the driving pressure on
  the channel cross-section balances the total drag, ``P_d H = V sum_films int n_x^2 ds``.
  Hence at small ``V``, ``P_d = D0 V / H`` with the static drag coefficient ``D0``.
* At ``V = 0`` the lens is two circular arcs of radius ``2h/sqrt(3)`` with centres on the
  wall, ``P_l = sqrt(3)/(2h)``, ``P_d = 0``, ``area = LENS_AREA_COEFF h^2``.

Critical velocity
-----------------
Following the branch of steady states from ``V = 0`` (pseudo-arclength continuation in
``V``), ``h`` decreases monotonically and ``V`` reaches a maximum ``V_c``: a fold
(saddle-node) of the solution branch. Above ``V_c`` there is no steady state. Past the
fold the (unstable) branch returns to lower ``V`` and ends where ``h -> 0`` and
``phi -> pi/3``: there the downstream (leading) lens film shrinks to zero length and the
spanning film reaches the wall, i.e. detaches from the lens. So the fold, not the
vanishing of the leading film, is what bounds the steady range.

Formulations (``method=``)
--------------------------
``"quadrature"`` (default)
    The tangent angle is the independent variable: on each film ``psi`` runs over a known
    interval, ``ds = dpsi / psi'(psi)``, and the positions and area follow by spectral
    (Chebyshev) quadrature. Four unknowns ``(phi, l, h, P_l)`` with
    ``P_d = V + phi / l`` (a parametrisation regular at ``V = 0``) and four conditions
    (the three films' vertical extents and the lens area), solved by Newton's method.
``"shooting"``
    Arc length as the independent variable: the ODEs ``(psi, x, y, area)'`` of the three
    films are integrated from J with :func:`scipy.integrate.solve_ivp` (DOP853) and seven
    unknowns ``(theta, h, P_d, P_l, L_span, L_up, L_down)`` are solved for the seven wall
    and area conditions. Its initial guess is the quadrature solution (the equations are
    independent; tests also start it from the static lens), and it uses the critical
    velocity from the quadrature branch to decide that there is no steady state.

No steady state
---------------
:func:`steady_lens` does *not* raise above ``V_c``: it returns a :class:`LensSteadyState`
with ``converged=False``, ``status="no_steady_state"``, a ``message`` and NaN numbers, so
that grids of velocities need no ``try``. Invalid input raises :class:`ValueError`.
"""

from __future__ import annotations

import cmath
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.polynomial import chebyshev as _cheb
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

__all__ = [
    "LENS_AREA_COEFF",
    "CriticalVelocity",
    "LensSteadyState",
    "NoSteadyState",
    "critical_velocity",
    "static_drag_coefficient",
    "static_lens",
    "steady_lens",
]

#: Area of the static dry lens divided by ``h**2`` (two 60-degree arcs on the wall).
LENS_AREA_COEFF = 4.0 * math.pi / 9.0 - 1.0 / math.sqrt(3.0)

_PI3 = math.pi / 3.0
_HALF_PI = math.pi / 2.0
_FILMS = ("spanning", "upstream", "downstream")

Method = Literal["quadrature", "shooting"]


class NoSteadyState(ValueError):
    """No steady state exists for the requested parameters (``V`` above ``V_c``).

    Not raised by :func:`steady_lens` (which returns ``converged=False``); raised by
    :meth:`LensSteadyState.require` for callers that prefer an exception.
    """


class _SolveError(RuntimeError):
    """Internal: a Newton solve failed (never leaks out of the public functions)."""


# ---------------------------------------------------------------------------------------
# Result types
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LensSteadyState:
    """A steady translating lens (or the report that none exists).

    Attributes
    ----------
    height:
        ``h``, height of the triple junction above the lens's wall.
    drive_pressure, lens_pressure:
        ``P_d`` and ``P_l`` (downstream gas at pressure 0).
    phi:
        Turning angle of the spanning film (radians), positive when J lags behind its top.
    velocity, area, width:
        The input ``V``, lens area and channel width ``H``.
    film_lengths:
        ``{"spanning", "upstream", "downstream"}`` arc lengths.
    films:
        Same keys, ``(N, 2)`` arrays of ``(x, y)`` points with J at ``x = 0``; spanning
        J -> top, upstream foot -> J, downstream J -> foot.
    junction_angles:
        Directions (radians from ``+x``) of the three films leaving J; pairwise 120 deg.
    converged, status, message, method:
        ``status`` is ``"ok"`` or ``"no_steady_state"``.
    """

    height: float
    drive_pressure: float
    lens_pressure: float
    phi: float
    velocity: float
    area: float
    width: float
    film_lengths: dict[str, float]
    films: dict[str, np.ndarray] = field(repr=False)
    junction_angles: dict[str, float]
    converged: bool
    status: str = "ok"
    message: str = ""
    method: str = "quadrature"

    def as_dict(self) -> dict[str, float | bool | str]:
        """Scalars only: the main numbers, ``length_<film>`` and ``angle_<film>``."""
        out: dict[str, float | bool | str] = {
            "height": self.height,
            "drive_pressure": self.drive_pressure,
            "lens_pressure": self.lens_pressure,
            "phi": self.phi,
            "velocity": self.velocity,
            "area": self.area,
            "width": self.width,
            "converged": self.converged,
            "status": self.status,
            "method": self.method,
        }
        for name in _FILMS:
            out[f"length_{name}"] = self.film_lengths.get(name, math.nan)
            out[f"angle_{name}"] = self.junction_angles.get(name, math.nan)
        return out

    def require(self) -> LensSteadyState:
        """Return ``self`` if converged, else raise :class:`NoSteadyState`."""
        if not self.converged:
            raise NoSteadyState(self.message)
        return self


@dataclass(frozen=True)
class CriticalVelocity:
    """The end of the steady branch followed from ``V = 0``.

    ``kind`` is ``"fold"`` (maximum of ``V`` along the branch: saddle-node) or
    ``"boundary"`` (the branch left the physically admissible set first); ``reason``
    explains it in words. The other fields are the state at ``V = velocity``.
    """

    velocity: float
    height: float
    phi: float
    drive_pressure: float
    lens_pressure: float
    area: float
    width: float
    kind: str
    reason: str


# ---------------------------------------------------------------------------------------
# Chebyshev quadrature on u in [0, 1]
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Cheb:
    """Chebyshev-Lobatto nodes ``u`` on [0, 1] and the cumulative-integral matrix ``Q``.

    ``(Q @ f)[j] = int_0^{u_j} f du`` for the interpolant of ``f``; ``w = Q[-1]``.
    """

    u: np.ndarray
    Q: np.ndarray
    w: np.ndarray


@lru_cache(maxsize=8)
def _chebyshev(n: int) -> _Cheb:
    t = np.cos(np.pi * np.arange(n) / (n - 1))[::-1]
    vander = _cheb.chebvander(t, n - 1)
    integ = np.zeros((n + 1, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        integ[:, j] = _cheb.chebint(e, lbnd=-1.0)
    q = 0.5 * _cheb.chebvander(t, n) @ integ @ np.linalg.inv(vander)
    q[0] = 0.0
    return _Cheb(u=0.5 * (t + 1.0), Q=q, w=q[-1].copy())


# ---------------------------------------------------------------------------------------
# Quadrature formulation: unknowns x = (phi, ell, h, P_l), P_d = V + phi/ell
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _QFilms:
    """Tangent angles and ``ds/dt`` at the quadrature nodes of each film, and ``P_d``."""

    pd: float
    psi: dict[str, np.ndarray]
    dsdu: dict[str, np.ndarray]


def _graded(t: np.ndarray, psi0: float, dpsi: float, a: float, v: float):
    """Map ``t in [0, 1] -> u in [0, 1]`` (``psi = psi0 + dpsi u``) graded at a near pole.

    ``ds/dpsi = 1/(a - V sin psi)`` has poles where ``sin psi = a/V``; near the fold one
    lies just outside the angle interval (a lens film nearly straight at J). The sinh map
    ``u = eps sinh(beta t)``, ``beta = asinh(1/eps)`` (``eps`` = pole distance in ``u``)
    keeps the Chebyshev quadrature spectrally accurate. Returns ``(u, du/dt)``.
    """
    if v == 0.0 or dpsi == 0.0:
        return t, np.ones_like(t)
    base = cmath.asin(a / v)
    d0 = d1 = math.inf
    for k in (-1, 0, 1):
        for c in (base + 2 * math.pi * k, math.pi - base + 2 * math.pi * k):
            us = (c - psi0) / dpsi
            d0, d1 = min(d0, abs(us)), min(d1, abs(us - 1.0))
    eps = min(d0, d1)
    if eps > 1e3:
        return t, np.ones_like(t)
    beta = math.asinh(1.0 / eps)
    if d0 <= d1:
        return eps * np.sinh(beta * t), eps * beta * np.cosh(beta * t)
    return 1.0 - eps * np.sinh(beta * (1.0 - t)), eps * beta * np.cosh(beta * (1.0 - t))


def _quad_films(x: np.ndarray, v: float, cheb: _Cheb) -> _QFilms:
    phi, ell, _h, pl = (float(c) for c in x)
    pd = v + phi / ell
    t = cheb.u
    # Spanning film: psi = pi/2 - phi w (w = 1 - u); psi' = P_d - V sin psi
    # = phi/ell + V (1 - cos(phi w)), so ds/du = phi / psi' = ell / (1 + ell V q) with
    # q = (1 - cos(phi w))/phi, regular at phi = 0.
    u, dudt = _graded(t, _HALF_PI - phi, phi, pd, v)
    w = 1.0 - u
    q = 0.5 * phi * w**2 * np.sinc(0.5 * phi * w / np.pi) ** 2
    ds_span = dudt * ell / (1.0 + ell * v * q)
    psi_span = _HALF_PI - phi * w
    # Upstream film (foot -> J): psi from pi/2 down to pi/6 - phi.
    turn_up = _PI3 + phi
    u, dudt = _graded(t, _HALF_PI, -turn_up, pd - pl, v)
    psi_up = _HALF_PI - turn_up * u
    ds_up = -dudt * turn_up / (pd - pl - v * np.sin(psi_up))
    # Downstream film (J -> foot): psi from -pi/6 - phi down to -pi/2.
    turn_dn = _PI3 - phi
    u, dudt = _graded(t, -math.pi / 6.0 - phi, -turn_dn, -pl, v)
    psi_dn = -math.pi / 6.0 - phi - turn_dn * u
    ds_dn = -dudt * turn_dn / (-pl - v * np.sin(psi_dn))
    return _QFilms(
        pd=pd,
        psi={"spanning": psi_span, "upstream": psi_up, "downstream": psi_dn},
        dsdu={"spanning": ds_span, "upstream": ds_up, "downstream": ds_dn},
    )


def _quad_residual(x: np.ndarray, v: float, area: float, width: float, cheb: _Cheb) -> np.ndarray:
    """Spanning rise ``H - h``, upstream rise ``h``, downstream drop ``h``, lens area."""
    h = float(x[2])
    f = _quad_films(x, v, cheb)
    ps, pu, pdn = f.psi["spanning"], f.psi["upstream"], f.psi["downstream"]
    ss, su, sd = f.dsdu["spanning"], f.dsdu["upstream"], f.dsdu["downstream"]
    y_up = cheb.Q @ (np.sin(pu) * su)
    y_dn = h + cheb.Q @ (np.sin(pdn) * sd)
    lens = cheb.w @ (y_up * np.cos(pu) * su) + cheb.w @ (y_dn * np.cos(pdn) * sd)
    return np.array(
        [
            cheb.w @ (np.sin(ps) * ss) - (width - h),
            y_up[-1] - h,
            y_dn[-1],
            lens - area,
        ]
    )


def _sin_range(a: float, b: float) -> tuple[float, float]:
    """Min and max of ``sin`` over the interval between ``a`` and ``b``."""
    lo, hi = min(a, b), max(a, b)
    vals = [math.sin(lo), math.sin(hi)]
    k0 = math.ceil((lo - _HALF_PI) / math.pi)
    k1 = math.floor((hi - _HALF_PI) / math.pi)
    for k in range(k0, min(k1, k0 + 2) + 1):
        vals.append(math.sin(_HALF_PI + k * math.pi))
    return min(vals), max(vals)


def _quad_inadmissible(x: np.ndarray, v: float, width: float, cheb: _Cheb) -> str | None:
    """Why ``x`` is not a physical lens (``None`` if it is)."""
    phi, ell, h, pl = (float(c) for c in x)
    if not np.all(np.isfinite(x)):
        return "non-finite unknowns"
    if h <= 0.0:
        return "the junction reaches the wall (h -> 0)"
    if h >= width:
        return "the junction reaches the top wall"
    if phi >= _PI3:
        return "the downstream (leading) lens film shrinks to zero turning (phi -> pi/3)"
    if phi <= -_PI3:
        return "the upstream lens film shrinks to zero turning (phi -> -pi/3)"
    if abs(phi) >= _HALF_PI or ell <= 0.0:
        return "the spanning film cannot reach the top wall"
    wq = 0.5 * phi * np.sinc(0.5 * phi / np.pi) ** 2
    if 1.0 + ell * v * wq <= 0.0:
        return "the spanning film becomes infinitely long"
    pd = v + phi / ell
    s_lo, s_hi = _sin_range(_HALF_PI, math.pi / 6.0 - phi)
    if pd - pl - v * s_lo >= 0.0:
        return "the upstream lens film becomes infinitely long (its curvature vanishes)"
    s_lo, s_hi = _sin_range(-math.pi / 6.0 - phi, -_HALF_PI)
    if -pl - v * s_lo >= 0.0:
        return "the downstream lens film becomes infinitely long (its curvature vanishes)"
    f = _quad_films(x, v, cheb)
    y_up = cheb.Q @ (np.sin(f.psi["upstream"]) * f.dsdu["upstream"])
    y_dn = h + cheb.Q @ (np.sin(f.psi["downstream"]) * f.dsdu["downstream"])
    tol = 1e-12 * width
    if y_up.max() > width + tol or y_dn.max() > width + tol:
        return "a lens film touches the top wall"
    if y_up.min() < -tol or y_dn.min() < -tol:
        return "a lens film crosses the wall"
    return None


# ---------------------------------------------------------------------------------------
# Newton solver with a finite-difference Jacobian
# ---------------------------------------------------------------------------------------


def _fd_jacobian(fun: Callable[[np.ndarray], np.ndarray], z: np.ndarray, step: float) -> np.ndarray:
    cols = []
    for i in range(z.size):
        dz = np.zeros_like(z)
        dz[i] = step * max(1.0, abs(z[i]))
        cols.append((fun(z + dz) - fun(z - dz)) / (2.0 * dz[i]))
    return np.column_stack(cols)


def _newton(
    fun: Callable[[np.ndarray], np.ndarray],
    z0: np.ndarray,
    *,
    tol: float,
    fd_step: float = 1e-6,
    max_iter: int = 40,
    max_step: float = 0.2,
    jac0: np.ndarray | None = None,
) -> np.ndarray:
    """Damped (chord-)Newton with a central-difference Jacobian.

    The Jacobian is re-evaluated only when the residual stops dropping fast. Converged when
    the step is below ``tol`` relative to ``max(1, |z|)``; raises :class:`_SolveError`.
    """
    z = np.asarray(z0, dtype=float).copy()
    with np.errstate(all="ignore"):
        r = fun(z)
        if not np.all(np.isfinite(r)):
            raise _SolveError("residual not finite at the initial guess")
        jac = jac0
        fresh = False
        for _ in range(max_iter):
            if jac is None:
                jac, fresh = _fd_jacobian(fun, z, fd_step), True
            try:
                dz = np.linalg.solve(jac, -r)
            except np.linalg.LinAlgError as exc:
                raise _SolveError("singular Jacobian") from exc
            big = np.abs(dz).max()
            if not np.isfinite(big):
                raise _SolveError("non-finite Newton step")
            if big > max_step:
                dz *= max_step / big
            lam = 1.0
            norm0 = np.abs(r).max()
            while True:
                zt = z + lam * dz
                rt = fun(zt)
                norm = np.abs(rt).max()
                if np.all(np.isfinite(rt)) and (norm < norm0 or big * lam < 1e-3 * tol):
                    break
                lam *= 0.5
                if lam < 1e-3:
                    break
            if lam < 1e-3:
                if fresh:
                    raise _SolveError("line search failed")
                jac = None  # stale Jacobian: retry with a fresh one
                continue
            z, r = zt, rt
            if np.all(np.abs(lam * dz) <= tol * np.maximum(1.0, np.abs(z))):
                return z
            if lam < 1.0 or norm > 0.1 * norm0:
                jac = None
            else:
                fresh = False
    raise _SolveError("Newton iteration did not converge")


# ---------------------------------------------------------------------------------------
# Static lens and initial data
# ---------------------------------------------------------------------------------------


def _real(name: str, value: object) -> float:
    """``float(value)`` for real numbers (incl. numpy scalars), else a ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


def _check_width(width: float) -> float:
    width = _real("width", width)
    if width <= 0.0:
        raise ValueError(f"width must be > 0, got {width!r}")
    return width


def _check_area(area: float, width: float) -> float:
    area = _real("area", area)
    amax = LENS_AREA_COEFF * width**2
    if not 0.0 < area < amax:
        raise ValueError(
            f"area must satisfy 0 < area < {amax:.6g} (= LENS_AREA_COEFF*width**2, the "
            f"largest static lens that fits the channel), got {area!r}"
        )
    return area


def _check_velocity(velocity: float) -> float:
    velocity = _real("velocity", velocity)
    if velocity < 0.0:
        raise ValueError(f"velocity must be >= 0 (flow in +x), got {velocity!r}")
    return velocity


def _check_rtol(rtol: float) -> float:
    rtol = _real("rtol", rtol)
    if not 1e-14 <= rtol <= 1e-3:
        raise ValueError(f"rtol must be in [1e-14, 1e-3], got {rtol!r}")
    return rtol


def static_lens(area: float, *, width: float = 1.0) -> tuple[float, float]:
    """Exact static lens: ``(h, P_l) = (sqrt(area / LENS_AREA_COEFF), sqrt(3) / (2 h))``."""
    width = _check_width(width)
    area = _check_area(area, width)
    h = math.sqrt(area / LENS_AREA_COEFF)
    return h, math.sqrt(3.0) / (2.0 * h)


def static_drag_coefficient(area: float, *, width: float = 1.0) -> float:
    """``D0 = sum int n_x^2 ds`` of the static lens, so that ``dP_d/dV = D0/H`` at ``V = 0``.

    Straight spanning film ``H - h`` plus two arcs of radius ``R = 2h/sqrt(3)`` each
    contributing ``R (pi/6 + sqrt(3)/8)``.
    """
    h, _ = static_lens(area, width=width)
    radius = 2.0 * h / math.sqrt(3.0)
    return (width - h) + 2.0 * radius * (math.pi / 6.0 + math.sqrt(3.0) / 8.0)


def _static_x(area: float, width: float) -> np.ndarray:
    h = math.sqrt(area / LENS_AREA_COEFF)
    return np.array([0.0, width - h, h, math.sqrt(3.0) / (2.0 * h)])


# ---------------------------------------------------------------------------------------
# Branch following (pseudo-arclength) and the fold
# ---------------------------------------------------------------------------------------

_BRANCH_N = 48
_MAX_N = 1024
_BRANCH_TOL = 1e-11


@dataclass(frozen=True)
class _Branch:
    """Pre-fold part of the branch: increasing ``v`` and the unknowns ``x`` (M, 4)."""

    v: np.ndarray
    x: np.ndarray
    vc: float
    xc: np.ndarray
    kind: str
    reason: str


def _tangent(jac: np.ndarray, prev: np.ndarray) -> np.ndarray:
    t = np.linalg.solve(np.vstack([jac, prev]), np.r_[np.zeros(jac.shape[0]), 1.0])
    t /= np.linalg.norm(t)
    return t if t @ prev > 0 else -t


def _solve_at_height(
    h: float, guess: np.ndarray, area: float, width: float, cheb: _Cheb, tol: float
) -> np.ndarray:
    """Solve for ``(phi, ell, P_l, V)`` at fixed ``h``; returns ``z = (phi, ell, h, P_l, V)``."""

    def fun(y: np.ndarray) -> np.ndarray:
        return _quad_residual(np.array([y[0], y[1], h, y[2]]), y[3], area, width, cheb)

    y = _newton(fun, np.array([guess[0], guess[1], guess[3], guess[4]]), tol=tol)
    return np.array([y[0], y[1], h, y[2], y[3]])


@lru_cache(maxsize=64)
def _branch(area: float, width: float) -> _Branch:
    """Follow the steady branch from the static lens until the fold (or a boundary)."""
    cheb = _chebyshev(_BRANCH_N)

    def fz(z: np.ndarray) -> np.ndarray:
        return _quad_residual(z[:4], z[4], area, width, cheb)

    z = np.r_[_static_x(area, width), 0.0]
    t = _tangent(_fd_jacobian(fz, z, 1e-6), np.array([0.0, 0.0, 0.0, 0.0, 1.0]))
    zs, ts = [z], [t]
    ds, ds_max = 0.05, 0.25 * math.sqrt(width)
    boundary: str | None = None
    for _ in range(2000):
        zp = z + ds * t

        def aug(
            y: np.ndarray, z0: np.ndarray = z, t0: np.ndarray = t, ds0: float = ds
        ) -> np.ndarray:
            return np.r_[fz(y), t0 @ (y - z0) - ds0]

        try:
            zn = _newton(aug, zp, tol=_BRANCH_TOL)
            bad = _quad_inadmissible(zn[:4], zn[4], width, cheb)
            if np.linalg.norm(zn - zp) > 0.5 * ds + 1e-9:
                raise _SolveError("corrector went too far")
        except _SolveError:
            bad, zn = "solver failure", None
        if bad is not None:
            ds *= 0.5
            if ds < 1e-9 * width:
                boundary = bad
                break
            continue
        tn = _tangent(_fd_jacobian(fz, zn, 1e-6), t)
        z, t = zn, tn
        if t[4] <= 0.0:
            break
        zs.append(z)
        ts.append(t)
        ds = min(1.5 * ds, ds_max)
    else:  # pragma: no cover - the branch always ends well before 2000 steps
        raise RuntimeError("branch following did not terminate")

    if boundary is None:
        # Fold between zs[-1] (dV/ds > 0) and z (dV/ds < 0): maximise V(h) in between.
        h_hi, h_lo = zs[-1][2], z[2]
        warm = [zs[-1]]

        def neg_v(h: float) -> float:
            zz = _solve_at_height(h, warm[-1], area, width, cheb, _BRANCH_TOL)
            warm.append(zz)
            return -zz[4]

        lo, hi = min(h_lo, h_hi), max(h_lo, h_hi)
        n = _BRANCH_N
        zc = None
        while True:
            # The lens films become nearly straight near J close to the fold (a pole of
            # ds/dpsi just outside the angle interval), so refine the quadrature until V_c
            # is stable.
            res = minimize_scalar(neg_v, bounds=(lo, hi), method="bounded", options={"xatol": 1e-8})
            zn = _solve_at_height(float(res.x), warm[-1], area, width, cheb, _BRANCH_TOL)
            done = zc is not None and abs(zn[4] - zc[4]) <= 1e-11 * max(1.0, zn[4])
            zc = zn
            if done or n >= _MAX_N:
                break
            n *= 2
            cheb = _chebyshev(n)
            warm.append(zc)
            lo, hi = max(lo, zc[2] - 2e-3), min(hi, zc[2] + 2e-3)
        kind = "fold"
        reason = (
            "fold (saddle-node) of the steady branch: V is maximal along the branch "
            "(dV/dh = 0); no steady state for larger V. Beyond the fold the branch is "
            "unstable and runs back to smaller V until h -> 0 and phi -> pi/3, where the "
            "downstream (leading) lens film shrinks to zero length and the spanning film "
            "detaches."
        )
    else:
        zc = zs[-1]
        kind = "boundary"
        reason = f"the steady branch leaves the admissible set: {boundary}"
    pts = np.array([*zs, zc]) if zc[4] > zs[-1][4] else np.array(zs)
    return _Branch(v=pts[:, 4], x=pts[:, :4], vc=float(zc[4]), xc=zc[:4], kind=kind, reason=reason)


# ---------------------------------------------------------------------------------------
# Solves at given V
# ---------------------------------------------------------------------------------------


def _guess_from_branch(br: _Branch, v: float) -> np.ndarray:
    return np.array([np.interp(v, br.v, br.x[:, k]) for k in range(4)])


def _solve_quadrature(
    area: float, v: float, width: float, rtol: float, br: _Branch
) -> tuple[np.ndarray, _Cheb]:
    """Solve at fixed ``v`` on the stable (pre-fold) branch, refining the quadrature."""
    guess = _guess_from_branch(br, v)
    n = 32
    while True:
        cheb = _chebyshev(n)

        def fun(x: np.ndarray, c: _Cheb = cheb) -> np.ndarray:
            return _quad_residual(x, v, area, width, c)

        x: np.ndarray | None
        try:
            x = _newton(fun, guess, tol=rtol)
            ok = _quad_inadmissible(x, v, width, cheb) is None and x[2] >= br.xc[2] - 1e-6
        except _SolveError:
            x, ok = None, False
        if not ok:
            # Near the fold: parametrise by h instead, bisecting on the stable side.
            x = _solve_near_fold(area, v, width, rtol, br, cheb)
        fine = _chebyshev(2 * n)
        if np.abs(_quad_residual(x, v, area, width, fine)).max() <= 0.1 * rtol or n >= _MAX_N:
            return x, cheb
        guess, n = x, 2 * n


def _solve_near_fold(
    area: float, v: float, width: float, rtol: float, br: _Branch, cheb: _Cheb
) -> np.ndarray:
    """Find ``h`` in ``[h_c, h_k]`` with ``V(h) = v`` by bisection (robust at a fold)."""
    k = max(int(np.searchsorted(br.v, v)) - 1, 0)
    z_hi = np.r_[br.x[k], br.v[k]]  # V(h_hi) <= v
    z_lo = np.r_[br.xc, br.vc]  # V(h_lo) = V_c >= v
    if v >= br.vc:
        return br.xc.copy()
    a, b = z_lo[2], z_hi[2]
    fa = z_lo[4] - v
    za, zb = z_lo, z_hi
    for _ in range(200):
        m = 0.5 * (a + b)
        zm = _solve_at_height(m, za if abs(m - a) < abs(m - b) else zb, area, width, cheb, rtol)
        fm = zm[4] - v
        if abs(fm) <= rtol * max(1.0, v) or abs(b - a) < 1e-15:
            break
        if (fm > 0) == (fa > 0):
            a, fa, za = m, fm, zm
        else:
            b, zb = m, zm
    x0 = zm[:4]

    def fun(x: np.ndarray) -> np.ndarray:
        return _quad_residual(x, v, area, width, cheb)

    try:  # polish at fixed V (fine unless within ~rtol of the fold)
        x = _newton(fun, x0, tol=rtol)
        if abs(x[2] - x0[2]) < 1e-3:
            return x
    except _SolveError:
        pass
    return x0


def _quad_state(x: np.ndarray, v: float, area: float, width: float, cheb: _Cheb) -> LensSteadyState:
    phi, _ell, h, pl = (float(c) for c in x)
    f = _quad_films(x, v, cheb)
    films: dict[str, np.ndarray] = {}
    lengths: dict[str, float] = {}
    for name in _FILMS:
        psi, ds = f.psi[name], f.dsdu[name]
        xs = cheb.Q @ (np.cos(psi) * ds)
        ys = cheb.Q @ (np.sin(psi) * ds)
        if name == "upstream":
            xs, ys = xs - xs[-1], ys - ys[-1] + h
        else:
            ys = ys + h
        films[name] = np.column_stack([xs, ys])
        lengths[name] = float(cheb.w @ ds)
    return _make_state(h, f.pd, pl, phi, v, area, width, lengths, films, "quadrature")


def _make_state(
    h: float,
    pd: float,
    pl: float,
    phi: float,
    v: float,
    area: float,
    width: float,
    lengths: dict[str, float],
    films: dict[str, np.ndarray],
    method: str,
) -> LensSteadyState:
    theta = _HALF_PI - phi
    angles = {
        "spanning": theta,
        "upstream": theta + 2.0 * _PI3,
        "downstream": theta - 2.0 * _PI3,
    }
    return LensSteadyState(
        height=h,
        drive_pressure=pd,
        lens_pressure=pl,
        phi=phi,
        velocity=v,
        area=area,
        width=width,
        film_lengths=lengths,
        films=films,
        junction_angles=angles,
        converged=True,
        method=method,
    )


def _failed_state(area: float, v: float, width: float, method: str, status: str, msg: str):
    nan = math.nan
    return LensSteadyState(
        height=nan,
        drive_pressure=nan,
        lens_pressure=nan,
        phi=nan,
        velocity=v,
        area=area,
        width=width,
        film_lengths={k: nan for k in _FILMS},
        films={k: np.empty((0, 2)) for k in _FILMS},
        junction_angles={k: nan for k in _FILMS},
        converged=False,
        status=status,
        message=msg,
        method=method,
    )


# ---------------------------------------------------------------------------------------
# Shooting formulation: z = (theta, h, P_d, P_l, L_span, L_up, L_down)
# ---------------------------------------------------------------------------------------


def _shoot_film(
    psi0: float, y0: float, length: float, dp: float, v: float, rtol: float, n_out: int = 0
):
    """Integrate ``(psi, x, y, int y dx)`` over signed arc length ``length`` from J.

    ``d psi/ds = dp - V sin psi`` with ``dp = P_left - P_right`` of the film's traversal
    direction (a negative ``length`` integrates backwards, as for the upstream film).
    """

    def rhs(_s: float, q: np.ndarray) -> np.ndarray:
        c, s = math.cos(q[0]), math.sin(q[0])
        return np.array([length * (dp - v * s), length * c, length * s, length * q[2] * c])

    t_eval = np.linspace(0.0, 1.0, n_out) if n_out else None
    sol = solve_ivp(
        rhs,
        (0.0, 1.0),
        np.array([psi0, 0.0, y0, 0.0]),
        method="DOP853",
        rtol=rtol,
        atol=1e-3 * rtol,
        t_eval=t_eval,
    )
    if not sol.success:
        raise _SolveError(f"solve_ivp failed: {sol.message}")
    return sol


def _shoot_residual(z: np.ndarray, v: float, area: float, width: float, rtol: float) -> np.ndarray:
    theta, h, pd, pl, ls, lu, ld = (float(c) for c in z)
    sp = _shoot_film(theta, h, ls, pd, v, rtol).y[:, -1]
    up = _shoot_film(theta - _PI3, h, -lu, pd - pl, v, rtol).y[:, -1]
    dn = _shoot_film(theta - 2.0 * _PI3, h, ld, -pl, v, rtol).y[:, -1]
    return np.array(
        [
            sp[0] - _HALF_PI,
            sp[2] - width,
            up[0] - _HALF_PI,
            up[2],
            dn[0] + _HALF_PI,
            dn[2],
            dn[3] - up[3] - area,  # int_J^foot y dx = -(area under the upstream film)
        ]
    )


def _solve_shooting(
    area: float, v: float, width: float, rtol: float, guess: np.ndarray
) -> LensSteadyState:
    """Shooting solve from a 7-vector guess ``(theta, h, P_d, P_l, L_s, L_u, L_d)``."""
    fd = max(1e-6, math.sqrt(rtol) * 3e-2)

    def fun(z: np.ndarray) -> np.ndarray:
        return _shoot_residual(z, v, area, width, rtol)

    z = _newton(fun, guess, tol=max(rtol, 1e-13), fd_step=fd, max_step=0.1)
    theta, h, pd, pl, ls, lu, ld = (float(c) for c in z)
    if min(ls, lu, ld, h) <= 0.0:
        raise _SolveError("shooting converged to a non-physical state")
    films: dict[str, np.ndarray] = {}
    specs = {
        "spanning": (theta, ls, pd),
        "upstream": (theta - _PI3, -lu, pd - pl),
        "downstream": (theta - 2.0 * _PI3, ld, -pl),
    }
    for name, (psi0, length, dp) in specs.items():
        sol = _shoot_film(psi0, h, length, dp, v, rtol, n_out=65)
        pts = np.column_stack([sol.y[1], sol.y[2]])
        films[name] = pts[::-1].copy() if name == "upstream" else pts
    lengths = {"spanning": ls, "upstream": lu, "downstream": ld}
    return _make_state(h, pd, pl, _HALF_PI - theta, v, area, width, lengths, films, "shooting")


def _seven_from_state(st: LensSteadyState) -> np.ndarray:
    lens = st.film_lengths
    return np.array(
        [
            _HALF_PI - st.phi,
            st.height,
            st.drive_pressure,
            st.lens_pressure,
            lens["spanning"],
            lens["upstream"],
            lens["downstream"],
        ]
    )


# ---------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------


def steady_lens(
    area: float,
    velocity: float,
    *,
    rtol: float = 1e-10,
    width: float = 1.0,
    method: Method = "quadrature",
) -> LensSteadyState:
    """Steady state of the lens of ``area`` translating at ``velocity`` (see module doc).

    The solution is the one on the branch connected to the static lens (found by
    continuation from ``V = 0``, cached per ``(area, width)``). Above the critical
    velocity the result has ``converged=False`` and ``status="no_steady_state"`` (no
    exception; use :meth:`LensSteadyState.require` to raise :class:`NoSteadyState`).

    Parameters
    ----------
    area:
        Lens area, ``0 < area < LENS_AREA_COEFF * width**2``.
    velocity:
        Translation speed ``V >= 0`` (in ``+x``, the flow direction).
    rtol:
        Relative tolerance of the Newton solve and of the quadrature / ODE integration.
    width:
        Channel width ``H > 0``.
    method:
        ``"quadrature"`` (angle parametrisation, fast) or ``"shooting"`` (``solve_ivp``).
    """
    width = _check_width(width)
    area = _check_area(area, width)
    v = _check_velocity(velocity)
    rtol = _check_rtol(rtol)
    if method not in ("quadrature", "shooting"):
        raise ValueError(f"method must be 'quadrature' or 'shooting', got {method!r}")
    br = _branch(area, width)
    if v > br.vc:
        msg = (
            f"no steady state for area={area:g}, velocity={v:g} (width={width:g}): the "
            f"critical velocity is V_c={br.vc:.8g} ({br.kind}: {br.reason})"
        )
        return _failed_state(area, v, width, method, "no_steady_state", msg)
    try:
        x, cheb = _solve_quadrature(area, v, width, rtol, br)
        state = _quad_state(x, v, area, width, cheb)
        if method == "shooting":
            state = _solve_shooting(area, v, width, rtol, _seven_from_state(state))
    except _SolveError as exc:  # pragma: no cover - not observed on the stable branch
        msg = f"solver failed for area={area:g}, velocity={v:g}: {exc}"
        return _failed_state(area, v, width, method, "solver_failure", msg)
    return state


def critical_velocity(area: float, *, tol: float = 1e-6, width: float = 1.0) -> CriticalVelocity:
    """Critical velocity ``V_c``: the end of the steady branch followed from ``V = 0``.

    The branch is followed by pseudo-arclength continuation; the end is a fold (maximum of
    ``V`` along the branch, located by maximising ``V(h)`` with the branch parametrised by
    ``h``) for all areas tried, see the module docstring. ``tol`` is the requested
    absolute accuracy of ``velocity``; the internal accuracy (~1e-10) is always better,
    so a looser ``tol`` costs nothing extra and a tighter one than 1e-9 is refused.
    Because ``V(h)`` is flat at a fold, ``height``/``phi``/pressures at the fold are only
    accurate to ~1e-6. Cached per ``(area, width)``; a cold call takes ~0.1 s.
    """
    width = _check_width(width)
    area = _check_area(area, width)
    if not 1e-9 <= _real("tol", tol) <= 1e-1:
        raise ValueError(f"tol must be in [1e-9, 0.1], got {tol!r}")
    br = _branch(area, width)
    phi, ell, h, pl = (float(c) for c in br.xc)
    return CriticalVelocity(
        velocity=br.vc,
        height=h,
        phi=phi,
        drive_pressure=br.vc + phi / ell,
        lens_pressure=pl,
        area=area,
        width=width,
        kind=br.kind,
        reason=br.reason,
    )
