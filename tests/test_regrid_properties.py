"""Regridding next to junctions and Plateau-border corners, over random valid scenes: no
corner is ever deleted and no segment leaves the allowed range (beyond one step's motion)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evolver_wrap.dump import edge_lengths, parse_dump
from evolver_wrap.run import run
from evolver_wrap.scene import DEFAULT_SCENE, SceneError

CORNERS = {"dry": {1: 1, 2: 3}, "wet": {1: 3, 2: 6, 4: 3}}


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                HealthCheck.function_scoped_fixture])
@given(area=st.floats(0.074, 0.295), velocity=st.floats(0.5, 3.0),
       ratio=st.sampled_from([0.0, 0.005, 0.01, 0.02]), theta=st.floats(0.11, 0.43))
def test_regridding_keeps_corners_and_segment_range(tmp_path_factory, area, velocity, ratio,
                                                     theta):
    o = {"lens.area": area, "drive.velocity": velocity, "numerics.segment_min": 0.01,
         "numerics.segment_max": 0.03, "numerics.dt": 4e-5, "numerics.t_max": 0.06,
         "numerics.dump_interval": 0.02, "numerics.minimise_rounds": 3}
    if ratio:
        o.update({"plateau_borders.area_ratio": ratio, "plateau_borders.contact_angle": theta})
    try:
        scene = DEFAULT_SCENE.with_overrides(o)
    except SceneError:
        return  # borders that do not fit this lens or mesh: refused, nothing to regrid
    r = run(scene, tmp_path_factory.mktemp("rg") / "r", progress=False)
    assert r.summary["status"] in ("t_max", "detached"), r.summary
    expected = CORNERS["wet" if scene.wet else "dry"]
    for _, p in r.dumps():
        d = parse_dump(p)
        kinds = d.vertices["vkind"].value_counts().to_dict()
        for kind, count in expected.items():
            assert kinds.get(kind, 0) == count, (p.name, kinds)
        lengths = edge_lengths(d)[d.edges["film"] > 0]
        assert np.all(lengths > 0.5 * 0.01), (p.name, lengths.min())
        assert np.all(lengths < 1.5 * 0.03), (p.name, lengths.max())
