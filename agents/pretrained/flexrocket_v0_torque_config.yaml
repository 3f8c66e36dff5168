algo: ppo
env_id: flexrocket/FlexRocket-v0
seed: 0
env_kwargs:
  action_mode: torque
hyperparams:
  policy: MlpPolicy
  n_timesteps: 10000000
  n_envs: 8
  vec_env: native
  normalize:
    norm_obs: true
    norm_reward: true
  eval_freq: 50000
  n_eval_episodes: 10
  checkpoint_freq: 100000
  torch_threads: 1
  n_steps: 1024
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    activation_fn: tanh
    log_std_init: -1.0
  env_kwargs:
    action_mode: torque
  max_grad_norm: 0.5
commands:
- flexrocket train --algo ppo --seed 0 --timesteps 5000000 --out runs/ppo_torque_s0
  --no-progress-bar
- flexrocket train --resume runs/ppo_torque_s0 --timesteps 7500000 --no-progress-bar
- flexrocket train --resume runs/ppo_torque_s0 --timesteps 10000000 --no-progress-bar
versions:
  python: 3.11.7
  numpy: 2.4.6
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  stable_baselines3: 2.9.2
  flexrocket: 0.1.0
  numba: 0.68.1
shipped:
  source: runs/ppo_torque_s0/best_model.zip (best eval mean return, 10 seeded eval
    episodes)
  num_timesteps: 7550000
  eval_mean_return: 2043.2
  note: trained 0-2.6M (killed by SIGTERM, resumed from the 2.6M checkpoint), to 7.5M,
    then resumed to 10M; the best eval came at 7.55M
