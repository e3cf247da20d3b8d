"""A full disk: space set aside while Evolver runs, dumps cut short set aside, and
Evolver's own failure on a full disk named as such."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .dump import DumpParseError, parse_dump
from .evolver import NO_ROOM, EvolverError, EvolverRuntimeError, OutputWriteError
from .files import atomic_write_json
from .ownership import RunDirectoryError
from .rundir import DUMP_DIR, MANIFEST_FILE
from .timestamps import now

#: Bytes set aside in the run directory while Evolver runs, given back before the final
#: summary.json and manifest.json are written, so that a full disk can still be recorded.
RESERVE_FILE = ".space_reserve"
RESERVE_BYTES = 256 * 1024
PARTIAL_SUFFIX = ".partial"


def reserve_space(out: Path) -> None:
    """Set RESERVE_BYTES aside (in pieces of 64 kB, below any sane file-size limit)."""
    chunk = 64 * 1024
    for i in range(-(-RESERVE_BYTES // chunk)):
        with open(out / f"{RESERVE_FILE}.{i}", "wb") as fh:
            fh.write(b"\0" * chunk)
            fh.flush()
            os.fsync(fh.fileno())


def release_space(out: Path) -> None:
    for p in out.glob(f"{RESERVE_FILE}.*"):
        p.unlink(missing_ok=True)


@contextlib.contextmanager
def setting_up(out: Path, manifest: dict[str, Any]) -> Iterator[None]:
    """Turn an OSError while the run directory is set up into a RunDirectoryError (and
    record it in the manifest if there is room)."""
    try:
        yield
    except OSError as exc:
        release_space(out)
        where = f" ({Path(exc.filename).name})" if exc.filename else ""
        reason = f"cannot set up {out}: {exc.strerror or exc}{where}"
        if exc.errno in NO_ROOM:
            reason = f"disk full: {reason}"
        manifest.update({"end": now(), "status": "failed", "reason": reason})
        with contextlib.suppress(OSError):
            atomic_write_json(out / MANIFEST_FILE, manifest)
        raise RunDirectoryError(reason) from exc


def set_aside_partial_dumps(out: Path) -> list[Path]:
    """Rename dumps that were cut short (a full disk, a kill during a dump) to
    ``*.dmp.partial``, so the last dump listed is a complete one. Every complete dump of a
    run ends with the same text (the script's procedures) as its initial dump."""
    dumps = sorted((out / DUMP_DIR).glob("*.dmp"))
    initial = [p for p in dumps if p.name.startswith("initial_")]
    tail = _tail(initial[0]) if initial and _complete_dump(initial[0], None) else None
    bad = []
    for p in dumps:
        if (p in initial and tail is not None) or _complete_dump(p, tail):
            continue
        p.rename(p.with_name(p.name + PARTIAL_SUFFIX))
        bad.append(p)
    return bad


def _tail(path: Path, n: int = 512) -> bytes:
    with open(path, "rb") as fh:
        fh.seek(0, os.SEEK_END)
        fh.seek(max(0, fh.tell() - n))
        return fh.read()


def _complete_dump(path: Path, tail: bytes | None) -> bool:
    if tail is not None:
        return _tail(path) == tail
    try:
        parse_dump(path)
    except (DumpParseError, OSError):
        return False
    return True


def disk_full_if_no_room(exc: EvolverError, out: Path) -> EvolverError:
    """Evolver's own failure on a full disk (it could not write a dump) says so."""
    if not isinstance(exc, EvolverRuntimeError) or not _no_room(out):
        return exc
    err = OutputWriteError(f"disk full: no space left in {out} and Evolver stopped ({exc}); "
                           "free space, then `evolver-wrap resume RUN_DIR` continues from the "
                           "last complete dump", exc.log, disk_full=True)
    err.__cause__ = exc
    return err


def _no_room(out: Path) -> bool:
    """Less free space than a dump needs (the reserve is still held)."""
    try:
        st = os.statvfs(out)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < 64 * 1024


