"""RL baselines on stable-baselines3 (extra ``rl``): the multi-car VecEnv, PPO/SAC training and
behaviour cloning."""
