"""Learned baselines (PPO) driven through slung_env's Controller interface."""
