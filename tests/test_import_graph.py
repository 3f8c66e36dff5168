"""The project's import graph, read from the source with ``ast``: every import counts,
function-level ones included (a function-level import must not hide a cycle).

- no cycle among the modules of ``flexrocket_env``, ``agents`` and ``scripts``;
- the layers point one way: ``flexrocket_env.dynamics`` and ``flexrocket_env.envs`` import
  nothing from ``agents`` or ``flexrocket_env.experiments``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("flexrocket_env", "agents", "scripts")


def project_modules() -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of the project's packages."""
    out = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def imports_of(name: str, path: Path, modules: set[str]) -> set[str]:
    """Project modules imported anywhere in ``path`` (module ``name``)."""
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    found: set[str] = set()

    def add(target: str) -> None:
        # the longest prefix that is a project module
        parts = target.split(".")
        for k in range(len(parts), 0, -1):
            cand = ".".join(parts[:k])
            if cand in modules:
                if cand != name:
                    found.add(cand)
                return

    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                add(a.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for a in node.names:
                sub = f"{mod}.{a.name}"
                add(sub if sub in modules else mod)
    return found


def import_graph() -> dict[str, set[str]]:
    mods = project_modules()
    names = set(mods)
    return {m: imports_of(m, f, names) for m, f in mods.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (a list of modules, first = last), or None."""
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return stack[stack.index(d) :] + [d]
            if d not in state:
                c = visit(d)
                if c:
                    return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            c = visit(m)
            if c:
                return c
    return None


def test_the_scan_sees_function_level_imports_and_finds_cycles() -> None:
    """The checker itself: a function-level import is an edge, and a planted cycle is found."""
    g = import_graph()
    # agents.evaluation imports the registry at module level; montecarlo's runner imports
    # the rollout; the reproduce command imports the closed loop inside main() (function
    # level), and the registry the SB3 controller inside a function
    assert "agents.controllers.registry" in g["agents.evaluation"]
    assert "agents.rollout" in g["flexrocket_env.experiments.montecarlo.runner"]
    assert "flexrocket_env.experiments.reproduce.closed_loop" in g["flexrocket_env.cli.reproduce"]
    assert "agents.controllers.sb3" in g["agents.controllers.registry"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle() -> None:
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


@pytest.mark.parametrize("layer", ["flexrocket_env.dynamics", "flexrocket_env.envs"])
def test_core_layers_import_no_agents_or_experiments(layer: str) -> None:
    g = import_graph()
    inside = [m for m in g if m == layer or m.startswith(layer + ".")]
    assert len(inside) > 3, f"{layer}: the scan found no modules"
    bad = {
        m: sorted(d for d in g[m] if d.split(".")[0] == "agents" or ".experiments" in d)
        for m in inside
    }
    bad = {m: d for m, d in bad.items() if d}
    assert not bad, f"{layer} imports upward: {bad}"
