"""``evolver-wrap animate``: an animation of a run's films from its dumps (real Evolver run,
short), bubbles filled by pressure or number of sides."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from PIL import Image

from evolver_wrap.animate import animate, frame_of
from evolver_wrap.cli import main
from evolver_wrap.run import run
from evolver_wrap.scene import Scene


@pytest.fixture(scope="module")
def foam_run(tmp_path_factory):
    """A three-bubble staircase pushed at V_d = 1 for a short time, a dump every 0.005."""
    scene = Scene.from_dict({"foam": {"kind": "staircase", "bubbles": 3, "bubble_area": 0.3},
                             "drive": {"velocity": 1.0},
                             "numerics": {"t_max": 0.02, "dump_interval": 0.005}})
    return run(scene, tmp_path_factory.mktemp("animate") / "run", progress=False)


@pytest.mark.evolver
def test_animation_has_a_frame_per_dump_and_the_foam_moves(foam_run, tmp_path):
    out = animate(foam_run, tmp_path / "a.gif", progress=False)
    times = sorted({round(t, 9) for t, _ in foam_run.dumps()})
    im = Image.open(out)
    assert im.n_frames == len(times) >= 4
    im.seek(0)
    first = np.asarray(im.convert("RGB"), dtype=float)
    im.seek(im.n_frames - 1)
    last = np.asarray(im.convert("RGB"), dtype=float)
    assert np.abs(first - last).mean() > 0.1  # the films moved between the frames


@pytest.mark.evolver
def test_sides_counted_in_the_dump_match_the_run_report(foam_run):
    fr = frame_of(foam_run.geometry(), 0.0)
    b = foam_run.bubbles
    last = b[b["t"] == b["t"].max()].set_index("bubble")
    for r in foam_run.topology.bubbles:
        assert fr.n_sides[r.id] == int(last.loc[r.number, "n_sides"])


@pytest.mark.evolver
def test_cli_animates_by_sides_and_refuses_bad_requests(foam_run, tmp_path, capsys):
    out = tmp_path / "sides.gif"
    assert main(["animate", str(foam_run.path), "--color-by", "n_sides", "--out", str(out),
                 "--quiet", "--max-frames", "3"]) == 0
    assert Image.open(out).n_frames == 3
    assert main(["animate", str(foam_run.path), "--out", str(tmp_path / "a.avi")]) == 2
    assert ".gif, .mp4" in capsys.readouterr().err
    assert main(["animate", str(tmp_path)]) == 2  # not a run directory


@pytest.mark.evolver
def test_mp4_is_written_without_a_system_ffmpeg(foam_run, tmp_path, monkeypatch):
    """With no ffmpeg on PATH the MP4 goes through imageio-ffmpeg's binary: an H.264 file of
    one frame per dump kept, its frames of even size and without a blank band."""
    import imageio_ffmpeg

    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None)
    out = tmp_path / "a.mp4"
    assert main(["animate", str(foam_run.path), "--out", str(out), "--quiet",
                 "--max-frames", "3"]) == 0
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8) for f in reader]
    w, h = meta["size"]
    assert meta["codec"] == "h264" and len(frames) == 3 and w % 2 == 0 and h % 2 == 0
    img = frames[-1].reshape(h, w, 3).astype(float)
    cols = np.nonzero((img < 250).any(axis=(0, 2)))[0]  # columns with anything drawn
    assert cols[-1] - cols[0] > 0.9 * w  # drawn across the width: no blank third


@pytest.mark.evolver
def test_still_draws_the_last_dump_sized_to_the_foam(foam_run, tmp_path):
    from evolver_wrap.animate import still

    out = still(foam_run, tmp_path / "s.png")
    im = np.asarray(Image.open(out).convert("RGB"), dtype=float)
    h, w, _ = im.shape
    cols = np.nonzero((im < 250).any(axis=(0, 2)))[0]
    assert w > h and cols[-1] - cols[0] > 0.9 * w
    with pytest.raises(ValueError, match="color_by"):
        animate(foam_run, color_by="area")
