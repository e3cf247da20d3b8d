"""Fold estimators and the relaxation fit, against exact results: the dry-limit theory's own
steady branch (its fold is known to 1e-6), the saddle-node normal form, exponential tails."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from evolver_wrap import theory
from evolver_wrap.fold import (
    fold_estimate,
    fold_from_cubic,
    fold_from_passages,
    fold_from_rates,
    fold_from_sqrt,
)
from evolver_wrap.relaxation import passage, relaxation


@pytest.mark.parametrize("area", [0.074, 0.295])
def test_branch_fits_find_the_theory_fold(area):
    vc = theory.critical_velocity(area).velocity
    v = np.array([0.9, 0.95, 0.975, 0.99]) * vc
    h = np.array([theory.steady_lens(area, x).height for x in v])
    for fit in (fold_from_cubic, fold_from_sqrt):
        got = fit(v, h)
        assert got is not None, fit.__name__
        assert got[0] == pytest.approx(vc, rel=1e-3), fit.__name__
    # three points cannot: the fits need four
    assert fold_from_cubic(v[:3], h[:3]) is None and fold_from_sqrt(v[:3], h[:3]) is None


def test_rates_of_the_normal_form_vanish_at_the_fold():
    # x' = mu - x^2, mu = c (V_c - V): stable node at sqrt(mu), rate 2 sqrt(mu)
    vc, c = 4.0, 3.0
    v = np.array([3.0, 3.5, 3.9])
    rate = 2 * np.sqrt(c * (vc - v))
    assert fold_from_rates(v, rate) == pytest.approx(vc, rel=1e-12)
    assert fold_from_rates(v[::-1], rate[::-1]) == pytest.approx(vc, rel=1e-12)  # any order
    assert fold_from_rates(v, 1 / rate) is None  # speeding up: no fold ahead


def test_estimate_interval_holds_every_estimate_and_respects_the_bracket():
    vc = theory.critical_velocity(0.205).velocity
    v = np.array([0.9, 0.95, 0.975, 0.99]) * vc
    h = [theory.steady_lens(0.205, x).height for x in v]
    rate = list(2 * np.sqrt(vc - v))
    est = fold_estimate(v, h, rate)
    assert set(est.estimates) == {"cubic", "sqrt", "rate"}
    assert all(abs(x - est.velocity) <= est.uncertainty + 1e-12 for x in est.estimates.values())
    assert abs(est.velocity / vc - 1) < 1e-3
    # a run that left the branch below every estimate: they are rejected, nothing is claimed
    cut = fold_estimate(v, h, rate, v_hi=v[-1] * 1.0001)
    assert "outside" in cut.note and cut.velocity is None


def _series(fun, t_end: float, dt: float = 1e-3) -> pd.DataFrame:
    t = np.arange(0, t_end, dt)
    return pd.DataFrame({"t": t, "height": fun(t)})


def test_relaxation_of_an_exponential_tail():
    ts = _series(lambda t: 0.3 + 0.05 * np.exp(-1.7 * t) + 0.02 * np.exp(-9 * t), 4.0)
    r = relaxation(ts)
    assert r.trend == "converging"
    assert r.rate == pytest.approx(1.7, rel=1e-3)
    assert r.limit == pytest.approx(0.3, abs=1e-6)
    assert abs(r.last - 0.3) > 1e3 * abs(r.limit - 0.3)  # the limit says more than the last


def test_relaxation_sees_a_run_leaving_the_ghost_of_a_fold():
    # x' = mu - x^2 with mu < 0 (past the fold): slows down near x = 0, then speeds up
    mu, x, dt, xs = -0.05, 0.6, 1e-3, []
    for _ in range(10000):
        xs.append(x)
        x += dt * (mu - x * x)
    ts = pd.DataFrame({"t": np.arange(len(xs)) * dt, "height": xs})
    assert relaxation(ts).trend == "diverging"
    # the same run stopped while still slowing down is not called diverging
    assert relaxation(ts.iloc[:3000]).trend != "diverging"


def _passage_run(mu: float, x0: float = 0.6, dt: float = 1e-3, x_end: float = -0.6):
    """x' = mu - x^2 (mu < 0: past the fold) from x0 until x reaches x_end (left the branch)."""
    x, xs = x0, []
    while x > x_end:
        xs.append(x)
        x += dt * (mu - x * x)
    return pd.DataFrame({"t": np.arange(len(xs)) * dt, "height": xs})


@pytest.mark.parametrize("mu", [-0.01, -0.05, -0.2])
def test_passage_speed_is_the_normal_form_distance_past_the_fold(mu):
    p = passage(_passage_run(mu))
    assert p is not None and p.interior
    # slowest |x'| = |mu| at x = 0 (binned: the bins' mean slope, within a few per cent)
    assert p.speed == pytest.approx(-mu, rel=0.03)
    assert abs(p.value) < 0.05
    # a run started at the ghost has its slowest point at the start: not interior
    assert not passage(_passage_run(mu, x0=0.0)).interior


def test_fold_from_passages_recovers_the_fold_with_an_honest_uncertainty():
    # speed = a (V - V_c) + c (V - V_c)^2: the normal form and its first correction
    vc, a, c = 4.05, 0.5, 0.15  # c / a as measured on the dry lenses: |c / a| < 0.3
    v = vc * np.array([1.03, 1.06, 1.09])
    s = a * (v - vc) + c * (v - vc) ** 2
    est = fold_from_passages(v, s)
    assert est is not None and len(est.velocities) == 3
    assert est.estimates["quadratic"] == pytest.approx(vc, rel=1e-9)  # exact here
    assert abs(est.velocity - vc) <= est.uncertainty  # the line's error is held
    assert est.uncertainty > 0  # the lines' zeros differ by the curvature
    line = fold_from_passages(v[:2], s[:2])
    assert abs(line.velocity - vc) <= line.uncertainty  # the two-point bound holds
    assert abs(line.velocity - vc) > 1e-4 * vc  # and the line alone is off
    # passages far above the nearest one are not used; speeds that do not fall: no fold
    assert fold_from_passages(np.r_[v, 2 * vc], np.r_[s, 10.0]).velocities == list(v)
    assert fold_from_passages(v, s[::-1]) is None
    # a fit below the fastest steady run is not the fold
    assert fold_from_passages(v, s, v_lo=1.01 * vc) is None


def test_the_search_places_runs_past_the_fold_farthest_first():
    from evolver_wrap.critical import PASSAGE_SLOTS, _next_velocity
    from evolver_wrap.fold import FoldEstimate

    none = FoldEstimate(None, None)
    # no run past the fold yet, nothing predicts it: x 1.5
    assert _next_velocity(1.0, None, none, 0.01) == 1.5
    # two passages (any distance) steer: the first slot is the farthest above their line
    passages = ([4.8, 5.0], [0.25, 0.31])  # line: zero at 4.8 - 0.25 / 0.3 = 3.9667
    zero = 4.8 - 0.25 / 0.3
    v = _next_velocity(1.5, 4.8, none, 0.01, None, [1.0, 1.5, 4.8, 5.0], passages)
    assert v == pytest.approx(zero * (1 + PASSAGE_SLOTS[0]), rel=1e-4)
    # that slot taken: the next one, nearer the fold
    v2 = _next_velocity(1.5, 4.8, none, 0.01, None, [1.0, 1.5, 4.8, 5.0, v], passages)
    assert v2 == pytest.approx(zero * (1 + PASSAGE_SLOTS[1]), rel=1e-4)
    # every slot taken: the bracket is split about the estimate, inside its middle half
    tried = [1.0, 1.5, 4.8, 5.0] + [zero * (1 + f) for f in PASSAGE_SLOTS]
    v3 = _next_velocity(1.5, 4.8, none, 0.01, None, tried, passages)
    assert 1.5 + 0.25 * 3.3 <= v3 <= 1.5 + 0.75 * 3.3
