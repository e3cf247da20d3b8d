"""Stored converged references (no Evolver): the standard wet lens, extrapolated over meshes.

``data/wet_reference.json`` is written by ``bench/wet_reference.py``: the standard wet case
(A_b 0.205, A_PB/A_b 0.01, theta 0.18, V_d 2) run with the default numerics scaled on three
meshes and Richardson-extrapolated, each value with its error estimate. There is no wet theory:
this is what the wet tests and ``bench/protocols.py`` measure the default protocol against.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

REFERENCE_PATH = Path(__file__).resolve().parent / "data" / "wet_reference.json"

#: The standard wet case, as scene overrides of the default scene.
WET_STANDARD: dict[str, Any] = {"lens.area": 0.205, "drive.velocity": 2.0,
                                "plateau_borders.area_ratio": 0.01,
                                "plateau_borders.contact_angle": 0.18}


@dataclass(frozen=True)
class Reference:
    """A reference value and its estimated error (absolute, same units)."""

    value: float
    error: float


@cache
def wet_reference() -> dict[str, Reference]:
    """``height``, ``drive_pressure`` and ``phi`` of the standard wet lens (steady state)."""
    data = json.loads(REFERENCE_PATH.read_text())
    return {q: Reference(float(r["value"]), float(r["error"]))
            for q, r in data["reference"].items()}
