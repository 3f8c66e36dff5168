"""Layering: flexrocket_env.dynamics never imports gymnasium, torch or control (STYLE.md)."""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys

import flexrocket_env.dynamics as dyn

FORBIDDEN = ("gymnasium", "torch", "control")


def test_dynamics_imports_no_env_or_learning_stack() -> None:
    modules = sorted(
        f"flexrocket_env.dynamics.{m.name}" for m in pkgutil.iter_modules(dyn.__path__)
    )
    # the modules this suite relies on must be among them (guards against an empty scan)
    assert {"flexrocket_env.dynamics.kernel", "flexrocket_env.dynamics.dense"} <= set(modules)
    # block the forbidden stacks outright: importing them raises, so the dynamics must work
    # without them (the package __init__ registers the env only when gymnasium imports)
    code = (
        "import importlib, importlib.abc, json, sys\n"
        f"blocked = {FORBIDDEN!r}\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path, target=None):\n"
        "        if name.split('.')[0] in blocked:\n"
        "            raise ModuleNotFoundError(f'blocked: {name}')\n"
        "sys.meta_path.insert(0, Block())\n"
        f"mods = {modules!r}\n"
        "for m in ['flexrocket_env.dynamics'] + mods:\n"
        "    importlib.import_module(m)\n"
        "from flexrocket_env.config import load_vehicle\n"
        "from flexrocket_env.dynamics.simulate import simulate\n"
        "tr = simulate(load_vehicle('paper_high_flex'), 'paper', 'paper', t_end=0.5)\n"
        "assert tr['y_m'][-1] > 0\n"
        "print(json.dumps(sorted(k for k in sys.modules)))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    loaded = json.loads(res.stdout.strip().splitlines()[-1])
    bad = [m for m in loaded if m.split(".")[0] in FORBIDDEN]
    assert not bad, f"dynamics pulled in {bad}"
    assert "numpy" in loaded and "flexrocket_env.dynamics.dense" in loaded


def _imports(path, package: str) -> set[str]:
    """Every module a source file imports (relative imports resolved), at any depth."""
    import ast

    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            out |= {base} | {f"{base}.{a.name}" for a in node.names}
    return out


def test_the_arrow_points_one_way() -> None:
    """cli -> experiments -> agents -> the library core (envs, dynamics, ...): no file of a
    lower layer imports a higher one, not even inside a function."""
    from pathlib import Path

    root = Path(dyn.__file__).resolve().parents[2]
    upper = {"flexrocket_env.cli", "flexrocket_env.experiments"}
    rules = {  # folder -> import prefixes it must not use
        "flexrocket_env": upper | {"agents"},
        "agents": upper,
    }
    checked, bad = 0, []
    for folder, forbidden in rules.items():
        for f in sorted((root / folder).rglob("*.py")):
            rel = f.relative_to(root)
            if rel.parts[:2] in (("flexrocket_env", "cli"), ("flexrocket_env", "experiments")):
                continue  # the upper layers themselves
            pkg = ".".join(rel.with_suffix("").parts)
            if f.name != "__init__.py":
                pkg = pkg.rsplit(".", 1)[0]
            else:
                pkg = pkg[: -len(".__init__")]
            checked += 1
            for m in _imports(f, pkg):
                if any(m == p or m.startswith(p + ".") for p in forbidden):
                    bad.append(f"{rel} imports {m}")
    # the scan covered the layers it guards
    assert checked > 40
    assert not bad, bad
