# flexrocket train's own settings (not rl-zoo3 keys, so not in ALGO.yml, which the zoo reads
# unchanged): `default:` updated by the block of the env id.  Keys: agents.training
# PIPELINE_KEYS; --config FILE and --hyperparams may set them too.
default:
  vec_env: native            # FlexRocketVectorEnv behind agents/vec_adapter.py (7-12x SubprocVecEnv)
  eval_freq: 50000           # env steps between evaluations (and one at the end of the run)
  n_eval_episodes: 10
  checkpoint_freq: 100000
  torch_threads: 1
  # reward_threshold: the env spec's (3300, "solved"); null: never stop early

flexrocket/FlexRocketResidual-v0:
  # the shipped recipe: the PID alone already scores near the threshold on this shaped task
  eval_freq: 100000
  n_eval_episodes: 20
  reward_threshold: null
