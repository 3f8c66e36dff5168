# flexrocket benchmark: recurrent PPO (sb3-contrib RecurrentPPO, torch; an LSTM of 32 units
# before a 64-unit MLP), memory instead of the PID's integrator and filters.  32 native envs
# x 128 steps (4096 samples per update), 2 epochs: the LSTM's backward pass through the
# sequences is the cost.
default:
  policy: MlpLstmPolicy
  n_envs: 32
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 128
  batch_size: 1024
  n_epochs: 2
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(activation_fn=nn.Tanh, net_arch=[64], lstm_hidden_size=32, log_std_init=-1.0)"
  reward_threshold: null
