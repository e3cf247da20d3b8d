"""The package as a package: no import cycles, version from the metadata, templates found
through the package, strict JSON."""

from __future__ import annotations

import ast
import json
import math
from importlib import metadata
from pathlib import Path

import pytest

import evolver_wrap
from evolver_wrap import render
from evolver_wrap.cli import main
from evolver_wrap.files import json_text, strict

PACKAGE = Path(evolver_wrap.__file__).parent


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports, for every module of every subpackage
    (dotted names: ``evolver_wrap.builders.wet``); every import statement counts, lazy ones
    in function bodies and TYPE_CHECKING blocks included: a cycle through a lazy import is
    still a cycle."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[:len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                for cand in [f"{target}.{a.name}" for a in node.names] + [target]:
                    if cand in modules:
                        deps.add(cand)
                        if cand != target:
                            break
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name in modules)
        graph[name] = deps - {name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state and (c := visit(m)):
                return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state and (c := visit(n)):
            return c
    return None


def test_modules_import_without_cycles():
    graph = import_graph()
    assert {"evolver_wrap.cli", "evolver_wrap.run", "evolver_wrap.builders.wet",
            "evolver_wrap.builders.polygons"} <= set(graph)
    assert find_cycle(graph) is None, f"import cycle: {' -> '.join(find_cycle(graph))}"


def test_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_version_is_the_distribution_metadata():
    assert evolver_wrap.__version__ == metadata.version("evolver_wrap")


def test_templates_are_found_through_the_package():
    for pkg, d in zip(render.TEMPLATE_PACKAGES, render.TEMPLATE_DIRS, strict=True):
        assert d.is_dir(), pkg
        assert list(d.rglob("*.j2")), f"no templates in {d}"
    env = render.environment()
    assert env.get_template("run.cmd.j2")
    assert env.get_template("blocks/report.cmd.j2")


def test_strict_json_has_no_nan_and_says_why():
    doc = {"a": 1.0, "b": math.nan, "c": [1.0, math.inf], "d": {"e": -math.inf}}
    text = json_text(doc)
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    assert back["b"] is None and back["c"] == [1.0, None] and back["d"]["e"] is None
    assert set(back["null_reasons"]) == {"b", "c[1]", "d.e"}
    assert strict({"x": math.nan}, "no_steady_state")["null_reasons"] == {"x": "no_steady_state"}


def test_theory_without_steady_state_prints_strict_json_and_exits_2(capsys):
    assert main(["theory", "--area", "0.205", "--velocity", "10"]) == 2
    out = json.loads(capsys.readouterr().out,
                     parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    assert out["status"] == "no_steady_state"
    assert out["height"] is None and out["null_reasons"]["height"] == "no_steady_state"


def test_theory_with_steady_state_exits_0(capsys):
    assert main(["theory", "--area", "0.205", "--velocity", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "ok" and 0.4 < out["height"] < 0.5
