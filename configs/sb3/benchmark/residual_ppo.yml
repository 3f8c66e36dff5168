# flexrocket benchmark: PPO as a residual on the PID (agents.controllers.residual; action 0 is
# the PID, +-1 is +-1 deg of nozzle command, low-passed at 1 Hz).  The PPO block of ppo.yml
# with the residual keys and the shipped recipe's small initial action noise (log_std -3.5),
# so the policy starts as the PID.  Planar tasks only (the PID residual is planar).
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
  policy_kwargs: "dict(activation_fn=nn.Tanh, net_arch=[64, 64], log_std_init=-3.5)"
  residual: pid
  residual_scale_deg: 1.0
  residual_filter_hz: 1.0
  reward_threshold: null
