algo: ppo
env_id: flexrocket/FlexRocket-v1
seed: 3000000
env_kwargs:
  action_mode: torque
  dispersion: severe
  w_load: 3.0
  w_bending: 3.0
hyperparams:
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs:
    net_arch: []
  env_kwargs:
    action_mode: torque
    dispersion: severe
    w_load: 3.0
    w_bending: 3.0
  residual: pid_lr
  residual_scale_deg: 1.0
  residual_filter_hz: 1.0
  search:
    method: ars
    base: pid_lr
    iterations: 8
    n_delta: 8
    n_top: 4
    n_seeds: 16
    delta_std: 0.05
    learning_rate: 0.03
    seed: 3000000
    residual_scale_deg: 1.0
    residual_filter_hz: 1.0
    w_load: 3.0
    w_bending: 3.0
    pitch_free_deg: 0.68
    w_pitch: 0.5
    w_fail: 5.0
    q_weight: 1.0
    load_weight: 3.0
    init: /tmp/s26p/ars2/lr.zip
commands:
- python -m agents.load_relief --out /tmp/s26p/ars3/lr --init /tmp/s26p/ars2/lr.zip
  --seed 3000000 --iterations 8 --n-delta 8 --n-top 4 --n-seeds 16 --delta-std 0.05
  --learning-rate 0.03 --pitch-free-deg 0.68 --w-pitch 0.5 --load-weight 3
