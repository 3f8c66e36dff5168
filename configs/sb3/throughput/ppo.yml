# The 3-minute recipe (issue 17 item 3): the shipped PID-residual PPO recipe (ppo.yml's
# flexrocket/FlexRocketResidual-v0 block: the same env kwargs, reward shaping, network, gSDE,
# gamma, GAE, learning rate, minibatch and epochs) on 256 native envs x 32 steps per rollout
# (the same 8192 samples per update as 8 x 1024), 1 M env steps, one evaluation (at the end,
# 20 episodes flown side by side).  ppo_1024x16.yml and ppo_1024x8.yml are layouts with higher
# rates, which learned worse (README, training throughput).
# The learner is a pipeline key: learner=sbx (JAX, the sbx extra) or learner=sb3 (torch).
#   nice -n 5 flexrocket train --algo ppo --env flexrocket/FlexRocketResidual-v0 \
#       --config configs/sb3/throughput/ppo.yml --out runs/fast_sbx
# A --config file of flexrocket train (zoo layout plus the pipeline keys learner, eval_freq,
# n_eval_episodes, checkpoint_freq, which python -m rl_zoo3.train does not take).
flexrocket/FlexRocketResidual-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 256
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
    action_mode: torque
    dispersion: dispersed
    tracking_scale_deg: 0.5
    w_bending: 5.0
    residual_scale_deg: 1.0
    residual_filter_hz: 1.0
  n_steps: 32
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
  learner: sbx
  # past n_timesteps: the one evaluation is the final one (1,000,000 evaluated twice, at
  # 1,000,448 steps and at the end of the last rollout, 1,007,616)
  eval_freq: 2000000
  n_eval_episodes: 20
  checkpoint_freq: 2000000
