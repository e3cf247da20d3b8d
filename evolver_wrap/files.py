"""Files the tool writes: atomic writes (readers never see half a file) and strict JSON.

Every JSON document the tool writes or prints goes through :func:`json_text`: it is strict
JSON (RFC 8259: no ``NaN`` or ``Infinity``). A non-finite number becomes ``null`` and the
document says why in ``null_reasons`` (key path -> what the value was).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any


def atomic_write_text(path: Path, text: str) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _describe(x: float) -> str:
    if math.isnan(x):
        return "NaN: not defined for this result"
    return "Infinity" if x > 0 else "-Infinity"


def strict(data: Any, reason: str | None = None) -> Any:
    """A copy of ``data`` with every non-finite float replaced by ``None``. When ``data`` is a
    dict and something was replaced, its ``null_reasons`` field maps each replaced key path
    (``a.b[2]``) to why: ``reason`` if given (e.g. "no_steady_state"), else what the value was.
    """
    reasons: dict[str, str] = {}

    def walk(obj: Any, path: str) -> Any:
        if isinstance(obj, float) and not math.isfinite(obj):
            reasons[path or "."] = reason or _describe(obj)
            return None
        if isinstance(obj, dict):
            return {k: walk(v, f"{path}.{k}" if path else str(k)) for k, v in obj.items()}
        if isinstance(obj, list | tuple):
            return [walk(v, f"{path}[{i}]") for i, v in enumerate(obj)]
        if hasattr(obj, "item") and callable(obj.item) and getattr(obj, "shape", None) == ():
            return walk(obj.item(), path)  # numpy scalar
        return obj

    out = walk(data, "")
    if reasons and isinstance(out, dict):
        prior = out.get("null_reasons") or {}
        out["null_reasons"] = {**prior, **reasons}
    return out


def json_text(data: Any, reason: str | None = None, indent: int | None = 2) -> str:
    """Strict JSON text of ``data`` (see :func:`strict`); raises if anything is left that JSON
    cannot hold."""
    return json.dumps(strict(data, reason), indent=indent, allow_nan=False)


def atomic_write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json_text(data) + "\n")


def read_toml(path: Path, error: type[Exception]) -> dict[str, Any]:
    """A TOML file's tables; a file that is not valid TOML raises ``error`` naming it."""
    import tomllib

    try:
        return tomllib.loads(Path(path).read_text())
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from exc


def read_json(path: Path) -> Any:
    return json.loads(Path(path).read_text())


#: Table columns that hold paths of run directories (written relative to the table).
PATH_COLUMNS = ("run_dir", "path", "dump")


def write_table(path: Path, table: Any) -> None:
    """Write a pandas table as CSV, atomically, with its path columns relative to the CSV's
    folder (a table is read beside its runs, and copied into docs/ without the machine's
    absolute paths)."""
    path = Path(path)
    base = path.parent.resolve()
    table = table.copy()
    for col in PATH_COLUMNS:
        if col in table.columns:
            table[col] = [_relative(v, base) for v in table[col]]
    atomic_write_text(path, table.to_csv(index=False))


def _relative(value: Any, base: Path) -> Any:
    if not isinstance(value, str | Path) or not str(value):
        return value
    p = Path(value)
    if not p.is_absolute():
        p = Path.cwd() / p
    return Path(os.path.relpath(p.resolve(), base)).as_posix()
