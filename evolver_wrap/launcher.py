"""The one edge where Evolver begins: find the binary, read its banner, launch it.

Everything above this seam (run directories, resume, sweeps, the critical search's
steering, the T1 log) talks to a :class:`Launcher` and cannot tell which one it has: the
real :class:`EvolverLauncher` (the default), or a :class:`~evolver_wrap.replay.Replay` of a
recorded run, which the tests of those layers use without the binary. A replay is chosen
with :func:`using` (this thread and what it calls) or, for sweeps whose points run in other
processes, with the environment variable ``EVOLVER_WRAP_REPLAY`` (a folder of recordings,
replay.py). A replay is never evidence for a physical claim: physics is tested with the
real Evolver.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Protocol

from . import evolver

REPLAY_ENV = "EVOLVER_WRAP_REPLAY"


class Launcher(Protocol):
    def find_binary(self, precision: str = "d") -> Path: ...

    def version_banner(self, binary: Path) -> str: ...

    def launch(self, binary: Path, datafile: str, script: str, cwd: Path, log_path: Path,
               timeout_s: float, on_line: Callable[[str], None] | None = None,
               on_start: Callable[[int], None] | None = None, append: bool = False,
               keep_fds: tuple[int, ...] = ()) -> evolver.LaunchResult: ...


class EvolverLauncher:
    """The real Surface Evolver binary (evolver.py)."""

    def find_binary(self, precision: str = "d") -> Path:
        return evolver.find_binary(precision)

    def version_banner(self, binary: Path) -> str:
        return evolver.version_banner(binary)

    def launch(self, binary: Path, datafile: str, script: str, cwd: Path, log_path: Path,
               timeout_s: float, on_line: Callable[[str], None] | None = None,
               on_start: Callable[[int], None] | None = None, append: bool = False,
               keep_fds: tuple[int, ...] = ()) -> evolver.LaunchResult:
        return evolver.launch(binary, datafile, script, cwd, log_path, timeout_s,
                              on_line=on_line, on_start=on_start, append=append,
                              keep_fds=keep_fds)


_CURRENT: contextvars.ContextVar[Launcher | None] = contextvars.ContextVar(
    "evolver_wrap_launcher", default=None)


def current_launcher() -> Launcher:
    """The launcher in use: set by :func:`using`, else a replay named by
    ``EVOLVER_WRAP_REPLAY``, else the real Evolver."""
    chosen = _CURRENT.get()
    if chosen is not None:
        return chosen
    folder = os.environ.get(REPLAY_ENV)
    if folder:
        from .replay import Replay

        return Replay(Path(folder))
    return EvolverLauncher()


@contextlib.contextmanager
def using(launcher: Launcher) -> Iterator[Launcher]:
    """Run the code inside with ``launcher`` (e.g. a replay) instead of the real Evolver."""
    token = _CURRENT.set(launcher)
    try:
        yield launcher
    finally:
        _CURRENT.reset(token)
