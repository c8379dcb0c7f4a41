"""agents: the DSBP expert, RL baselines and the planner-vs-RL evaluation."""
