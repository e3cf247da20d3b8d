"""MkDocs hooks (mkdocs.yml ``hooks:``): the generated pages and the benchmark figures.

* ``reference/scene.md``, ``reference/effects.md`` and ``gallery.md`` are generated from the
  code at every build (``docs/gen_reference.py``), so they cannot drift from it;
* ``bench/results/*.png|csv|txt`` are served as ``results/...`` (the numerics and validation
  pages show the figures and tables the benchmark scripts write there).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]


def _gen():
    spec = importlib.util.spec_from_file_location("gen_reference", ROOT / "docs" /
                                                  "gen_reference.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("gen_reference", mod)
    spec.loader.exec_module(mod)
    return mod


def on_files(files, config):
    gen = _gen()
    for uri, make in (("reference/scene.md", gen.scene_reference),
                      ("reference/effects.md", gen.effects_reference),
                      ("gallery.md", gen.gallery_page)):
        files.append(File.generated(config, uri, content=make()))
    results = ROOT / "bench" / "results"
    for p in sorted(results.iterdir()):
        if p.suffix in (".png", ".csv", ".txt"):
            files.append(File.generated(config, f"results/{p.name}", abs_src_path=str(p)))
    return files
