"""The scene model: TOML in and out, overrides, hashing, and refusal of bad input."""

from __future__ import annotations

import pytest

from evolver_wrap.scene import DEFAULT_SCENE, Scene, SceneError, parse_override


def test_toml_round_trip(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(DEFAULT_SCENE.to_toml())
    assert Scene.from_toml(p) == DEFAULT_SCENE


def test_static_scene_has_no_drive(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[lens]\narea = 0.131\n")
    s = Scene.from_toml(p)
    assert s.drive is None and not s.dynamic and s.lens.area == 0.131


def test_overrides_and_hash():
    s = DEFAULT_SCENE.with_overrides(dict([parse_override("drive.velocity=2.5")]))
    assert s.drive.velocity == 2.5
    assert s.hash() != DEFAULT_SCENE.hash()
    assert s.hash() == DEFAULT_SCENE.with_overrides({"drive.velocity": 2.5}).hash()
    assert parse_override("numerics.precision=ld") == ("numerics.precision", "ld")


@pytest.mark.parametrize(
    "overrides, key",
    [
        ({"lens.area": -0.1}, "lens.area"),
        ({"lens.area": 0.0}, "lens.area"),
        ({"lens.area": 0.9}, "lens.area"),  # cannot fit a channel of width 1
        ({"channel.width": 0.0}, "channel.width"),
        ({"numerics.dt": -1e-5}, "numerics.dt"),
        ({"numerics.dt": 0.0}, "numerics.dt"),
        ({"numerics.segment_min": 0.0}, "numerics.segment_min"),
        ({"numerics.segment_min": 0.02, "numerics.segment_max": 0.01}, "numerics.segment_max"),
        ({"numerics.precision": "single"}, "numerics.precision"),
        ({"drive.velocity": -1.0}, "drive.velocity"),
        ({"numerics.t_max": 0.0}, "numerics.t_max"),
        ({"numerics.steady_tol": 0.0}, "numerics.steady_tol"),
        ({"lens.colour": 1}, "lens.colour"),
        ({"numerics.dt": "fast"}, "numerics.dt"),
    ],
)
def test_bad_values_are_refused_with_key_and_range(overrides, key):
    with pytest.raises(SceneError) as exc:
        DEFAULT_SCENE.with_overrides(overrides)
    msg = str(exc.value)
    assert key in msg
    assert "allowed" in msg or "expected" in msg


def test_unknown_section(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[lens]\narea = 0.2\n[froth]\nx = 1\n")
    with pytest.raises(SceneError, match="unknown section"):
        Scene.from_toml(p)


def test_malformed_toml(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[lens\narea = ")
    with pytest.raises(SceneError, match="not valid TOML"):
        Scene.from_toml(p)


def test_presets_name_the_protocol_and_file_keys_override_them(tmp_path):
    from evolver_wrap.scene import PRESETS

    fast = DEFAULT_SCENE.with_overrides({"numerics.preset": "fast"})
    assert fast.numerics.preset == "fast"
    for key, value in PRESETS["fast"].items():
        assert getattr(fast.numerics, key) == value
    # back to the paper's protocol by name
    paper = fast.with_overrides({"numerics.preset": "paper"})
    assert paper.numerics == DEFAULT_SCENE.with_overrides({"numerics.preset": "paper"}).numerics
    assert paper.numerics.method == "explicit" and paper.numerics.dt == 1e-5
    # a key beside the preset in a scene file wins over the preset's value
    p = tmp_path / "s.toml"
    p.write_text('[drive]\nvelocity = 2.0\n[numerics]\npreset = "fine"\ndt = 1e-4\n')
    s = Scene.from_toml(p)
    assert s.numerics.dt == 1e-4 and s.numerics.segment_min == PRESETS["fine"]["segment_min"]
    # and the written scene reads back to itself
    p.write_text(s.to_toml())
    assert Scene.from_toml(p) == s


@pytest.mark.parametrize("overrides, words", [
    ({"numerics.preset": "quick"}, ["numerics.preset", "paper", "fast", "fine"]),
    ({"numerics.method": "rk4"}, ["numerics.method", "explicit", "implicit"]),
    ({"numerics.steady_rule": "eyeball"}, ["numerics.steady_rule", "window", "extrapolated"]),
    ({"numerics.method": "implicit", "numerics.implicit_theta": 0.3},
     ["numerics.implicit_theta", "[0.5, 1]"]),
    # the implicit step may exceed the explicit limit, but not move a point most of a segment
    ({"numerics.method": "implicit", "numerics.dt": 2e-3}, ["numerics.dt", "= 0.0016 for the"]),
])
def test_method_and_preset_errors_name_key_and_allowed_values(overrides, words):
    with pytest.raises(SceneError) as err:
        DEFAULT_SCENE.with_overrides(overrides)
    for w in words:
        assert w in str(err.value)


def test_implicit_step_may_exceed_the_explicit_limit():
    s = DEFAULT_SCENE.with_overrides({"numerics.method": "implicit", "numerics.dt": 4e-4})
    assert s.numerics.dt > 0.5 * s.numerics.segment_min ** 2
    with pytest.raises(SceneError, match="explicit stability limit"):
        s.with_overrides({"numerics.method": "explicit"})


def test_the_defaults_are_the_default_preset():
    from evolver_wrap.scene import DEFAULT_PRESET, PRESETS, Numerics

    n = Numerics()
    assert n.preset == DEFAULT_PRESET
    for key, value in PRESETS[DEFAULT_PRESET].items():
        assert getattr(n, key) == value, key
