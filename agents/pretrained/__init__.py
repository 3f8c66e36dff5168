"""Shipped trained policies (Stable-Baselines3 zips with their VecNormalize statistics)."""
