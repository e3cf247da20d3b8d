"""Property-based checks of scene validation: every invalid scene is refused before Evolver
starts, with the key and its allowed range in the message; no valid scene is refused."""

from __future__ import annotations

import math
import tomllib

from hypothesis import given, settings
from hypothesis import strategies as st

from evolver_wrap.geometry import LENS_AREA_COEFF
from evolver_wrap.scene import DEFAULT_SCENE, Scene, SceneError, max_implicit_dt

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=200, deadline=None)
@given(area=finite, velocity=finite, dt=finite)
def test_out_of_range_values_are_refused_naming_the_key(area, velocity, dt):
    o = {"lens.area": area, "drive.velocity": velocity, "numerics.dt": dt}
    area_ok = 0 < area < 0.95 * LENS_AREA_COEFF
    v_ok = 0 <= velocity <= 100
    # the default method is implicit: a point may move at most part of a segment per step
    # (and one step must fit in a report interval)
    n = DEFAULT_SCENE.numerics
    dt_ok = 0 < dt <= min(1e-2, max_implicit_dt(n.segment_min, velocity), n.report_interval)
    try:
        s = DEFAULT_SCENE.with_overrides(o)
    except SceneError as exc:
        msg = str(exc)
        assert not (area_ok and v_ok and dt_ok), msg
        bad = [k for k, ok in (("lens.area", area_ok), ("drive.velocity", v_ok),
                               ("numerics.dt", dt_ok)) if not ok]
        assert any(k in msg for k in bad + ["numerics.report_interval",
                                            "numerics.steady_window",
                                            "numerics.dump_interval"]), msg
        assert "allowed" in msg
    else:
        assert area_ok and v_ok and dt_ok
        assert s.lens.area == area


@settings(max_examples=100, deadline=None)
@given(ratio=st.floats(0, 0.05), theta=st.floats(0.1, 1.0),
       area=st.floats(0.05, 0.5))
def test_wet_scenes_in_range_are_accepted_or_refused_for_fit(ratio, theta, area):
    o = {"plateau_borders.area_ratio": ratio, "plateau_borders.contact_angle": theta,
         "lens.area": area}
    try:
        s = DEFAULT_SCENE.with_overrides(o)
    except SceneError as exc:
        # the only reasons a value in these ranges may be refused: the borders do not fit
        # the lens, or the mesh is too coarse for them
        assert ("fit under the lens" in str(exc) or "at least 2 segments" in str(exc)), exc
    else:
        assert s.wet == (ratio > 0)


@settings(max_examples=150, deadline=None)
@given(text=st.text(max_size=200))
def test_arbitrary_toml_text_never_crashes_the_loader(tmp_path_factory, text):
    p = tmp_path_factory.mktemp("t") / "s.toml"
    p.write_text(text)
    try:
        Scene.from_toml(p)
    except SceneError:
        pass  # a clear refusal is fine; anything else is a bug


@settings(max_examples=100, deadline=None)
@given(section=st.sampled_from(["channel", "lens", "drive", "numerics", "plateau_borders"]),
       key=st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12),
       value=st.one_of(finite, st.text(max_size=5), st.booleans()))
def test_unknown_or_mistyped_keys_are_named(section, key, value):
    data = tomllib.loads(DEFAULT_SCENE.to_toml())
    data.setdefault(section, {})[key] = value
    try:
        Scene.from_dict(data)
    except SceneError as exc:
        assert f"{section}.{key}" in str(exc) or key in str(exc)


def test_largest_lens_that_fits_is_accepted_and_one_beyond_refused():
    a_max = 0.95 * LENS_AREA_COEFF
    DEFAULT_SCENE.with_overrides({"lens.area": a_max * (1 - 1e-9)})
    try:
        DEFAULT_SCENE.with_overrides({"lens.area": a_max})
    except SceneError as exc:
        assert "lens.area" in str(exc) and "fits the channel" in str(exc)
    else:
        raise AssertionError("a lens that does not fit was accepted")
    assert math.isfinite(a_max)
