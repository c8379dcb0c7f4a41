"""dsbp vector env: ``num_envs`` independent worlds of the same scenario source, stepped as one.

| Import        | ``dsbp_env.vector_env(scenario=..., num_envs=B, **config)``                  |
|---------------|-------------------------------------------------------------------------------|
| Actions       | ``(B, N, 2)`` float, per car as in ``DSBPParallelEnv``                        |
| Observations  | ``(B, N, D)`` float32, per car as in ``DSBPParallelEnv``                      |
| Rewards       | ``(B, N)`` float64                                                           |
| Terminations  | ``(B, N)`` bool (and truncations)                                            |
| Infos         | dict of arrays (see ``DSBPVectorEnv``)                                        |
| Autoreset     | Gymnasium 1.x ``AutoresetMode.NEXT_STEP`` (default) or ``SAME_STEP``          |
| State         | ``(B, 13 N + 1)`` float32                                                     |

Usage::

    import numpy as np
    import dsbp_env

    env = dsbp_env.vector_env(scenario="intersection", num_envs=64)
    obs, infos = env.reset(seed=0)          # obs (64, N, D); infos["alive"] (64, N)
    rng = np.random.default_rng(0)
    for _ in range(100):
        actions = rng.uniform(env.action_low, env.action_high, size=(64, env.n_agents, 2))
        obs, rewards, terminations, truncations, infos = env.step(actions)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from dsbp_env.envs.config import EnvConfig
from dsbp_env.envs.parallel import DSBPParallelEnv, _make_config
from dsbp_env.envs.rewards import REWARD_TERMS
from dsbp_env.envs.scenario_source import ScenarioLike

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

AUTORESET_MODES: tuple[str, ...] = ("next_step", "same_step")
INFO_KEYS: tuple[str, ...] = (
    "alive", "active", "collision", "collided_with", "goal_reached", "distance_to_goal",
    *(f"reward_{t}" for t in REWARD_TERMS),
)


class DSBPVectorEnv:
    """``num_envs`` worlds of ``DSBPParallelEnv``, every array batched as ``(B, N, ...)``.

    ## Worlds, seeds and episodes

    World ``b`` is exactly ``dsbp_env.parallel_env(scenario, **config)`` reset with seed
    ``seed + b`` (Gymnasium's ``SyncVectorEnv`` convention) and driven by ``actions[b]``:
    its observations, rewards, terminations, truncations and infos are bit-identical (the
    tests check it over full episodes). ``reset(seed=None)`` seeds every world from fresh OS
    entropy; ``seed`` may also be a sequence of ``B`` ints (one per world). A world's later
    episodes (autoresets) continue its own ``np_random`` as ``parallel_env.reset()`` without a
    seed does. Car ``i`` of every world is ``possible_agents[i]`` (``car_i``).

    ## Arrays

    * ``reset(seed=None, options=None) -> (obs (B, N, D) float32, infos)``;
    * ``step(actions (B, N, 2)) -> (obs, rewards (B, N) float64, terminations (B, N) bool,
      truncations (B, N) bool, infos)``.

    Actions are per car as in the parallel env (physical or normalized, clipped to the
    space). Actions of cars that are not alive (finished, crashed, truncated) and of worlds
    being reset are IGNORED (they may hold anything, NaN included); a non-finite action of an
    alive car raises a ValueError naming the world and the car.

    A row ``[b, i]`` of the step outputs is meaningful where ``infos["active"][b, i]``: car
    ``i`` was alive at the start of the step (it is in the parallel env's dicts of that
    step), or world ``b`` was reset in this call (then the row is the reset's). Other rows are
    zero (black death): observation 0, reward 0, not terminated, not truncated.

    ``infos`` (every entry an array; the keys are ``INFO_KEYS`` plus ``"reset"``):

    | key                 | shape  | dtype   | meaning                                        |
    |---------------------|--------|---------|------------------------------------------------|
    | ``alive``           | (B, N) | bool    | car acts in the next step                      |
    | ``active``          | (B, N) | bool    | row is meaningful in this step (see above)     |
    | ``collision``       | (B, N) | int64   | 0 none, 1 obstacle, 2 vehicle, 3 boundary      |
    | ``collided_with``   | (B, N) | int64   | other car's index for a vehicle crash, else -1 |
    | ``goal_reached``    | (B, N) | bool    | reached its goal in this step                  |
    | ``distance_to_goal``| (B, N) | float64 | [m] after the step                             |
    | ``reward_<term>``   | (B, N) | float64 | the reward terms (progress, goal, ...)         |
    | ``reset``           | (B,)   | bool    | world b was (auto)reset in this call           |

    ## Autoreset

    A world's episode ends when it has no alive car left. With
    ``autoreset_mode="next_step"`` (Gymnasium 1.x's default ``AutoresetMode.NEXT_STEP``) the
    step that ends it returns its final observations as usual; the NEXT ``step`` call resets
    that world instead of stepping it (its actions are ignored) and returns the reset
    observations with reward 0, no termination and no truncation, and ``infos["reset"][b]``.
    With ``autoreset_mode="same_step"`` (``AutoresetMode.SAME_STEP``) the world is reset in
    the step that ends it: ``obs[b]`` is the reset observation, the step's true final
    observations are in ``infos["final_obs"]`` ``(B, N, D)`` (valid where
    ``infos["_final_obs"]`` ``(B,)``), and the other info arrays describe the ending step;
    ``infos["alive"]`` is already the new episode's.

    ## Arguments

    ``vector_env(scenario="intersection", num_envs=1, render_mode=None,
    autoreset_mode="next_step", config=None, **config_kwargs)``: ``scenario``, ``config``
    and ``config_kwargs`` as for ``parallel_env``; ``render_mode`` None or ``"rgb_array"``
    (``render(world=b)`` returns world b's frame).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - Gymnasium's convention
        "render_modes": ["rgb_array"],
        "name": "dsbp_vector_v0",
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        scenario: ScenarioLike = "intersection",
        num_envs: int = 1,
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = "next_step",
        config: EnvConfig | Mapping[str, Any] | None = None,
        **config_kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got "
                f"{render_mode!r}"
            )
        self.config = _make_config(config, config_kwargs)
        self.render_mode = render_mode
        self.num_envs = int(num_envs)
        self.metadata = {**type(self).metadata, "autoreset_mode": (
            AutoresetMode.NEXT_STEP if self.autoreset_mode == "next_step"
            else AutoresetMode.SAME_STEP)}
        self._envs = [DSBPParallelEnv(scenario, render_mode=render_mode, config=self.config)
                      for _ in range(self.num_envs)]
        first = self._envs[0]
        self.possible_agents: list[str] = list(first.possible_agents)
        self.n_agents = len(self.possible_agents)
        self.single_observation_space: spaces.Box = first.observation_space("car_0")
        self.obs_dim = int(self.single_observation_space.shape[0])
        low = np.stack([first.action_space(a).low for a in self.possible_agents])
        high = np.stack([first.action_space(a).high for a in self.possible_agents])
        self.action_low: NDArray[np.float32] = low  # (N, 2) per-car action bounds
        self.action_high: NDArray[np.float32] = high
        b, n, d = self.num_envs, self.n_agents, self.obs_dim
        self.observation_space = spaces.Box(
            np.broadcast_to(self.single_observation_space.low, (b, n, d)),
            np.broadcast_to(self.single_observation_space.high, (b, n, d)), dtype=np.float32)
        self.action_space = spaces.Box(np.broadcast_to(low, (b, n, 2)),
                                       np.broadcast_to(high, (b, n, 2)), dtype=np.float32)
        self.single_state_space: spaces.Box = first.state_space
        self._alive = np.zeros((b, n), dtype=bool)
        self._needs_reset = np.zeros(b, dtype=bool)
        self._started = False

    # ------------------------------------------------------------------ properties
    @property
    def alive(self) -> BoolArray:
        """``(B, N)`` cars that act in the next step (a copy)."""
        return self._alive.copy()

    def observation_table(self) -> str:
        """The per-car observation layout as a Markdown table."""
        return self._envs[0].observation_table()

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, np.ndarray]]:
        """Reset every world; world b gets seed ``seed + b`` (see the class docstring)."""
        seeds = _world_seeds(seed, self.num_envs)
        b, n, d = self.num_envs, self.n_agents, self.obs_dim
        obs = np.zeros((b, n, d), dtype=np.float32)
        infos = self._empty_infos()
        for w, env in enumerate(self._envs):
            o, inf = env.reset(seed=seeds[w])
            self._write_reset(w, o, inf, obs, infos)
        self._alive = infos["alive"].copy()
        self._needs_reset[:] = False
        self._started = True
        infos["reset"][:] = True
        return obs, infos

    def step(self, actions: ArrayLikeActions) -> tuple[
        NDArray[np.float32], FloatArray, BoolArray, BoolArray, dict[str, np.ndarray]
    ]:
        """Step every world one control period (or reset it, see Autoreset)."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        act = self._check_actions(actions)
        b, n, d = self.num_envs, self.n_agents, self.obs_dim
        obs = np.zeros((b, n, d), dtype=np.float32)
        rewards = np.zeros((b, n))
        term = np.zeros((b, n), dtype=bool)
        trunc = np.zeros((b, n), dtype=bool)
        infos = self._empty_infos()
        same_step = self.autoreset_mode == "same_step"
        if same_step:
            infos["final_obs"] = np.zeros((b, n, d), dtype=np.float32)
            infos["_final_obs"] = np.zeros(b, dtype=bool)
        for w, env in enumerate(self._envs):
            if self._needs_reset[w]:
                o, inf = env.reset()
                self._write_reset(w, o, inf, obs, infos)
                infos["reset"][w] = True
                self._needs_reset[w] = False
                continue
            acts = {a: act[w, i] for i, a in enumerate(self.possible_agents) if self._alive[w, i]}
            o, r, te, tr, inf = env.step(acts)
            for a, ob in o.items():
                i = int(a[4:])
                obs[w, i] = ob
                rewards[w, i] = r[a]
                term[w, i] = te[a]
                trunc[w, i] = tr[a]
                infos["active"][w, i] = True
                _write_info(infos, w, i, inf[a])
            alive = np.zeros(n, dtype=bool)
            for a in env.agents:
                alive[int(a[4:])] = True
            infos["alive"][w] = alive
            if not alive.any():
                if same_step:
                    infos["final_obs"][w] = obs[w]
                    infos["_final_obs"][w] = True
                    o, inf = env.reset()
                    obs[w] = 0.0
                    for a, ob in o.items():
                        obs[w, int(a[4:])] = ob
                    infos["alive"][w] = True
                    infos["reset"][w] = True
                else:
                    self._needs_reset[w] = True
        self._alive = infos["alive"].copy()
        return obs, rewards, term, trunc, infos

    def state(self) -> NDArray[np.float32]:
        """``(B, 13 N + 1)`` float32: row b is world b's ``DSBPParallelEnv.state()``."""
        if not self._started:
            raise RuntimeError("call reset() before state()")
        return np.stack([env.state() for env in self._envs])

    def render(self, world: int = 0) -> np.ndarray | None:
        """World ``world``'s current frame (H, W, 3) uint8 (``render_mode="rgb_array"``)."""
        self._check_world(world)
        return self._envs[world].render()

    def close(self) -> None:
        """Release the renderers (if any)."""
        for env in self._envs:
            env.close()

    # ------------------------------------------------------------------ helpers
    def _check_world(self, world: int) -> None:
        if isinstance(world, bool) or not isinstance(world, int | np.integer) or not (
                0 <= world < self.num_envs):
            raise ValueError(f"world must be an int in [0, {self.num_envs}), got {world!r}")

    def _check_actions(self, actions: ArrayLikeActions) -> FloatArray:
        shape = (self.num_envs, self.n_agents, 2)
        try:
            act = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"actions must be a float array of shape {shape}: {exc}") from None
        if act.shape != shape:
            raise ValueError(f"actions must have shape {shape} (worlds, cars, 2), got {act.shape}")
        acting = self._alive & ~self._needs_reset[:, None]
        bad = acting & ~np.isfinite(act).all(axis=2)
        if bad.any():
            w, i = (int(v) for v in np.argwhere(bad)[0])
            raise ValueError(
                f"action of world {w}, car {self.possible_agents[i]!r} is not finite: "
                f"{act[w, i].tolist()}")
        return act

    def _empty_infos(self) -> dict[str, np.ndarray]:
        b, n = self.num_envs, self.n_agents
        infos: dict[str, np.ndarray] = {
            "alive": np.zeros((b, n), dtype=bool),
            "active": np.zeros((b, n), dtype=bool),
            "collision": np.zeros((b, n), dtype=np.int64),
            "collided_with": np.full((b, n), -1, dtype=np.int64),
            "goal_reached": np.zeros((b, n), dtype=bool),
            "distance_to_goal": np.zeros((b, n)),
        }
        for t in REWARD_TERMS:
            infos[f"reward_{t}"] = np.zeros((b, n))
        infos["reset"] = np.zeros(b, dtype=bool)
        return infos

    def _write_reset(self, w: int, o: dict[str, Any], inf: dict[str, Any],
                     obs: NDArray[np.float32], infos: dict[str, np.ndarray]) -> None:
        for a, ob in o.items():
            i = int(a[4:])
            obs[w, i] = ob
            infos["alive"][w, i] = True
            infos["active"][w, i] = True
            _write_info(infos, w, i, inf[a])


ArrayLikeActions = Any


def _write_info(infos: dict[str, np.ndarray], w: int, i: int, info: dict[str, Any]) -> None:
    from dsbp_env.core.world import COLLISION_NAMES

    infos["collision"][w, i] = COLLISION_NAMES.index(info["collision"])
    other = info["collided_with"]
    infos["collided_with"][w, i] = -1 if other is None else int(other[4:])
    infos["goal_reached"][w, i] = info["goal_reached"]
    infos["distance_to_goal"][w, i] = info["distance_to_goal"]
    for t, v in info["reward_terms"].items():
        infos[f"reward_{t}"][w, i] = v


def _autoreset_mode(mode: str | AutoresetMode) -> str:
    if isinstance(mode, AutoresetMode):
        if mode == AutoresetMode.NEXT_STEP:
            return "next_step"
        if mode == AutoresetMode.SAME_STEP:
            return "same_step"
        raise ValueError(f"autoreset_mode {mode} is not supported; use NEXT_STEP or SAME_STEP")
    if mode not in AUTORESET_MODES:
        raise ValueError(f"autoreset_mode must be one of {AUTORESET_MODES}, got {mode!r}")
    return str(mode)


def _world_seeds(seed: int | Sequence[int] | None, b: int) -> list[int | None]:
    """Per-world seeds: ``seed + w``, the given sequence, or None (fresh entropy) for all."""
    if seed is None:
        return [None] * b
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        return [int(seed) + w for w in range(b)]
    seeds = list(seed)
    if len(seeds) != b or not all(isinstance(s, int | np.integer) and not isinstance(s, bool)
                                  and s >= 0 for s in seeds):
        raise ValueError(f"seed must be None, an int >= 0 or {b} ints >= 0 (one per world), "
                         f"got {seed!r}")
    return [int(s) for s in seeds]


def vector_env(
    scenario: ScenarioLike = "intersection",
    num_envs: int = 1,
    render_mode: str | None = None,
    autoreset_mode: str | AutoresetMode = "next_step",
    **config: Any,
) -> DSBPVectorEnv:
    """``num_envs`` batched worlds (see ``DSBPVectorEnv`` for the full specification)."""
    return DSBPVectorEnv(scenario=scenario, num_envs=num_envs, render_mode=render_mode,
                         autoreset_mode=autoreset_mode, **config)
