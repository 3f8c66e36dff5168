"""Glue for RL libraries that need more than the Gymnasium id (:mod:`.rllib`).

torchrl, skrl and Stable-Baselines3 take the registered ids as they are (README "Using other
RL libraries"); the modules here import their library only when called.
"""
