"""The built wheel: its import names, its package data, and the library working from it.

The wheel is built from a copy of the source tree (a stale ``build/`` directory in the
checkout could otherwise leak old modules into it) with ``pip wheel --no-build-isolation``.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The distribution's import names: nothing generic such as ``scripts`` or ``configs``.
TOP_LEVEL = {"flexrocket_env", "agents"}
_SKIP = shutil.ignore_patterns(
    ".git", ".venv*", "venv", "build", "dist", "*.egg-info", "__pycache__", "results", "runs"
)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    src = tmp_path_factory.mktemp("src") / "flexrocket"
    shutil.copytree(ROOT, src, ignore=_SKIP)
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
    res = subprocess.run(
        [*cmd, "-w", str(out), str(src)], capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stderr
    (whl,) = out.glob("flexrocket-*.whl")
    return whl


@pytest.fixture(scope="module")
def unpacked(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel unpacked: a pure-Python wheel's files are its installed layout."""
    d = tmp_path_factory.mktemp("site")
    with zipfile.ZipFile(wheel) as z:
        z.extractall(d)
    return d


def _names(wheel: Path) -> list[str]:
    with zipfile.ZipFile(wheel) as z:
        return z.namelist()


def test_top_level_import_names_are_the_projects(wheel: Path) -> None:
    names = _names(wheel)
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == TOP_LEVEL
    (top_txt,) = [n for n in names if n.endswith(".dist-info/top_level.txt")]
    with zipfile.ZipFile(wheel) as z:
        assert set(z.read(top_txt).decode().split()) == TOP_LEVEL


def test_every_module_and_data_file_is_shipped(wheel: Path) -> None:
    names = set(_names(wheel))
    # every module of the two packages (guards setup.py's package list)
    for pkg in TOP_LEVEL:
        for f in (ROOT / pkg).rglob("*.py"):
            rel = f.relative_to(ROOT).as_posix()
            assert rel in names, f"{rel} is missing from the wheel"
    # configs/ ships as flexrocket_env/configs/, every YAML file of it
    configs = [f for f in (ROOT / "configs").rglob("*") if f.suffix in (".yaml", ".yml")]
    assert len(configs) >= 9  # vehicles, baselines, sb3, dispersions
    for f in configs:
        rel = f.relative_to(ROOT / "configs").as_posix()
        assert f"flexrocket_env/configs/{rel}" in names, f"configs/{rel} is missing"
    # the shipped policy: model, normalisation statistics (.npz, no pickle), config
    pretrained = [f for f in (ROOT / "agents" / "pretrained").iterdir() if f.is_file()]
    assert {f.suffix for f in pretrained} >= {".zip", ".npz", ".yaml"}
    assert ".pkl" not in {f.suffix for f in pretrained}  # issue 14: no pickle shipped
    for f in pretrained:
        assert f"agents/pretrained/{f.name}" in names
    assert "flexrocket_env/py.typed" in names


def test_console_scripts_point_into_the_package(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as z:
        (ep,) = [n for n in z.namelist() if n.endswith(".dist-info/entry_points.txt")]
        text = z.read(ep).decode()
    scripts = dict(
        (k.strip(), v.strip())
        for k, v in (line.split("=") for line in text.splitlines() if "=" in line)
    )
    assert scripts == {
        "flexrocket": "flexrocket_env.cli:main",
        "flexrocket-reproduce": "flexrocket_env.cli.reproduce:main",
        "flexrocket-bench": "flexrocket_env.cli.bench:main",
        "flexrocket-benchmark": "flexrocket_env.cli.benchmark:main",
        "flexrocket-evaluate": "flexrocket_env.cli.evaluate:main",
        "flexrocket-design": "flexrocket_env.cli.design:main",
        "flexrocket-train": "flexrocket_env.cli.train:main",
        "flexrocket-montecarlo": "flexrocket_env.cli.montecarlo:main",
        "flexrocket-video": "flexrocket_env.cli.video:main",
        "flexrocket-identify": "flexrocket_env.cli.identify:main",
        "flexrocket-tune": "flexrocket_env.cli.tune:main",
    }


_CHECK = """
import importlib.util, json, sys
from importlib import resources
import flexrocket_env
from flexrocket_env import config
from flexrocket_env.cli import SUBCOMMANDS
v = config.load_vehicle("paper_high_flex")
data, where = config.read_config("pid", "baselines")
print(json.dumps({
    "file": flexrocket_env.__file__,
    "configs": str(resources.files("flexrocket_env.configs")),
    "vehicle": v.name,
    "vehicles": config.builtin_vehicles(),
    "pid_config": bool(data) and where.endswith("pid.yaml"),
    "subcommands": {k: importlib.util.find_spec(m.split(":")[0]) is not None
                    for k, m in SUBCOMMANDS.items()},
    "configs_importable": importlib.util.find_spec("configs") is not None,
    "scripts_importable": importlib.util.find_spec("scripts") is not None,
}))
"""


def _check_output(python: str | Path, cwd: Path) -> dict:
    res = subprocess.run(
        [str(python), "-c", _CHECK], cwd=cwd, capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def _assert_works_from(out: dict, site: Path) -> None:
    assert Path(out["file"]).is_relative_to(site), out["file"]  # not the checkout
    assert Path(out["configs"]).is_relative_to(site)
    assert out["vehicle"] == "paper_high_flex"
    assert {"paper_rigid", "paper_low_flex", "paper_high_flex"} <= set(out["vehicles"])
    assert out["pid_config"]  # a built-in baseline config by name
    assert all(out["subcommands"].values()), out["subcommands"]
    assert not out["configs_importable"] and not out["scripts_importable"]


def test_library_and_configs_work_from_the_wheel(unpacked: Path) -> None:
    """The unpacked wheel first on ``sys.path`` (the dependencies come from this venv)."""
    _assert_works_from(_check_output(sys.executable, unpacked), unpacked)


@pytest.mark.slow  # a fresh venv and the wheel's dependencies from the package index
def test_wheel_installs_into_a_fresh_venv(wheel: Path, tmp_path: Path) -> None:
    env = tmp_path / "venv"
    venv.create(env, with_pip=True)
    py = env / "bin" / "python"
    res = subprocess.run(
        [str(py), "-m", "pip", "install", "-q", str(wheel)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr
    site = Path(
        subprocess.check_output(
            [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            text=True,
        ).strip()
    )
    _assert_works_from(_check_output(py, tmp_path), site)
    help_out = subprocess.run(
        [str(env / "bin" / "flexrocket"), "--help"], capture_output=True, text=True, timeout=60
    )
    assert help_out.returncode == 0 and "reproduce" in help_out.stdout


def test_scripts_folder_holds_plain_wrappers_of_the_cli() -> None:
    from flexrocket_env.cli import SUBCOMMANDS

    folder = ROOT / "scripts"
    assert not (folder / "__init__.py").exists()  # not an import package
    files = sorted(folder.glob("*.py"))
    assert len(files) >= 6
    targets = {m.split(":")[0] for m in SUBCOMMANDS.values()}
    for f in files:
        text = f.read_text()
        (line,) = [x for x in text.splitlines() if x.startswith("from flexrocket_env.cli")]
        assert line.split()[1] in targets and line.endswith("import main"), f.name
    res = subprocess.run(
        [sys.executable, str(folder / "reproduce.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0 and "--closed-loop" in res.stdout
