"""SBX (``sbx-rl``, the JAX implementation of the SB3 algorithms) as a ``flexrocket train`` learner.

The pipeline key ``learner: sbx`` (:mod:`agents.training`) trains PPO with ``sbx.PPO`` instead
of ``stable_baselines3.PPO``: the same constructor keywords, the same VecEnvs, VecNormalize,
callbacks and evaluation, with the rollout forward pass and the minibatch updates compiled by
XLA (many small updates of a 64 x 64 MLP are 3-5x faster than torch's eager ones on one core).
SB3 and SBX differ in two places that change a recipe, both handled here:

- SBX's final actor layer is initialised like the hidden ones unless ``ortho_init=True``
  (SB3's default, which scales it by 0.01): :func:`sbx_policy_kwargs` sets ``ortho_init``
  to SB3's default, so a residual policy starts near the PID as with SB3;
- ``use_sde`` in SBX keeps one Gaussian noise draw per env over a rollout (no state
  dependence); the recipe's gSDE is therefore exploration of a different kind under SBX.

The update phase (``n_epochs`` x minibatches of ``_one_update``) runs as one jitted
``lax.scan`` instead of SBX's Python loop (:func:`_fused_train`: the same minibatches and
updates, a third of the CPU time at minibatch 512).

The finished model is converted into a plain SB3 (torch) PPO model with the same weights
(:func:`to_sb3_ppo`), so ``model.zip`` loads like every other model (safely, without pickle,
:mod:`agents.controllers.sb3`) and ``flexrocket evaluate`` flies it.  Checkpoints stay SBX
models (resume with the same learner).

``sbx`` and ``jax`` are optional (the ``sbx`` extra); importing this module needs them.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["SBX_ALGOS", "flax_activation", "sbx_policy_kwargs", "single_thread", "to_sb3_ppo"]

#: algorithms ``learner: sbx`` trains
SBX_ALGOS = ("ppo",)


def single_thread() -> None:
    """Ask XLA for one CPU thread (before jax is imported: the machine is shared)."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "intra_op_parallelism_threads" not in flags:
        os.environ["XLA_FLAGS"] = (
            flags + " --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
        ).strip()


def _sbx() -> Any:
    single_thread()
    try:
        import sbx
    except ImportError as e:
        raise ImportError(
            f"learner: sbx needs the sbx extra (pip install 'flexrocket[sbx]'): {e}"
        ) from None
    return sbx


@functools.cache
def _ppo_class() -> type:
    """``sbx.PPO`` whose learning rate keeps one dtype in the optimiser state.

    SBX writes the scheduled learning rate into optax's ``inject_hyperparams`` state as a
    Python float (a weakly typed scalar to JAX) before every update phase, and the first
    optimiser step turns it into a strongly typed float32 array: the jitted PPO update sees
    two argument signatures and XLA compiles it twice (5-6 s each on the loaded 2-core
    machine; ``JAX_LOG_COMPILES=1`` shows both).  Here the rate is written as float32 from
    the start, so the update compiles once.  Nothing else changes (same values).
    """
    import jax.numpy as jnp

    base = _sbx().PPO

    class PPO(base):  # type: ignore[misc, valid-type]
        __doc__ = base.__doc__

        def _update_learning_rate(self, optimizers: Any, learning_rate: float) -> None:
            self.logger.record("train/learning_rate", float(learning_rate))
            lr = jnp.asarray(learning_rate, dtype=jnp.float32)
            for opt in optimizers if isinstance(optimizers, list) else [optimizers]:
                opt.hyperparams["learning_rate"] = lr

        def train(self) -> None:
            """SBX's PPO update phase as one compiled call (:func:`_fused_train`)."""
            if not _fused_train(self):
                super().train()

    PPO.__module__ = __name__
    PPO.__qualname__ = "PPO"
    return PPO


#: the rollout-buffer arrays of one update phase, as SB3's ``RolloutBuffer.get`` flattens them
_BUFFER_ARRAYS = ("observations", "actions", "values", "log_probs", "advantages", "returns")


def _fused_train(model: Any) -> bool:
    """``sbx.PPO.train`` with its minibatch loop inside one jitted ``lax.scan``.

    SBX's update phase runs a Python loop over ``n_epochs`` x minibatches: each minibatch is
    cut from SB3's torch ``RolloutBuffer`` (``get``: torch indexing, ``.numpy()``), goes
    through the jitted ``PPO._one_update``, and two eager ``jnp`` reductions with ``.item()``
    (approximate KL, clip fraction) wait for it.  On one core that loop cost as much CPU as
    the updates themselves (recipe throughput/ppo.yml, minibatch 512: 400 ms per 8192-sample
    phase of 5 epochs, the jitted updates alone 190 ms).  Here the same updates run in one
    call: the minibatch indices are the same ``np.random.permutation`` draws per epoch as
    ``RolloutBuffer.get``'s (the same global numpy generator, in the same order), every
    minibatch goes through the same ``_one_update`` (inlined in a ``lax.scan``), and the
    logged means (KL, clip fraction) and last losses are those of SBX's loop.

    Returns False (the caller runs SBX's own loop) where the fused form does not apply: an
    adaptive learning rate (``target_kl``, which changes the rate between minibatches), a
    minibatch size that does not divide the rollout (SBX's truncated last minibatch),
    discrete actions or a CNN policy (shared features).
    """
    import jax.numpy as jnp
    from gymnasium import spaces
    from stable_baselines3.common.utils import explained_variance

    rb = model.rollout_buffer
    n = rb.buffer_size * rb.n_envs
    cnn = type(model.policy).__name__ == "CnnPolicy"
    if (
        model.target_kl is not None
        or n % model.batch_size
        or cnn
        or not isinstance(model.action_space, spaces.Box)
    ):
        return False
    model._update_learning_rate(
        [model.policy.actor_state.opt_state[1], model.policy.vf_state.opt_state[1]],
        learning_rate=model.lr_schedule(model._current_progress_remaining),
    )
    clip_range = float(model.clip_range_schedule(model._current_progress_remaining))
    # RolloutBuffer.get: flatten (step, env) -> env * n_steps + step once, then one
    # permutation of all samples per epoch
    if not rb.generator_ready:
        for name in _BUFFER_ARRAYS:
            rb.__dict__[name] = rb.swap_and_flatten(rb.__dict__[name])
        rb.generator_ready = True
    # SB3's buffer draws from numpy's global generator (seeded by set_random_seed)
    perms = np.stack([np.random.permutation(n) for _ in range(model.n_epochs)])  # noqa: NPY002
    f32 = np.float32
    (actor, vf), stats = _all_updates(
        model.policy.actor_state,
        model.policy.vf_state,
        jnp.asarray(rb.observations, dtype=f32),
        jnp.asarray(rb.actions.reshape(n, -1), dtype=f32),
        jnp.asarray(rb.advantages.reshape(n), dtype=f32),
        jnp.asarray(rb.returns.reshape(n), dtype=f32),
        jnp.asarray(rb.log_probs.reshape(n), dtype=f32),
        jnp.asarray(perms.reshape(-1, model.batch_size), dtype=jnp.int32),
        f32(clip_range),
        f32(model.ent_coef),
        f32(model.vf_coef),
        normalize_advantage=bool(model.normalize_advantage),
    )
    model.policy.actor_state, model.policy.vf_state = actor, vf
    kl, clip_fraction, pg_loss, policy_loss, entropy_loss, value_loss = (
        float(x) for x in np.asarray(stats)
    )
    model._n_updates += model.n_epochs
    log = model.logger.record
    log("train/entropy_loss", entropy_loss)
    log("train/policy_gradient_loss", policy_loss)
    log("train/value_loss", value_loss)
    log("train/approx_kl", kl)
    log("train/clip_fraction", clip_fraction)
    log("train/pg_loss", pg_loss)
    log("train/explained_variance", explained_variance(rb.values.flatten(), rb.returns.flatten()))
    log_std = model.policy.actor_state.params["params"].get("log_std")
    if log_std is not None:
        log("train/std", float(np.exp(np.asarray(log_std)).mean()))
    log("train/n_updates", model._n_updates, exclude="tensorboard")
    log("train/clip_range", clip_range)
    return True


@functools.cache
def _all_updates_fn() -> Any:
    import jax
    import jax.numpy as jnp

    one_update = _sbx().PPO._one_update  # the jitted update of one minibatch

    @functools.partial(jax.jit, static_argnames=("normalize_advantage",))
    def all_updates(
        actor: Any,
        vf: Any,
        obs: Any,
        act: Any,
        adv: Any,
        ret: Any,
        logp: Any,
        idx: Any,
        clip_range: Any,
        ent_coef: Any,
        vf_coef: Any,
        normalize_advantage: bool,
    ) -> Any:
        eps = 1e-7  # SBX's, against log(0)

        def step(states: Any, i: Any) -> Any:
            states, (pg, pl, el, vl, ratio) = one_update(
                *states,
                obs[i],
                act[i],
                adv[i],
                ret[i],
                logp[i],
                clip_range,
                ent_coef,
                vf_coef,
                normalize_advantage=normalize_advantage,
                share_features_extractor=False,
            )
            kl = jnp.mean((ratio - 1.0 + eps) - jnp.log(ratio + eps))
            cf = jnp.mean(jnp.abs(ratio - 1) > clip_range)
            return states, jnp.stack([kl, cf, pg, pl, el, vl])

        states, per_update = jax.lax.scan(step, (actor, vf), idx)
        # SBX logs the mean KL and clip fraction over the phase, the losses of the last update
        return states, jnp.concatenate([per_update[:, :2].mean(axis=0), per_update[-1, 2:]])

    return all_updates


def _all_updates(*args: Any, **kwargs: Any) -> Any:
    return _all_updates_fn()(*args, **kwargs)


def algo_class(algo: str) -> type:
    """The SBX class of ``algo`` (one of :data:`SBX_ALGOS`): for ``ppo`` ``sbx.PPO`` with
    the learning-rate dtype fixed (:func:`_ppo_class`)."""
    if algo not in SBX_ALGOS:
        raise ValueError(f"learner: sbx: implemented for {list(SBX_ALGOS)}, got algo {algo!r}")
    return {"ppo": _ppo_class}[algo]()


def flax_activation(torch_cls: Any) -> Any:
    """The ``flax.linen`` function of a ``torch.nn`` activation class (by name)."""
    import flax.linen as fnn

    name = getattr(torch_cls, "__name__", str(torch_cls)).lower()
    table = {"tanh": fnn.tanh, "relu": fnn.relu, "elu": fnn.elu, "gelu": fnn.gelu}
    table.update({"silu": fnn.silu, "sigmoid": fnn.sigmoid, "leakyrelu": fnn.leaky_relu})
    if name not in table:
        raise ValueError(f"policy_kwargs.activation_fn: {name} has no SBX form; allowed {table}")
    return table[name]


#: the SB3 ``ActorCriticPolicy`` keywords SBX's PPO policy takes
_SBX_POLICY_KEYS = ("net_arch", "activation_fn", "log_std_init", "ortho_init")


def sbx_policy_kwargs(policy_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """SB3 PPO ``policy_kwargs`` (torch activation classes) as SBX's: flax activation,
    ``ortho_init`` SB3's default (True) unless given; other keywords are an error."""
    pk = dict(policy_kwargs or {})
    bad = sorted(set(pk) - set(_SBX_POLICY_KEYS))
    if bad:
        raise ValueError(
            f"policy_kwargs.{bad[0]}: not taken by the SBX PPO policy; allowed {_SBX_POLICY_KEYS}"
        )
    if "activation_fn" in pk:
        pk["activation_fn"] = flax_activation(pk["activation_fn"])
    else:  # SB3's default activation is tanh, SBX's is tanh too: say it
        pk["activation_fn"] = flax_activation("tanh")
    pk.setdefault("ortho_init", True)
    return pk


def _dense(params: Mapping[str, Any], name: str) -> tuple[np.ndarray, np.ndarray]:
    d = params[name]
    return np.asarray(d["kernel"], dtype=np.float32), np.asarray(d["bias"], dtype=np.float32)


def to_sb3_ppo(model: Any, env: Any, ppo_kwargs: Mapping[str, Any] | None = None) -> Any:
    """A ``stable_baselines3.PPO`` with the weights of the SBX PPO ``model``.

    The SB3 model is built with the recipe's constructor keywords ``ppo_kwargs`` (torch form;
    ``policy_kwargs``: ``net_arch``, ``activation_fn``, ``log_std_init``) on ``env``, without
    gSDE (SBX's exploration noise is a plain diagonal Gaussian: its ``log_std`` has one entry
    per action, which SB3's gSDE noise matrix cannot hold; deterministic actions, the mean,
    are the same either way); flax ``Dense_i`` (kernel (in, out)) become
    ``mlp_extractor.policy_net`` / ``value_net`` Linear layers (weight (out, in)), the last one
    ``action_net`` / ``value_net``, and ``log_std`` is copied.  Raises if the layer counts or
    shapes disagree (a different architecture).
    """
    import torch
    from stable_baselines3 import PPO

    kw = {
        k: v for k, v in dict(ppo_kwargs or {}).items() if k not in ("use_sde", "sde_sample_freq")
    }
    kw["policy_kwargs"] = {
        k: v for k, v in dict(kw.get("policy_kwargs") or {}).items() if k != "ortho_init"
    }
    out = PPO("MlpPolicy", env, device="cpu", **kw)
    actor = model.policy.actor_state.params["params"]
    critic = model.policy.vf_state.params["params"]
    pol = out.policy
    pi = [m for m in pol.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    vf = [m for m in pol.mlp_extractor.value_net if isinstance(m, torch.nn.Linear)]
    a_names = sorted((k for k in actor if k.startswith("Dense_")), key=lambda k: int(k[6:]))
    c_names = sorted((k for k in critic if k.startswith("Dense_")), key=lambda k: int(k[6:]))
    if len(a_names) != len(pi) + 1 or len(c_names) != len(vf) + 1:
        raise ValueError(
            f"to_sb3_ppo: SBX actor/critic have {len(a_names)}/{len(c_names)} layers, the SB3 "
            f"policy {len(pi) + 1}/{len(vf) + 1} (net_arch differs)"
        )
    pairs = [(actor, n, m) for n, m in zip(a_names, [*pi, pol.action_net])]
    pairs += [(critic, n, m) for n, m in zip(c_names, [*vf, pol.value_net])]
    with torch.no_grad():
        for src, name, lin in pairs:
            w, b = _dense(src, name)
            if w.T.shape != tuple(lin.weight.shape):
                raise ValueError(f"to_sb3_ppo: {name}: shape {w.T.shape} != {lin.weight.shape}")
            lin.weight.copy_(torch.from_numpy(w.T.copy()))
            lin.bias.copy_(torch.from_numpy(b.copy()))
        pol.log_std.copy_(torch.from_numpy(np.asarray(actor["log_std"], dtype=np.float32)))
    out.num_timesteps = int(model.num_timesteps)
    return out
