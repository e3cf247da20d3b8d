"""Tests of the steady viscous-froth lens theory (``evolver_wrap.theory``).

Conventions as in the module: channel 0 < y < H, lens on y = 0, flow and translation in
+x, ``phi`` = turning angle of the spanning film (> 0 when J lags behind its top).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from evolver_wrap import theory as th
from evolver_wrap.theory import (
    LENS_AREA_COEFF,
    CriticalVelocity,
    LensSteadyState,
    NoSteadyState,
    critical_velocity,
    steady_lens,
)

A_REF = 0.205


def _film_integrals(st: LensSteadyState) -> dict[str, dict[str, float]]:
    """Independent adaptive quadrature over the tangent angle of each film.

    On a film ``dpsi/ds = dP - V sin(psi)``, so ``ds = dpsi / (dP - V sin psi)``; returns the
    length, the rise ``int sin(psi) ds`` and the drag ``int n_x^2 ds`` of each film.
    """
    v, pd, pl = st.velocity, st.drive_pressure, st.lens_pressure
    theta = st.junction_angles["spanning"]
    specs = {  # (psi at start, psi at end, P_left - P_right), in traversal order
        "spanning": (theta, math.pi / 2, pd),
        "upstream": (math.pi / 2, theta - math.pi / 3, pd - pl),
        "downstream": (theta - 2 * math.pi / 3, -math.pi / 2, -pl),
    }

    def integ(g, a: float, b: float, dp: float) -> float:
        if a == b:
            return 0.0
        val, _ = quad(lambda p: g(p) / (dp - v * math.sin(p)), a, b, epsabs=1e-14, epsrel=1e-13)
        return val

    out = {}
    for name, (a, b, dp) in specs.items():
        out[name] = {
            "length": integ(lambda p: 1.0, a, b, dp),
            "rise": integ(math.sin, a, b, dp),
            "drag": integ(lambda p: math.sin(p) ** 2, a, b, dp),
        }
    return out


def _close(st1: LensSteadyState, st2: LensSteadyState, tol: float) -> None:
    for key in ("height", "drive_pressure", "lens_pressure", "phi"):
        assert getattr(st1, key) == pytest.approx(getattr(st2, key), abs=tol), key


# --- static lens --------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["quadrature", "shooting"])
def test_static_lens_is_two_circular_arcs(method):
    st = steady_lens(A_REF, 0.0, method=method)
    assert st.converged and st.status == "ok"
    assert st.height == pytest.approx(0.50033, abs=1e-5)
    assert st.height == pytest.approx(math.sqrt(A_REF / LENS_AREA_COEFF), abs=1e-10)
    assert st.lens_pressure == pytest.approx(math.sqrt(3) / (2 * st.height), abs=1e-8)
    assert st.drive_pressure == pytest.approx(0.0, abs=1e-10)
    assert st.phi == pytest.approx(0.0, abs=1e-10)
    radius = 2 * st.height / math.sqrt(3)
    # spanning film straight and vertical; arcs of radius R centred on the wall
    span = st.films["spanning"]
    assert np.allclose(span[:, 0], 0.0, atol=1e-10)
    assert span[-1, 1] == pytest.approx(1.0, abs=1e-10)
    for name, sign in (("upstream", 1), ("downstream", -1)):  # centre beyond J
        pts = st.films[name]
        centre = np.array([sign * radius / 2, 0.0])
        assert np.allclose(np.hypot(*(pts - centre).T), radius, atol=1e-9)
        assert st.film_lengths[name] == pytest.approx(radius * math.pi / 3, abs=1e-9)
    assert st.film_lengths["spanning"] == pytest.approx(1 - st.height, abs=1e-10)


# --- reference values and internal consistency ----------------------------------------------


@pytest.mark.parametrize("method", ["quadrature", "shooting"])
def test_reference_values_v2(method):
    st = steady_lens(A_REF, 2.0, method=method)
    assert st.converged
    assert round(st.height, 4) == 0.4461
    assert round(st.drive_pressure, 3) == 2.584
    assert round(st.phi, 4) == 0.3519
    # phi > 0: the junction lags behind the top of the spanning film
    assert st.films["spanning"][-1, 0] > 0.0
    assert st.films["spanning"][0, 0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("method", ["quadrature", "shooting"])
def test_tolerance_independence(method):
    loose = steady_lens(0.205, 3.0, rtol=1e-8, method=method)
    tight = steady_lens(0.205, 3.0, rtol=1e-11, method=method)
    _close(loose, tight, 1e-8)


@pytest.mark.parametrize(("area", "v"), [(0.205, 1.0), (0.205, 3.5), (0.074, 5.0), (0.295, 2.0)])
def test_force_balance_and_geometry(area, v):
    st = steady_lens(area, v)
    ints = _film_integrals(st)
    drag = sum(f["drag"] for f in ints.values())
    assert st.drive_pressure * st.width == pytest.approx(v * drag, abs=1e-8)
    h = st.height
    assert ints["spanning"]["rise"] == pytest.approx(st.width - h, abs=1e-9)
    assert ints["upstream"]["rise"] == pytest.approx(h, abs=1e-9)
    assert ints["downstream"]["rise"] == pytest.approx(-h, abs=1e-9)
    for name in th._FILMS:
        assert st.film_lengths[name] == pytest.approx(ints[name]["length"], abs=1e-9)
    # Film ends: walls and junction
    f = st.films
    assert f["upstream"][0, 1] == pytest.approx(0.0, abs=1e-10)
    assert f["downstream"][-1, 1] == pytest.approx(0.0, abs=1e-10)
    assert np.allclose(f["upstream"][-1], [0.0, h], atol=1e-10)
    assert np.allclose(f["downstream"][0], [0.0, h], atol=1e-10)
    # Lens area by the shoelace formula on the film points (coarse check)
    pts = np.vstack([f["upstream"], f["downstream"][1:]])
    x, y = pts.T
    shoelace = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert shoelace == pytest.approx(area, rel=2e-3)
    # 120-degree junction
    angles = sorted(a % (2 * math.pi) for a in st.junction_angles.values())
    gaps = np.diff(angles + [angles[0] + 2 * math.pi])
    assert np.allclose(gaps, 2 * math.pi / 3, atol=1e-12)


def test_small_velocity_slope_is_static_drag():
    h = math.sqrt(A_REF / LENS_AREA_COEFF)
    radius = 2 * h / math.sqrt(3)
    # straight spanning film (n_x = 1) + two 60-degree arcs, int sin^2(psi) R dpsi each
    arc = quad(lambda p: math.sin(p) ** 2 * radius, math.pi / 6, math.pi / 2)[0]
    d0 = (1 - h) + 2 * arc
    assert d0 == pytest.approx(th.static_drag_coefficient(A_REF), abs=1e-12)
    v = 1e-3
    p1 = steady_lens(A_REF, v).drive_pressure
    p2 = steady_lens(A_REF, 2 * v).drive_pressure
    slope = 2 * p1 / v - p2 / (2 * v)  # Richardson: removes the O(V) term of P_d / V
    assert slope == pytest.approx(d0, abs=1e-5)


# --- the two formulations -------------------------------------------------------------------


@pytest.mark.parametrize(("area", "v"), [(0.205, 1.0), (0.205, 3.9), (0.074, 5.5), (0.295, 3.0)])
def test_methods_agree(area, v):
    _close(steady_lens(area, v), steady_lens(area, v, method="shooting"), 1e-8)


def test_shooting_converges_from_static_guess():
    """The shooting solve does not need the quadrature solution as its initial guess."""
    h0, pl0 = th.static_lens(A_REF)
    radius = 2 * h0 / math.sqrt(3)
    guess = np.array(
        [math.pi / 2, h0, 0.0, pl0, 1 - h0, radius * math.pi / 3, radius * math.pi / 3]
    )
    st = th._solve_shooting(A_REF, 1.0, 1.0, 1e-10, guess)
    _close(st, steady_lens(A_REF, 1.0), 1e-8)


# --- critical velocity ----------------------------------------------------------------------


def test_critical_velocity_is_a_fold():
    cv = critical_velocity(A_REF)
    assert isinstance(cv, CriticalVelocity)
    assert cv.kind == "fold" and "fold" in cv.reason
    assert 3.5 < cv.velocity < 5.0
    below = steady_lens(A_REF, cv.velocity - 1e-4)
    assert below.converged
    assert below.height == pytest.approx(cv.height, abs=5e-3)
    assert below.height > cv.height  # the stable side of the fold
    shoot = steady_lens(A_REF, cv.velocity - 1e-4, method="shooting")
    _close(below, shoot, 1e-7)
    above = steady_lens(A_REF, cv.velocity + 1e-4)
    assert not above.converged and above.status == "no_steady_state"
    assert math.isnan(above.height) and "critical velocity" in above.message
    with pytest.raises(NoSteadyState, match="no steady state"):
        above.require()
    # Independent check that V is maximal there: V(h) along the branch parametrised by h
    br = th._branch(A_REF, 1.0)
    cheb = th._chebyshev(64)
    z = np.r_[br.xc, br.vc]
    for h in np.linspace(cv.height - 0.05, cv.height + 0.05, 11):
        z = th._solve_at_height(h, z, A_REF, 1.0, cheb, 1e-11)
        assert z[4] <= cv.velocity + 1e-9
    # Past the fold the branch goes back to lower V as h -> 0 with phi -> pi/3
    z = th._solve_at_height(0.02, z, A_REF, 1.0, cheb, 1e-11)
    assert z[4] < cv.velocity - 0.5 and z[0] == pytest.approx(math.pi / 3, abs=0.05)


def test_critical_velocity_decreases_with_area():
    vs = [critical_velocity(a).velocity for a in (0.074, 0.131, 0.205, 0.295)]
    assert all(a > b for a, b in zip(vs, vs[1:], strict=False))


def test_grid_and_as_dict():
    cv = critical_velocity(A_REF).velocity
    res = [steady_lens(A_REF, v) for v in np.linspace(0, 5, 11)]
    assert [r.converged for r in res] == [v <= cv for v in np.linspace(0, 5, 11)]
    hs = [r.height for r in res if r.converged]
    assert all(a > b for a, b in zip(hs, hs[1:], strict=False))
    d = res[4].as_dict()
    assert set(d) >= {"height", "drive_pressure", "lens_pressure", "phi", "velocity", "area"}
    assert all(isinstance(x, float | bool | str) for x in d.values())


def test_width_scaling_static():
    st = steady_lens(0.5, 0.0, width=2.0)
    assert st.height == pytest.approx(math.sqrt(0.5 / LENS_AREA_COEFF), abs=1e-10)
    assert st.film_lengths["spanning"] == pytest.approx(2.0 - st.height, abs=1e-10)


# --- input validation -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"area": 0.0, "velocity": 1.0}, "area"),
        ({"area": -0.1, "velocity": 1.0}, "area"),
        ({"area": 0.9, "velocity": 1.0}, "area"),  # static lens taller than the channel
        ({"area": 0.205, "velocity": -1.0}, "velocity"),
        ({"area": 0.205, "velocity": math.nan}, "velocity"),
        ({"area": 0.205, "velocity": 1.0, "rtol": 0.0}, "rtol"),
        ({"area": 0.205, "velocity": 1.0, "width": -1.0}, "width"),
        ({"area": 0.205, "velocity": 1.0, "method": "magic"}, "method"),
    ],
)
def test_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        steady_lens(**kwargs)


def test_bad_input_critical_velocity():
    with pytest.raises(ValueError, match="area"):
        critical_velocity(-1.0)
    with pytest.raises(ValueError, match="tol"):
        critical_velocity(0.205, tol=0.0)
