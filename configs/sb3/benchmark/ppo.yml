# flexrocket benchmark (docs/benchmark.md): plain PPO, the nozzle command from the observation
# (no PID).  A --config file of flexrocket train (zoo layout; `default:` serves every task);
# the benchmark sets n_timesteps (--budget), the env kwargs of the task, eval_freq,
# n_eval_episodes and checkpoint_freq itself.  Cheap settings: 64 native envs x 64 steps
# (4096 samples per update), SBX (JAX) learner, measured fastest for PPO on this machine.
default:
  policy: MlpPolicy
  learner: sbx
  n_envs: 64
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(activation_fn=nn.Tanh, net_arch=[64, 64], log_std_init=-1.0)"
  reward_threshold: null
