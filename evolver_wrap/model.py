"""A Surface Evolver model from a user's own files: plain data, TOML in and out, validation.

A model TOML names a datafile (``.fe``, or a Jinja template ``.fe.j2``) and optionally a
command script (plain, or ``.j2``), both relative to the TOML::

    [model]
    datafile = "cat.fe"          # its PARAMETERs are set from [model.parameters]
    script = "catenoid.cmd.j2"   # optional; a Jinja template sees the parameters
    steps = 4                    # optional: the script defines `model_step`, run 4 times
    dump_every = 1               # dump after every this many steps (resume starts there)
    timeout_s = 600              # wall-clock limit of one run
    precision = "d"              # Evolver build: d, ld or q

    [model.parameters]           # values: the datafile's PARAMETERs, the templates' variables
    ZMAX = 0.5

    [model.declare.ZMAX]         # optional declaration: checked before Evolver starts
    type = "float"               # float | int | bool | str
    min = 0.0
    max = 0.6627                 # inclusive bounds
    default = 0.5                # used when [model.parameters] does not set it
    doc = "half the distance between the rings"

    [model.report]               # name -> Evolver expression, into summary.json
    area = "total_area"

A value of ``[model.parameters]`` must be declared, or be a ``PARAMETER`` of the datafile
(case-insensitive, as Evolver's names are), or a variable of one of the Jinja templates;
anything else is refused. This module knows nothing of Evolver processes: rendering and
running live in :mod:`evolver_wrap.model_render` and :mod:`evolver_wrap.model_run`.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import jinja2
import jinja2.meta

from .files import read_toml
from .scene import PRECISIONS, SceneError

#: Types a declared parameter may have, and the Python types its values may take.
PARAM_TYPES: dict[str, tuple[type, ...]] = {"float": (int, float), "int": (int,),
                                            "bool": (bool,), "str": (str,)}
#: Names the wrapper's own Evolver code uses (prefix) or that a report may not take.
RESERVED_PREFIX = "ew_"
RESERVED_REPORT = {"step", "status", "reason", "wall_s", "cpu_s", "rows", "parameters"}
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
#: ``PARAMETER NAME = value`` lines of a datafile's top section (Evolver is case-blind).
PARAMETER_LINE = re.compile(r"^(\s*parameter\s+)([A-Za-z][A-Za-z0-9_]*)(\s*=\s*)(.*?)(\s*//.*)?$",
                            re.IGNORECASE | re.MULTILINE)
MODEL_KEYS = {"datafile", "script", "steps", "dump_every", "timeout_s", "precision",
              "parameters", "declare", "report"}
DECLARE_KEYS = {"type", "min", "max", "default", "choices", "doc"}


class ModelError(SceneError):
    """A model value is missing, unknown or outside its allowed range (the message names
    the key and what it allows)."""


@dataclass(frozen=True)
class Declared:
    """A declared parameter: its type, inclusive bounds, allowed values and default."""

    name: str
    type: str = "float"
    min: float | None = None
    max: float | None = None
    choices: tuple[Any, ...] | None = None
    default: Any = None
    doc: str = ""

    def allowed(self) -> str:
        """The allowed range in words, e.g. 'a float in [0, 0.6627]'."""
        if self.choices is not None:
            return f"one of {list(self.choices)}"
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        return f"a{'n' if self.type == 'int' else ''} {self.type}" + (
            f" in [{lo}, {hi}]" if self.type in ("float", "int") else "")

    def check(self, value: Any) -> Any:
        """``value`` as this parameter's type; :class:`ModelError` naming the parameter and
        its allowed range when it does not fit."""
        key = f"model.parameters.{self.name}"
        ok_types = PARAM_TYPES[self.type]
        if isinstance(value, bool) and self.type != "bool" or not isinstance(value, ok_types):
            raise ModelError(f"{key} = {value!r}: must be {self.allowed()}")
        if self.type == "float":
            value = float(value)
            if not math.isfinite(value):
                raise ModelError(f"{key} = {value!r}: must be {self.allowed()} (finite)")
        if self.choices is not None and value not in self.choices:
            raise ModelError(f"{key} = {value!r}: must be {self.allowed()}")
        if (self.min is not None and value < self.min) or (self.max is not None
                                                           and value > self.max):
            raise ModelError(f"{key} = {value!r}: out of range; must be {self.allowed()}")
        return value

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"type": self.type}
        for k in ("min", "max", "default"):
            if getattr(self, k) is not None:
                d[k] = getattr(self, k)
        if self.choices is not None:
            d["choices"] = list(self.choices)
        if self.doc:
            d["doc"] = self.doc
        return d


def _declared(name: str, spec: Any) -> Declared:
    where = f"model.declare.{name}"
    if not isinstance(spec, dict):
        raise ModelError(f"{where}: must be a table (type, min, max, default, choices, doc)")
    unknown = sorted(set(spec) - DECLARE_KEYS)
    if unknown:
        raise ModelError(f"{where}: unknown key(s) {unknown}; allowed {sorted(DECLARE_KEYS)}")
    ptype = spec.get("type", "float")
    if ptype not in PARAM_TYPES:
        raise ModelError(f"{where}.type = {ptype!r}: must be one of {sorted(PARAM_TYPES)}")
    for k in ("min", "max"):
        v = spec.get(k)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)
                              or ptype not in ("float", "int")):
            raise ModelError(f"{where}.{k} = {v!r}: bounds are numbers, for float and int "
                             "parameters only")
    if spec.get("min") is not None and spec.get("max") is not None and spec["min"] > spec["max"]:
        raise ModelError(f"{where}: min {spec['min']} > max {spec['max']}")
    choices = spec.get("choices")
    if choices is not None and (not isinstance(choices, list) or not choices):
        raise ModelError(f"{where}.choices: must be a non-empty list")
    d = Declared(name, ptype, spec.get("min"), spec.get("max"),
                 tuple(choices) if choices is not None else None, spec.get("default"),
                 str(spec.get("doc", "")))
    if d.default is not None:
        d.check(d.default)
    return d


def datafile_parameters(text: str) -> dict[str, str]:
    """``{NAME: value text}`` of the ``PARAMETER NAME = value`` lines of a datafile (names
    as written; Evolver matches them case-insensitively)."""
    return {m.group(2): m.group(4).strip() for m in PARAMETER_LINE.finditer(text)}


def template_variables(text: str) -> set[str]:
    """The variables a Jinja template reads (its undeclared names)."""
    env = jinja2.Environment()
    try:
        return set(jinja2.meta.find_undeclared_variables(env.parse(text)))
    except jinja2.TemplateSyntaxError as exc:
        raise ModelError(f"template syntax error at line {exc.lineno}: {exc.message}") from exc


def is_template(name: str) -> bool:
    return name.endswith(".j2")


@dataclass(frozen=True)
class Model:
    """A user's Surface Evolver model: its files' names and texts, parameter values and
    declarations, the report and the run settings. Plain data: the texts travel with it
    (to a Dask or SLURM worker), and :meth:`hash` covers them."""

    datafile_name: str
    datafile_text: str
    script_name: str | None = None
    script_text: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    declare: dict[str, Declared] = field(default_factory=dict)
    report: dict[str, str] = field(default_factory=dict)
    steps: int | None = None
    dump_every: int = 1
    timeout_s: float = 3600.0
    precision: str = "d"
    #: the folder of the model's files (Jinja ``include``s are looked up there); not hashed
    source_dir: Path | None = field(default=None, compare=False)

    # ------------------------------------------------------------------ TOML
    @classmethod
    def from_toml(cls, path: str | Path) -> Model:
        """Read a model TOML; the files it names are read relative to it."""
        path = Path(path)
        return cls.from_dict(read_toml(path, ModelError), path.parent)

    @classmethod
    def from_dict(cls, data: dict[str, Any], base: Path) -> Model:
        """A model from the parsed TOML ``data``; file names are relative to ``base``."""
        extra = sorted(set(data) - {"model"})
        if extra:
            raise ModelError(f"unknown table(s) {extra} beside [model]")
        m = data.get("model")
        if not isinstance(m, dict):
            raise ModelError("a model TOML needs a [model] table")
        unknown = sorted(set(m) - MODEL_KEYS)
        if unknown:
            raise ModelError(f"model: unknown key(s) {unknown}; allowed {sorted(MODEL_KEYS)}")
        if not isinstance(m.get("datafile"), str):
            raise ModelError("model.datafile: required, the path of a .fe or .fe.j2 file "
                             "relative to the TOML")
        datafile = base / m["datafile"]
        script = base / m["script"] if isinstance(m.get("script"), str) else None
        if "script" in m and script is None:
            raise ModelError("model.script: must be a path (a string)")
        for key, p in (("datafile", datafile), ("script", script)):
            if p is not None and not p.is_file():
                raise ModelError(f"model.{key} = {str(m[key])!r}: no such file {p}")
        declare = m.get("declare", {})
        for key in ("parameters", "declare", "report"):
            if not isinstance(m.get(key, {}), dict):
                raise ModelError(f"model.{key}: must be a table")
        model = cls(
            datafile_name=datafile.name, datafile_text=datafile.read_text(),
            script_name=script.name if script else None,
            script_text=script.read_text() if script else None,
            parameters=dict(m.get("parameters", {})),
            declare={k: _declared(k, v) for k, v in declare.items()},
            report={k: v for k, v in m.get("report", {}).items()},
            steps=m.get("steps"), dump_every=m.get("dump_every", 1),
            timeout_s=m.get("timeout_s", 3600.0), precision=m.get("precision", "d"),
            source_dir=datafile.parent.resolve())
        model.validate()
        return model

    def to_dict(self) -> dict[str, Any]:
        """The model as its TOML tables (file names, not texts)."""
        m: dict[str, Any] = {"datafile": self.datafile_name}
        if self.script_name:
            m["script"] = self.script_name
        if self.steps is not None:
            m["steps"] = self.steps
            m["dump_every"] = self.dump_every
        m.update({"timeout_s": self.timeout_s, "precision": self.precision,
                  "parameters": dict(self.parameters),
                  "declare": {k: d.to_dict() for k, d in self.declare.items()},
                  "report": dict(self.report)})
        return {"model": m}

    def to_toml(self) -> str:
        """TOML text that :meth:`from_toml` reads back (beside copies of the files)."""
        m = self.to_dict()["model"]
        lines = ["[model]"]
        lines += [f"{k} = {_toml(v)}" for k, v in m.items() if not isinstance(v, dict)]
        for table in ("parameters", "report"):
            lines += ["", f"[model.{table}]"]
            lines += [f"{_key(k)} = {_toml(v)}" for k, v in m[table].items()]
        for name, spec in m["declare"].items():
            lines += ["", f"[model.declare.{_key(name)}]"]
            lines += [f"{k} = {_toml(v)}" for k, v in spec.items()]
        return "\n".join(lines) + "\n"

    def write_sources(self, directory: Path) -> None:
        """The model's files into ``directory`` (as named), so that the TOML of
        :meth:`to_toml` written there reads back as this model."""
        directory.mkdir(parents=True, exist_ok=True)
        (directory / self.datafile_name).write_text(self.datafile_text)
        if self.script_name and self.script_text is not None:
            (directory / self.script_name).write_text(self.script_text)

    # ------------------------------------------------------------------ identity
    def hash(self) -> str:
        """Content hash (16 hex digits) of everything that decides the run: settings,
        resolved parameters, report, and the texts of both files."""
        payload = {**self.to_dict()["model"], "parameters": self.resolved_parameters(),
                   "datafile_text": self.datafile_text, "script_text": self.script_text}
        text = json.dumps(payload, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def with_overrides(self, overrides: dict[str, Any]) -> Model:
        """A copy with ``model.parameters.NAME`` and ``model.KEY`` (steps, dump_every,
        timeout_s, precision) values replaced, validated."""
        params = dict(self.parameters)
        settings: dict[str, Any] = {}
        for key, value in overrides.items():
            if key.startswith("model.parameters."):
                params[key.removeprefix("model.parameters.")] = value
            elif key in ("model.steps", "model.dump_every", "model.timeout_s",
                         "model.precision"):
                settings[key.removeprefix("model.")] = value
            else:
                raise ModelError(f"{key}: a model takes model.parameters.NAME or model.steps, "
                                 "model.dump_every, model.timeout_s, model.precision")
        out = replace(self, parameters=params, **settings)
        out.validate()
        return out

    # ------------------------------------------------------------------ validation
    def datafile_parameter_names(self) -> dict[str, str]:
        """``{lower-case name: name as written}`` of the datafile's PARAMETERs."""
        return {k.lower(): k for k in datafile_parameters(self.datafile_text)}

    def template_names(self) -> set[str]:
        names: set[str] = set()
        for name, text in ((self.datafile_name, self.datafile_text),
                           (self.script_name, self.script_text)):
            if name and text is not None and is_template(name):
                try:
                    names |= template_variables(text)
                except ModelError as exc:
                    raise ModelError(f"{name}: {exc}") from None
        return names

    def resolved_parameters(self) -> dict[str, Any]:
        """Every parameter value the run uses: given values (checked against their
        declaration), then declared defaults (the datafile's own PARAMETER values are
        left as written)."""
        out = {}
        for name, d in self.declare.items():
            if name in self.parameters:
                out[name] = d.check(self.parameters[name])
            elif d.default is not None:
                out[name] = d.check(d.default)
        for name, value in self.parameters.items():
            out.setdefault(name, value)
        return out

    def validate(self) -> None:
        """Refuse anything Evolver would trip over, before it starts: unknown or badly
        typed settings, a parameter outside its declared range (named, with the range),
        an undeclared parameter the files do not use, a bad report name."""
        if not (self.datafile_name.endswith(".fe") or self.datafile_name.endswith(".fe.j2")):
            raise ModelError(f"model.datafile = {self.datafile_name!r}: must be a .fe or "
                             ".fe.j2 file")
        if self.precision not in PRECISIONS:
            raise ModelError(f"model.precision = {self.precision!r}: must be one of "
                             f"{list(PRECISIONS)}")
        if isinstance(self.timeout_s, bool) or not isinstance(self.timeout_s, int | float) \
                or not self.timeout_s > 0:
            raise ModelError(f"model.timeout_s = {self.timeout_s!r}: must be a number > 0")
        for key in ("steps", "dump_every"):
            v = getattr(self, key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ModelError(f"model.{key} = {v!r}: must be an integer >= 1")
        if self.steps is not None and not re.search(r"\bmodel_step\s*:=|procedure\s+model_step\b",
                                                    self.script_text or "", re.IGNORECASE):
            raise ModelError(f"model.steps = {self.steps}: the script must define the "
                             "command `model_step := {...}` that one step runs")
        for name in (*self.parameters, *self.declare):
            if not _NAME.match(name) or name.lower().startswith(RESERVED_PREFIX):
                raise ModelError(f"model.parameters.{name}: a parameter name is a letter then "
                                 f"letters, digits or _, not starting with {RESERVED_PREFIX!r}")
        for name, expr in self.report.items():
            if not _NAME.match(name) or name in RESERVED_REPORT \
                    or name.lower().startswith(RESERVED_PREFIX):
                raise ModelError(f"model.report.{name}: a report name is a letter then letters, "
                                 f"digits or _, not one of {sorted(RESERVED_REPORT)}")
            if not isinstance(expr, str) or not expr.strip() or '"' in expr \
                    or "\n" in expr or ";" in expr:
                raise ModelError(f"model.report.{name} = {expr!r}: must be one Evolver "
                                 "expression (no quotes, semicolons or newlines)")
        for name, d in self.declare.items():
            if name not in self.parameters and d.default is None:
                raise ModelError(f"model.parameters.{name}: required (declared without a "
                                 f"default); must be {d.allowed()}")
        values = self.resolved_parameters()  # checks every declared value
        known = self.datafile_parameter_names()
        variables = self.template_names()
        for name, value in values.items():
            used_as_parameter = name.lower() in known
            if not (used_as_parameter or name in variables or name in self.declare):
                raise ModelError(
                    f"model.parameters.{name}: not a PARAMETER of {self.datafile_name} "
                    f"({sorted(known.values()) or 'it has none'}), not a template variable "
                    f"({sorted(variables) or 'none'}) and not declared in [model.declare]")
            if used_as_parameter and (isinstance(value, bool)
                                      or not isinstance(value, int | float)
                                      or not math.isfinite(value)):
                raise ModelError(f"model.parameters.{name} = {value!r}: a datafile PARAMETER "
                                 "takes a finite number")

    @property
    def resumable(self) -> bool:
        """A stepped model dumps as it goes, so a killed run can continue (resume)."""
        return self.steps is not None


def is_model_toml(path: str | Path) -> bool:
    """True when the TOML file at ``path`` holds a ``[model]`` table."""
    try:
        return "model" in tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return False


def _key(name: str) -> str:
    return name if re.match(r"^[A-Za-z0-9_-]+$", name) else json.dumps(name)


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if value != value else
                                                         ("inf" if value > 0 else "-inf"))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return json.dumps(str(value))
