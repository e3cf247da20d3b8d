"""evolver_wrap: viscous-froth simulations of 2D foams through Surface Evolver.

Conventions (dimensionless, as in Vitasari & Cox): channel walls at y=0 (the lens's
wall) and y=H; flow in +x; film tension 1; drag coefficient 1.
"""

from .api import run
from .model import Model, ModelError
from .model_run import ModelRun, resume_model, run_model
from .run import Run
from .scene import Channel, Drive, Lens, Numerics, Scene, SceneError
from .version import __version__

__all__ = ["Channel", "Drive", "Lens", "Model", "ModelError", "ModelRun", "Numerics", "Run",
           "Scene", "SceneError", "resume_model", "run", "run_model", "__version__"]
