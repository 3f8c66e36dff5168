algo: ppo
env_id: flexrocket/FlexRocket-v0
seed: 10000000
env_kwargs: &id001
  action_mode: torque
  dispersion: dispersed
hyperparams:
  policy: MlpPolicy
  frame_stack: 4
  action_stack: 3
  frame_padding: first
  frame_products: time_to_burnout_fraction
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs:
    net_arch: []
    activation_fn: tanh
  env_kwargs: *id001
  distillation:
    teacher: pid
    frame_stack: 4
    net_arch: []
    rounds: 1
    n_envs: 32
    epochs: 8
    batch_size: 1024
    learning_rate: 0.001
    seed: 10000000
    dispersion: dispersed
    beta: 0.0
    lr_decay: 1.0
    action_stack: 3
    teacher_config: agents/pretrained/flexrocket_v0_torque_standalone_teacher.yaml
    frame_padding: first
    frame_products: time_to_burnout_fraction
    fit: lstsq
    skip_start: 4
    ridge: 1.0e-12
    clip_obs: 1000.0
commands:
- python -m agents.distillation --out agents/pretrained/flexrocket_v0_torque_standalone
  --teacher pid --teacher-config agents/pretrained/flexrocket_v0_torque_standalone_teacher.yaml
  --frame-stack 4 --action-stack 3 --frame-padding first --frame-products time_to_burnout_fraction
  --net-arch --fit lstsq --skip-start 4 --clip-obs 1000 --rounds 1 --n-envs 32 --force
