"""The accuracy-against-cost benchmark in its quick form (real Evolver runs, ~2-3 minutes).

The refinement check is physics, not luck: at the quick meshes (segments 0.02-0.06 and
0.01-0.03, dt = 0.4 segment_min^2, A_b 0.131, V_d 3) the driving-pressure error against the
dry-limit theory is measured at about +1.1e-2 and +0.5e-2, while the run-to-run scatter of the
late-time mean (dt variants, builds) is below 1e-4, two orders of magnitude smaller than the
difference tested.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pandas as pd
import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench" / "accuracy_vs_time.py"


def _load_bench():
    spec = importlib.util.spec_from_file_location("accuracy_vs_time", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["accuracy_vs_time"] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Run ``accuracy_vs_time.py --quick`` once into a temporary directory."""
    out = tmp_path_factory.mktemp("bench")
    bench = _load_bench()
    rc = bench.main(["--quick", "--out", str(out / "results"), "--runs", str(out / "runs"),
                     "--workers", "2"])
    assert rc == 0
    return out / "results"


@pytest.mark.evolver
@pytest.mark.slow
def test_quick_writes_files(quick: Path) -> None:
    for name in ("quick_accuracy_vs_time.csv", "quick_accuracy_vs_time.png",
                 "quick_table.md", "quick_convergence.csv"):
        path = quick / name
        assert path.exists() and path.stat().st_size > 0, name
    table = pd.read_csv(quick / "quick_accuracy_vs_time.csv")
    for col in ("cpu_s", "wall_s", "steps", "n_vertices", "err_height", "err_drive_pressure",
                "err_phi", "lens_area_drift", "reference", "status"):
        assert col in table.columns, col
    assert set(table["precision"]) == {"d", "ld", "q"}
    assert (table["cpu_s"] > 0).all()
    assert table["wet"].any() and (~table["wet"]).any()


@pytest.mark.evolver
@pytest.mark.slow
def test_error_falls_with_refinement(quick: Path) -> None:
    table = pd.read_csv(quick / "quick_accuracy_vs_time.csv")
    space = table[table["groups"].str.contains("space")].sort_values("segment_min")
    assert list(space["segment_min"]) == [0.01, 0.02]
    assert (space["status"] == "t_max").all()  # fixed-time runs, late-time means
    fine, coarse = space.iloc[0], space.iloc[1]
    pd_falls = abs(fine["err_drive_pressure"]) < abs(coarse["err_drive_pressure"])
    h_falls = abs(fine["err_height"]) < abs(coarse["err_height"])
    assert pd_falls or h_falls
    # the P_d error of the coarse mesh is clearly resolved (about 1 %), not noise
    assert 3e-3 < coarse["err_drive_pressure"] < 3e-2


@pytest.mark.evolver
def test_protocols_quick_compares_fast_with_fine(tmp_path):
    """bench/protocols.py --quick: the same files as the full comparison, and what it
    measures could fail: fine must be the more expensive protocol and the wrapper's own
    share of a run a fraction of it."""
    path = BENCH.parent / "protocols.py"
    spec = importlib.util.spec_from_file_location("protocols", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["protocols"] = module
    spec.loader.exec_module(module)
    out = tmp_path / "results"
    assert module.main(["--quick", "--out", str(out), "--runs", str(tmp_path / "runs")]) == 0
    for name in ("quick_protocols.csv", "quick_protocols.md", "quick_protocols.png"):
        assert (out / name).stat().st_size > 0, name
    table = pd.read_csv(out / "quick_protocols.csv")
    cpu = table.groupby("protocol")["cpu_s"].median()
    assert cpu["fine"] > 2 * cpu["fast"], cpu
    # the wrapper's own share of a run's time is a fraction (its size is the benchmark's
    # figure, not a test's: measured 4-25 % on a loaded machine)
    assert ((table["overhead"] >= 0) & (table["overhead"] < 1)).all(), table["overhead"]
