"""The general builder: a foam of bubble polygons, dry or wet, with an obstacle's arcs
where there is one; and the ``polygons`` kind (the user's own polygons, or the bodies of a
2D string-model datafile). The foam graph and the dry mesh are polygons.py's, the Plateau
borders wet.py's: this module puts them together, so neither needs the other."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..geometry import Mesh
from ..topology import Topology
from .common import segment_target
from .obstacle import disc_of, obstacle_observables
from .polygons import Point, _error, dry_mesh, foam_graph, foam_topology
from .wet import wet_mesh

if TYPE_CHECKING:
    from ..scene import Scene


def build_polygons(scene: Scene, polygons: list[list[Point]], kind: str
                   ) -> tuple[Topology, Mesh]:
    """Topology and mesh of a foam of the given bubble polygons (dry or wet; an obstacle's
    arcs as sides between points on its circle)."""
    width = scene.channel.width
    g = foam_graph(polygons, width, disc_of(scene))
    seg = segment_target(scene)
    if scene.wet:
        m, films, borders = wet_mesh(g, scene, seg, len(polygons))
    else:
        m, films = dry_mesh(g, width, seg, len(polygons))
        borders = []
    topo = foam_topology(kind, m, films, len(polygons), borders)
    if g.disc is not None:
        topo.observables += obstacle_observables()
    return topo, m


def polygons_from_datafile(path: Path) -> list[list[Point]]:
    """The bodies of a 2D string-model Evolver datafile as polygons (each body's facet
    loop); bodies are taken in id order."""
    from ..dump import DumpParseError, parse_dump

    try:
        d = parse_dump(path, require_read=False)
    except (OSError, DumpParseError) as exc:
        raise _error(f"file {str(path)!r}: cannot read it as an Evolver datafile ({exc})"
                     ) from exc
    v, e = d.vertices, d.edges
    polys = []
    for _, body in d.bodies.iterrows():
        loop: list[int] = []
        for f in body["facets"]:
            edges = d.facets.loc[abs(f), "edges"]
            edges = edges if f > 0 else [-x for x in reversed(edges)]
            for ed in edges:
                row = e.loc[abs(ed)]
                loop.append(int(row["v1"] if ed > 0 else row["v2"]))
        polys.append([(float(v.loc[p, "x"]), float(v.loc[p, "y"])) for p in loop])
    if not polys:
        raise _error(f"file {str(path)!r} has no bodies")
    return polys


def build(scene: Scene) -> tuple[Topology, Mesh]:
    """The ``polygons`` kind: the scene's own bubbles, or a datafile's bodies."""
    f = scene.foam
    polys = ([list(p) for p in f.polygons] if f.polygons
             else polygons_from_datafile(Path(f.file)))
    return build_polygons(scene, polys, "polygons")
