"""T1 quality on a driven random foam (issue 13): after every T1 the new corners are back at
their angles within a few steps, no T1 is undone at once (no flip-flop), and between the
T1s, once the moved area is paid back, no bubble's area drifts."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from evolver_wrap.scene import Scene

#: 20 bubbles, seed 1, polydispersity 0.2, V_d = 10, dt 2e-4: six T1s by t = 0.6 (docs/t1.md)
FOAM = {"foam": {"kind": "random", "bubbles": 20, "seed": 1, "polydispersity": 0.2},
        "drive": {"velocity": 10.0}}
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


@pytest.mark.evolver
@pytest.mark.slow
def test_random_foam_t1s_recover_their_angles_do_not_flip_flop_and_keep_areas(tmp_path):
    from evolver_wrap.run import run

    scene = Scene.from_dict({**FOAM, "numerics": {"t_max": 0.6, "dt": DT,
                                                  "dump_interval": 5 * DT}})
    r = run(scene, tmp_path / "rf20", progress=False)
    s = r.summary
    assert s["status"] == "t_max" and s["n_t1_refused"] == 0
    t1 = pd.read_csv(r.path / "t1.csv")
    assert len(t1) >= 4 and set(t1["kind"]) == {"interior", "wall"}
    times = list(t1["t"])

    # 120 degrees (90 at a wall) back within a few steps: 5 steps on, and 20 steps on
    err5 = angle_errors_after(r, times, 5)
    err20 = angle_errors_after(r, times, 20)
    print("angle error 5 steps after each T1:", err5)
    print("angle error 20 steps after each T1:", err20)
    assert max(err5) < 1e-3 and max(err20) < 1e-4

    # no flip-flop
    assert flip_flops(t1) == []

    # areas: no drift once the moved area is paid back
    b = r.bubbles
    targets = b[b["t"] == b["t"].min()].set_index("bubble")["area"].to_dict()
    drift = area_drifts(b, targets, times, float(b["t"].max()))
    print("largest area drift per unit time:", max(drift.values()),
          "bubble", max(drift, key=drift.get))
    assert max(drift.values()) < 1e-4
