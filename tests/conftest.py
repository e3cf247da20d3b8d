"""Shared fixtures. Tests run the real Surface Evolver (Debian package evolver-nox)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from evolver_wrap.scene import Numerics, Scene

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


@pytest.fixture(scope="session")
def steady_run(tmp_path_factory):
    """The paper's dry lens driven at V_d = 2 from rest to its steady state (paper protocol)."""
    from evolver_wrap.run import run

    return run(Scene(numerics=Numerics(t_max=3.0)), tmp_path_factory.mktemp("steady") / "run",
               progress=False)
