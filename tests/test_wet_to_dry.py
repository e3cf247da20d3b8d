"""Wet -> dry (issue 14): the recorded mesh-converged wet lens at small borders.

``evolver_wrap/data/wet_to_dry.json`` is written by ``bench/wet_to_dry.py`` (A_b 0.205,
theta 0.18, V_d 2, A_PB/A_b 0.01 ... 0.0002, radius border mesh, three meshes per area ratio,
Richardson). The slow test runs the coarsest mesh of A_PB/A_b 0.001 again (~10 CPU s) and checks
it against the record; the fast ones check what the record claims.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from evolver_wrap.reference import REFERENCE_PATH
from evolver_wrap.theory import steady_lens

DATA = REFERENCE_PATH.with_name("wet_to_dry.json")
BENCH = Path(__file__).resolve().parent.parent / "bench"
QUANTITIES = ("height", "drive_pressure", "phi")


def _data() -> dict:
    return json.loads(DATA.read_text())


def test_recorded_dry_values_are_the_theory():
    data = _data()
    st = steady_lens(0.205, 2.0)
    assert data["dry_theory"]["height"] == pytest.approx(st.height, rel=1e-9)
    assert data["dry_theory"]["drive_pressure"] == pytest.approx(st.drive_pressure, rel=1e-9)
    assert data["dry_theory"]["phi"] == pytest.approx(st.phi, rel=1e-9)


def test_recorded_wet_lens_approaches_the_dry_one_monotonically():
    """Smaller borders: h up, P_d and phi down, towards the dry values, each step larger than
    the two values' errors (the measured law, docs/wet_to_dry.md)."""
    data = _data()
    conv = sorted(data["converged"], key=lambda c: -c["r"])
    assert len(conv) >= 3
    dry = data["dry_theory"]
    for q, sign in (("height", +1), ("drive_pressure", -1), ("phi", -1)):
        for big, small in zip(conv, conv[1:], strict=False):
            step = sign * (small[q]["value"] - big[q]["value"])
            assert step > big[q]["error"] + small[q]["error"], (q, big["area_ratio"])
            # still on the wet side of the dry value
            assert sign * (dry[q] - small[q]["value"]) > 0, (q, small["area_ratio"])


@pytest.mark.evolver
@pytest.mark.slow
def test_fresh_run_reproduces_the_recorded_mesh_value(tmp_path):
    """A_PB/A_b 0.001, coarsest mesh (f = 2): a fresh run's steady values equal the record's
    (the same scene and build: agreement far below the mesh error, measured ~1e-4 of h between
    f = 2 and f = sqrt 2), and the recorded converged value is within 3x the mesh-to-mesh
    change of it (the extrapolation stays in its asymptotic range)."""
    sys.path.insert(0, str(BENCH))
    try:
        import wet_to_dry
    finally:
        sys.path.remove(str(BENCH))
    data = _data()
    rec = next(m for m in data["meshes"] if m["area_ratio"] == 0.001 and m["factor"] == 2.0)
    fresh = wet_to_dry.run_point(0.001, 2.0, tmp_path, rec["t_end"], reuse_only=False)
    assert fresh is not None and fresh["status"] == "t_max"
    conv = next(c for c in data["converged"] if c["area_ratio"] == 0.001)
    finer = [m for m in data["meshes"] if m["area_ratio"] == 0.001 and m["factor"] < 2.0]
    for q in QUANTITIES:
        mesh_change = abs(rec[q] - max(finer, key=lambda m: m["factor"])[q])
        assert fresh[q] == pytest.approx(rec[q], abs=0.05 * mesh_change), q
        assert abs(fresh[q] - conv[q]["value"]) < 3 * mesh_change + conv[q]["error"], q
