"""What every builder shares: the mesh's segment length, the corners of a mesh, the
columns every driven channel reports."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..geometry import APEX, FIXED_CORNER, JUNCTION, WALL_CONTACT, Mesh
from ..topology import Corner, Film, Observable, Region

if TYPE_CHECKING:
    from ..scene import Scene


def segment_target(scene: Scene) -> float:
    """Segment length of the initial mesh: halfway between the shortest interior segment
    and the longest segment allowed (regridding keeps it in range from then on)."""
    return 0.5 * (scene.numerics.interior_segment_limit + scene.numerics.segment_max)


def corners_of(m: Mesh, films: list[Film]) -> list[Corner]:
    """Every corner vertex of a mesh with its kind and the films that meet there."""
    tension = {f.id: f.tension for f in films}
    at: dict[int, list[int]] = {}
    for e in m.edges:
        if e["film"] > 0:
            for v in (e["v1"], e["v2"]):
                at.setdefault(v, []).append(e["film"])
    out = []
    for v in m.vertices:
        k = v["kind"]
        fs = tuple(sorted(set(at.get(v["id"], []))))
        if k == JUNCTION:
            wet = any(abs(tension[f] - 1.0) > 1e-12 for f in fs)
            out.append(Corner(v["id"], "border_corner" if wet else "junction", fs))
        elif k == APEX:
            out.append(Corner(v["id"], "apex", fs))
        elif k == WALL_CONTACT:
            out.append(Corner(v["id"], "wall_contact", fs, wall=v["constraint"],
                              angle=v["wpsi"]))
        elif k == FIXED_CORNER:
            out.append(Corner(v["id"], "fixed", fs, wall=v["constraint"] or 0))
    return out


def channel_observables(driving: int, borders: list[Region]
                        ) -> tuple[list[Observable], list[Observable]]:
    """The driving bubble's pressure (a steady-state quantity) and area, and each Plateau
    border's area and pressure (time-series columns ``border_area_<name>``, ...)."""
    drive = [Observable("drive_pressure", f"pres[{driving}]", steady=True),
             Observable("drive_area", f"body[{driving}].volume")]
    rest = []
    for b in borders:
        rest.append(Observable(f"border_area_{b.name}", f"body[{b.id}].volume"))
        rest.append(Observable(f"border_pressure_{b.name}", f"pres[{b.id}]"))
    return drive, rest

