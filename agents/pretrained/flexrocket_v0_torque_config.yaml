algo: ppo
env_id: flexrocket/FlexRocket-v0
seed: 0
env_kwargs:
  action_mode: torque
  dispersion: dispersed
  tracking_scale_deg: 0.5
  w_bending: 5.0
hyperparams:
  policy: MlpPolicy
  n_timesteps: 5000000
  n_envs: 8
  vec_env: native
  normalize:
    norm_obs: true
    norm_reward: true
  eval_freq: 100000
  n_eval_episodes: 20
  checkpoint_freq: 100000
  torch_threads: 1
  n_steps: 1024
  batch_size: 512
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 5.0e-05
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    activation_fn: tanh
    log_std_init: -3.5
  env_kwargs:
    action_mode: torque
    dispersion: dispersed
    tracking_scale_deg: 0.5
    w_bending: 5.0
  residual: pid
  residual_scale_deg: 1.0
  residual_filter_hz: 1.0
  reward_threshold: null
  max_grad_norm: 0.5
  use_sde: true
commands:
- flexrocket train --algo ppo --seed 0 --out /work/runs_helper/runs/final --no-progress-bar
versions:
  python: 3.11.7
  numpy: 2.4.6
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  flexrocket: 0.1.0
  numba: 0.68.1
