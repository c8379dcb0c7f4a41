"""``make_policy(spec)``: build a policy from a short string (the evaluation's ``--policy``).

======================= ================================================================
spec                    policy
======================= ================================================================
``random``              ``RandomPolicy`` (uniform actions)
``naive``               ``NaivePolicy`` (straight to the goal at nominal speed)
``dsbp``                ``agents.expert.DSBPExpert`` (the DSBP planner as an expert)
``ppo`` / ``ppo=PATH``  ``SB3Policy`` of a PPO zip (default: the shipped ``ppo_2car``)
``sac`` / ``sac=PATH``  ``SB3Policy`` of a SAC zip (default: the shipped ``sac_2car``)
``bc`` / ``bc=PATH``    ``SB3Policy`` of a behaviour-cloned zip (default: ``bc_dagger_2car``)
``sb3=PATH``            ``SB3Policy``, algorithm read from the config JSON beside the zip
``mappo`` / ``ippo``    ``NumpyActorPolicy`` of a BenchMARL actor exported to ``.npz``
(``=PATH``)             (default: seed 1 of each headline config,
                        ``mappo_4car_obs_critic_s1.npz`` / ``ippo_4car_s1.npz``)
======================= ================================================================

Without torch or stable-baselines3 (the base install), the SB3 specs drive the exported actor
``NAME.npz`` beside ``NAME.zip`` (``NumpyActorPolicy``, same deterministic actions); a
``PATH`` ending in ``.npz`` always does.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from agents.expert import DSBPExpert
from agents.policies.naive_policy import NaivePolicy
from agents.policies.numpy_policy import NumpyActorPolicy
from agents.policies.protocol import Policy
from agents.policies.random_policy import RandomPolicy
from agents.policies.sb3_policy import MissingModelError, SB3Policy

POLICY_NAMES: tuple[str, ...] = (
    "random",
    "naive",
    "dsbp",
    "ppo",
    "sac",
    "bc",
    "sb3",
    "mappo",
    "ippo",
)
MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
SHIPPED_MODELS: dict[str, str] = {
    "ppo": "ppo_2car.zip",
    "sac": "sac_2car.zip",
    "bc": "bc_dagger_2car.zip",
}
# BenchMARL actors exported to .npz (``dsbp marl train --export``)
# (2x10^7 samples; seed 1 of each headline config, fixed by rule, not picked by evaluation;
# MAPPO's is the observation critic, since the state-only critic collapses)
MARL_MODELS: dict[str, str] = {
    "mappo": "mappo_4car_obs_critic_s1.npz",
    "ippo": "ippo_4car_s1.npz",
}
_ALGO_OF: dict[str, str | None] = {
    "ppo": "PPO",
    "sac": "SAC",
    "bc": None,
    "sb3": None,
    "mappo": "MAPPO",
    "ippo": "IPPO",
}


def make_policy(spec: str, seed: int | None = None) -> Policy:
    """The policy named by ``spec`` (table above); ``seed`` seeds the random policy.

    An unknown name raises a ValueError listing the valid ones; a missing model file raises
    ``MissingModelError`` (a FileNotFoundError and a ValueError).
    """
    if not isinstance(spec, str):
        raise TypeError(f"policy spec must be a str such as 'ppo=models/ppo.zip', got {spec!r}")
    kind, sep, arg = spec.strip().partition("=")
    kind = kind.strip().lower()
    if kind not in POLICY_NAMES:
        raise ValueError(
            f"unknown policy {kind!r} (spec {spec!r}); valid: {', '.join(POLICY_NAMES)} "
            "(SB3 models as 'ppo=PATH', 'sac=PATH', 'bc=PATH' or 'sb3=PATH')"
        )
    if kind in ("random", "naive", "dsbp") and sep:
        raise ValueError(f"policy {kind!r} takes no argument, got {spec!r}")
    if kind == "random":
        return RandomPolicy(seed)
    if kind == "naive":
        return NaivePolicy()
    if kind == "dsbp":
        return DSBPExpert()
    if sep and not arg.strip():
        raise ValueError(f"policy spec {spec!r} has an empty path after '='")
    if not sep and kind == "sb3":
        raise ValueError("policy 'sb3' needs a path: 'sb3=models/NAME.zip'")
    path = Path(arg.strip()) if sep else MODELS_DIR / {**SHIPPED_MODELS, **MARL_MODELS}[kind]
    label = kind if not sep else f"{kind}:{path.stem}"
    return model_policy(path, _ALGO_OF[kind], label)


def model_policy(path: Path, algo: str | None, label: str) -> Policy:
    """``SB3Policy`` of ``path``, or ``NumpyActorPolicy`` of its ``.npz`` when ``path`` ends
    in ``.npz`` or torch / stable-baselines3 are not installed."""

    if path.suffix == ".npz" or algo in ("MAPPO", "IPPO"):  # BenchMARL: exported actors only
        return NumpyActorPolicy(path, algo=algo, name=label)
    if rl_available():
        return SB3Policy(path, algo=algo, name=label)
    npz = path.with_suffix(".npz")
    if not npz.is_file():
        raise MissingModelError(
            f"{path} needs torch and stable-baselines3 (pip install 'dsbp[rl]'), and its "
            f"exported actor {npz} does not exist (write it with `dsbp export-npz {path}` "
            "where the rl extra is installed)"
        )
    return NumpyActorPolicy(npz, algo=algo, name=label)


def rl_available() -> bool:
    """Whether torch and stable-baselines3 can be imported (the rl extra)."""
    try:
        return all(importlib.util.find_spec(m) is not None for m in ("torch", "stable_baselines3"))
    except (ImportError, ValueError):  # a blocked or half-imported module
        return False
