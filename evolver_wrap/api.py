"""The package's ``run``: one call for a scene (:func:`evolver_wrap.run.run`) or a user's
model (:func:`evolver_wrap.model_run.run_model`, docs/models.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .model import Model
from .model_run import ModelRun, run_model
from .run import Run
from .run import run as run_scene
from .scene import Scene


def run(scene: Scene | Model, out: str | Path, **options: Any) -> Run | ModelRun:
    """Run a :class:`~evolver_wrap.scene.Scene` (every option of :func:`evolver_wrap.run.run`)
    or a :class:`~evolver_wrap.model.Model` (``overwrite``, ``progress``, ``command``) in the
    directory ``out``."""
    if isinstance(scene, Model):
        return run_model(scene, out, **options)
    return run_scene(scene, out, **options)
