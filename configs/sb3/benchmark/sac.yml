# flexrocket benchmark: SAC (stable-baselines3, torch).  Cheap update settings for a fixed
# env-step budget: 64 native envs, one gradient step per vector step (64 env steps), a
# 64 x 64 network, a replay buffer as large as the budget.
default:
  policy: MlpPolicy
  n_envs: 64
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.995
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[64, 64])"
  reward_threshold: null
