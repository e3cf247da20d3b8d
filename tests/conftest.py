"""Shared fixtures. Tests run the real Surface Evolver (Debian package evolver-nox)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from evolver_wrap.scene import PRESETS, Numerics, Scene

FIXTURES = Path(__file__).parent / "fixtures"


def pytest_collection_modifyitems(config, items):
    if shutil.which("evolver-nox-d") is None:
        pytest.exit("Surface Evolver (evolver-nox-d) is not installed: "
                    "sudo apt-get install evolver-nox", returncode=3)


@pytest.fixture(scope="session")
def static_run(tmp_path_factory):
    """The static dry lens of the paper, A_b = 0.205 (run once per session)."""
    from evolver_wrap.run import run

    return run(Scene(drive=None), tmp_path_factory.mktemp("static") / "run", progress=False)


@pytest.fixture(scope="session", params=["paper", "fast"])
def steady_run(request, tmp_path_factory):
    """The paper's dry lens driven at V_d = 2 from rest to its steady state, once with the
    paper's protocol and once with the default (fast) one: every test of it checks both."""
    from evolver_wrap.run import run

    numerics = Numerics(**{**PRESETS[request.param], "t_max": 3.0, "preset": request.param})
    return run(Scene(numerics=numerics), tmp_path_factory.mktemp("steady") / "run",
               progress=False)
