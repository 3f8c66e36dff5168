# TD3 hyperparameters for FlexRocket-v0 (rl-baselines3-zoo layout: a `default:` block, then
# blocks keyed by env id that update it).  Keys: the keywords of stable_baselines3.TD3 plus the
# pipeline keys of agents.training.PIPELINE_KEYS.
default:
  policy: MlpPolicy
  n_timesteps: 1000000
  n_envs: 4
  vec_env: native
  normalize: {norm_obs: true, norm_reward: false}
  eval_freq: 50000
  n_eval_episodes: 10
  checkpoint_freq: 100000
  torch_threads: 1
  learning_rate: 1.0e-3
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: {net_arch: [400, 300]}

flexrocket/FlexRocket-v0:
  env_kwargs: {action_mode: torque}
  gamma: 0.995
