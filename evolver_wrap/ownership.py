"""Who owns a run: the lifetime of Evolver tied to its wrapper, one owner per run directory,
and the signals that interrupt a run cleanly.

* **Parent-death signal.** Every Evolver child is started with ``PR_SET_PDEATHSIG`` =
  SIGKILL (Linux ``prctl``, set in the child between fork and exec, so it needs no code of
  the wrapper to run): when the wrapper dies, however it dies (SIGKILL included), the kernel
  kills its Evolver at once. The signal is tied to the *thread* that started the child; the
  launching thread is the one that waits for Evolver, so it outlives it.
* **Run lock.** The owner of a run directory holds an exclusive ``flock`` on its
  ``.owner.lock`` for the whole run, and Evolver inherits the locked descriptor: the lock is
  free only when no process of the run is left. ``run --force``, ``resume``, sweeps and the
  critical search all take it first and refuse (:class:`RunDirectoryBusy`) while it is held.
* **Signals.** :func:`interrupting_signals` turns SIGTERM and SIGHUP (SIGINT already is
  KeyboardInterrupt) into :class:`Interrupted`, so the ordinary clean-up runs: Evolver is
  ended, the run is recorded ``interrupted`` and stays resumable.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import fcntl
import os
import signal
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

#: The lock file inside a run directory (kept: removing it could let two owners lock two
#: different files).
LOCK_FILE = ".owner.lock"

_PR_SET_PDEATHSIG = 1


class RunDirectoryError(RuntimeError):
    """The run directory cannot be used (exists with another run in it, ...)."""


class RunDirectoryBusy(RunDirectoryError):
    """Another live process (a wrapper or its Evolver) owns the run directory."""


class Interrupted(KeyboardInterrupt):
    """The wrapper received SIGTERM or SIGHUP (or SIGINT): the run was ended cleanly."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"signal {signal.Signals(signum).name}")

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


# ------------------------------------------------------------------ parent-death signal
def _libc() -> ctypes.CDLL | None:
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name or "libc.so.6", use_errno=True)
    except OSError:  # not Linux/glibc: no parent-death signal
        return None


_LIBC = _libc()


def die_with_parent(sig: int = signal.SIGKILL) -> Callable[[], None]:
    """A ``preexec_fn`` for :class:`subprocess.Popen`: the child gets ``sig`` when the
    thread that started it ends. Checks the race where the parent died before ``prctl``."""
    parent = os.getpid()
    libc = _LIBC

    def preexec() -> None:
        if libc is not None:
            libc.prctl(_PR_SET_PDEATHSIG, sig, 0, 0, 0)
        if os.getppid() != parent:  # the wrapper is already gone
            os._exit(1)

    return preexec


def set_parent_death_signal(sig: int = signal.SIGTERM) -> None:
    """Ask the kernel to send ``sig`` to *this* process when its parent thread ends (used by
    local sweep workers, so that a killed sweep takes its workers, hence their Evolvers,
    with it)."""
    if _LIBC is not None:
        _LIBC.prctl(_PR_SET_PDEATHSIG, sig, 0, 0, 0)


# ------------------------------------------------------------------ the run lock
class RunLock:
    """An exclusive ``flock`` on ``<run dir>/.owner.lock``; ``fd`` is passed to Evolver so
    the lock lives as long as any process of the run."""

    def __init__(self, directory: Path):
        self.directory = Path(directory)
        self.path = self.directory / LOCK_FILE
        self.fd: int | None = None

    def acquire(self) -> RunLock:
        self.directory.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read_holder(fd)
            os.close(fd)
            raise RunDirectoryBusy(
                f"{self.directory} is owned by a live run ({holder}); it is refused until no "
                "process of that run is left") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"host {os.uname().nodename} pid {os.getpid()}\n".encode())
        self.fd = fd
        return self

    def note_child(self, pid: int) -> None:
        """Record the Evolver pid in the lock file (for the refusal message)."""
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.write(self.fd, f"evolver pid {pid}\n".encode())

    def release(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None

    def __enter__(self) -> RunLock:
        return self.acquire() if self.fd is None else self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _read_holder(fd: int) -> str:
    try:
        text = os.pread(fd, 256, 0).decode(errors="replace").strip()
    except OSError:
        text = ""
    return ", ".join(text.splitlines()) or "holder unknown"


def owned(directory: Path) -> bool:
    """True while a live process holds the run directory's lock."""
    path = Path(directory) / LOCK_FILE
    if not path.exists():
        return False
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


# ------------------------------------------------------------------ signals
_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


def raise_interrupted(signum: int, frame: object) -> None:
    raise Interrupted(signum)


@contextlib.contextmanager
def interrupting_signals() -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP raise :class:`Interrupted` in the main thread
    (as SIGINT raises KeyboardInterrupt). Outside the main thread it does nothing (Python
    delivers signals to the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in _SIGNALS}
    for s in _SIGNALS:
        if previous[s] in (signal.SIG_DFL, None) or previous[s] is raise_interrupted:
            signal.signal(s, raise_interrupted)
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)
