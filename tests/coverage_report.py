"""Line coverage per module, measured and kept in ``docs/measurements/coverage.json``.

    python tests/coverage_report.py            # measure (both runs below, 30+ min), write the file
    python tests/coverage_report.py --from SUITE.json KERNELS.json  # from earlier reports
    python tests/readme_figures.py coverage    # then re-render the README block from the file

Two runs, each a coverage.py JSON report (``--cov-report=json``; settings in
``pyproject.toml``: the library layers, the CLI subprocesses of the tests included):

1. ``suite``: the default test run (not ``slow``) under pytest-cov, :data:`SUITE`.
2. ``jit-off``: the unit tests of the numba-compiled kernels with ``NUMBA_DISABLE_JIT=1``
   (:data:`KERNELS`): coverage.py cannot trace inside a compiled function, so in the suite
   run only the module-level lines of a kernel module count; with the JIT off the same
   kernels run as plain Python and their bodies are traced.

A module's figure is the union of the lines executed in the two runs (both are real
executions of the same source; only the kernels' bodies need the second).  Modules under
80 % carry the reason of :data:`REASONS` (or tests are added for them).  A plain file beside
``tests/mutation.py`` (a development tool), not part of the installed package.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from datetime import UTC, datetime
from pathlib import Path

from flexrocket_env.machine import cpu_name

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "measurements" / "coverage.json"

#: the numba-compiled modules (their JIT bodies are measured by the jit-off run)
JIT_MODULES = (
    "flexrocket_env/dynamics/kernel.py",
    "flexrocket_env/dynamics/kernel3d.py",
    "flexrocket_env/dynamics/integrators.py",
    "flexrocket_env/dynamics/_small_linalg.py",
    "flexrocket_env/dynamics/loads.py",
    "flexrocket_env/dynamics/loads3d.py",
    "flexrocket_env/dynamics/kinematics3d.py",
    "flexrocket_env/dynamics/section_loads.py",
    "flexrocket_env/dynamics/section_loads3d.py",
    "flexrocket_env/envs/_kernels.py",
    "flexrocket_env/envs/_kernels3d.py",
    "flexrocket_env/dynamics/gimbal_stop3d.py",
)

#: run 1: the default test run
SUITE = "python -m pytest -p no:cacheprovider -n 2 --dist loadfile --cov --cov-report=json:{out}"

#: run 2: the kernels' unit tests with the JIT off (plain-Python kernels: a few minutes); the
#: end-rule tests call the reward/end rule directly, the others one right-hand side, a few
#: RK4 steps or a station-load evaluation at a time against the dense Kane formulation
KERNEL_TESTS = (
    "tests/test_dense_vs_ordern.py::test_derivatives_and_torque_agree",
    "tests/test_dense_vs_ordern.py::test_mass_matrix_is_spd_and_matches_closed_forms",
    "tests/test_3d_dense.py::test_order_n_matches_dense_on_random_states",
    "tests/test_3d_dense.py::test_dense_mass_matrix_is_symmetric_positive_definite",
    "tests/test_section_loads.py::test_root_moment_equals_the_hinge_torque",
    "tests/test_section_loads.py::test_rigid_beam_closed_form",
    "tests/test_station_loads.py::test_jit_station_moments_equal_the_offline_force_summation",
    "tests/test_station_loads3d.py::test_jit_moments_equal_the_offline_sum_and_the_hinge_torques",
    "tests/test_3d_plane.py::test_kernel_in_plane_equals_planar_kernel",
    "tests/test_task_spec.py::test_env_step_is_substeps_rk4_steps_of_the_dynamics",
    "tests/test_task_spec.py::test_3d_env_step_is_substeps_rk4_steps_of_the_dynamics",
    "tests/test_task_spec.py::test_planar_sensors_against_the_true_state",
    "tests/test_task_spec.py::test_3d_sensors_against_the_true_state",
    "tests/test_task_spec.py::test_caps_at_their_boundary",
    "tests/test_dense_vs_ordern.py::test_burnout_and_nozzle_stop_agree",
    "tests/test_flight.py::test_batched_rk4_equals_the_single_rocket_integrator",
    "tests/test_fidelity.py::test_dense_formulation_agrees_with_the_order_n_kernel",
    "tests/test_fidelity.py::test_alpha_at_the_centre_of_pressure_in_a_pure_pitch_rate",
    "tests/test_fidelity.py::test_alpha_at_the_centre_of_pressure_with_elastic_motion",
    "tests/test_task_spec.py::test_nan_quantities_give_a_finite_reward",
    "tests/test_task_spec.py::test_end_rule_at_every_boundary_and_in_the_documented_order",
    "tests/test_task_spec.py::test_reward_ratios_are_capped_at_ten",
)
KERNELS = (
    "NUMBA_DISABLE_JIT=1 python -m pytest -p no:cacheprovider -n 2 -W ignore::RuntimeWarning "
    "--cov --cov-report=json:{out} " + " ".join(KERNEL_TESTS)
)

#: why a module stays under 80 % (module -> reason); checked by tests/test_readme.py's block
REASONS: dict[str, str] = {
    "flexrocket_env/dynamics/gimbal_stop3d.py": (
        "numba kernel (the 3-D torque-mode stop lock): not in the jit-off selection; flown with "
        "the JIT on by tests/test_station_loads3d.py (the locked flight equals the "
        "prescribed-motion flight with the gimbal held, 1e-8 over 50 steps)"
    ),
    "flexrocket_env/dynamics/loads3d.py": (
        "numba kernel: the jit-off selection misses the v2 cp air data (air_data3d_at, "
        "cp_state), which tests/test_fidelity3d.py checks with the JIT on against a direct "
        "vector computation (1e-12)"
    ),
    "flexrocket_env/experiments/design.py": (
        "the design study (margins of every controller at 12 frozen times, planar and 3-D) "
        "takes minutes per run: its tests (tests/test_linear*.py, test_pid_lr.py margins) are "
        "marked slow and are not in the default run"
    ),
    "flexrocket_env/cli/design.py": (
        "`flexrocket design`'s run path calls the design study (minutes; slow tests); its "
        "argument checks are in the default run"
    ),
    "agents/learner_benchmark.py": (
        "a hand-run training benchmark (`python -m agents.learner_benchmark`, minutes to "
        "hours of training); not imported by the default run"
    ),
    "agents/sbx_learner.py": (
        "needs the `sbx` extra (JAX), which the README's test install does not include"
    ),
    "agents/distillation.py": (
        "the DAgger distillation that trained the shipped stand-alone policy (minutes of "
        "training); the shipped policy's behaviour is tested, the training is run by hand"
    ),
    "flexrocket_env/envs/render_bench.py": (
        "the render-time measurement behind the README's render-times block, run by "
        "`python tests/readme_figures.py --refresh render-times` on an idle machine"
    ),
    "flexrocket_env/interop/rllib.py": (
        "needs Ray and trains: tests/test_rllib.py runs one PPO iteration and is marked slow"
    ),
    "flexrocket_env/envs/core3d.py": (
        "AscentCore3D, a thin compatibility class (4 statements) over AscentCore on the "
        "spatial model, which the envs use directly"
    ),
    "agents/controllers/sb3.py": (
        "the missing lines are the rl-zoo3 run-folder loading (zoo YAML, params folder, "
        "checkpoint names) and error branches for malformed model files; the zoo path is "
        "flown in a slow test (tests/test_sb3_models.py trains rl-zoo3 for 2,048 steps)"
    ),
    "flexrocket_env/atomic.py": (
        "the missing lines are operating-system failure branches (an uninspectable target, "
        "mkstemp or os.replace failing, cleanup on an exception)"
    ),
    "flexrocket_env/envs/_kernels3d.py": (
        "numba kernel: the jit-off selection misses the 3-D v1 station loads and deformed-axis "
        "accelerometer, the gust and re-solved-mode branches, the 3-D full-state observation "
        "and the threaded step; the env-level tests that fly them (test_station_loads3d.py, "
        "test_3d_time_varying.py, test_env3d.py) take minutes each as plain Python and run "
        "with the JIT on in the suite, where coverage cannot trace the kernel"
    ),
}


def _run(command: str, out: Path) -> None:
    env = dict(os.environ)
    words = command.format(out=out).split()
    while "=" in words[0]:
        k, v = words.pop(0).split("=", 1)
        env[k] = v
    words[0] = sys.executable if words[0] == "python" else words[0]
    print("$", command.format(out=out), file=sys.stderr)
    subprocess.run(words, cwd=ROOT, env=env, check=False)  # a failing test still measures
    if not out.exists():
        raise SystemExit(f"coverage_report: {out} was not written by: {command}")


def _files(report: Path) -> dict[str, dict]:
    data = json.loads(report.read_text())
    return {
        Path(k).as_posix().split(f"{ROOT.as_posix()}/")[-1]: v for k, v in data["files"].items()
    }


def combine(suite: Path, *kernels: Path) -> dict:
    """The per-module table of the suite's report and the jit-off report(s) (see the module
    docstring; the jit-off run may come in parts, their executed lines are united)."""
    a, b = _files(suite), {}
    for k in kernels:
        for name, f in _files(k).items():
            b.setdefault(name, {"executed_lines": []})["executed_lines"] += f["executed_lines"]
    modules = {}
    for name in sorted(a):
        fa = a[name]
        n = fa["summary"]["num_statements"]
        if n == 0:
            continue
        executed = set(fa["executed_lines"])
        how = "tests"
        extra = set(b.get(name, {"executed_lines": []})["executed_lines"]) - executed
        if extra or name in JIT_MODULES:
            executed |= extra
            how = "tests + jit-off"
        covered = len(executed)
        row = {
            "lines": n,
            "covered": covered,
            "percent": round(100.0 * covered / n, 1),
            "measured": how,
        }
        if name in JIT_MODULES:
            row["numba"] = True
        if how != "tests":
            row["percent_first_run_only"] = round(fa["summary"]["percent_covered"], 1)
        if name in REASONS:
            row["reason"] = REASONS[name]
        modules[name] = row
    lines = sum(r["lines"] for r in modules.values())
    covered = sum(r["covered"] for r in modules.values())
    return {
        "lines": lines,
        "covered": covered,
        "percent": round(100.0 * covered / lines, 1),
        "modules": modules,
    }


def machine() -> dict:
    import coverage

    return {
        "cpu": cpu_name() or platform.machine(),
        "cores": os.cpu_count(),
        "load_1min": round(os.getloadavg()[0], 2),
        "python": platform.python_version(),
        "coverage": coverage.__version__,
    }


def write(data: dict, out: Path = OUT) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    tmp.replace(out)  # atomic


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--from",
        dest="reports",
        nargs="+",
        metavar="REPORT",
        type=Path,
        help="build from earlier coverage JSON reports instead of measuring: the suite's, then "
        "the jit-off run's (one or more parts)",
    )
    ap.add_argument("--date", default="", help="date of the --from reports (default: now)")
    ap.add_argument(
        "--note", default="", help="what the figures do not cover (e.g. an interrupted run)"
    )
    ap.add_argument(
        "--suite-command", default="", help="the command of a --from suite report, if not SUITE"
    )
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args(argv)
    if a.reports:
        for p in a.reports:
            if not p.is_file():
                ap.error(f"--from: no coverage report {p}")
        if len(a.reports) < 2:
            ap.error("--from: the suite's report and at least one jit-off report")
        tables = combine(*a.reports)
    else:
        with tempfile.TemporaryDirectory() as work:
            suite, kernels = Path(work) / "suite.json", Path(work) / "kernels.json"
            _run(SUITE, suite)
            _run(KERNELS, kernels)
            tables = combine(suite, kernels)
    data = {
        "date": a.date or datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine(),
        "runs": {
            "suite": a.suite_command or SUITE.format(out="SUITE.json"),
            "jit-off": KERNELS.format(out="K.json"),
        },
        "kernel_tests": list(KERNEL_TESTS),
        "note": a.note,
        **tables,
    }
    write(data, a.out)
    low = {k: r["percent"] for k, r in tables["modules"].items() if r["percent"] < 80}
    print(f"{tables['percent']} % of {tables['lines']} lines; under 80 %: {low}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
