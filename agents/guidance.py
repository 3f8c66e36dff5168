"""PID guidance for PPO: behaviour cloning of the PID autopilot before reinforcement learning.

The pipeline key ``guide: pid`` (agents/training.py) runs :func:`pretrain_from_pid` on a fresh
PPO model before ``learn()``:

1. :func:`collect_pid` flies ``bc_steps`` env steps of the training env (native vector env,
   ``n_envs`` rockets, the training seed) with the batched PID of :mod:`agents.controllers.pid`
   and records (observation, PID action, reward, done); ``bc_noise`` adds Gaussian noise to
   the flown actions (DART: the data then shows how the PID recovers from perturbations,
   which the clone needs far more than exact nominal labels).  With ``bc_dagger`` rounds > 0 the
   later rounds are flown by the cloned policy while the PID, run alongside on the same
   observations, labels every step (DAgger): the data then covers the states the policy
   itself visits (on this env DAgger was worse than DART noise: the clone's failing
   episodes fill the data with large recovery commands).
2. :func:`fit_vecnormalize` sets the ``VecNormalize`` statistics of the training env from the
   demonstrations (observation mean/variance; the running variance of the discounted return,
   as VecNormalize would accumulate it).
3. :func:`clone` regresses the mean-action network of the PPO policy on the PID actions (MSE
   on normalised observations, Adam, ``bc_epochs`` epochs), sets ``log_std`` to
   ``bc_log_std``, and regresses the value network on the discounted normalised returns of
   the demonstrations, so that a following PPO fine-tune starts from a critic that knows
   the PID's returns.

The PID is stateful (integrator, notch and low-pass filters) and the policy is a
feed-forward MLP of one observation, so the clone is an approximation of the PID.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexrocket_env import ENV_ID
from flexrocket_env.config import ConfigError

from .controllers.registry import make_controller
from .vec_adapter import make_native_vec_env

__all__ = ["Demos", "collect_pid", "fit_vecnormalize", "clone", "pretrain_from_pid", "bc_error"]


@dataclass
class Demos:
    """Demonstrations: rows are (env step, sub-env) flattened in time-major order."""

    obs: NDArray[np.float32]  # (T, N, obs_dim) raw observations
    act: NDArray[np.float32]  # (T, N, 1) PID actions (labels)
    rew: NDArray[np.float32]  # (T, N) rewards of the executed actions
    done: NDArray[np.bool_]  # (T, N) episode ended at this step

    def __len__(self) -> int:
        return int(self.obs.shape[0] * self.obs.shape[1])

    def flat(self) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        d = self.obs.shape[-1]
        return self.obs.reshape(-1, d), self.act.reshape(-1, self.act.shape[-1])


def _pid(env_kwargs: Mapping[str, Any], n: int, pid_config: str = "pid") -> Any:
    if env_kwargs.get("observation_mode", "sensors") != "sensors":
        raise ConfigError(
            "guide: pid: the PID flies sensors observations; env_kwargs.observation_mode must "
            f"be sensors, got {env_kwargs['observation_mode']!r}"
        )
    ctrl, _, _ = make_controller("pid", dict(env_kwargs), {"pid": pid_config}, n=n)
    return ctrl


def collect_pid(
    env_kwargs: Mapping[str, Any] | None,
    n_envs: int,
    steps: int,
    seed: int = 0,
    driver: Callable[[NDArray[np.float32]], NDArray[np.float32]] | None = None,
    pid_config: str = "pid",
    env_id: str = ENV_ID,
    noise: float = 0.0,
) -> Demos:
    """Fly ``steps`` env steps (rounded up to whole vector steps) of ``n_envs`` rockets.

    The executed action is the PID's, or ``driver(obs)`` if given (the PID still labels),
    plus Gaussian noise of standard deviation ``noise`` (action units; DART-style
    perturbations that show the clone how the PID recovers).
    """
    rng = np.random.default_rng(seed)

    kw = dict(env_kwargs or {})
    venv = make_native_vec_env(env_id, n_envs, kw)
    venv.seed(seed)
    pid = _pid(kw, n_envs, pid_config)
    t = max(1, -(-int(steps) // n_envs))
    obs_b = np.empty((t, n_envs, venv.observation_space.shape[0]), np.float32)
    act_b = np.empty((t, n_envs, 1), np.float32)
    rew_b = np.empty((t, n_envs), np.float32)
    done_b = np.empty((t, n_envs), bool)
    obs = venv.reset()
    pid.reset()
    for k in range(t):
        a = pid.act(obs)
        obs_b[k], act_b[k] = obs, a
        ex = a if driver is None else driver(obs)
        if noise > 0.0:
            ex = ex + noise * rng.standard_normal(ex.shape)
        ex = np.clip(ex, -1.0, 1.0).astype(np.float32)
        obs, r, dones, _ = venv.step(ex)
        rew_b[k], done_b[k] = r, dones
        if dones.any():
            pid.reset(dones)
    venv.close()
    return Demos(obs_b, act_b, rew_b, done_b)


def _discounted(rew: NDArray, done: NDArray, gamma: float) -> NDArray[np.float64]:
    """Discounted return-to-go per sub-env, cut at episode ends (the tail is truncated)."""
    out = np.zeros(rew.shape, np.float64)
    g = np.zeros(rew.shape[1])
    for k in range(rew.shape[0] - 1, -1, -1):
        g = rew[k] + gamma * g * (~done[k])
        out[k] = g
    return out


def fit_vecnormalize(vn: Any, demos: Demos) -> None:
    """Set a ``VecNormalize``'s observation and return statistics from demonstrations."""
    o, _ = demos.flat()
    if vn.norm_obs:
        vn.obs_rms.mean = o.mean(axis=0).astype(np.float64)
        vn.obs_rms.var = o.var(axis=0).astype(np.float64)
        vn.obs_rms.count = float(len(o))
    if vn.norm_reward:
        ret = np.zeros(demos.rew.shape[1])
        rets = np.empty(demos.rew.shape, np.float64)
        for k in range(demos.rew.shape[0]):  # VecNormalize's running discounted return
            ret = ret * vn.gamma + demos.rew[k]
            rets[k] = ret
            ret[demos.done[k]] = 0.0
        vn.ret_rms.mean = np.float64(rets.mean())
        vn.ret_rms.var = np.float64(rets.var())
        vn.ret_rms.count = float(rets.size)


def _norm_obs(vn: Any, o: NDArray) -> NDArray[np.float32]:
    return (vn.normalize_obs(o) if vn is not None else o).astype(np.float32)


def _mean_action(policy: Any, obs_t: Any) -> Any:
    feats = policy.extract_features(obs_t, policy.pi_features_extractor)
    return policy.action_net(policy.mlp_extractor.forward_actor(feats))


def _value(policy: Any, obs_t: Any) -> Any:
    feats = policy.extract_features(obs_t, policy.vf_features_extractor)
    return policy.value_net(policy.mlp_extractor.forward_critic(feats)).squeeze(-1)


def bc_error(model: Any, vn: Any, demos: Demos) -> float:
    """RMS difference of the policy's deterministic action (clipped) and the PID's."""
    import torch

    o, a = demos.flat()
    with torch.no_grad():
        m = _mean_action(model.policy, torch.as_tensor(_norm_obs(vn, o))).clamp(-1, 1)
    return float(np.sqrt(np.mean((m.numpy() - a) ** 2)))


def _fit(params: list, loss_fn: Callable, n: int, epochs: int, batch: int, lr: float, rng):
    import torch

    opt = torch.optim.Adam(params, lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(1, epochs * (-(-n // batch))))
    for _ in range(epochs):
        perm = torch.as_tensor(rng.permutation(n))
        for i in range(0, n, batch):
            loss = loss_fn(perm[i : i + batch])
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()


def clone(
    model: Any,
    vn: Any,
    demos: Demos,
    *,
    epochs: int = 20,
    batch_size: int = 512,
    lr: float = 1e-3,
    log_std: float = -3.0,
    gamma: float = 0.99,
    value: bool = True,
    seed: int = 0,
) -> None:
    """Regress ``model.policy``'s mean action on the PID actions (and its value on returns)."""
    import torch

    pol = model.policy
    o, a = demos.flat()
    obs_t = torch.as_tensor(_norm_obs(vn, o))
    act_t = torch.as_tensor(a)
    # the PID's torque commands are ~0.005 of full scale: weight the squared error by the
    # action variance so that the loss is O(1) (Adam's epsilon would otherwise matter)
    w = 1.0 / max(float(a.var()), 1e-12)
    rng = np.random.default_rng(seed)
    pol.set_training_mode(True)
    actor = [*pol.mlp_extractor.policy_net.parameters(), *pol.action_net.parameters()]

    def bc_loss(idx: Any) -> Any:
        return w * torch.mean((_mean_action(pol, obs_t[idx]) - act_t[idx]) ** 2)

    _fit(actor, bc_loss, len(o), epochs, batch_size, lr, rng)
    with torch.no_grad():
        pol.log_std.fill_(float(log_std))
    if value:
        r = demos.rew.astype(np.float64)
        if vn is not None and vn.norm_reward:
            r = vn.normalize_reward(r)
        ret = _discounted(r, demos.done, gamma).reshape(-1)
        ret_t = torch.as_tensor(ret, dtype=torch.float32)
        wv = 1.0 / max(float(ret.var()), 1e-12)
        critic = [*pol.mlp_extractor.value_net.parameters(), *pol.value_net.parameters()]

        def v_loss(idx: Any) -> Any:
            return wv * torch.mean((_value(pol, obs_t[idx]) - ret_t[idx]) ** 2)

        _fit(critic, v_loss, len(o), epochs, batch_size, lr, rng)
    pol.set_training_mode(False)


def _driver(model: Any, vn: Any) -> Callable[[NDArray[np.float32]], NDArray[np.float32]]:
    import torch

    def act(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        with torch.no_grad():
            m = _mean_action(model.policy, torch.as_tensor(_norm_obs(vn, obs)))
        return m.numpy().astype(np.float32)

    return act


def pretrain_from_pid(
    model: Any,
    vn: Any,
    env_kwargs: Mapping[str, Any] | None,
    *,
    steps: int,
    n_envs: int,
    seed: int = 0,
    epochs: int = 20,
    log_std: float = -3.0,
    dagger: int = 0,
    gamma: float = 0.99,
    lr: float = 1e-3,
    batch_size: int = 512,
    noise: float = 0.0,
    log: Callable[[str], None] | None = None,
) -> dict[str, float]:
    """Clone the PID into ``model`` (PPO); ``vn``: the training ``VecNormalize`` or None."""
    if not hasattr(model.policy, "action_net") or not hasattr(model.policy, "log_std"):
        raise ConfigError("guide: pid: behaviour cloning needs a PPO (Gaussian MLP) policy")
    demos = collect_pid(env_kwargs, n_envs, steps, seed, noise=noise)
    if vn is not None:
        fit_vecnormalize(vn, demos)
    kw = dict(epochs=epochs, batch_size=batch_size, lr=lr, log_std=log_std, gamma=gamma)
    stats = {"bc_samples": float(len(demos)), "bc_rmse_before": bc_error(model, vn, demos)}
    clone(model, vn, demos, seed=seed, **kw)
    stats["bc_rmse"] = bc_error(model, vn, demos)
    if log:
        log(f"guide: pid: {len(demos)} PID steps, action RMSE {stats['bc_rmse']:.4f}")
    for k in range(dagger):
        new = collect_pid(env_kwargs, n_envs, steps, seed + 7919 * (k + 1), _driver(model, vn))
        demos = Demos(*(np.concatenate([x, y], axis=1) for x, y in _aligned(demos, new)))
        clone(model, vn, demos, seed=seed + k + 1, **kw)
        stats[f"dagger{k + 1}_rmse"] = bc_error(model, vn, demos)
        if log:
            log(
                f"guide: pid: DAgger round {k + 1}: {len(demos)} steps, action RMSE "
                f"{stats[f'dagger{k + 1}_rmse']:.4f}"
            )
    return stats


def _aligned(a: Demos, b: Demos) -> list[tuple[NDArray, NDArray]]:
    t = min(a.obs.shape[0], b.obs.shape[0])
    return [
        (x[:t], y[:t]) for x, y in zip((a.obs, a.act, a.rew, a.done), (b.obs, b.act, b.rew, b.done))
    ]
