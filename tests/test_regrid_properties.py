"""Regridding next to junctions and Plateau-border corners, over random valid scenes: no
corner is ever deleted and no segment leaves the allowed range (beyond one step's motion)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evolver_wrap.dump import edge_lengths, parse_dump
from evolver_wrap.run import run
from evolver_wrap.scene import DEFAULT_SCENE, SceneError

pytestmark = pytest.mark.evolver

CORNERS = {"dry": {1: 1, 2: 3}, "wet": {1: 3, 2: 6, 4: 3}}


# derandomize: the same examples on every machine (a CI run must not meet a scene this
# machine never tried); each run is bounded by numerics.timeout_s
@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(area=st.floats(0.074, 0.295), velocity=st.floats(0.5, 3.0),
       ratio=st.sampled_from([0.0, 0.005, 0.01, 0.02]), theta=st.floats(0.11, 0.43),
       preset=st.sampled_from(["paper", "fast"]))
def test_regridding_keeps_corners_and_segment_range(tmp_path_factory, area, velocity, ratio,
                                                     theta, preset):
    # paper: the explicit scheme on a coarse uniform mesh; fast: the default graded mesh
    o = {"lens.area": area, "drive.velocity": velocity, "numerics.t_max": 0.06,
         "numerics.dump_interval": 0.02, "numerics.minimise_rounds": 3,
         "numerics.preset": preset, "numerics.timeout_s": 120.0}
    if preset == "paper":
        o.update({"numerics.segment_min": 0.01, "numerics.segment_max": 0.03,
                  "numerics.dt": 4e-5})
    if ratio:
        o.update({"plateau_borders.area_ratio": ratio, "plateau_borders.contact_angle": theta})
    try:
        scene = DEFAULT_SCENE.with_overrides(o)
    except SceneError:
        return  # borders that do not fit this lens or mesh: refused, nothing to regrid
    n = scene.numerics
    r = run(scene, tmp_path_factory.mktemp("rg") / "r", progress=False)
    assert r.summary["status"] in ("t_max", "detached"), r.summary
    expected = CORNERS["wet" if scene.wet else "dry"]
    for _, p in r.dumps():
        d = parse_dump(p)
        kinds = d.vertices["vkind"].value_counts().to_dict()
        for kind, count in expected.items():
            assert kinds.get(kind, 0) == count, (p.name, kinds)
        film = (d.edges["film"] > 0).to_numpy()
        lengths = edge_lengths(d)[film]
        assert np.all(lengths > 0.5 * n.segment_min), (p.name, lengths.min())
        assert np.all(lengths < 1.5 * n.segment_max), (p.name, lengths.max())
        # at corners and wall contacts the segments stay below end_segment_max
        kind = d.vertices["vkind"]
        tails = kind.loc[d.edges["v1"]].to_numpy()[film]
        heads = kind.loc[d.edges["v2"]].to_numpy()[film]
        at_end = (tails != 0) | (heads != 0)
        assert np.all(lengths[at_end] < 1.5 * n.end_segment_limit), (p.name, lengths[at_end].max())
