"""The package's import graph against the layering rules of docs/architecture.md.

Every module under hybridfbsm/ is parsed with ``ast``; every import in it
(module level and inside functions, relative ones resolved; not those under
``if TYPE_CHECKING:``, which never run) is an edge. Importing ``a.b.c`` also
runs the ``__init__`` of ``a`` and ``a.b``, so those are edges too, except
for a module inside that package (its package is already being imported).
A package ``__init__`` importing its own submodules is not a cycle: it is
how a package gathers its names, and the submodule never runs the
``__init__`` again.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[2] / "hybridfbsm"

#: the old flat modules kept as shims for one release (CHANGELOG.md): only users import them
SHIMS = {f"hybridfbsm.{m}" for m in ("stages", "stage_inputs", "stage_uncertainty", "stage_bearings", "results",
                                     "results_uncertainty", "jobs", "job_checks", "validation")}
#: the front ends: may import anything (but a shim)
APP = {"hybridfbsm.cli", "hybridfbsm.cli_tools", "hybridfbsm.__main__", "hybridfbsm.quicklook"}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        parts = path.relative_to(PKG.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _is_package(name: str, modules: dict) -> bool:
    return modules[name].name == "__init__.py"


def _type_checking_nodes(tree) -> set[int]:
    """ids of the nodes under ``if TYPE_CHECKING:`` (annotations only, never run)."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for stmt in node.body:
                skip |= {id(n) for n in ast.walk(stmt)}
    return skip


def _targets(name: str, node, modules: dict) -> list[str]:
    """The hybridfbsm modules an import statement names."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        base = name.split(".") if _is_package(name, modules) else name.split(".")[:-1]
        base = base[:len(base) - (node.level - 1)]
        mod = ".".join(base + ([node.module] if node.module else []))
    else:
        mod = node.module or ""
    # ``from pkg import sub`` imports the submodule pkg.sub; ``from pkg import name`` the package
    return [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod for a in node.names]


def import_graph() -> dict[str, set[str]]:
    """module -> the hybridfbsm modules it imports (and whose package __init__ it runs)."""
    modules = _modules()
    graph = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        skip = _type_checking_nodes(tree)
        edges = set()
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Import, ast.ImportFrom)) or id(node) in skip:
                continue
            for target in _targets(name, node, modules):
                parts = target.split(".")
                for k in range(1, len(parts) + 1):
                    t = ".".join(parts[:k])
                    if t in modules and t != name and not (k < len(parts) and (name + ".").startswith(t + ".")):
                        edges.add(t)
        # a package's __init__ gathering its own submodules is not an edge of the graph
        if _is_package(name, modules):
            edges = {t for t in edges if not t.startswith(name + ".")}
        graph[name] = edges
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (as a path that returns to its start), or None."""
    state, stack = {}, []

    def visit(n):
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


def layer(name: str) -> str:
    """The layer of a module (docs/architecture.md, "Layering rules")."""
    if name in SHIMS:
        return "shim"
    if name in APP:
        return "app"
    for top in ("pipeline", "report"):
        if name == f"hybridfbsm.{top}" or name.startswith(f"hybridfbsm.{top}."):
            return top
    return "domain"


#: layer -> the layers it may import (its own included)
ALLOWED = {"domain": {"domain"},
           "pipeline": {"domain", "pipeline"},
           "report": {"domain", "pipeline", "report"},
           "app": {"domain", "pipeline", "report", "app"},
           "shim": {"domain", "pipeline", "report"}}


def layering_faults(graph: dict[str, set[str]]) -> list[str]:
    """Every import edge the rules forbid, as 'a -> b (rule)'."""
    faults = []
    for a, targets in sorted(graph.items()):
        for b in sorted(targets):
            la, lb = layer(a), layer(b)
            if lb == "report" and a == "hybridfbsm.pipeline.runner":
                continue  # run_job writes the report: the one pipeline module that may
            if lb not in ALLOWED[la]:
                faults.append(f"{a} -> {b} ({la} may not import {lb})")
            elif la == "pipeline" and b in ("hybridfbsm.pipeline.runner",) and a != b:
                faults.append(f"{a} -> {b} (only the front ends and the report run the stages)")
            elif la == "report" and b in ("hybridfbsm.pipeline.runner", "hybridfbsm.pipeline.job"):
                faults.append(f"{a} -> {b} (the report draws results; it neither reads nor runs a job)")
    return faults


def test_the_graph_sees_function_level_and_relative_imports():
    g = import_graph()
    # function-level, relative: the runner's uncertainty stage is imported inside _uncertainty
    assert "hybridfbsm.pipeline.stages.uncertainty" in g["hybridfbsm.pipeline.runner"]
    # ``from .stages import campbell`` names the submodule, not the package
    assert "hybridfbsm.pipeline.stages.campbell" in g["hybridfbsm.pipeline.runner"]
    # importing a submodule runs its package: report.build's sections
    assert "hybridfbsm.report.sections.predict" in g["hybridfbsm.report.build"]
    # annotations-only imports are not edges
    assert "hybridfbsm.pipeline.stages.modal" not in g["hybridfbsm.pipeline.result"]


def test_a_cycle_is_found():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_layering_rules_hold():
    faults = layering_faults(import_graph())
    assert not faults, "imports against docs/architecture.md:\n" + "\n".join(faults)


@pytest.mark.parametrize("domain", ["hybridfbsm.bearing_id", "hybridfbsm.export"])
def test_bearing_id_and_export_import_no_job_code(domain):
    g = import_graph()
    mods = [m for m in g if m == domain or m.startswith(domain + ".")]
    bad = {(m, t) for m in mods for t in g[m] if layer(t) != "domain"}
    assert mods and not bad, bad


def test_nothing_in_the_package_imports_a_shim():
    g = import_graph()
    assert not [(a, b) for a, t in g.items() for b in t if b in SHIMS and a not in SHIMS]
