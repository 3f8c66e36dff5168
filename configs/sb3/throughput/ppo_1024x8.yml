# A faster layout that learned worse (issue 17 item 3; README, training throughput: after
# 1 M steps 100 / 100 unseen dispersed episodes at 0.160 deg pitch RMS, the PID 0.138 deg):
# the shipped PID-residual PPO recipe of
# ppo.yml unchanged (env kwargs, reward shaping, network, gSDE, gamma, GAE, learning rate,
# minibatch 512, 5 epochs: the same 8192 samples and 80 minibatch updates per rollout) on
# 1024 native envs x 8 steps, so the rollout's per-step Python cost (policy call, residual
# PID, VecNormalize, SB3 buffer) is shared by 4 x the rockets; 1 M env steps; one
# evaluation, at the end (eval_freq past n_timesteps: 20 episodes flown side by side).
# learner: sbx runs the update phase as one compiled call (agents.sbx_learner).
#   flexrocket train --algo ppo --env flexrocket/FlexRocketResidual-v0 \
#       --config configs/sb3/throughput/ppo_1024x8.yml --out runs/fast_1024x8
# A --config file of flexrocket train (zoo layout plus the pipeline keys learner, eval_freq,
# n_eval_episodes, checkpoint_freq, which python -m rl_zoo3.train does not take).
flexrocket/FlexRocketResidual-v0:
  n_timesteps: 1000000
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
  n_steps: 8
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
  eval_freq: 2000000
  n_eval_episodes: 20
  checkpoint_freq: 2000000
