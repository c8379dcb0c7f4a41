"""``dsbp demo``: the main job on the built-in default scenario ``narrow_passage``.

1. Plan every car with DSBP (the plan the DSBP expert makes at the start of the first
   evaluation episode) and write the paper's four-panel figure.
2. Drive the expert (``DSBPExpert``) in the env beside the shipped RL baselines (PPO, SAC and
   behaviour cloning: SB3 models with the rl extra, else their exported ``.npz`` actors in
   NumPy, same actions; MAPPO and IPPO: their exported ``.npz`` actors) and the naive and
   random baselines for a few seeded episodes; write the
   metrics table (Markdown, CSV, JSON), the bar charts, an MP4 of the first episode of every
   policy and ``grid.mp4``: those first episodes (same scenario and seed) side by side, each
   tile labelled with the policy and its outcome.
3. Print a summary.

Everything goes to ``OUT/demo/``. If the expert is not installed, the plan comes from
``DSBPPlanner`` directly and only the baselines are driven (the summary says so).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from agents.evaluation.evaluate import evaluate
from agents.evaluation.report import markdown_table
from agents.evaluation.runner import episode_seed
from agents.evaluation.video_grid import write_video_grid
from agents.policies.registry import (
    MARL_MODELS,
    MODELS_DIR,
    SHIPPED_MODELS,
    make_policy,
    rl_available,
)
from dsbp_env.envs.parallel import parallel_env
from dsbp_env.scenarios.io import load_scenario
from planners.dsbp import DSBPPlanner
from planners.figures.four_panel import write_four_panel
from planners.result import Budget
from planners.separation import min_separation

SCENARIO = "narrow_passage"
BASELINES: tuple[str, ...] = ("naive", "random")
# SB3 PPO trained on the vector env with 2x10^7 samples (agents/rl/configs/ppo_4car_vec.json),
# the best RL baseline of the evaluation on heldout4
VECTOR_PPO = "ppo_4car_vec"


def _expert_available() -> bool:
    try:
        import agents.expert  # noqa: F401
    except ImportError:
        return False
    return True


def shipped_rl_policies() -> tuple[str, ...]:
    """The policy specs of the shipped RL baselines that can be driven: ``ppo``, ``sac``,
    ``bc`` (their zip with the rl extra (torch, stable-baselines3), their exported ``.npz``
    without it), the best SB3 PPO of the evaluation (``VECTOR_PPO``, same rule), then
    ``mappo`` and ``ippo`` (their ``.npz``, with or without torch)."""

    suffix = ".zip" if rl_available() else ".npz"
    sb3 = tuple(
        kind
        for kind, name in SHIPPED_MODELS.items()
        if (MODELS_DIR / name).with_suffix(suffix).is_file()
    )
    vector = MODELS_DIR / f"{VECTOR_PPO}{suffix}"
    best = (f"ppo={vector}",) if vector.is_file() else ()
    marl = tuple(kind for kind, name in MARL_MODELS.items() if (MODELS_DIR / name).is_file())
    return sb3 + best + marl


def policy_label(spec: str) -> str:
    """The evaluation's label of a policy spec: ``ppo`` or ``ppo:NAME`` for ``ppo=.../NAME``."""
    kind, sep, arg = spec.partition("=")
    return f"{kind}:{Path(arg).stem}" if sep else kind


def rl_backend() -> str:
    """How the shipped RL models run: ``"SB3 (torch)"`` or ``"NumPy (.npz)"``."""

    return "SB3 (torch)" if rl_available() else "NumPy (.npz)"


def write_grid(report: Any, folder: Path) -> Path:
    """``folder/grid.mp4``: the first episode of every policy, tiled and labelled."""

    first = {m.policy: m for m in report.result.episodes if m.episode == 0}
    tiles = [
        (f"{label}{_outcome(first.get(label))}", path)
        for (_group, label), path in report.result.videos.items()
    ]  # in policy order
    return write_video_grid(tiles, folder / "grid.mp4", columns=3 if len(tiles) > 4 else 2)


def _outcome(m: Any) -> str:
    """`` - success`` or `` - fail: <what the cars that failed hit>`` of an episode."""
    if m is None:
        return ""
    if m.success:
        return " - success"
    return " - fail: " + ", ".join(sorted({o for o in m.outcomes if o != "goal"}))


def plan_first_episode(scenario: str, seed: int) -> tuple[Any, Any, str]:
    """(scenario, DSBPResult, source) of the plan the expert makes at the start of an episode.

    ``seed`` is the episode seed (the expert re-seeds from it, so this is the plan the
    evaluation's episode drives). Without the expert,
    ``DSBPPlanner.for_scenario(sc, seed=seed)`` plans.
    """

    if _expert_available():
        env = parallel_env(scenario)
        try:
            env.reset(seed=seed)
            expert = make_policy("dsbp")
            expert.reset(env, seed=seed)
            outcome = getattr(expert, "outcome", None)
            if outcome is not None:
                return outcome.request.scenario, outcome.result, "DSBP expert"
        finally:
            env.close()

    sc = load_scenario(scenario)
    result = DSBPPlanner.for_scenario(sc, seed=seed).solve(sc, Budget(max_seconds=5.0))
    return sc, result, "DSBPPlanner"


def run_demo(
    out: str | os.PathLike[str] = "results",
    *,
    seed: int = 0,
    episodes: int = 5,
    workers: int = 1,
    progress: bool = True,
) -> int:
    """Run the demo into ``out/demo``; returns the exit code (0)."""

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"the demo's episodes must be an int >= 1, got {episodes!r}")
    folder = Path(out) / "demo"
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    expert = _expert_available()
    # 1. the plan of the first episode (the same seed as the evaluation's episode 0)
    scenario, result, source = plan_first_episode(SCENARIO, episode_seed(seed, SCENARIO, 0, 0))
    figure = write_four_panel(scenario, result, folder / f"four_panel_{SCENARIO}.png")
    # 2. the expert and the baselines in the env
    rl = shipped_rl_policies()
    policies = (("dsbp",) if expert else ()) + rl + BASELINES
    report = _evaluate(folder, policies, episodes, seed, workers, progress)
    grid = write_grid(report, folder)
    # 3. summary
    _print_plan(scenario, result, source)
    _print_notes(expert, rl)
    print()
    print(markdown_table(report.rows), end="")
    print()
    print(f"four-panel figure: {figure}")
    print(f"video grid (first episode of every policy, same seed): {grid}")
    for (_group, label), path in report.result.videos.items():
        print(f"video ({label}): {path}")
    print(
        f"metrics table: {report.files['markdown']} (also {report.files['csv'].name}, "
        f"{report.files['json'].name}, episodes.jsonl)"
    )
    print(f"demo finished in {time.perf_counter() - t0:.1f} s")
    return 0


def _evaluate(
    folder: Path,
    policies: tuple[str, ...],
    episodes: int,
    seed: int,
    workers: int,
    progress: bool,
) -> Any:
    """``evaluate`` of every policy on the demo scenario, with videos."""
    return evaluate(
        [SCENARIO],
        list(policies),
        folder,
        episodes=episodes,
        seed=seed,
        workers=workers,
        video=True,
        progress=progress,
        command=f"dsbp evaluate --scenario {SCENARIO} "
        + " ".join(f"--policy {p}" for p in policies)
        + f" --episodes {episodes} --seed {seed} --video --out {folder}",
    )


def _print_plan(scenario: Any, result: Any, source: str) -> None:
    trajs = [tr for tr in result.trajectories if tr is not None]
    sep = min_separation(trajs) if len(trajs) >= 2 else float("inf")
    print(f"demo: {SCENARIO}, {scenario.n_vehicles} cars")
    print(
        f"plan ({source}): {result.status.value} in {result.seconds:.2f} s; maneuver times "
        + ", ".join(f"{tr.t_end:.1f} s" for tr in trajs)
        + (f"; planned min separation {sep:.2f} m" if sep != float("inf") else "")
    )


def _print_notes(expert: bool, rl: tuple[str, ...]) -> None:
    if not expert:
        print("note: agents.expert is not available, so only the baselines were driven")
    if rl:
        sb3 = [policy_label(k) for k in rl if k.partition("=")[0] in SHIPPED_MODELS]
        marl = [k for k in rl if k in MARL_MODELS]
        print(
            f"RL baselines ({', '.join(policy_label(k) for k in rl)}): the shipped models; "
            + (f"{', '.join(sb3)} run by {rl_backend()}" if sb3 else "")
            + ("; " if sb3 and marl else "")
            + (f"{', '.join(marl)} (BenchMARL) by NumPy (.npz)" if marl else "")
        )
    else:
        print(
            "note: no shipped RL model file was found (agents/models/*.zip with the rl "
            "extra, *.npz without), so no RL policy was driven"
        )
