"""The documentation: the README and the site (mkdocs.yml, docs/) say what the code does.

The scene reference and the effects table are generated from the code; these tests check
that the generation covers everything the code accepts, that every scene is in the gallery,
that no page tells the history of its own writing, and that the site builds in strict mode.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from evolver_wrap import scene as scene_mod
from evolver_wrap.effects import EFFECTS
from evolver_wrap.scene import Scene, SceneError

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, DOCS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(name, mod)
    spec.loader.exec_module(mod)
    return mod


gen = _load("gen_reference")
gallery = _load("gallery")


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]


#: phrases that tell who wrote a part, where or when (not what was measured): the helper or
#: session that made it, the branch it was on, a merge, a commit it was made at, the load
#: of the machine while it was measured, a date
HISTORY = [r"\bhelpers?\b", r"\bsessions?\b", r"\bon (a |this )branch\b",
           r"\bbranch [`'\"]?[a-z0-9]*(rule|fix|docs|main)\b", r"\bgit branch\b",
           r"\bmerged (after|before|from|into) (main|the \w+ branch)\b", r"\bmade at\b",
           r"\bnot rerun\b", r"\b(before|since|after|until) (issue|#) ?#?\d+",
           r"\(issue #?\d+", r"\bissue #?\d+'s\b", r"\b20\d\d-\d\d-\d\d\b",
           r"\b(commit|at|base) `?[0-9a-f]{7,40}\b", r"\bload average\b",
           r"\bother agents?\b", r"\bthis machine\b", r"\bwritten (by|on|when)\b"]


def test_no_page_tells_who_made_it_or_when():
    hits = []
    for p in pages():
        for i, line in enumerate(p.read_text().splitlines(), 1):
            for pat in HISTORY:
                m = re.search(pat, line, re.I)
                if m:
                    hits.append(f"{p.relative_to(ROOT)}:{i}: {m.group(0)!r}: {line.strip()[:90]}")
    assert not hits, "history of writing in the docs:\n" + "\n".join(hits)


def accepted_keys() -> set[str]:
    """Every section.key a scene accepts, as the scene's own error message lists them."""
    keys = set()
    for section in ("channel", "lens", "foam", "obstacle", "drive", "plateau_borders",
                    "diffusion", "domain", "shear", "numerics"):
        with pytest.raises(SceneError) as err:
            Scene.from_dict({section: {"no_such_key": 1}})
        listed = re.search(r"allowed in \[\w+\]: \[(.*?)\]", str(err.value)).group(1)
        keys |= {f"{section}.{k.strip(chr(39))}" for k in listed.split(", ")}
    return keys


def test_scene_reference_lists_every_key_a_scene_accepts_with_its_meaning():
    rows = {f"{sec}.{key}": (default, meaning, allowed)
            for sec, key, default, meaning, allowed in gen.scene_keys()}
    page = gen.scene_reference()
    missing = accepted_keys() - set(rows)
    assert not missing, f"keys a scene accepts but the scene reference omits: {missing}"
    undocumented = sorted(k for k, (_, meaning, _) in rows.items() if not meaning)
    assert not undocumented, (f"keys without a meaning (a '#:' comment beside the field in "
                              f"scene.py): {undocumented}")
    for key in rows:
        assert f"| `{key.split('.')[1]}` |" in page
    # every validated key's range is on the page
    for key in gen.validation_rules():
        assert key in rows, f"scene.py validates {key}, which the reference does not list"
        assert rows[key][2], f"{key}: its allowed values are missing"


def test_scene_reference_defaults_are_the_dataclasses():
    rows = {f"{sec}.{key}": default for sec, key, default, _, _ in gen.scene_keys()}
    for f in dataclasses.fields(scene_mod.Numerics):
        assert rows[f"numerics.{f.name}"] == f.default


def test_every_block_file_is_in_the_registry_or_included_by_one():
    blocks = ROOT / "fe_scripts" / "blocks"
    files = {p.name.removesuffix(".cmd.j2") for p in blocks.glob("*.cmd.j2")}
    registered = {e.name for e in EFFECTS}
    included = set(gen.block_includes())
    assert registered <= files, f"registry entries without a block: {registered - files}"
    assert files <= registered | included, (f"block files neither in effects.EFFECTS nor "
                                            f"included by a block: {files - registered - included}")
    table = gen.effects_reference()
    for name in registered:
        assert f"| `{name}` |" in table


def test_every_scene_is_in_the_gallery_with_its_picture_and_in_the_readme():
    assert not gallery.missing_scenes()
    readme = (ROOT / "README.md").read_text()
    for e in gallery.GALLERY:
        png = DOCS / "figures" / "gallery" / f"{e.name}.png"
        assert png.exists(), f"{png.relative_to(ROOT)}: run docs/gallery.py {e.name}"
        assert f"docs/figures/gallery/{e.name}.png" in readme
        assert f"scenes/{e.scene}" in gen.gallery_page()
    assert "docs/gallery.py" in readme


def test_readme_is_short_and_names_its_commands():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 160
    # CI (.ci/run) runs this command; the README must give it as written
    assert "./setup.sh && .venv/bin/python -m pytest -q" in readme
    assert ".venv/bin/evolver-wrap run scenes/standard_wet.toml --out runs/standard" in readme
    assert "mkdocs build --strict" in readme
    for link in re.findall(r"\]\(([^)#]+)", readme):
        if not link.startswith("http"):
            assert (ROOT / link).exists(), f"README links to a missing file: {link}"


@pytest.mark.skipif(shutil.which("mkdocs") is None
                    and not (Path(sys.executable).parent / "mkdocs").exists(),
                    reason="mkdocs not installed (pip install -e '.[docs]'; setup.sh does)")
def test_site_builds_in_strict_mode(tmp_path):
    exe = Path(sys.executable).parent / "mkdocs"
    cmd = [str(exe) if exe.exists() else "mkdocs", "build", "--strict", "--site-dir",
           str(tmp_path / "site")]
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    for page in ("reference/scene/index.html", "gallery/index.html", "api/index.html",
                 "validation/index.html"):
        assert (tmp_path / "site" / page).exists()
