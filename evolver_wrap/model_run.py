"""Run a :class:`~evolver_wrap.model.Model`: the same run directory, manifest, lock, launch,
timeouts and stall detection as a scene's run, with the model's own files.

A model's run directory holds::

    model.toml, source/  the model (its TOML and copies of its files: reads back as it)
    cat.fe, run.cmd      the rendered datafile and command script (runnable by hand)
    evolver.log          everything Evolver printed
    timeseries.csv       one row per ``report`` call: step and every [model.report] name
    dumps/               step_t<row>.dmp (stepped models), final_t<row>.dmp
    summary.json         status ("done" or "failed"), reason, every report value at the end,
                         rows, wall_s, cpu_s, parameters
    manifest.json        provenance: kind "model", model hash (``scene_hash``, the cache
                         key), template digest, parameters, binary and banner, versions,
                         commands, times, status

A stepped model (``model.steps``) that was killed, timed out or interrupted continues from
its last step dump with :func:`resume_model` (``evolver-wrap resume RUN_DIR``).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any

from . import protocol
from .dump import DumpParseError, parse_dump
from .evolver import (
    EvolverError,
    EvolverScriptError,
    output_error,
)
from .files import atomic_write_json, atomic_write_text, read_json
from .launcher import current_launcher
from .model import Model, ModelError
from .model_render import (
    FINISHED,
    INDEX,
    RESUME_SCRIPT,
    SCRIPT,
    model_digest,
    render_datafile,
    render_resume,
    render_script,
    rendered_datafile_name,
)
from .ownership import (
    LOCK_FILE,
    Interrupted,
    RunDirectoryError,
    RunLock,
    interrupting_signals,
)
from .provenance import provenance
from .rundir import (
    DUMP_DIR,
    LOG_FILE,
    MANIFEST_FILE,
    SUMMARY_FILE,
    TIMESERIES_FILE,
    Run,
    prepare_directory,
    read_timeseries,
)
from .stream import LineConsumer
from .timestamps import now

MODEL_FILE = "model.toml"
SOURCE_DIR = "source"
FINISHED_MODEL = FINISHED


class ModelRun(Run):
    """Typed handle to a model's run directory (``.summary``, ``.timeseries``,
    ``.geometry()`` as for any run; ``.model`` reads the model back)."""

    @property
    def model(self) -> Model:
        return Model.from_toml(self.path / SOURCE_DIR / MODEL_FILE)


def is_model_run(path: str | Path) -> bool:
    """True for a run directory of a model."""
    return (Path(path) / SOURCE_DIR / MODEL_FILE).exists()


class _Output(LineConsumer):
    """Consumes Evolver's lines: ``TS`` rows to timeseries.csv (columns from ``HEADER``),
    the final ``REPORT`` values and the ``STATUS``."""

    def __init__(self, out: Path, names: list[str], append: bool):
        self.names = names
        self.path = out / TIMESERIES_FILE
        fresh = not (append and self.path.exists() and self.path.stat().st_size > 0)
        self.file = open(self.path, "w" if fresh else "a")  # noqa: SIM115 - closed below
        if fresh:
            self.file.write(",".join([INDEX, *names]) + "\n")
            self.file.flush()
        self.final: dict[str, float] | None = None
        self.status: str | None = None
        self.rows = 0

    def _on_ts(self, rec: protocol.Record) -> None:
        if len(rec.items) == 1 + len(self.names):
            row = [str(int(rec.items[0])), *(repr(_number(f)) for f in rec.items[1:])]
            self.file.write(",".join(row) + "\n")
            self.file.flush()
            self.rows = int(rec.items[0])

    def _on_report(self, rec: protocol.Record) -> None:
        if len(rec.items) == len(self.names):
            self.final = {n: _number(f) for n, f in zip(self.names, rec.items, strict=True)}

    def _on_status(self, rec: protocol.Record) -> None:
        self.status = rec["status"]

    def close(self) -> None:
        try:
            self.file.close()
        except OSError:
            pass


def _number(text: str) -> float:
    """A printed Evolver number; NaN for ``(NaN)``, ``inf`` and the like."""
    try:
        return float(text)
    except ValueError:
        return math.nan


def _manifest(model: Model, binary: Path, command: list[str] | None) -> dict[str, Any]:
    datafile = rendered_datafile_name(model)
    manifest: dict[str, Any] = {
        "kind": "model",
        "scene_hash": model.hash(),  # the cache key, under the name every run uses
        "model_hash": model.hash(),
        "template_digest": model_digest(model),
        "model_files": {"datafile": model.datafile_name, "script": model.script_name},
        "parameters": model.resolved_parameters(),
        **provenance(binary, current_launcher().version_banner(binary), command, SCRIPT,
                     datafile),
    }
    return manifest


def run_model(model: Model, out: str | Path, *, overwrite: bool = False,
              progress: bool | None = None, command: list[str] | None = None) -> ModelRun:
    """Run ``model`` in directory ``out`` and return its :class:`ModelRun`.

    Everything is checked and rendered before Evolver starts (a bad parameter raises
    :class:`~evolver_wrap.model.ModelError` naming it and its range). Raises an
    :class:`~evolver_wrap.evolver.EvolverError` subclass when Evolver fails, times out
    (``model.timeout_s``) or stalls; the directory then keeps its log, time series and
    dumps, with status ``failed`` and the reason in manifest.json and summary.json.
    ``progress`` is accepted for the same call as :func:`evolver_wrap.run.run` (a model
    has no clock to show)."""
    model.validate()
    datafile_text, script_text = render_datafile(model), render_script(model)
    out = Path(out)
    binary = current_launcher().find_binary(model.precision)
    manifest = _manifest(model, binary, command)
    if out.exists() and any(p.name != LOCK_FILE for p in out.iterdir()) and not overwrite:
        prepare_directory(out, overwrite)  # refuses, before taking anything
    with RunLock(out) as lock:
        prepare_directory(out, overwrite)
        try:
            model.write_sources(out / SOURCE_DIR)
            atomic_write_text(out / SOURCE_DIR / MODEL_FILE, model.to_toml())
            atomic_write_text(out / rendered_datafile_name(model), datafile_text)
            atomic_write_text(out / SCRIPT, script_text)
            atomic_write_json(out / MANIFEST_FILE, manifest)
        except OSError as exc:
            raise RunDirectoryError(f"cannot set up {out}: {exc.strerror or exc}") from exc
        return _execute(out, model, manifest, binary, rendered_datafile_name(model), SCRIPT,
                        lock)


def _execute(out: Path, model: Model, manifest: dict[str, Any], binary: Path, datafile: str,
             script: str, lock: RunLock, *, append: bool = False,
             before: dict[str, Any] | None = None) -> ModelRun:
    """Launch Evolver on the rendered files in ``out``, stream, summarise, record."""
    names = list(model.report)
    output: _Output | None = None
    error: BaseException | None = None
    wall = cpu = math.nan
    status, reason = "failed", "Evolver ended without the final REPORT line"
    try:
        with interrupting_signals():
            output = _Output(out, names, append)
            result = current_launcher().launch(binary, datafile, script, out, out / LOG_FILE,
                                               model.timeout_s,
                            on_line=output, on_start=lambda pid: _record_pid(out, manifest,
                                                                             pid, lock),
                            append=append,
                            keep_fds=(lock.fd,) if lock.fd is not None else ())
        wall, cpu = result.wall_s, result.cpu_s
        if output.status == FINISHED_MODEL and output.final is not None:
            status, reason = FINISHED_MODEL, ""
    except KeyboardInterrupt as exc:
        error = exc
        status = "interrupted"
        reason = str(exc) if isinstance(exc, Interrupted) else "KeyboardInterrupt"
    except OSError as exc:
        error = output_error(exc, TIMESERIES_FILE, out / LOG_FILE)
        reason = str(error)
    except EvolverScriptError as exc:  # the message of a scene's run blames the templates
        error = EvolverScriptError(str(exc).split(" (log:")[0].replace(
            "; this is a bug in the templates", "; check the model's datafile, script and "
            "report expressions"), exc.log)
        reason = str(error)
    except EvolverError as exc:
        error = exc
        reason = str(exc)
    finally:
        if output is not None:
            output.close()
    if status != FINISHED_MODEL:
        set_aside_broken_dumps(out)
    prev = before or {}
    summary: dict[str, Any] = {
        "status": status, "reason": reason,
        **(output.final if output and output.final else {n: None for n in names}),
        "rows": output.rows if output else 0,
        "wall_s": wall + (prev.get("wall_s") or 0.0),
        "cpu_s": cpu + (prev.get("cpu_s") or 0.0),
        "parameters": model.resolved_parameters(),
    }
    manifest.update({"end": now(), "status": status, "reason": reason})
    try:
        atomic_write_json(out / SUMMARY_FILE, summary)
        atomic_write_json(out / MANIFEST_FILE, manifest)
    except OSError as exc:
        raise RunDirectoryError(f"{out}: the run ended ({status}) but its end could not be "
                                f"recorded ({exc.strerror or exc})") from (error or exc)
    if error is not None:
        raise error
    if status != FINISHED_MODEL:
        raise EvolverError(f"the model's run did not finish: {reason}", out / LOG_FILE)
    return ModelRun(out)


def _record_pid(out: Path, manifest: dict[str, Any], pid: int, lock: RunLock) -> None:
    lock.note_child(pid)
    manifest["evolver_pid"] = pid
    atomic_write_json(out / MANIFEST_FILE, manifest)


def set_aside_broken_dumps(out: Path) -> list[Path]:
    """Rename dumps that do not parse (cut short by a kill or a full disk) to
    ``*.dmp.partial``, so the last dump listed is complete."""
    bad = []
    for p in sorted((out / DUMP_DIR).glob("*.dmp")):
        try:
            parse_dump(p)
        except (DumpParseError, OSError, ValueError):
            p.rename(p.with_name(p.name + ".partial"))
            bad.append(p)
    return bad


def _step_of(path: Path) -> int | None:
    try:
        return int(path.stem.rsplit("_t", 1)[1])
    except (IndexError, ValueError):
        return None


def resume_model(run_dir: str | Path, *, command: list[str] | None = None) -> ModelRun:
    """Continue a stepped model's run that did not finish from its last complete step dump.
    Time-series rows after that step are dropped and written again; the result is that of an
    uninterrupted run up to the dump's 15 significant digits."""
    r = ModelRun(Path(run_dir))
    if not is_model_run(r.path) or not (r.path / MANIFEST_FILE).exists():
        raise RunDirectoryError(f"{r.path} is not a model's run directory")
    model = r.model
    if not model.resumable:
        raise RunDirectoryError(f"{r.path}: the model has no model.steps, so it writes no "
                                "step dumps to resume from; run it again instead")
    with RunLock(r.path) as lock:
        manifest = read_json(r.path / MANIFEST_FILE)
        status = manifest.get("status", "missing")
        status = "interrupted" if status == "running" else status
        if status == FINISHED_MODEL:
            raise RunDirectoryError(f"{r.path} finished ({status}); nothing to resume")
        set_aside_broken_dumps(r.path)
        dumps = sorted((s, p) for p in (r.path / DUMP_DIR).glob("step_t*.dmp")
                       if (s := _step_of(p)) is not None)
        if not dumps:
            raise RunDirectoryError(f"{r.path}: no step dump to resume from (the run died "
                                    "before its first); run it again instead")
        row, dump = dumps[-1]
        ts = read_timeseries(r.path / TIMESERIES_FILE)
        if not ts.empty:
            atomic_write_text(r.path / TIMESERIES_FILE,
                              ts[ts[INDEX] <= row].to_csv(index=False))
        for p in (r.path / DUMP_DIR).glob("final_*.dmp"):
            p.unlink()
        atomic_write_text(r.path / RESUME_SCRIPT, render_resume(model, dump, row))
        prev = r.summary
        manifest.setdefault("resumes", []).append(
            {"from_dump": str(dump.relative_to(r.path)), "step": row,
             "previous_status": status, "start": now(),
             "command_line": command if command is not None else sys.argv})
        manifest.update({"status": "running", "wrapper_pid": os.getpid(),
                         "host": os.uname().nodename, "end": None})
        atomic_write_json(r.path / MANIFEST_FILE, manifest)
        binary = current_launcher().find_binary(model.precision)
        return _execute(r.path, model, manifest, binary, str(dump.relative_to(r.path)),
                        RESUME_SCRIPT, lock, append=True, before=prev)


def load_model(path: str | Path, overrides: list[tuple[str, Any]] | None = None) -> Model:
    """The model TOML at ``path`` with ``model.parameters.NAME=VALUE`` overrides."""
    model = Model.from_toml(path)
    return model.with_overrides(dict(overrides)) if overrides else model


__all__ = ["ModelError", "ModelRun", "is_model_run", "load_model", "resume_model",
           "run_model"]
