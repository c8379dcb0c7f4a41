"""The planner-vs-RL evaluation: per-episode metrics, a multi-process runner, reports, figures.

``evaluate(scenarios, policies, out_dir, episodes=..., seed=..., workers=...)`` runs it all
(the ``dsbp evaluate`` command); the pieces are ``metrics`` (``EpisodeMetrics``), ``episode``
(``run_episode``), ``runner`` (``run_evaluation``, ``load_episodes``), ``report``
(``summarize``, ``write_report``) and ``figures`` (``write_figures``); ``ray_backend``
(``RayBackend``, extra ``ray``) runs the episodes as Ray tasks on a cluster.
"""

from agents.evaluation.episode import run_episode, run_episode_video
from agents.evaluation.evaluate import EvaluationReport, evaluate
from agents.evaluation.fingerprint import ResumeMismatch
from agents.evaluation.metrics import COLLISION_KINDS, OUTCOMES, EpisodeMetrics
from agents.evaluation.report import markdown_table, summarize, write_report
from agents.evaluation.runner import (
    EvaluationConfig,
    EvaluationError,
    PolicyEntry,
    episode_seed,
    load_episodes,
    run_evaluation,
)
from agents.evaluation.scenarios import ScenarioGroup, resolve_scenario

__all__ = [
    "COLLISION_KINDS",
    "OUTCOMES",
    "EpisodeMetrics",
    "EvaluationConfig",
    "EvaluationError",
    "EvaluationReport",
    "PolicyEntry",
    "ResumeMismatch",
    "ScenarioGroup",
    "episode_seed",
    "evaluate",
    "load_episodes",
    "markdown_table",
    "resolve_scenario",
    "run_episode",
    "run_episode_video",
    "run_evaluation",
    "summarize",
    "write_report",
]
