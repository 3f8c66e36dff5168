# SAC hyperparameters in rl-baselines3-zoo's format (one complete block per env id; see
# ppo.yml): python -m rl_zoo3.train --algo sac --env flexrocket/FlexRocket-v0
# --gym-packages flexrocket_env -conf configs/sb3/sac.yml.  `flexrocket train --algo sac`
# reads the same block, its pipeline settings from configs/sb3/pipeline.yml.

flexrocket/FlexRocket-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    action_mode: torque
  learning_rate: 3.0e-4
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.995
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[256, 256])"
