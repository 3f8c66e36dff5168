# PPO hyperparameters in rl-baselines3-zoo's format: one complete block per env id, read by
# the zoo unchanged:
#   python -m rl_zoo3.train --algo ppo --env flexrocket/FlexRocketResidual-v0 \
#       --gym-packages flexrocket_env -conf configs/sb3/ppo.yml
# Keys: the zoo's (n_timesteps, policy, n_envs, normalize, env_kwargs, policy_kwargs as the
# zoo's "dict(...)" string, env_wrapper, vec_env_wrapper, ...) and the keywords of
# stable_baselines3.PPO.  `flexrocket train --algo ppo --env ENV` reads the same block
# (policy_kwargs parsed without eval) and its pipeline settings (native vector env, eval and
# checkpoint periods, reward threshold) from configs/sb3/pipeline.yml.

flexrocket/FlexRocketResidual-v0:
  # The recipe of agents/pretrained/flexrocket_v0_torque.zip (README "Training an RL
  # controller"): a residual policy on top of the PID autopilot, which runs inside this env
  # (agents/controllers/residual_env.py).  The policy's output, low-passed at 1 Hz and scaled
  # to +-1 deg, is added to the PID's nozzle command, so a zero output is the PID.  gSDE
  # exploration (state-dependent, fixed over a rollout) learned about twice as fast as white
  # Gaussian noise, which the vehicle filters out of a 50 Hz command; the 1 Hz filter stops
  # the policy dithering the nozzle and exciting bending mode 1.  The training reward is
  # shaped (dispersed episodes, a 0.5 deg tracking scale, w_bending 5).
  n_timesteps: 5000000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
    action_mode: torque
    dispersion: dispersed
    tracking_scale_deg: 0.5
    w_bending: 5.0
    residual_scale_deg: 1.0
    residual_filter_hz: 1.0
  n_steps: 1024
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 5.0e-5
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  policy_kwargs: "dict(activation_fn=nn.Tanh, net_arch=[64, 64], log_std_init=-3.5)"

flexrocket/FlexRocket-v0:
  # Plain PPO on the nozzle torque (no PID; the earlier shipped policy, 36/40 dispersed
  # burnouts with 4.7 deg pitch RMS after 10 M steps).
  n_timesteps: 7500000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
    action_mode: torque
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(activation_fn=nn.Tanh, net_arch=[64, 64], log_std_init=-1.0)"

flexrocket/FlexRocket3D-v0:
  # Both gimbal axes (2 torques); untuned: the PPO block of FlexRocket-v0 on the 3-D vehicle.
  n_timesteps: 7500000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
    action_mode: torque
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(activation_fn=nn.Tanh, net_arch=[64, 64], log_std_init=-1.0)"
