"""The output protocol: every kind of line the Evolver scripts print for the wrapper,
declared once, with the printf statements the templates use generated from the declaration
and one parser that every reader uses (the run's stream, the launcher's heartbeat, the T1
log, the obstacle's minimised force, the benchmarks).

A line is ``TAG field field ...``. A :class:`LineKind` names its fields and their types;
``rest`` takes the remainder of the line as one string (a reason, a free note), and a
trailing ``items`` field takes any number of values (the time series, the films' lengths, a
steady window's values). Fields with a default may be missing from a line (lines of older
scripts, which a resumed old run still prints).

In a template::

    {{ emit("BUBBLE", "t_now", "region_bubble[ii]", ...) }};     the whole line
    {{ emit_start("FILMS", "t_now") }}; ... {{ emit_item("FILMS", "film_len[ii]") }};
    {{ emit_end() }};                                            one value at a time

(one value at a time where a line has one value per film: Evolver holds no format string
above 2000 characters).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

TYPES = {"float": float, "int": int, "str": str}
#: ``num``: a number kept as the text Evolver printed (tables are written with Evolver's own
#: digits; nan and the like as printed)
FORMATS = {"float": "%.10g", "num": "%.10g", "int": "%d", "str": "%s"}


@dataclass(frozen=True)
class Field:
    name: str
    type: str = "float"  #: float | num | int | str | rest (the remainder of the line)
    fmt: str = ""  #: its printf format (default by type)
    default: Any = None  #: a value for lines that lack it (None: required)

    @property
    def format(self) -> str:
        return self.fmt or FORMATS.get(self.type, "%s")


@dataclass(frozen=True)
class LineKind:
    tag: str
    fields: tuple[Field, ...] = ()
    #: a trailing list of values (type and printf format); None: no such list
    items: Field | None = None
    doc: str = ""

    @property
    def required(self) -> int:
        return sum(1 for f in self.fields if f.default is None and f.type != "rest")


@dataclass(frozen=True)
class Record:
    """One parsed line: its kind's tag, its named fields, its trailing items."""

    tag: str
    values: dict[str, Any] = field(default_factory=dict)
    items: list[Any] = field(default_factory=list)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]


def _f(spec: str) -> Field:
    """``name`` (float), ``name:int``, ``name:str``, ``name:rest``, ``name:float:%.15g``."""
    name, *rest = spec.split(":")
    typ = rest[0] if rest else "float"
    return Field(name, typ, rest[1] if len(rest) > 1 else "")


def _kind(tag: str, specs: str = "", items: str | None = None, doc: str = "",
          defaults: dict[str, Any] | None = None) -> LineKind:
    fields = tuple(_f(s) for s in specs.split())
    if defaults:
        fields = tuple(Field(f.name, f.type, f.fmt, defaults.get(f.name, f.default))
                       for f in fields)
    return LineKind(tag, fields, _f(items) if items else None, doc)


T1_FIELDS = ("t kind:str x y film:int left_before:int right_before:int left_after:int "
             "right_after:int t_vanish")

LINES: dict[str, LineKind] = {k.tag: k for k in (
    _kind("HEADER", items="name:str", doc="the time-series column names"),
    _kind("TS", items="value:num:%.15g", doc="one time-series row (columns: HEADER)"),
    _kind("BUBBLE", "t:num bubble:int area:num:%.15g pressure:num:%.15g "
          "centroid_x:num:%.15g centroid_y:num:%.15g n_sides:int perimeter:num:%.15g",
          doc="one bubble at one report"),
    _kind("FILMHEADER", items="name:str", doc="the films' names, by id"),
    _kind("FILMS", "t:num", items="length:num:%.10g", doc="every film's length, by id"),
    _kind("WINDOW", "t", items="value:float:%.15g",
          doc="a steady window: the observables' means, then their changes"),
    _kind("STATUS", "status:str reason:rest", doc="how the run ended"),
    _kind("STEPS", "steps:int rejected:int", defaults={"rejected": 0},
          doc="the number of steps taken (and rejected: the adaptive step)"),
    _kind("DETACH", "t test:str gap:float:%.6g leading_film_length:float:%.6g",
          doc="the detachment test fired"),
    _kind("DUMP", "file:str t", defaults={"t": -1.0},
          doc="a dump was written (a model's dumps carry no time: -1)"),
    _kind("REPORT", items="value:num:%.17g",
          doc="a model's [model.report] values at its end (model_run.py)"),
    _kind("T1", T1_FIELDS, defaults={"t_vanish": -1.0},
          doc="a topological change (t1.py: the T1 log)"),
    _kind("T1REFUSED", "t note:rest", doc="a T1 that Evolver refused"),
    _kind("T2", "t:float:%.17g bubble:int x:float:%.17g y:float:%.17g "
          "area_before:float:%.17g",
          doc="a bubble shrank away and was removed (t1.py: the T2 log)"),
    _kind("MINIMISE", "note:rest", doc="the static minimisation's diagnostics"),
    _kind("OBSTACLE_T1", "note:rest", doc="a T1 at the obstacle that went wrong"),
    _kind("QS", "force_x:float:%.15g force_y:float:%.15g drive_pressure:float:%.15g",
          doc="a minimised obstacle force (obstacle.py)"),
    _kind("PROFILE", "note:rest", doc="a benchmark's per-step profile"),
)}


def kind(tag: str) -> LineKind:
    try:
        return LINES[tag]
    except KeyError:
        raise KeyError(f"no output line kind {tag!r}; kinds: {sorted(LINES)}") from None


def _convert(f: Field, text: str) -> Any:
    if f.type == "num":  # as printed (nan and the like included)
        return text
    return TYPES[f.type](text) if f.type in TYPES else text


def parse(line: str) -> Record | None:
    """The record of one output line, or None: not a protocol line, or a line cut short
    (the last line of a killed run) or malformed."""
    tag, _, body = line.strip().partition(" ")
    k = LINES.get(tag)
    if k is None:
        return None
    values: dict[str, Any] = {}
    words = body.split()
    try:
        for i, f in enumerate(k.fields):
            if f.type == "rest":
                parts = body.split(maxsplit=i)
                values[f.name] = parts[i] if len(parts) > i else ""
                words = []
                break
            if i < len(words):
                values[f.name] = _convert(f, words[i])
            elif f.default is not None:
                values[f.name] = f.default
            else:
                return None
        n = len([f for f in k.fields if f.type != "rest"])
        extra = words[n:]
        if extra and k.items is None:
            return None
        items = [_convert(k.items, w) for w in extra] if k.items else []
    except ValueError:
        return None
    return Record(tag, values, items)


def parse_lines(lines: list[str], *tags: str) -> list[Record]:
    """The records of ``lines`` (only those with one of ``tags``, if given)."""
    out = []
    for line in lines:
        if tags and not line.startswith(tags):
            continue
        r = parse(line)
        if r is not None and (not tags or r.tag in tags):
            out.append(r)
    return out


# ------------------------------------------------------------------ the templates' side
def _printf(fmt: str, exprs: tuple[str, ...]) -> str:
    args = "".join(f", {e}" for e in exprs)
    return f'printf "{fmt}"{args}'


def _inline(fmts: list[str], exprs: tuple[str, ...]) -> tuple[list[str], tuple[str, ...]]:
    """A field given as a quoted word (``'"interior"'``) is written into the format."""
    out_f, out_e = [], []
    for f, e in zip(fmts, exprs, strict=True):
        if len(e) > 1 and e[0] == e[-1] == '"' and " " not in e and "%" not in e:
            out_f.append(e[1:-1])
        else:
            out_f.append(f)
            out_e.append(e)
    return out_f, tuple(out_e)


def emit(tag: str, *exprs: str) -> str:
    """The printf statement of a whole ``tag`` line, its fields the Evolver expressions
    ``exprs`` in declaration order (a quoted word is written as it is; a trailing items
    list: one expression each)."""
    k = kind(tag)
    fields = [f for f in k.fields if f.type != "rest"]
    rest = [f for f in k.fields if f.type == "rest"]
    if k.items is None and not rest:  # trailing fields with a default may be left out
        fields = fields[:max(len(exprs), k.required)]
    n_items = len(exprs) - len(fields) - len(rest)
    if n_items < 0 or (n_items and k.items is None):
        raise ValueError(f"{tag} line: {len(exprs)} expressions for fields "
                         f"{[f.name for f in k.fields]}")
    fmts = [f.format for f in fields] + ["%s"] * len(rest)
    if k.items is not None:
        fmts += [k.items.format] * n_items
    fmts, exprs = _inline(fmts, exprs)
    return _printf(" ".join([tag, *fmts]) + "\\n", exprs)


def emit_text(tag: str, text: str, *exprs: str) -> str:
    """The printf statement of a ``tag`` line with a fixed text (words of its fields, or a
    format for ``exprs``): the STATUS lines, the HEADER of the time series."""
    kind(tag)
    return _printf(f"{tag} {text}\\n" if text else f"{tag}\\n", exprs)


def emit_columns(tag: str, columns: list[tuple[str, str, str]]) -> str:
    """A line of trailing values with a format each: ``columns`` (name, printf format,
    Evolver expression), e.g. the time series' TS line (columns named by its HEADER)."""
    if kind(tag).items is None:
        raise ValueError(f"{tag} line has no trailing values")
    return _printf(" ".join([tag, *(c[1] for c in columns)]) + "\\n",
                   tuple(c[2] for c in columns))


def emit_word(tag: str, word: str) -> str:
    """One fixed trailing word of a line written one value at a time (a film's name)."""
    k = kind(tag)
    if k.items is None or k.items.type != "str" or not word or " " in word:
        raise ValueError(f"{tag} line: {word!r} is not one of its words")
    return _printf(f" {word}", ())


def emit_start(tag: str, *exprs: str) -> str:
    """The start of a line written one value at a time: the tag and its fields."""
    k = kind(tag)
    fields = [f for f in k.fields if f.type != "rest"]
    if len(exprs) != len(fields):
        raise ValueError(f"{tag} line: fields {[f.name for f in fields]}, got {exprs}")
    return _printf(" ".join([tag, *(f.format for f in fields)]), exprs)


def emit_item(tag: str, expr: str, fmt: str = "") -> str:
    """One trailing value of a line written one value at a time (in the items' format, or
    ``fmt``)."""
    k = kind(tag)
    if k.items is None:
        raise ValueError(f"{tag} line has no trailing values")
    return _printf(f" {fmt or k.items.format}", (expr,))


def emit_end() -> str:
    return 'printf "\\n"'


def jinja_globals() -> dict[str, Any]:
    """What the templates use to print protocol lines."""
    return {"emit": emit, "emit_text": emit_text, "emit_start": emit_start,
            "emit_item": emit_item, "emit_end": emit_end, "emit_columns": emit_columns,
            "emit_word": emit_word}
