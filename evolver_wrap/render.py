"""Render a scene into an Evolver datafile and command script (Jinja templates).

The command script is composed of one block per physical effect (``fe_scripts/blocks``);
:func:`effect_blocks` decides which ones a scene needs, so a static scene renders no
viscous stepping at all.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import jinja2

from . import __version__
from .geometry import DRIVING, LENS, Mesh, dry_lens_mesh
from .scene import Scene

#: Where templates/ and fe_scripts/ live (the repository root; override with
#: EVOLVER_WRAP_ROOT when the package is installed elsewhere).
ROOT = Path(os.environ.get("EVOLVER_WRAP_ROOT", Path(__file__).resolve().parent.parent))
TEMPLATE_DIRS = [ROOT / "templates", ROOT / "fe_scripts"]

DATAFILE = "lens.fe"
SCRIPT = "run.cmd"

#: Per-vertex work attributes of the dynamics (reals), declared in the datafile.
DYNAMIC_VERTEX_REALS = ["fx", "fy", "cx", "cy", "lsum", "mx", "my", "nx", "ny", "ww", "kn", "wcot"]

#: Static blocks always present; dynamic blocks in the order they are defined.
STATIC_BLOCKS = ["globals", "report", "dump", "minimise"]
DYNAMIC_BLOCKS = ["curvature", "pressure", "motion", "sweep", "junction", "wall", "regrid", "drive",
                  "steady", "guard", "stepper"]


@dataclass(frozen=True)
class Rendered:
    datafile: str
    script: str

    def write(self, directory: Path) -> tuple[Path, Path]:
        directory.mkdir(parents=True, exist_ok=True)
        fe, cmd = directory / DATAFILE, directory / SCRIPT
        fe.write_text(self.datafile)
        cmd.write_text(self.script)
        return fe, cmd


def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader([str(d) for d in TEMPLATE_DIRS]),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=False,
    )


def effect_blocks(scene: Scene) -> list[str]:
    """The script blocks a scene calls for (a static scene gets no stepping blocks)."""
    return STATIC_BLOCKS + (DYNAMIC_BLOCKS if scene.dynamic else [])


def build_mesh(scene: Scene) -> Mesh:
    seg = 0.5 * (scene.numerics.segment_min + scene.numerics.segment_max)
    return dry_lens_mesh(scene.lens.area, scene.channel.width, seg)


def render(scene: Scene) -> Rendered:
    """Render the datafile and command script of a scene."""
    env = environment()
    mesh = build_mesh(scene)
    n = scene.numerics
    ctx = {
        "title": f"evolver_wrap scene {scene.hash()}",
        "version": __version__,
        "mesh": mesh,
        "width": scene.channel.width,
        "films": mesh.films,
        "regions": mesh.bodies,
        "drive_region": DRIVING,
        "lens_region": LENS,
        "leading_film": 3,
        "dynamic": scene.dynamic,
        "drive": scene.drive,
        "numerics": n,
        "blocks": effect_blocks(scene),
        "binary_hint": f"evolver-nox-{n.precision}",
        "vertex_work_reals": DYNAMIC_VERTEX_REALS if scene.dynamic else [],
    }
    return Rendered(
        datafile=env.get_template("lens.fe.j2").render(**ctx),
        script=env.get_template("run.cmd.j2").render(**ctx),
    )


def template_digest() -> str:
    """Hash of every template file, so a cache can tell when the scripts changed."""
    h = hashlib.sha256()
    for d in TEMPLATE_DIRS:
        for p in sorted(d.rglob("*.j2")):
            h.update(p.relative_to(ROOT).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]
