# PPO hyperparameters for FlexRocket-v0 (rl-baselines3-zoo layout: a `default:` block, then
# blocks keyed by env id that update it).  Keys: the keywords of stable_baselines3.PPO plus the
# pipeline keys of agents.training.PIPELINE_KEYS.  `flexrocket train --algo ppo --help`.
# Optional PID guidance (agents/guidance.py, off unless set): `guide: pid` clones the PID
# autopilot into the policy and value before learning; `bc_steps` (PID demonstration env
# steps, default 200000), `bc_noise` (std of noise on the flown PID actions, DART-style;
# 0.02 worked best), `bc_epochs` (20), `bc_log_std` (-3), `bc_dagger` (DAgger rounds, 0).
# The cloned policy is saved as RUN/bc_model.zip (+ bc_model_vecnormalize.pkl).
default:
  policy: MlpPolicy
  n_timesteps: 1000000
  n_envs: 8
  vec_env: native
  normalize: {norm_obs: true, norm_reward: true}
  eval_freq: 50000
  n_eval_episodes: 10
  checkpoint_freq: 100000
  torch_threads: 1
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh}

flexrocket/FlexRocket-v0:
  # the recipe of agents/pretrained/flexrocket_v0_torque.zip (README "Training an RL
  # controller"); plain PPO reaches burnout on every eval episode after ~100k steps.  A
  # reward-shaping curriculum on tracking_scale_deg (10 -> 5 -> 3 -> 2 deg) was tried and
  # tracked worse on the task at equal steps: see the README.
  n_timesteps: 7500000
  env_kwargs: {action_mode: torque}
  gamma: 0.995
  gae_lambda: 0.95
  n_steps: 1024
  batch_size: 512
  learning_rate: lin_3.0e-4
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, log_std_init: -1.0}
