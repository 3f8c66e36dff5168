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
