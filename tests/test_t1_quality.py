"""T1 quality on a driven random foam (issue 13): after every T1 the new corners are back at
their angles within a few steps, no T1 is undone at once (no flip-flop), and between the
T1s, once the moved area is paid back, no bubble's area drifts."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from evolver_wrap.scene import Scene

#: 20 bubbles, seed 1, polydispersity 0.2, V_d = 10, dt 2e-4: two T1s by t = 0.6 with the
#: default rule (a short film swapped only while it is vanishing), six with the threshold
#: alone (THRESHOLD_ONLY), four interior and two at the wall (docs/t1.md)
FOAM = {"foam": {"kind": "random", "bubbles": 20, "seed": 1, "polydispersity": 0.2},
        "drive": {"velocity": 10.0}}
#: a horizon far beyond the run: every film below t1_length that shrinks is swapped (the rule
#: of before). The quality tests use it for its six T1s, interior and at the wall: what they
#: check (the corners after a swap, flip-flops, the area budget) is the swap itself, the
#: same code whichever rule picks the films.
THRESHOLD_ONLY = 1e9
#: the film (bubble_1 | bubble_3) that the threshold alone swaps at t = 0.4612, 0.32 before
#: it would vanish at its rate then; with the default rule it levels off (docs/t1.md)
SLOW_FILM = "bubble_1|bubble_3"
DT = 2e-4
#: the moved area is paid 10 % per step: after 100 steps 0.9^100 = 3e-5 of it is left
PAYBACK = 100 * DT
#: a film swapped again within this time of its first swap is a flip-flop
FLIP_FLOP_WINDOW = 0.05


def angle_errors_after(run, t1_times, steps: int) -> list[float]:
    """The largest corner-angle error (end tangents, the run's rule) at the first dump at
    least ``steps`` steps after each T1."""
    from evolver_wrap.analysis import corner_angles
    from evolver_wrap.dump import parse_dump

    dumps = run.dumps()
    out = []
    for t in t1_times:
        p = next(p for tp, p in dumps if tp >= t + (steps - 0.5) * DT)
        out.append(float(corner_angles(parse_dump(p), corner_rule="extrapolated")["error"]
                         .abs().max()))
    return out


def area_drifts(bubbles: pd.DataFrame, targets: dict[int, float], t1_times, t_end: float,
                ) -> dict[int, float]:
    """Per bubble: the largest |slope| of the relative area deviation over the stretches
    between the T1s, each starting one payback after a T1 (stretches of at least 0.05)."""
    edges = [0.0, *t1_times, t_end]
    out: dict[int, float] = {}
    for b, g in bubbles.groupby("bubble"):
        dev = (g.set_index("t")["area"] - targets[b]) / targets[b]
        worst = 0.0
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            start = lo + PAYBACK if lo > 0 else 0.02  # the start-up too
            seg = dev.loc[start:hi - DT]
            if seg.index.size and seg.index[-1] - seg.index[0] >= 0.05:
                worst = max(worst, abs(np.polyfit(seg.index, seg.values, 1)[0]))
        out[int(b)] = worst
    return out


def flip_flops(t1: pd.DataFrame) -> list[tuple[float, float, int]]:
    """(t1, t2, film) of every interior film swapped twice within FLIP_FLOP_WINDOW, and of
    every change whose regions after are the regions before of an earlier change (undone)."""
    out = []
    rows = list(t1.itertuples(index=False))
    for i, a in enumerate(rows):
        for b in rows[i + 1:]:
            if b.t - a.t > FLIP_FLOP_WINDOW:
                break
            same_film = a.kind == b.kind == "interior" and a.film == b.film
            undone = set(b.regions_after.split("|")) == set(a.regions_before.split("|"))
            if same_film or undone:
                out.append((a.t, b.t, int(a.film)))
    return out


@pytest.fixture(scope="module")
def foam_run(tmp_path_factory):
    """The foam to t = 0.6 with the threshold-only rule (four interior, two wall T1s), a
    dump every 5 steps."""
    from evolver_wrap.run import run

    scene = Scene.from_dict({**FOAM, "numerics": {"t_max": 0.6, "dt": DT,
                                                  "dump_interval": 5 * DT,
                                                  "t1_horizon": THRESHOLD_ONLY}})
    r = run(scene, tmp_path_factory.mktemp("t1q") / "rf20", progress=False)
    assert r.summary["status"] == "t_max" and r.summary["n_t1_refused"] == 0
    return r


@pytest.fixture(scope="module")
def foam_run_half_dt(tmp_path_factory):
    """The same foam at dt / 2, to t = 0.3 (its first two T1s)."""
    from evolver_wrap.run import run

    scene = Scene.from_dict({**FOAM, "numerics": {"t_max": 0.3, "dt": DT / 2}})
    r = run(scene, tmp_path_factory.mktemp("t1q") / "rf20_half_dt", progress=False)
    assert r.summary["status"] == "t_max"
    return r


@pytest.fixture(scope="module")
def foam_run_default_rule(tmp_path_factory):
    """The same foam to t = 0.6 with the default rule."""
    from evolver_wrap.run import run

    scene = Scene.from_dict({**FOAM, "numerics": {"t_max": 0.6, "dt": DT,
                                                  "dump_interval": 0.05}})
    r = run(scene, tmp_path_factory.mktemp("t1q") / "rf20_default", progress=False)
    assert r.summary["status"] == "t_max" and r.summary["n_t1_refused"] == 0
    return r


def _t1(r) -> pd.DataFrame:
    return pd.read_csv(r.path / "t1.csv")


def _drift(r, t_end: float) -> dict[int, float]:
    b = r.bubbles
    b = b[b["t"] <= t_end]
    targets = b[b["t"] == b["t"].min()].set_index("bubble")["area"].to_dict()
    times = [t for t in _t1(r)["t"] if t < t_end]
    return area_drifts(b, targets, times, t_end)


@pytest.mark.evolver
@pytest.mark.slow
def test_random_foam_corners_are_back_at_their_angles_a_few_steps_after_every_t1(foam_run):
    """Every corner (junctions at 120 degrees, wall contacts at 90; end tangents, the run's
    rule) 5 steps and 20 steps after each of the T1s, interior and at the wall."""
    t1 = _t1(foam_run)
    assert len(t1) >= 4 and set(t1["kind"]) == {"interior", "wall"}
    err5 = angle_errors_after(foam_run, list(t1["t"]), 5)
    err20 = angle_errors_after(foam_run, list(t1["t"]), 20)
    print("angle error 5 / 20 steps after each T1:", err5, err20)
    assert max(err5) < 1e-3 and max(err20) < 1e-4


@pytest.mark.evolver
@pytest.mark.slow
def test_random_foam_t1s_are_not_undone(foam_run):
    """No film swapped twice within FLIP_FLOP_WINDOW, no change that restores the regions
    an earlier one separated."""
    assert flip_flops(_t1(foam_run)) == []


@pytest.mark.evolver
@pytest.mark.slow
def test_random_foam_areas_do_not_drift_once_the_moved_area_is_paid_back(foam_run):
    """Largest |d(A/A_0)/dt| over the stretches between the T1s (each from one payback
    after a T1), every bubble: below 1e-4 per unit time (measured 4.8e-4 with the open-loop
    rates of before, 2.2e-5 aiming each step at the target areas, docs/stability.md)."""
    drift = _drift(foam_run, 0.6)
    print("largest area drift per unit time:", max(drift.values()))
    assert max(drift.values()) < 1e-4


@pytest.mark.evolver
@pytest.mark.slow
def test_random_foam_area_drift_is_not_the_time_step_error(foam_run, foam_run_half_dt):
    """With the open-loop rates the drift between the T1s was first order in dt (4.8e-4 at
    dt, 2.0e-4 at dt / 2 to t = 0.3: each region lagged its target by one step's corner
    sweep). Aimed at the targets, each step's residual is taken up by the next: the drift
    is below 1e-4 per unit time at both steps, not a step error that halves with dt."""
    d1 = max(_drift(foam_run, 0.3).values())
    d2 = max(_drift(foam_run_half_dt, 0.3).values())
    print("largest area drift per unit time to t = 0.3, dt and dt / 2:", d1, d2)
    assert d1 < 1e-4 and d2 < 1e-4


@pytest.mark.evolver
@pytest.mark.slow
def test_a_short_film_that_is_not_vanishing_is_not_swapped(foam_run, foam_run_default_rule):
    """With the threshold alone, SLOW_FILM is swapped when it crosses t1_length although at
    its rate it would vanish only 0.32 later (its t_vanish), far beyond the foam's time scale
    d_b / V_d; the default rule leaves it: it levels off at a small length (0.0092 at t = 0.6,
    the same at half the mesh, bench/t1_convergence.py) with its junctions at 120 degrees,
    and the two T1s that are left are those of the threshold rule, at the same steps."""
    from evolver_wrap.analysis import corner_angles
    from evolver_wrap.dump import parse_dump

    forced = _t1(foam_run)
    pair = set(SLOW_FILM.split("|"))
    slow = forced[[set(r.split("|")) == pair for r in forced["regions_before"]]]
    d_b_over_vd = (4 * 0.1 / np.pi) ** 0.5 / 10.0  # mean bubble area 0.1 H^2, V_d = 10
    assert len(slow) == 1 and slow["t_vanish"].iloc[0] - slow["t"].iloc[0] > 5 * d_b_over_vd
    t1 = _t1(foam_run_default_rule)
    assert list(t1["t"]) == list(forced["t"].iloc[:2])
    assert all(set(r.split("|")) != pair for r in t1["regions_before"])
    length = foam_run_default_rule.film_lengths()[SLOW_FILM]
    assert 0.004 < length.iloc[-1] < 0.0105  # short (below t1_length), resolved, not gone
    t_last, last = foam_run_default_rule.dumps()[-1]
    assert t_last == pytest.approx(0.6)
    errors = corner_angles(parse_dump(last), corner_rule="extrapolated")["error"].abs()
    assert errors.max() < 1e-6


def test_the_flip_flop_check_sees_a_swap_undone_and_a_film_swapped_twice():
    cols = ["t", "kind", "film", "regions_before", "regions_after"]
    undone = pd.DataFrame([(0.1, "wall", 4, "bubble_1|bubble_3", "driving|wall_top"),
                           (0.12, "wall", 9, "driving|wall_top", "bubble_3|bubble_1")],
                          columns=cols)
    twice = pd.DataFrame([(0.1, "interior", 7, "bubble_1|bubble_2", "bubble_3|bubble_4"),
                          (0.13, "interior", 7, "bubble_3|bubble_4", "bubble_5|bubble_6")],
                         columns=cols)
    apart = twice.assign(t=[0.1, 0.2])
    assert flip_flops(undone) == [(0.1, 0.12, 4)]
    assert flip_flops(twice) == [(0.1, 0.13, 7)]
    assert flip_flops(apart) == []


def test_t1_lines_carry_the_films_vanishing_time(tmp_path):
    """``t_vanish`` (the log's last field) goes to t1.csv, empty where the log has -1, and the
    first change's one to the summary as ``t_first_t1_vanish``; a log of before (ten fields)
    still parses."""
    from evolver_wrap.t1 import parse_t1_lines, write_t1_log

    lines = ["T1 0.0376 interior 0.78 0.68 12 5 7 8 4 0.04501", "T1 0.05 wall 1.0 0 5 3 -1 1 2 -1",
             "T1 0.06 interior 0.5 0.4 3 1 2 3 0"]
    rows, _ = parse_t1_lines(lines, None)
    assert [r["t_vanish"] for r in rows] == [0.04501, None, None]
    (tmp_path / "evolver.log").write_text("\n".join(lines) + "\n")
    fields = write_t1_log(tmp_path, tmp_path / "evolver.log", None)
    assert fields["t_first_t1"] == 0.0376 and fields["t_first_t1_vanish"] == 0.04501
    t1 = pd.read_csv(tmp_path / "t1.csv")
    assert list(t1.columns[-1:]) == ["t_vanish"] and t1["t_vanish"].isna().sum() == 2
