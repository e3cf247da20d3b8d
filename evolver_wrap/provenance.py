"""Provenance: what every run's manifest.json records of where and how it ran (a scene's
run, run.py, and a user's model, model_run.py, alike)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from .timestamps import now
from .version import __version__


def git_commit() -> str | None:
    """The package's git commit, where it runs from a checkout."""
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return (out.stdout.strip() or None) if out.returncode == 0 else None


def provenance(binary: Path, banner: str, command: list[str] | None, script: str,
               datafile: str) -> dict[str, Any]:
    """The manifest's record of the binary, the versions, the command lines, the host, the
    wrapper's pid, the start and (inside a SLURM job) the job's id; status ``running``."""
    manifest: dict[str, Any] = {
        "evolver_binary": str(binary),
        "evolver_banner": banner,
        "package_version": __version__,
        "git_commit": git_commit(),
        "python": sys.version.split()[0],
        "command_line": command if command is not None else sys.argv,
        "evolver_command": [binary.name, "-x", "-f", script, datafile],
        "host": os.uname().nodename,
        "wrapper_pid": os.getpid(),
        "start": now(),
        "end": None,
        "status": "running",
    }
    if os.environ.get("SLURM_JOB_ID"):  # run inside a SLURM job (sweep --slurm): which one
        manifest["slurm_job_id"] = os.environ["SLURM_JOB_ID"]
    return manifest
