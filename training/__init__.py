"""Training and evaluation commands of wheelleg (PPO, Stable-Baselines3)."""
