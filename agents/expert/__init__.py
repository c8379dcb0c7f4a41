"""The DSBP expert: plan with DSBP, track the timed trajectories in the env, replan."""

from agents.expert.config import ExpertConfig
from agents.expert.expert import DSBPExpert

__all__ = ["DSBPExpert", "ExpertConfig"]
