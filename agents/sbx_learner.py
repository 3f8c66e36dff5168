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

    PPO.__module__ = __name__
    PPO.__qualname__ = "PPO"
    return PPO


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
