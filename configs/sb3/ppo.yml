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
  # controller"): a residual policy on top of the PID autopilot (agents/controllers/residual.py).  The
  # policy's output, low-passed at 1 Hz and scaled to +-1 deg, is added to the PID's nozzle
  # command, so a zero output is the PID.  gSDE exploration (state-dependent, fixed over a
  # rollout) learned about twice as fast as white Gaussian noise, which the vehicle filters
  # out of a 50 Hz command; the 1 Hz filter stops the policy dithering the nozzle and exciting
  # bending mode 1.  The training reward is shaped (dispersed
  # episodes, a 0.5 deg tracking scale, w_bending 5); evaluation flies the same shaped task on
  # 20 seeded episodes.  Plain PPO (no residual; the earlier shipped policy) needs
  # `--hyperparams residual=null` and the former block: log_std_init -1, gamma 0.995,
  # lin_3e-4, 7.5 M steps, env_kwargs {action_mode: torque}.
  n_timesteps: 5000000
  env_kwargs: {action_mode: torque, dispersion: dispersed, tracking_scale_deg: 0.5, w_bending: 5.0}
  residual: pid
  residual_scale_deg: 1.0
  residual_filter_hz: 1.0
  reward_threshold: null
  eval_freq: 100000
  n_eval_episodes: 20
  gamma: 0.99
  gae_lambda: 0.95
  n_steps: 1024
  batch_size: 512
  n_epochs: 5
  learning_rate: 5.0e-5
  max_grad_norm: 0.5
  use_sde: true
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, log_std_init: -3.5}
