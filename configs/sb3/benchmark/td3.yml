# flexrocket benchmark: TD3 (stable-baselines3, torch), the update settings of sac.yml and
# Gaussian action noise of 0.1.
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
  policy_delay: 2
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[64, 64])"
  reward_threshold: null
