"""Stable-Baselines3 hyperparameters (rl-baselines3-zoo layout), read by agents.training."""
