"""What every CLI subcommand shares: loading a scene with ``--set`` overrides and printing
strict JSON. (Its own module so that ``cli`` and ``cli_sweep`` both import it, not each
other.)"""

from __future__ import annotations

from typing import Any

from .files import json_text
from .model import Model, is_model_toml
from .scene import DEFAULT_SCENE, Scene, parse_override


def load_scene(path: str | None, overrides: list[str]) -> Scene | Model:
    """The scene in ``path`` (the default scene if None) with ``SECTION.KEY=VALUE``
    overrides applied; a TOML with a ``[model]`` table is a :class:`~evolver_wrap.model.
    Model` (overrides ``model.parameters.NAME=VALUE``)."""
    if path and is_model_toml(path):
        model = Model.from_toml(path)
        return model.with_overrides(dict(parse_override(o) for o in overrides)) \
            if overrides else model
    scene = Scene.from_toml(path) if path else DEFAULT_SCENE
    if overrides:
        scene = scene.with_overrides(dict(parse_override(o) for o in overrides))
    return scene


def print_json(data: Any, reason: str | None = None) -> None:
    """Print ``data`` as strict JSON (non-finite numbers become null; see files.strict)."""
    print(json_text(data, reason))
