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
======================= ================================================================
"""

from __future__ import annotations

from pathlib import Path

from agents.policies.protocol import Policy

POLICY_NAMES: tuple[str, ...] = ("random", "naive", "dsbp", "ppo", "sac", "bc", "sb3")
MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
SHIPPED_MODELS: dict[str, str] = {"ppo": "ppo_2car.zip", "sac": "sac_2car.zip",
                                  "bc": "bc_dagger_2car.zip"}
_ALGO_OF: dict[str, str | None] = {"ppo": "PPO", "sac": "SAC", "bc": None, "sb3": None}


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
        from agents.policies.random_policy import RandomPolicy

        return RandomPolicy(seed)
    if kind == "naive":
        from agents.policies.naive_policy import NaivePolicy

        return NaivePolicy()
    if kind == "dsbp":
        from agents.expert import DSBPExpert

        return DSBPExpert()
    from agents.policies.sb3_policy import SB3Policy

    if sep and not arg.strip():
        raise ValueError(f"policy spec {spec!r} has an empty path after '='")
    if not sep and kind == "sb3":
        raise ValueError("policy 'sb3' needs a path: 'sb3=models/NAME.zip'")
    path = Path(arg.strip()) if sep else MODELS_DIR / SHIPPED_MODELS[kind]
    label = kind if not sep else f"{kind}:{path.stem}"
    return SB3Policy(path, algo=_ALGO_OF[kind], name=label)
