"""Run directories written before the engine's output protocol, long films table and
datafile name (tests/fixtures/old_run: a dry lens to t = 0.4, written at d18d2bc with
``lens.fe``, a wide ``films.csv`` and a topology.json without boundaries) still read,
resume and serve as warm starts."""

from __future__ import annotations

import gzip
import shutil
from pathlib import Path

import pytest

from evolver_wrap.run import Run, resume, run

OLD = Path(__file__).parent / "fixtures" / "old_run"


def old_run(dest: Path) -> Run:
    shutil.copytree(OLD, dest)
    for gz in dest.rglob("*.gz"):
        gz.with_suffix("").write_bytes(gzip.decompress(gz.read_bytes()))
        gz.unlink()
    return Run(dest)


def test_an_old_run_directory_reads(tmp_path):
    r = old_run(tmp_path / "old")
    assert r.status == "t_max" and r.datafile.name == "lens.fe"
    films = r.films
    assert list(films.columns) == ["t", "film", "length"]
    assert list(films["film"].unique()) == ["spanning", "upstream", "downstream"]
    assert len(films) == 3 * len(r.timeseries)
    wide = r.film_lengths()
    assert list(wide.columns) == ["spanning", "upstream", "downstream"]
    assert [b.name for b in r.topology.boundaries] == ["bottom", "top", "above_bottom",
                                                       "below_top"]


@pytest.mark.evolver
def test_an_old_run_directory_resumes(tmp_path):
    r = old_run(tmp_path / "old")
    before = r.timeseries
    resumed = resume(r.path, t_max=0.5, progress=False)
    ts = resumed.timeseries
    assert resumed.status == "t_max" and ts["t"].iloc[-1] == pytest.approx(0.5)
    assert ts["t"].is_monotonic_increasing and not ts["t"].duplicated().any()
    assert ts.iloc[:len(before)].equals(before)  # the rows up to its last dump kept
    films = resumed.films  # converted to the long form, then appended to
    assert (films.groupby("t").size() == 3).all()
    assert films["t"].nunique() == len(ts)


@pytest.mark.evolver
def test_an_old_run_directory_is_a_warm_start(tmp_path):
    old = old_run(tmp_path / "old")
    scene = old.scene.with_overrides({"drive.velocity": 2.2, "numerics.t_max": 0.1})
    w = run(scene, tmp_path / "warm", progress=False, warm_start=old.path)
    assert w.status == "t_max" and len(w.timeseries) > 5
    assert w.manifest["template_digest"] == old.manifest["template_digest"]
    assert w.manifest["warm_start"]["procedures"] == "the source run's (other templates)"
    assert (w.films.groupby("t").size() == 3).all()
