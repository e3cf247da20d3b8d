"""The one edge to the outside world: find the Evolver binary, launch it, classify failures.

Everything else in the package talks to Evolver only through :func:`launch`.
"""

from __future__ import annotations

import contextvars
import errno
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from . import protocol
from .ownership import die_with_parent

INSTALL_HINT = (
    "install Surface Evolver with `sudo apt-get install evolver-nox` (Debian/Ubuntu: gives "
    "evolver-nox-d, -ld and -q), or point the EVOLVER environment variable at a binary"
)


class EvolverError(RuntimeError):
    """Evolver could not be run, or its run failed. ``log`` points at the full output."""

    def __init__(self, message: str, log: Path | None = None):
        self.log = log
        super().__init__(message + (f" (log: {log})" if log else ""))


class EvolverNotFound(EvolverError):
    """No Evolver binary for the requested precision."""


class EvolverScriptError(EvolverError):
    """A rendered script or datafile has a syntax error (a bug in the templates)."""


class EvolverRuntimeError(EvolverError):
    """Evolver stopped with a runtime error, or died from a signal."""


class EvolverTimeout(EvolverError):
    """The run exceeded its wall-clock limit and was killed."""


class EvolverStalled(EvolverError):
    """Evolver printed nothing for much longer than its own output rate implies (the
    minimiser stuck inside one step): it was ended instead of waiting out the timeout."""


class EvolverCancelled(EvolverError):
    """The caller asked for the run to stop (a cancelled Dask future); Evolver was ended."""


class OutputWriteError(EvolverError):
    """The wrapper could not write the run's output (its log or time series); Evolver was
    stopped at once. ``disk_full`` is True for ENOSPC, EDQUOT and EFBIG."""

    def __init__(self, message: str, log: Path | None = None, disk_full: bool = False):
        self.disk_full = disk_full
        super().__init__(message, log)


#: errno values that mean "no room for the output": disk full, quota, file-size limit.
NO_ROOM = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


def output_error(exc: OSError, what: str, log: Path | None = None) -> OutputWriteError:
    """An :class:`OutputWriteError` for ``exc`` raised while writing ``what``; a full disk
    reads "disk full: ..." (the reason recorded in summary.json and manifest.json)."""
    full = exc.errno in NO_ROOM
    cause = os.strerror(exc.errno) if exc.errno else str(exc)
    if not full:
        return OutputWriteError(f"cannot write {what}: {cause}; Evolver was stopped", log)
    return OutputWriteError(
        f"disk full: {cause} writing {what}; Evolver was stopped. Free space (or move the "
        "run directory), then `evolver-wrap resume RUN_DIR` continues from the last complete "
        "dump", log, disk_full=True)


class SimulationFailed(EvolverError):
    """Evolver ran, but the simulation's own guards stopped it (NaN, area jump, zig-zag
    mesh, collapsed segment): the reason is in the message and in summary.json."""


def find_binary(precision: str = "d") -> Path:
    """The Evolver binary: $EVOLVER if set, else ``evolver-nox-<precision>`` on PATH."""
    env = os.environ.get("EVOLVER")
    if env:
        path = Path(env)
        if not (path.is_file() and os.access(path, os.X_OK)):
            found = shutil.which(env)
            if not found:
                raise EvolverNotFound(f"EVOLVER={env!r} is not an executable file; {INSTALL_HINT}")
            path = Path(found)
        return path
    name = f"evolver-nox-{precision}"
    found = shutil.which(name)
    if not found:
        raise EvolverNotFound(f"no `{name}` on PATH; {INSTALL_HINT}")
    return Path(found)


def version_banner(binary: Path) -> str:
    """First line of ``binary -V`` (e.g. 'Surface Evolver 2.70a ...')."""
    try:
        out = subprocess.run([str(binary), "-V"], stdin=subprocess.DEVNULL, capture_output=True,
                             text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EvolverNotFound(f"{binary} does not run ({exc}); {INSTALL_HINT}") from exc
    text = (out.stdout or out.stderr).strip()
    if not text:
        raise EvolverNotFound(f"{binary} -V printed nothing; is it Surface Evolver? {INSTALL_HINT}")
    return text.splitlines()[0]


@dataclass(frozen=True)
class LaunchResult:
    returncode: int
    wall_s: float
    cpu_s: float
    command: list[str]


def command_line(binary: Path, script: str, datafile: str) -> list[str]:
    """Batch mode: -x makes errors exit non-zero instead of reading stdin."""
    return [str(binary), "-x", "-f", script, datafile]


#: Stall detection: once Evolver has printed STALL_WARMUP progress lines (time-series rows,
#: prefix PROGRESS_PREFIX), a silence longer than max(STALL_MIN_S, STALL_FACTOR x the longest
#: of the last STALL_WINDOW gaps between them) ends it. Only progress lines count: the
#: script's echo at the start says nothing of the step rate, and the static minimisation
#: before the first step (tens of seconds for a wet foam) is covered by timeout_s alone.
#: Environment variables EVOLVER_WRAP_STALL_FACTOR / EVOLVER_WRAP_STALL_MIN_S override the
#: defaults (e.g. on a cluster with slow nodes).
PROGRESS_PREFIX = protocol.kind("TS").tag + " "  # a time-series row (protocol.py)
STALL_FACTOR = 50.0
STALL_MIN_S = 60.0
STALL_WARMUP = 5
STALL_WINDOW = 50

#: A check the launcher polls while Evolver runs; True asks it to stop (see run_point: a
#: cancelled Dask future). Context-local, so no signature above launch carries it.
STOP_CHECK: contextvars.ContextVar[Callable[[], bool] | None] = contextvars.ContextVar(
    "evolver_wrap_stop_check", default=None)


def stall_settings() -> tuple[float, float]:
    """(factor, minimum seconds) of the stall rule, from the environment or the defaults."""
    def env(name: str, default: float) -> float:
        text = os.environ.get(name)
        if text is None:
            return default
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"{name}={text!r} must be a positive number") from None
        if not value > 0:
            raise ValueError(f"{name}={text!r} must be a positive number")
        return value

    return env("EVOLVER_WRAP_STALL_FACTOR", STALL_FACTOR), env("EVOLVER_WRAP_STALL_MIN_S",
                                                               STALL_MIN_S)


class _Heartbeat:
    """Times between progress lines; says when a silence is a stall."""

    def __init__(self, factor: float, min_s: float):
        self.factor, self.min_s = factor, min_s
        self.last = time.monotonic()
        self.lines = 0
        self.gaps: list[float] = []
        self.lock = threading.Lock()

    def beat(self) -> None:
        now = time.monotonic()
        with self.lock:
            if self.lines >= 1:
                self.gaps.append(now - self.last)
                del self.gaps[:-STALL_WINDOW]
            self.last = now
            self.lines += 1

    def limit(self) -> float | None:
        """The silence (s) that counts as a stall; None before the rate is known."""
        with self.lock:
            if self.lines < STALL_WARMUP or not self.gaps:
                return None
            return max(self.min_s, self.factor * max(self.gaps))

    def silence(self) -> float:
        with self.lock:
            return time.monotonic() - self.last


def launch(binary: Path, datafile: str, script: str, cwd: Path, log_path: Path,
           timeout_s: float, on_line: Callable[[str], None] | None = None,
           on_start: Callable[[int], None] | None = None, append: bool = False,
           keep_fds: tuple[int, ...] = ()) -> LaunchResult:
    """Run Evolver in ``cwd`` with stdin closed, streaming every output line to ``log_path``
    and ``on_line``. Raises an :class:`EvolverError` subclass on any failure.

    Evolver dies with the calling thread (parent-death signal), is ended when it stalls
    (:class:`EvolverStalled`) or when :data:`STOP_CHECK` says so, and inherits ``keep_fds``
    (the run directory's lock, so the lock is held while Evolver lives)."""
    cmd = command_line(binary, script, datafile)
    # line-buffer Evolver's stdout so progress streams (stdbuf is in coreutils)
    stdbuf = shutil.which("stdbuf")
    argv = [stdbuf, "-oL", *cmd] if stdbuf else cmd
    factor, min_s = stall_settings()
    heartbeat = _Heartbeat(factor, min_s)
    should_stop = STOP_CHECK.get()
    start = time.monotonic()
    try:
        proc = subprocess.Popen(argv, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, bufsize=1,
                                start_new_session=True, preexec_fn=die_with_parent(),
                                pass_fds=keep_fds)
    except OSError as exc:
        raise EvolverNotFound(f"cannot start {binary}: {exc}; {INSTALL_HINT}") from exc
    tail: list[str] = []
    callback_error: list[BaseException] = []
    write_error: list[OutputWriteError] = []

    def stop(exc: BaseException) -> None:
        """First failure on our side: keep it and stop Evolver (output is not recorded)."""
        if not callback_error and not write_error:
            if isinstance(exc, OutputWriteError):
                write_error.append(exc if exc.log else OutputWriteError(
                    str(exc), log_path, disk_full=exc.disk_full))
            elif isinstance(exc, OSError):
                write_error.append(output_error(exc, "the streamed output", log_path))
            else:
                callback_error.append(exc)
        _kill(proc)

    def pump() -> None:
        assert proc.stdout is not None
        log = _open_log(log_path, append, stop)
        for line in proc.stdout:  # keep draining after a failure so Evolver never blocks
            if line.startswith(PROGRESS_PREFIX):
                heartbeat.beat()
            if log is not None and not write_error:
                try:
                    log.write(line)
                    log.flush()
                except OSError as exc:
                    stop(output_error(exc, log_path.name, log_path))
            tail.append(line)
            del tail[:-200]
            if on_line and not callback_error and not write_error:
                try:
                    on_line(line.rstrip("\n"))
                except BaseException as exc:  # noqa: BLE001 - re-raised below
                    stop(exc)
        _close_quietly(log)

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    rusage = None
    status = 0
    polls = 0
    try:
        _started(on_start, proc.pid, log_path)
        while True:
            pid, status, rusage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() - start > timeout_s:
                _end(proc, reader)
                raise EvolverTimeout(
                    f"Evolver exceeded its wall-clock limit of {timeout_s:g} s and was killed "
                    "(raise numerics.timeout_s, or coarsen the scene)", log_path)
            limit = heartbeat.limit()
            if limit is not None and heartbeat.silence() > limit:
                silent = heartbeat.silence()
                _end(proc, reader)
                raise EvolverStalled(
                    f"stalled: Evolver printed nothing for {silent:.1f} s, more than "
                    f"{limit:.1f} s = max({min_s:g} s, {factor:g} x the longest recent gap "
                    "between its output lines); it was ended", log_path)
            polls += 1
            if should_stop is not None and polls % 25 == 0 and should_stop():
                _end(proc, reader)
                raise EvolverCancelled("cancelled: the caller asked the run to stop; Evolver "
                                       "was ended", log_path)
            time.sleep(0.02)
    except BaseException:
        if proc.poll() is None:
            _kill(proc)
            proc.wait()
        raise
    reader.join(10)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.monotonic() - start
    cpu = (rusage.ru_utime + rusage.ru_stime) if rusage else float("nan")
    if write_error:
        raise write_error[0]
    if callback_error:
        raise callback_error[0]
    if proc.returncode != 0:
        raise classify_failure(proc.returncode, "".join(tail), log_path)
    return LaunchResult(proc.returncode, wall, cpu, cmd)


def _end(proc: subprocess.Popen, reader: threading.Thread) -> None:
    """Kill Evolver, reap it, let the reader drain what it printed."""
    _kill(proc)
    os.wait4(proc.pid, 0)
    reader.join(5)


def _started(on_start: Callable[[int], None] | None, pid: int, log_path: Path) -> None:
    """Tell the caller the pid (run.py records it in the manifest)."""
    if on_start is None:
        return
    try:
        on_start(pid)
    except OSError as exc:
        raise output_error(exc, "the manifest", log_path) from exc


def _open_log(path: Path, append: bool, stop: Callable[[BaseException], None]):
    try:
        return open(path, "a" if append else "w")  # noqa: SIM115 - closed by the pump
    except OSError as exc:
        stop(output_error(exc, path.name, path))
        return None


def _close_quietly(fh) -> None:
    """Close a log whose last flush may fail again (the failure is already recorded)."""
    if fh is None:
        return
    try:
        fh.close()
    except OSError:
        pass


def _kill(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


_SCRIPT_LINE = re.compile(r"(\S+\.(?:cmd|fe)) Line (\d+)")


def classify_failure(returncode: int, output: str, log_path: Path) -> EvolverError:
    """Turn a non-zero exit into the most specific exception, quoting Evolver's message."""
    if returncode == -signal.SIGXFSZ:
        return OutputWriteError(
            "disk full: Evolver exceeded the file-size limit (RLIMIT_FSIZE, signal SIGXFSZ) "
            "writing a file of the run directory; raise the limit (ulimit -f), then "
            "`evolver-wrap resume RUN_DIR` continues from the last complete dump",
            log_path, disk_full=True)
    if returncode < 0:
        return EvolverRuntimeError(
            f"Evolver was killed by signal {-returncode} ({signal.Signals(-returncode).name})",
            log_path)
    where = _SCRIPT_LINE.findall(output)
    loc = f" at {where[-1][0]} line {where[-1][1]}" if where else ""
    if "syntax error" in output.lower() or "DATAFILE ERROR" in output:
        msg = _first_error_line(output) or "syntax error"
        return EvolverScriptError(
            f"Evolver rejected a rendered file{loc}: {msg} (exit {returncode}); this is a bug "
            "in the templates", log_path)
    msg = _first_error_line(output) or "no message"
    return EvolverRuntimeError(f"Evolver stopped with exit code {returncode}{loc}: {msg}",
                               log_path)


def _first_error_line(output: str) -> str:
    for line in output.splitlines():
        if "ERROR" in line or "error" in line:
            return line.strip()
    return ""
