"""Render a :class:`~evolver_wrap.model.Model` into the datafile and command script Evolver
runs, and the script that resumes it from a dump.

The datafile: a ``.fe.j2`` is rendered by Jinja with the parameters as variables (an
undefined variable is an error, before Evolver starts); then each ``PARAMETER NAME = value``
line whose NAME is a model parameter (case-insensitive) gets the model's value, written
with 17 significant digits.

The script ``run.cmd`` is the user's script (rendered by Jinja if ``.j2``) between a
prologue and an epilogue the wrapper writes (docs/models.md):

* ``report`` -- a command that prints one time-series row: ``TS <row> <value> ...``, one value
  per ``[model.report]`` expression in their order, where ``<row>`` counts the rows (1, 2,
  ...). Rows go to ``timeseries.csv`` with the columns ``step`` and the names. Evolver parses
  a command's body where it is defined: for an unstepped script that calls ``report`` it is
  defined in the prologue (its expressions see only the datafile's names), else in the
  epilogue (after the script's own globals).
* ``ew_dump`` -- a command that writes ``dumps/step_t<row>.dmp`` (a complete Evolver state).

A stepped model (``steps = N``) defines ``model_step := { ... }`` in its script; after the
script the epilogue runs ``model_step; report`` until N steps are done, dumping every
``dump_every`` steps. Every model ends with one ``REPORT`` line (every expression, at the end
of the script), a final dump ``dumps/final_t<row>.dmp``, ``STATUS done`` and ``quit``; so a
user's script must not ``quit`` itself.
"""

from __future__ import annotations

import hashlib
import math
import re
from pathlib import Path
from typing import Any

import jinja2

from . import protocol
from .model import PARAMETER_LINE, Model, ModelError, is_template
from .version import __version__

#: the STATUS of a model run that reached its end
FINISHED = "done"

SCRIPT = "run.cmd"
RESUME_SCRIPT = "resume.cmd"
#: Bump when the prologue or epilogue below changes: it is part of every model's digest.
WRAPPER_REVISION = "1"
#: The time-series index column (the row number of ``report``: the step of a stepped model).
INDEX = "step"


def rendered_datafile_name(model: Model) -> str:
    """``cat.fe`` for ``cat.fe`` and ``cat.fe.j2`` alike."""
    return model.datafile_name.removesuffix(".j2")


def _environment(model: Model) -> jinja2.Environment:
    loader = jinja2.FileSystemLoader(str(model.source_dir)) if model.source_dir else None
    return jinja2.Environment(loader=loader, undefined=jinja2.StrictUndefined,
                              keep_trailing_newline=True)


def _render_template(model: Model, name: str, text: str) -> str:
    if not is_template(name):
        return text
    try:
        return _environment(model).from_string(text).render(**model.resolved_parameters())
    except jinja2.UndefinedError as exc:
        raise ModelError(f"{name}: {exc.message}; give it a value in [model.parameters] "
                         "(or a default in [model.declare])") from exc
    except jinja2.TemplateError as exc:
        raise ModelError(f"{name}: template error: {exc}") from exc


def evolver_number(value: Any) -> str:
    """A parameter value as Evolver reads it (17 significant digits for reals)."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float) and math.isfinite(value):
        return f"{value:.17g}"
    raise ModelError(f"{value!r}: not a number Evolver can read")


def render_datafile(model: Model) -> str:
    """The datafile text: Jinja first (for ``.fe.j2``), then the PARAMETER values."""
    text = _render_template(model, model.datafile_name, model.datafile_text)
    values = {k.lower(): v for k, v in model.resolved_parameters().items()}

    def set_value(m: Any) -> str:
        name = m.group(2)
        if name.lower() not in values:
            return m.group(0)
        note = f"  // set by the model (was {m.group(4).strip()})"
        return f"{m.group(1)}{name}{m.group(3)}{evolver_number(values[name.lower()])}{note}"

    return PARAMETER_LINE.sub(set_value, text)


def _printf(prefix: str, model: Model, with_row: bool) -> str:
    """The TS row (the row number, then every [model.report] expression) or the final
    REPORT line (the expressions), as the output protocol declares them."""
    exprs = [f"({e})" for e in model.report.values()]
    columns = [("row", "%d", "ew_row")] * with_row + [(n, "%.17g", e) for n, e in
                                                        zip(model.report, exprs, strict=True)]
    return protocol.emit_columns(prefix, columns)


def _report_command(model: Model) -> str:
    return "report := { ew_row += 1; " + _printf("TS", model, True) + " }"


def calls_report(model: Model) -> bool:
    """The user's (unstepped) script calls ``report`` itself."""
    return re.search(r"\breport\b", model.script_text or "", re.IGNORECASE) is not None


def prologue(model: Model) -> str:
    """Globals and commands the wrapper defines before the user's script runs. Evolver
    parses a command's body when it is defined, so ``report`` is defined here only for a
    script that calls it (its expressions may then use only what the datafile defines);
    otherwise, and for the final report, in the epilogue, after the script's own globals."""
    names = " ".join([INDEX, *model.report])
    lines = [
        f"// evolver_wrap {__version__}: a model run (see docs/models.md). The model's script",
        f"// ({model.script_name or 'none'}) runs between this prologue and the epilogue.",
        f"// Run by hand: evolver-nox-{model.precision} -x -f {SCRIPT} "
        f"{rendered_datafile_name(model)} < /dev/null",
        "ew_row := 0",
        f"ew_steps := {model.steps or 0}",
        f"ew_dump_every := {model.dump_every}",
        "// ew_dump: the whole state, as dumps/step_t<row>.dmp",
        'ew_dump := { ew_dump_name := sprintf "dumps/step_t%d.dmp", ew_row; dump ew_dump_name;',
        f'            {protocol.emit("DUMP", "ew_dump_name")} }}',
    ]
    if model.steps is None and calls_report(model):
        lines += ["// report: one time-series row of every [model.report] expression",
                  _report_command(model)]
    lines += [protocol.emit_text("HEADER", names),
              "// ---------------------------------------------------------------- the "
              "model's script", ""]
    return "\n".join(lines)


def epilogue(model: Model) -> str:
    """The step loop of a stepped model, then the final report, dump and quit."""
    lines = ["", "// ---------------------------------------------------------------- epilogue"]
    if model.steps is not None:
        lines += [
            "// report: one time-series row of every [model.report] expression",
            _report_command(model),
            "// steps: model_step then a report row, dumping every ew_dump_every steps",
            "ew_loop := { while ew_row < ew_steps do { model_step; report;",
            "             if ew_row % ew_dump_every == 0 then ew_dump } }",
            "ew_loop",
        ]
    lines += [
        "// the end: every [model.report] expression once, a final dump, the status",
        "ew_final := { " + _printf("REPORT", model, False) + ";",
        '              ew_dump_name := sprintf "dumps/final_t%d.dmp", ew_row; dump ew_dump_name;',
        f'              {protocol.emit("DUMP", "ew_dump_name")}; '
        f'{protocol.emit_text("STATUS", FINISHED)} }}',
        "ew_final", "quit", ""]
    return "\n".join(lines)


def render_script(model: Model) -> str:
    """The command script ``run.cmd``."""
    body = ""
    if model.script_name and model.script_text is not None:
        body = _render_template(model, model.script_name, model.script_text)
        if not body.endswith("\n"):
            body += "\n"
    return prologue(model) + body + epilogue(model)


def render_resume(model: Model, dump: Path, row: int) -> str:
    """The script that continues a stepped model from ``dump`` (written after step
    ``row``): the dump carries the mesh, every variable and every command of the run, so
    only the remaining steps and the end are run."""
    if model.steps is None:
        raise ModelError("only a stepped model (model.steps) can resume")
    return "\n".join([
        f"// Resume a model run of evolver_wrap {__version__} from {dump.as_posix()} (after "
        f"step {row}).",
        "// The dump is the datafile: it holds the mesh, the globals and the commands.",
        f"ew_row := {row}",
        f"ew_steps := {model.steps}",
        f"ew_dump_every := {model.dump_every}",
    ]) + epilogue(model)


def model_digest(model: Model) -> str:
    """The model's "template digest": its files' texts and the wrapper's own Evolver code
    (a cache can tell when either changed)."""
    h = hashlib.sha256()
    h.update(f"evolver_wrap model wrapper {WRAPPER_REVISION}".encode())
    h.update(prologue(model).encode())
    h.update(epilogue(model).encode())
    for part in (model.datafile_name, model.datafile_text, model.script_name or "",
                 model.script_text or ""):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:16]
