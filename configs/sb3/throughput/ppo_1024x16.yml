# The highest-rate layout measured (issue 17 item 3): the shipped PID-residual PPO recipe (ppo.yml's
# flexrocket/FlexRocketResidual-v0 block: the same env kwargs, reward shaping, network, gSDE,
# gamma, GAE) laid out for the learner loop's cost: 1024 native envs x 16 steps per rollout
# (16,384 samples), 4 minibatches of 4096, 3 epochs (12 gradient steps per rollout instead of
# 80 per 8192 samples), learning rate 2e-4 for the larger batches; evaluations every 1 M steps
# on 64 episodes flown side by side (one native vector env batch: the cost of one episode).
# The learner is a pipeline key: learner=sbx (JAX, the sbx extra) or learner=sb3 (torch).
#   nice -n 5 flexrocket train --algo ppo --env flexrocket/FlexRocketResidual-v0 \
#       --config configs/sb3/throughput/ppo_1024x16.yml --out runs/fast_1024
# A --config file of flexrocket train (zoo layout plus the pipeline keys learner, eval_freq,
# n_eval_episodes, checkpoint_freq, which python -m rl_zoo3.train does not take).
flexrocket/FlexRocketResidual-v0:
  n_timesteps: 3000000
  policy: MlpPolicy
  n_envs: 1024
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
    action_mode: torque
    dispersion: dispersed
    tracking_scale_deg: 0.5
    w_bending: 5.0
    residual_scale_deg: 1.0
    residual_filter_hz: 1.0
  n_steps: 16
  batch_size: 4096
  n_epochs: 3
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 2.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  policy_kwargs: "dict(activation_fn=nn.Tanh, net_arch=[64, 64], log_std_init=-3.5)"
  learner: sbx
  eval_freq: 1000000
  n_eval_episodes: 64
  checkpoint_freq: 1000000
