"""Mutation testing of the task, agents and experiments layers with mutmut (a separately run
job, not CI).

    python tests/mutation.py --job task      # task.py, task3d.py: episode draws, constants
    python tests/mutation.py --job agents    # the PID law and schedule, the shared servo stage
    python tests/mutation.py --job experiments   # Monte Carlo draws, interval, store checks,
                                             # reproduce cases, design times, gradtune cost
    python tests/mutation.py --job kernel    # the reward/end rule of the step kernel
    python tests/mutation.py --job task --max-children 2 --list   # also list survivors
    python tests/mutation.py --job task --again --list   # rerun the survivors (new tests)
    python tests/mutation.py --job task --sample 150     # a seeded random sample of mutants
    python tests/mutation.py --job agents --only '*linear_controller*'   # one method's mutants
    python tests/mutation.py --job agents --sample 40 --exclude '*linear_controller*'  # the rest
    python tests/mutation.py --job agents --no-run --only '*'   # score every decided mutant

Each job copies the packages, the configs and its test files into ``.mutation/<job>/`` (a
scratch folder, git-ignored) with a ``[tool.mutmut]`` section naming the files to mutate and
the fast tests that guard them, runs ``mutmut run`` there and prints the score (killed /
(killed + survived); timeouts count as killed, mutants no selected test reaches are reported
separately) and the survivors; the survivors listed in ``EQUIVALENT`` are left out of the
score and printed with the reason they are equivalent.  ``mutmut show <name>`` inside that
folder shows a mutant.

Numba: mutmut rewrites each mutated function into a trampoline that picks the active mutant
at run time, which nopython code cannot call.  The task and agents files have no JIT code
and run with the JIT on.  The ``kernel`` job mutates ``envs/_kernels.py`` with
``NUMBA_DISABLE_JIT=1`` (every ``@njit`` is then plain Python, so the trampolines work) and
a test selection that calls the reward/end rule directly (the env-level tests would take
minutes per mutant without the JIT); only ``reward_and_end`` is mutated there.
"""

from __future__ import annotations

import argparse
import ast
import fnmatch
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: job -> (files to mutate, test selection, extra environment, top-level names to mutate per
#: file (None: the whole file)).  The selections are restricted to what the task and agents
#: layers decide (episode draws, task constants, reward weights and limits, controller laws and
#: schedules); configuration validation (error messages naming a field and its range) is
#: guarded by the error tests of every layer and left out to keep a job near an hour of CPU.
JOBS: dict[str, tuple[list[str], list[str], dict[str, str], dict[str, list[str]] | None]] = {
    "task": (
        ["flexrocket_env/envs/task.py", "flexrocket_env/envs/task3d.py"],
        # the fast tests that guard the task layer (about 1 min of CPU in all): the draws
        # against their distributions, the override ranges, the limits at their boundary,
        # one env step against the integrator (substeps), the sensors at the drawn station and
        # the reward weights of one angle-mode flight; the two 3-D and torque-mode reward
        # flights and the noise-sigma test (a minute each) are left to the full suite
        ["tests/test_task_spec.py::test_planar_wind_and_gust_draws",
         "tests/test_task_spec.py::test_planar_vehicle_dispersions",
         "tests/test_task_spec.py::test_3d_draws",
         "tests/test_task_spec.py::test_modal_damping_override_range_is_closed",
         "tests/test_task_spec.py::test_episode_override_errors",
         "tests/test_task_spec.py::test_unknown_episode_parameter_names_are_errors",
         "tests/test_task_spec.py::test_caps_at_their_boundary",
         "tests/test_task_spec.py::test_end_rule_at_every_boundary_and_in_the_documented_order",
         "tests/test_task_spec.py::test_reward_ratios_are_capped_at_ten",
         "tests/test_task_spec.py::test_limits_are_strict_at_their_boundary",
         "tests/test_task_spec.py::test_env_step_is_substeps_rk4_steps_of_the_dynamics",
         "tests/test_task_spec.py::test_3d_env_step_is_substeps_rk4_steps_of_the_dynamics",
         "tests/test_task_spec.py::test_planar_sensors_against_the_true_state",
         "tests/test_task_spec.py::test_reward_terms_follow_their_formulas_to_burnout",
         "tests/test_env.py::test_automatic_substeps_resolve_the_highest_mode",
         "tests/test_task_mutants.py"],
        {},
        {
            "flexrocket_env/envs/task.py": [
                "auto_substeps", "task_constants", "n_uniforms", "parameter_range",
                "sample_episodes", "_station_shapes", "draw_uniforms", "set_sensor_noise",
                "draw_structure", "draw_propulsion_aero", "apply_overrides",
                "scale_propulsion_aero",
            ],
            "flexrocket_env/envs/task3d.py": [
                "task_constants3d", "n_uniforms3d", "sample_episodes3d",
            ],
        },
    ),
    "agents": (
        ["agents/controllers/pid.py", "agents/controllers/common.py"],
        ["tests/test_agents.py::test_pid_act_and_reset",
         "tests/test_agents.py::test_bad_config_is_a_clear_error",
         "tests/test_agents.py::test_pid_rejects_bad_dt",
         # the registry's protocol check of the planar angle-mode PID and the rollout of a
         # vector env against single envs; the torque-mode and 3-D cases (45 s and 150 s a run
         # on this loaded machine, the 3-D one flying pid3d) are left to the full suite:
         # the torque-mode law is checked by the batch and dispersed-episode tests below
         "tests/test_controllers.py::test_registered_controllers_follow_the_protocol"
         "[pid-flexrocket/FlexRocket-v0-angle]",
         "tests/test_controllers.py::test_rollout_flies_a_vector_env_like_single_envs",
         "tests/test_agents.py::test_pid_integrator_clamps_and_resets",
         "tests/test_agents.py::test_pid_anti_windup_under_saturation",
         "tests/test_agents.py::test_pid_gains_are_scheduled",
         "tests/test_agents.py::test_bending_filter_attenuates_mode_two",
         "tests/test_agents.py::test_pid_flies_a_dispersed_episode",
         "tests/test_task_spec.py::test_pid_gain_schedule_at_and_between_breakpoints",
         "tests/test_task_spec.py::test_batch_pid_equals_scalar_pids_with_filters_and_partial_resets",
         "tests/test_task_spec.py::test_pid_load_relief_gain_and_schedule_ends",
         "tests/test_task_spec.py::test_servo_torque_and_output_stage_follow_the_documented_law",
         "tests/test_task_spec.py::test_pid_bending_filter_per_action_mode",
         "tests/test_task_spec.py::test_pid_integrates_when_not_saturated_and_holds_only_into_saturation",
         "tests/test_agents_mutants.py",
         # the small-signal law of the design study's margins, against command()
         "tests/test_linear_controller.py"],
        {},
        {
            "agents/controllers/pid.py": ["PIDController", "bending_filter"],
            "agents/controllers/common.py": ["servo_torque", "output_stage"],
        },
    ),
    "experiments": (
        ["flexrocket_env/experiments/montecarlo/spec.py",
         "flexrocket_env/experiments/montecarlo/statistics.py",
         "flexrocket_env/experiments/montecarlo/store.py",
         "flexrocket_env/experiments/reproduce/cases.py",
         "flexrocket_env/experiments/design.py",
         "flexrocket_env/experiments/gradtune.py"],
        # the direct tests of the decision functions (about 3 s, plus one 26-step flight for
        # the gradient tuner's pieces, marked slow: the job runs it anyway) and the Monte
        # Carlo tests of the draws and the interval that take no flight
        ["tests/test_experiments_mutants.py",
         "tests/test_montecarlo.py::test_truncated_normal_stays_inside_its_bounds",
         "tests/test_montecarlo.py::test_run_seed_is_the_spawned_seed_sequence",
         "tests/test_montecarlo.py::test_wilson_interval_closed_forms",
         "tests/test_montecarlo.py::test_bad_dispersion_file_names_the_field"],
        {},
        {
            "flexrocket_env/experiments/montecarlo/spec.py": [
                "Distribution", "parse_distribution", "DispersionSpec",
                "dispersion_from_mapping", "Campaign", "run_seed_sequence", "run_parameters",
            ],
            "flexrocket_env/experiments/montecarlo/statistics.py": [
                "wilson_interval", "_correlations",
            ],
            "flexrocket_env/experiments/montecarlo/store.py": [
                "config_hash", "new_manifest", "load_manifest", "StoreCheck", "check_store",
                "done_batches",
            ],
            "flexrocket_env/experiments/reproduce/cases.py": [
                "CaseRun", "_failure_time", "loss_of_control_time", "value_at",
            ],
            "flexrocket_env/experiments/design.py": [
                "transmission_zeros", "frozen_times", "margins_table",
            ],
            "flexrocket_env/experiments/gradtune.py": [
                "controller_state", "torch_pid", "concat_starts", "window_cost",
            ],
        },
    ),
    "kernel": (
        ["flexrocket_env/envs/_kernels.py"],
        ["tests/test_task_spec.py::test_caps_at_their_boundary",
         "tests/test_task_spec.py::test_nan_quantities_give_a_finite_reward",
         "tests/test_task_spec.py::test_end_rule_at_every_boundary_and_in_the_documented_order",
         "tests/test_task_spec.py::test_reward_ratios_are_capped_at_ten"],
        {"NUMBA_DISABLE_JIT": "1"},
        {"flexrocket_env/envs/_kernels.py": ["reward_and_end", "_capped", "_penalty"]},
    ),
}  # fmt: skip


#: job -> {mutmut name: why the mutant is equivalent (no test can tell it from the code)};
#: a survivor listed here is left out of the score and printed with its reason.  The names
#: hold for the code they were read from (mutmut numbers the mutants of a function in order):
#: after an edit of a listed function, check them with ``mutmut show NAME``.
EQUIVALENT: dict[str, dict[str, str]] = {
    "agents": {
        "agents.controllers.pid.xǁPIDControllerǁcommand__mutmut_29":
            "self._first[:] = None: None stored into a bool array is False",
        "agents.controllers.pid.xǁPIDControllerǁcommand__mutmut_38":
            "attitude_offset(o, s, None, first): no attitude_offset reads a_f (the plain "
            "PID's returns None, pid_lr's filters its own relief signal from o)",
        "agents.controllers.pid.xǁPIDControllerǁcommand__mutmut_103":
            "xi <= self.xi for xi < self.xi in the hold test: where xi == self.xi, holding "
            "keeps xi and gives cmd = base - xi, the values not holding gives",
        "agents.controllers.pid.xǁPIDControllerǁcommand__mutmut_107":
            "xi >= self.xi for xi > self.xi (the lower limit): as command__mutmut_103",
        "agents.controllers.pid.xǁPIDControllerǁ__init____mutmut_51":
            "_first = np.ones(n, dtype=None): a float 1/0 row mask; every reader makes it "
            "bool (.any(), Biquad.reset's np.asarray(mask, dtype=bool), stores of True/False)",
        "agents.controllers.pid.xǁPIDControllerǁ__init____mutmut_53":
            "np.ones(n) without dtype: as __init____mutmut_51",
        "agents.controllers.pid.xǁPIDControllerǁlinear_controller__mutmut_11":
            "z = control.tf([1, 0], [1], None): the returned system is rebuilt from the "
            "matrices with dt given",
        "agents.controllers.pid.xǁPIDControllerǁlinear_controller__mutmut_20":
            "if (ki > 0) or True: the gains are >= 0 (config check), and at ki = 0 "
            "python-control reduces kp + 0 z/(z-1) to the static kp, the same system",
        "agents.controllers.pid.xǁPIDControllerǁlinear_controller__mutmut_27":
            "if ki >= 0: as linear_controller__mutmut_20",
        "agents.controllers.pid.xǁPIDControllerǁlinear_controller__mutmut_31":
            "static PI control.tf([kp], [1], None): a static gain has no timebase, and the "
            "system is rebuilt with dt",
        "agents.controllers.pid.xǁPIDControllerǁlinear_controller__mutmut_34":
            "static PI control.tf([kp], [1]) without dt: as linear_controller__mutmut_31",
    },
    "task": {
        "flexrocket_env.envs.task.x_draw_uniforms__mutmut_15":
            "rng.integers(0, 2**63 - 1) without dtype=np.int64: Generator.integers' default "
            "dtype is np.int64, the same draw",
        "flexrocket_env.envs.task.x_draw_uniforms__mutmut_13":
            "rng.integers(2**63 - 1, dtype=np.int64): one bound is the high one, [0, 2**63 - 1)"
            ", the same draw",
        "flexrocket_env.envs.task.x_sample_episodes__mutmut_117":
            "draw_structure(E, u[:, : 2 + mu], mu): it reads only the first 1 + mu columns",
        "flexrocket_env.envs.task.x_sample_episodes__mutmut_125":
            "draw_propulsion_aero(E, u[:, :5]): it reads only the first 4 columns",
        "flexrocket_env.envs.task3d.x_task_constants3d__mutmut_26":
            "gimbal_stop_lock=2.0 for 1.0: a flag the kernel reads as != 0.0",
    },
    "experiments": {
        "flexrocket_env.experiments.design.x_transmission_zeros__mutmut_2":
            "n = A.shape[1] for A.shape[0]: A is the square state matrix",
        "flexrocket_env.experiments.gradtune.x_controller_state__mutmut_5":
            "np.array(...) without dtype=np.float64: every state array of the numpy PID "
            "(xi, last_cmd, the filters' s1, s2) is float64 already",
        "flexrocket_env.experiments.montecarlo.statistics.x_wilson_interval__mutmut_66":
            "min(2.0, centre + half) for min(1.0, ...): for k < n the Wilson upper bound is "
            "below 1 by far more than rounding (k = n takes the other branch)",
        "flexrocket_env.experiments.montecarlo.statistics.x__correlations__mutmut_3":
            ".astype(None) for .astype(float): numpy's dtype None is float64",
        "flexrocket_env.experiments.montecarlo.store.x_config_hash__mutmut_8":
            "json.dumps(allow_nan=None) for False: json tests the flag's truth only",
        "flexrocket_env.experiments.montecarlo.store.x_load_manifest__mutmut_26":
            "ok = None for ok = False: only `not ok` reads it",
    },
}  # fmt: skip


def prepare(job: str, max_children: int) -> Path:
    files, tests, _env, names = JOBS[job]
    work = ROOT / ".mutation" / job
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "pretrained", "golden")
    for d in ("flexrocket_env", "agents", "configs", "scripts"):
        shutil.copytree(ROOT / d, work / d, ignore=ignore)
    (work / "tests").mkdir()
    shutil.copy(ROOT / "tests" / "conftest.py", work / "tests" / "conftest.py")
    for t in {t.split("::")[0] for t in tests}:
        shutil.copy(ROOT / t, work / t)
    py = (ROOT / "pyproject.toml").read_text()
    py = re.sub(r"addopts = .*\n", 'addopts = "-p no:cacheprovider -x -q"\n', py)
    if _env.get("NUMBA_DISABLE_JIT") == "1":
        # plain-Python splitmix64 overflows uint64 on purpose (numba wraps silently)
        py = re.sub(r"filterwarnings = .*\n", "", py)
    sel = ", ".join(f'"{t}"' for t in tests)
    only = ", ".join(f'"{f}"' for f in files)
    py += (
        "\n[tool.mutmut]\n"
        'source_paths = ["flexrocket_env", "agents", "configs", "scripts"]\n'
        f"only_mutate = [{only}]\n"
        f"pytest_add_cli_args_test_selection = [{sel}]\n"
        "timeout_multiplier = 5.0\n"
        # string mutants: the strings here are error messages (their field names are matched
        # by the error tests; the wording is not behaviour) and dict keys (a wrong key is a
        # KeyError on the first call, killed by every test), so they add run time, no insight
        'disable_mutation_types = ["string"]\n'
        "use_git_change_detection = false\n"
    )
    (work / "pyproject.toml").write_text(py)
    for f, keep in (names or {}).items():  # keep the other definitions out of this job
        _pragma_all_but(work / f, keep, drop_njit=_env.get("NUMBA_DISABLE_JIT") == "1")
    return work


def _pragma_all_but(path: Path, keep: list[str], drop_njit: bool = False) -> None:
    """Fence every top-level statement of ``path`` except the definitions named in ``keep``
    in mutmut's ``# pragma: no mutate start`` / ``end`` so that only those are mutated.  With
    ``drop_njit`` the ``@njit`` decorators of the kept functions are dropped (mutmut leaves
    decorated functions alone; with ``NUMBA_DISABLE_JIT=1`` the decorator does nothing)."""
    text = path.read_text()
    lines = text.splitlines()
    tree = ast.parse(text)
    spans = []  # (first line incl. decorators, last line), 0-based, of the kept definitions
    for node in tree.body:
        if getattr(node, "name", None) in keep:
            first = min([node.lineno] + [d.lineno for d in node.decorator_list]) - 1
            spans.append((first, node.end_lineno - 1, node.lineno - 1))
    missing = set(keep) - {getattr(n, "name", None) for n in tree.body}
    assert not missing, f"{path}: no top-level {sorted(missing)}"
    out, i = [], 0
    for first, last, defline in spans:
        out += ["# pragma: no mutate start", *lines[i:first], "# pragma: no mutate end"]
        deco = lines[first:defline]
        if drop_njit:
            deco = [d for d in deco if not d.startswith("@njit")]
        out += deco + lines[defline : last + 1]
        i = last + 1
    out += ["# pragma: no mutate start", *lines[i:], "# pragma: no mutate end"]
    path.write_text("\n".join(out) + "\n")


def mutant_names(work: Path, files: list[str]) -> list[str]:
    """Every generated mutant of the job (mutmut's names: ``module.x_function__mutmut_N``)."""
    out = []
    for f in files:
        module = f.removesuffix(".py").replace("/", ".")
        text = (work / "mutants" / f).read_text()
        # functions: x_NAME__mutmut_N; methods (defined in their class): xǁCLASSǁNAME__mutmut_N
        found = re.findall(r"^\s*def (x\S+?__mutmut_\d+)\(", text, re.M)
        out += [f"{module}.{m}" for m in found]
    return sorted(out)


def sample(
    work: Path, files: list[str], k: int, seed: int, exclude: list[str] | None = None
) -> list[str]:
    """``k`` mutants drawn without replacement by a seeded generator (a simple random sample:
    its kill fraction estimates the job's score, with a binomial confidence interval) from
    the job's mutants whose names match no ``exclude`` glob (those scored in full by
    ``--only``); kept in ``sample.txt`` so that a report or a rerun reads the same sample."""
    import numpy as np

    names = [
        n
        for n in mutant_names(work, files)
        if not any(fnmatch.fnmatch(n, g) for g in exclude or [])
    ]
    pick = np.random.default_rng(seed).choice(len(names), size=min(k, len(names)), replace=False)
    chosen = sorted(names[i] for i in pick)
    (work / "sample.txt").write_text("\n".join(chosen) + "\n")
    return chosen


def results(work: Path) -> dict[str, list[str]]:
    r = subprocess.run(
        [sys.executable, "-m", "mutmut", "results", "--all", "true"],
        cwd=work,
        capture_output=True,
        text=True,
    )
    out: dict[str, list[str]] = {}
    for line in r.stdout.splitlines():
        m = re.match(r"\s*(\S+): (.+)$", line)
        if m:
            out.setdefault(m.group(2).strip(), []).append(m.group(1))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--job", choices=sorted(JOBS), required=True)
    ap.add_argument("--max-children", type=int, default=2)
    ap.add_argument("--list", action="store_true", help="print the diff of every survivor")
    ap.add_argument("--no-run", action="store_true", help="only report an earlier run")
    ap.add_argument(
        "--sample",
        type=int,
        default=0,
        metavar="K",
        help="run only K mutants drawn at random (seeded, --seed); the score is then an estimate",
    )
    ap.add_argument("--seed", type=int, default=0, help="seed of --sample")
    ap.add_argument(
        "--again",
        action="store_true",
        help="rerun only the survivors of the earlier run, against the current test files",
    )
    ap.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="GLOB",
        help="run (and score) only the mutants whose mutmut name matches GLOB (fnmatch, e.g. "
        "'*linear_controller*'); repeatable; not with --sample",
    )
    ap.add_argument(
        "--exclude",
        action="append",
        default=[],
        metavar="GLOB",
        help="with --sample: draw the sample from the mutants matching no GLOB (the ones "
        "scored in full by an earlier --only run); repeatable",
    )
    a = ap.parse_args(argv)
    if a.exclude and not a.sample:
        ap.error("--exclude: only with --sample")
    if a.only and a.sample:
        ap.error("--only: not with --sample (a sample is drawn from the whole job)")
    if a.max_children < 1:
        ap.error(f"--max-children: must be >= 1, got {a.max_children}")
    work = ROOT / ".mutation" / a.job
    env = dict(os.environ, **JOBS[a.job][2])
    if a.again:
        if not (work / "mutants").is_dir():
            ap.error(f"--again: no earlier run in {work}; run without --again first")
        for t in {t.split("::")[0] for t in JOBS[a.job][1]} | {"tests/conftest.py"}:
            shutil.copy(ROOT / t, work / t)  # new tests are picked up by mutmut's stats
        before = results(work)
        decided = {n for k in ("killed", "timeout", "survived") for n in before.get(k, [])}
        run = [sys.executable, "-m", "mutmut", "run", "--max-children", str(a.max_children)]
        survivors = before.get("survived", [])
        if survivors:
            subprocess.run(run + survivors, cwd=work, env=env, check=False)
            # mutmut forgets every verdict on a function that an edited test file covers:
            # rerun the mutants decided before that are unchecked now
            reset = sorted(decided & set(results(work).get("not checked", [])))
            if reset:
                print(f"rerunning {len(reset)} mutants whose verdicts the test change reset")
                subprocess.run(run + reset, cwd=work, env=env, check=False)
    elif not a.no_run:
        run = [sys.executable, "-m", "mutmut", "run", "--max-children", str(a.max_children)]
        if a.sample and (work / "mutants").is_dir() and not (work / "sample.txt").exists():
            pass  # mutants generated by an earlier (interrupted) full run: sample those
        else:
            work = prepare(a.job, a.max_children)
            if a.sample:  # generate the mutants only (no name matches: mutmut stops there)
                subprocess.run([*run, "no-such-mutant"], cwd=work, env=env, capture_output=True)
        names = (
            sample(work, JOBS[a.job][0], a.sample, a.seed, a.exclude) if a.sample else list(a.only)
        )
        if names and a.sample:  # sampled mutants an earlier run of these files decided stand
            done = {n for k, v in results(work).items() if k != "not checked" for n in v}
            names = [n for n in names if n not in done]
        if names or not a.sample:
            subprocess.run([*run, *names], cwd=work, env=env, check=False)
    res = results(work)
    if a.only:
        res = {
            k: [n for n in v if any(fnmatch.fnmatch(n, g) for g in a.only)] for k, v in res.items()
        }
        print(f"mutants matching {a.only}")
    sampled = not a.only and (work / "sample.txt").exists()
    if sampled:
        chosen = set((work / "sample.txt").read_text().split())
        res = {k: [n for n in v if n in chosen] for k, v in res.items()}
        print(f"random sample of {len(chosen)} mutants (sample.txt)")
    killed = len(res.get("killed", [])) + len(res.get("timeout", []))
    equivalent = [n for n in res.get("survived", []) if n in EQUIVALENT.get(a.job, {})]
    survived = [n for n in res.get("survived", []) if n not in equivalent]
    other = {k: len(v) for k, v in res.items() if k not in ("killed", "timeout", "survived")}
    total = killed + len(survived)
    score = killed / total if total else float("nan")
    print(
        f"job {a.job}: {killed} killed, {len(survived)} survived, {len(equivalent)} "
        f"equivalent, other {other}"
    )
    print(f"mutation score {score:.1%} ({killed}/{total}, equivalent mutants excluded)")
    for name in equivalent:
        print(f"equivalent: {name}: {EQUIVALENT[a.job][name]}")
    if sampled and total:
        from scipy.stats import binomtest

        ci = binomtest(killed, total).proportion_ci(0.95, method="exact")
        print(f"  95 % confidence interval of the job's score: {ci.low:.1%} - {ci.high:.1%}")
    for name in survived:
        print("survived:", name)
        if a.list:
            show = subprocess.run(
                [sys.executable, "-m", "mutmut", "show", name],
                cwd=work,
                env=env,
                capture_output=True,
                text=True,
            )
            print(show.stdout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
