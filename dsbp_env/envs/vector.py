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

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from numpy.typing import ArrayLike, NDArray

from dsbp_env._util.types import BoolArray, FloatArray
from dsbp_env.core.batch import BatchWorld, WorldTables
from dsbp_env.core.safety import check_stability, check_tunnelling
from dsbp_env.envs.action_kernels import hold_commands
from dsbp_env.envs.action_types import ActionType, make_action_type
from dsbp_env.envs.config import EnvConfig
from dsbp_env.envs.observations import Limits, ObservationBuilder
from dsbp_env.envs.parallel import _make_config, _state_space
from dsbp_env.envs.rewards import REWARD_TERMS, reward_weights
from dsbp_env.envs.scenario_source import ScenarioLike, ScenarioSource
from dsbp_env.envs.transition import goal_distance, start_poses, step_batch
from dsbp_env.geometry import lidar_endpoints
from dsbp_env.scenarios.scenario import Scenario

AUTORESET_MODES: tuple[str, ...] = ("next_step", "same_step")
VECTOR_INFO_KEYS: tuple[str, ...] = (
    "alive",
    "active",
    "collision",
    "collided_with",
    "goal_reached",
    "distance_to_goal",
    *(f"reward_{t}" for t in REWARD_TERMS),
    "reset",
    "nonphysical",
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

    ``infos`` (every entry an array; the keys are ``VECTOR_INFO_KEYS``, the parallel env's
    ``dsbp_env.INFO_KEYS`` plus ``alive``, ``active`` and ``reset``):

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
    | ``nonphysical``     | (B,)   | bool    | world b diverged in this step (see below)      |

    A world whose state turns non-physical (non-finite, or a speed above twice
    ``max_speed``: an integrator unsuitable for the situation) is not scored from that state:
    its live cars are truncated with reward 0 and observation 0, ``infos["nonphysical"][b]``
    is set, and the world autoresets like any ended world; the other worlds go on (the
    parallel env raises a ``NonPhysicalStateError`` instead).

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
        self.config = cfg = _make_config(config, config_kwargs)
        self.render_mode = render_mode
        self.num_envs = b = int(num_envs)
        self.metadata = {
            **type(self).metadata,
            "autoreset_mode": (
                AutoresetMode.NEXT_STEP
                if self.autoreset_mode == "next_step"
                else AutoresetMode.SAME_STEP
            ),
        }
        self._source = ScenarioSource(scenario, cfg)
        template = self._source.template
        self.possible_agents: list[str] = [f"car_{i}" for i in range(template.n_vehicles)]
        self.n_agents = n = template.n_vehicles
        self._build_spaces(template, cfg, b, n)
        self.core = BatchWorld(
            b,
            n,
            substep=cfg.substep,
            integrator=cfg.integrator,
            wreck_policy=cfg.wreck_policy,
            on_nonphysical="flag",
            goal_policy=cfg.goal_policy,
        )
        self._fixed = None if self._source.is_drawn else self._checked_tables(template)
        self._tables: list[WorldTables | None] = [self._fixed] * b
        if self._fixed is not None:
            for w in range(b):
                self.core.set_tables(w, self._fixed)
        self._init_episode_state(b, n, cfg.trail_length if render_mode is not None else 1)
        # Constants of every step.
        self._weights = reward_weights(cfg)
        self._reward_keys = tuple(f"reward_{t}" for t in REWARD_TERMS)
        self._every_world = np.ones(b, dtype=bool)
        self._cars: tuple[Any, ...] | None = None  # VehicleParams of the last drawn scenario
        self._next_step = self.autoreset_mode == "next_step"

    def _build_spaces(self, template: Scenario, cfg: EnvConfig, b: int, n: int) -> None:
        """The action type, observation builder and the single and batched spaces."""
        self.action_type: ActionType = make_action_type(
            cfg.action_type, [v.params for v in template.vehicles]
        )
        x0, y0, x1, y1 = template.bounds
        limits = Limits(
            speed=float(self.action_type.high[:, 1].max()),
            distance=float(math.hypot(x1 - x0, y1 - y0)),
        )
        self._obs = ObservationBuilder(cfg, limits)
        self.single_observation_space: spaces.Box = self._obs.space()
        self.obs_dim = d = self._obs.dim
        boxes = [self.action_type.space(i) for i in range(n)]
        a_low = np.stack([box.low for box in boxes])
        a_high = np.stack([box.high for box in boxes])
        self.single_state_space: spaces.Box = _state_space(template, limits, n)
        self.action_low: NDArray[np.float32] = a_low  # (N, 2) per-car action bounds
        self.action_high: NDArray[np.float32] = a_high
        self.observation_space = spaces.Box(
            np.broadcast_to(self._obs.low, (b, n, d)),
            np.broadcast_to(self._obs.high, (b, n, d)),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(
            np.broadcast_to(a_low, (b, n, 2)), np.broadcast_to(a_high, (b, n, 2)), dtype=np.float32
        )

    def _init_episode_state(self, b: int, n: int, t: int) -> None:
        """Per-world episode state (zeroed) and a trail ring buffer of ``t`` positions."""
        self.np_random: list[np.random.Generator | None] = [None] * b
        self._live = np.zeros((b, n), dtype=bool)
        self._distance = np.zeros((b, n))
        self._steps = np.zeros(b, dtype=np.int64)
        self._needs_reset = np.zeros(b, dtype=bool)
        self._started = False
        self._renderers: dict[int, Any] = {}
        # Trails for rendering (as the parallel env's World keeps them): a ring buffer of the
        # last trail_length positions per world, only with a render_mode.
        self._trail = np.zeros((b, t, n, 2))
        self._trail_n = np.zeros(b, dtype=np.int64)
        self._trail_head = np.zeros(b, dtype=np.int64)
        self._rays = np.zeros((b, n), dtype=bool)  # cars observed last: their rays are drawn

    # ------------------------------------------------------------------ properties
    @property
    def started(self) -> bool:
        """``reset()`` has been called."""
        return self._started

    @property
    def needs_reset(self) -> BoolArray:
        """``(B,)`` worlds whose episode has ended and that the next ``step`` resets (a copy;
        ``next_step`` autoreset only)."""
        return self._needs_reset.copy()

    def reset_worlds(
        self, worlds: ArrayLike, observations: NDArray[np.float32]
    ) -> NDArray[np.float32]:
        """Reset the worlds of the ``(B,)`` mask ``worlds`` now, each from its own generator
        (as an autoreset does), for a caller that drives resets itself (e.g. TorchRL's
        ``"_reset"`` mask). Returns a copy of ``observations (B, N, D)`` whose rows of those
        worlds are their reset observations."""
        if not self._started:
            raise RuntimeError("call reset() before reset_worlds()")
        mask = np.asarray(worlds, dtype=bool).reshape(self.num_envs)
        for w in np.flatnonzero(mask):
            self._reset_world(int(w))
        self._needs_reset[mask] = False
        obs = np.array(observations, dtype=np.float32, copy=True)
        obs[mask] = 0.0
        fresh = np.zeros_like(self._live)
        fresh[mask] = True
        return self._obs.compute_batch(self.core, fresh, obs)

    @property
    def alive(self) -> BoolArray:
        """``(B, N)`` cars that act in the next step (a copy)."""
        return self._live.copy()

    def scenario(self, world: int) -> Scenario:
        """The scenario of world ``world``'s current episode."""
        self._check_world(world)
        tables = self._tables[world]
        return tables.scenario if tables is not None else self._source.template

    def observation_table(self) -> str:
        """The per-car observation layout as a Markdown table."""
        return self._obs.table()

    # ------------------------------------------------------------------ episode
    def reset(
        self, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, np.ndarray]]:
        """Reset every world; world b gets seed ``seed + b`` (see the class docstring)."""
        for w, s in enumerate(_world_seeds(seed, self.num_envs)):
            self.np_random[w], _ = seeding.np_random(s)
            self._reset_world(w)
        self._needs_reset[:] = False
        self._started = True
        obs = self._obs.compute_batch(self.core, self._live)
        infos = self._infos(
            np.zeros((self.num_envs, self.n_agents, len(REWARD_TERMS))), self._live.copy()
        )
        infos["reset"][:] = True
        return obs, infos

    def _reset_world(self, w: int) -> None:
        """Draw world ``w``'s scenario (if drawn) and start poses from its ``np_random``."""
        rng = self.np_random[w]
        assert rng is not None
        cfg = self.config
        if self._source.is_drawn:
            sc = self._source.draw(rng)
            cars = tuple(v.params for v in sc.vehicles)
            new_cars = cars != self._cars  # the action type and stability depend on them only
            if new_cars:
                self._use_action_type(sc)
            self._tables[w] = self._checked_tables(sc, stability=new_cars)
            self._cars = cars
            self.core.set_tables(w, self._tables[w])
        sc = self.scenario(w)
        base = np.array([v.start for v in sc.vehicles], dtype=np.float64).reshape(-1, 3)
        nominal = np.array([v.speed for v in sc.vehicles], dtype=np.float64)
        speeds = nominal if cfg.start_speed == "nominal" else np.zeros(self.n_agents)
        self.core.reset_world(w, start_poses(self.core, w, base, nominal, cfg, rng), speeds)
        self._live[w] = True
        self._steps[w] = 0
        self._distance[w] = goal_distance(self.core, w)
        if self.render_mode is not None:
            self._trail_n[w] = self._trail_head[w] = 0
            self._rays[w] = True
            self._record_trails(np.arange(w, w + 1))

    def _use_action_type(self, sc: Scenario) -> None:
        """The action type of ``sc``'s cars (the limits of a drawn scenario's cars must not
        change under physical actions)."""
        cfg = self.config
        action_type = make_action_type(cfg.action_type, [v.params for v in sc.vehicles])
        if cfg.action_type == "physical" and not action_type.same_bounds(self.action_type):
            raise ValueError(
                f"scenario {sc.name!r} has other steer/speed limits than the env's action "
                "spaces; a scenario factory must keep the VehicleParams limits fixed"
            )
        self.action_type = action_type

    def _checked_tables(self, scenario: Scenario, stability: bool = True) -> WorldTables:
        """The core tables of ``scenario``; refuses unstable or tunnelling settings (as the
        parallel env's World does, ``dsbp_env.core.safety``). ``stability=False`` skips the
        stability rule and the car-car tunnelling rule, which depend on the cars'
        ``VehicleParams`` only (for the next scenario of a source with the cars of the
        previous one)."""
        cfg = self.config
        tables = WorldTables(scenario, cfg.substep)
        if stability:
            check_stability(scenario, cfg.substep, cfg.integrator)
        check_tunnelling(scenario, cfg.substep, tables.obstacles, pairs=stability)
        return tables

    def step(
        self, actions: ArrayLikeActions
    ) -> tuple[NDArray[np.float32], FloatArray, BoolArray, BoolArray, dict[str, np.ndarray]]:
        """Step every world one control period (or reset it, see Autoreset)."""
        return self._step(actions, True)

    def step_arrays(
        self, actions: ArrayLikeActions
    ) -> tuple[NDArray[np.float32], FloatArray, BoolArray, BoolArray, dict[str, np.ndarray]]:
        """``step`` for adapters that read only a few infos (the SB3 ``VecEnv``): the same
        step and the same five outputs, but ``infos`` holds only ``active``, ``done``
        (``terminations | truncations``, a new array) and ``alive`` (the env's own array:
        copy it to keep it), plus ``collision`` and ``goal_reached`` when a car is done in
        this step, and ``final_obs`` / ``_final_obs`` / ``reset`` only when a world was
        (auto)reset in this call."""
        return self._step(actions, False)

    def _step(
        self, actions: ArrayLikeActions, full: bool
    ) -> tuple[NDArray[np.float32], FloatArray, BoolArray, BoolArray, dict[str, np.ndarray]]:
        """One step; ``full``: every info array (``step``), else ``step_arrays``'s."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        act = self._check_actions(actions)
        resetting = self._needs_reset
        any_reset = self._next_step and bool(resetting.any())  # never with same_step
        if any_reset:  # next_step autoreset: those worlds are reset instead of stepped
            stepping = ~resetting
            acting = self._live & stepping[:, None]
        else:
            stepping, acting = self._every_world, self._live
        core = self.core
        at = self.action_type
        bad = hold_commands(
            at.kernel_kind,
            act,
            at.low,
            at.high,
            acting,
            core.steer_command,
            core.speed_command,
            self._steps,
            stepping,
        )
        if bad >= 0:
            w, i = divmod(bad, self.n_agents)
            raise ValueError(
                f"action of world {w}, car {self.possible_agents[i]!r} is not finite: "
                f"{act[w, i].tolist()}"
            )
        tr = step_batch(
            core,
            self.config,
            self._obs,
            acting,
            self._distance,
            self._steps,
            stepping,
            weights=self._weights,
        )
        # Rows of worlds not stepped are zero in ``tr``: those worlds are reset just below,
        # which sets their goal distances and live cars.
        self._distance, self._live = tr.distance, tr.live
        if self.render_mode is not None:
            self._record_trails(np.flatnonzero(stepping))
            self._rays[stepping] = acting[stepping]
        obs, active = tr.obs, acting  # ``acting`` is no longer the env's own ``_live``
        if any_reset:
            for w in np.flatnonzero(resetting).tolist():
                self._reset_world(w)
            fresh = np.zeros_like(self._live)
            fresh[resetting] = True
            self._obs.compute_batch(core, fresh, obs)
            active = active | fresh
            self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        any_done = tr.n_done > 0
        if full:
            infos = self._step_infos(tr.terms, active, resetting if any_reset else None)
        else:
            infos = {"active": active, "done": tr.done}
            if any_done:  # the events of this step, read before a world is reset below
                infos["collision"] = np.where(active, core.collision, 0)
                infos["goal_reached"] = core.finished & active
            if any_reset:
                infos["reset"] = resetting.copy()
        # A stepped world starts every step with a live car (ended worlds are reset), so
        # only a step in which a car is done can end one.
        if any_done and tr.ended.any():
            self._end_worlds(tr.ended, obs, infos)
        elif full and self.autoreset_mode == "same_step":
            infos["final_obs"] = np.zeros(obs.shape, dtype=np.float32)
            infos["_final_obs"] = np.zeros(self.num_envs, dtype=bool)
        infos["alive"] = self._live.copy() if full else self._live
        return obs, tr.rewards, tr.terminated, tr.truncated, infos

    def _end_worlds(
        self, ended: BoolArray, obs: NDArray[np.float32], infos: dict[str, np.ndarray]
    ) -> None:
        """The worlds of ``ended (B,)`` have no live car left: reset them now (``same_step``,
        their final observations go to ``infos["final_obs"]`` and ``obs`` gets their reset
        observations) or mark them for the next step (``next_step``)."""
        if self.autoreset_mode != "same_step":
            self._needs_reset = ended
            return
        infos["final_obs"] = obs.copy()
        infos["_final_obs"] = ended
        for w in np.flatnonzero(ended).tolist():
            self._reset_world(w)
        obs[ended] = 0.0
        self._obs.compute_batch(self.core, self._live & ended[:, None], obs)
        infos["reset"] = infos["reset"] | ended if "reset" in infos else ended.copy()

    def _step_infos(
        self, terms: FloatArray, active: BoolArray, resetting: BoolArray | None
    ) -> dict[str, np.ndarray]:
        """The info arrays of a step (``alive`` is set by the caller at the end)."""
        core = self.core
        infos: dict[str, np.ndarray] = {
            "alive": self._live,
            "active": active,
            "collision": np.where(active, core.collision, 0),
            "collided_with": np.where(active, core.collided_with, -1),
            "goal_reached": core.finished & active,
            "distance_to_goal": np.where(active, self._distance, 0.0),
        }
        for k, name in enumerate(self._reward_keys):
            infos[name] = terms[..., k]
        if resetting is None:
            infos["reset"] = np.zeros(self.num_envs, dtype=bool)
            infos["nonphysical"] = core.nonphysical.copy()
        else:
            infos["reset"] = resetting.copy()
            infos["nonphysical"] = core.nonphysical & ~resetting
        return infos

    def _infos(self, terms: FloatArray, active: BoolArray) -> dict[str, np.ndarray]:
        """The info arrays after ``reset`` (every world reset, none stepped)."""
        infos = self._step_infos(terms, active, None)
        infos["alive"] = self._live.copy()
        infos["nonphysical"] = np.zeros(self.num_envs, dtype=bool)
        return infos

    def state(self) -> NDArray[np.float32]:
        """``(B, 13 N + 1)`` float32: row b is world b's ``DSBPParallelEnv.state()``."""
        if not self._started:
            raise RuntimeError("call reset() before state()")
        core = self.core
        s = core.states
        from dsbp_env.core.physics import CAR_GOAL_X, CAR_GOAL_Y

        block = np.stack(
            (
                s[..., 0],
                s[..., 1],
                np.cos(s[..., 2]),
                np.sin(s[..., 2]),
                s[..., 3],
                s[..., 4],
                s[..., 5],
                core.steer,
                core.car[..., CAR_GOAL_X],
                core.car[..., CAR_GOAL_Y],
                core.alive,
                core.crashed,
                core.finished,
            ),
            axis=-1,
        )
        frac = np.minimum(self._steps / self.config.max_steps, 1.0)
        state = np.concatenate((block.reshape(self.num_envs, -1), frac[:, None]), axis=1).astype(
            np.float32
        )
        space = self.single_state_space
        return np.clip(state, space.low, space.high)

    def render(self, world: int = 0) -> np.ndarray | None:
        """World ``world``'s current frame (H, W, 3) uint8 (``render_mode="rgb_array"``)."""
        self._check_world(world)
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: pass render_mode='rgb_array'")
            return None
        if not self._started:
            raise RuntimeError("call reset() before render()")
        from dsbp_env.render.renderer import Renderer

        sc = self.scenario(world)
        cfg = self.config
        renderer = self._renderers.get(world)
        if renderer is None or renderer.scenario is not sc:
            renderer = Renderer(sc, cfg.render_width, cfg.render_height)
            self._renderers[world] = renderer
        core = self.core
        parked = core.finished[world] & core.park
        gone = (core.finished[world] & ~parked) | (core.crashed[world] & (not core.remain))
        t = core.substeps[world] * core.h
        caption = f"{sc.name}  t = {t:.1f} s  step {self._steps[world]}"  # as parallel_env
        return renderer.draw(
            core.states[world, :, :3],
            alive=core.alive[world] | parked,
            trails=self.trails(world),
            lidar_endpoints=self._lidar_endpoints(world),
            caption=caption,
            reached=gone,
        )

    def trails(self, world: int) -> list[FloatArray]:
        """Per car of world ``world``, its recorded positions ``(M, 2)`` (oldest first, at most
        ``trail_length``; recorded only with a ``render_mode``)."""
        self._check_world(world)
        n, t = int(self._trail_n[world]), self._trail.shape[1]
        order = (self._trail_head[world] - n + np.arange(n)) % t
        pts = self._trail[world, order]
        return [pts[:, i] for i in range(self.n_agents)]

    def _record_trails(self, worlds: NDArray[np.intp]) -> None:
        """Append the current positions of ``worlds`` to their trails (with a render_mode)."""
        if self.render_mode is None or worlds.size == 0:
            return
        head = self._trail_head[worlds]
        self._trail[worlds, head] = self.core.states[worlds, :, :2]
        self._trail_head[worlds] = (head + 1) % self._trail.shape[1]
        self._trail_n[worlds] = np.minimum(self._trail_n[worlds] + 1, self._trail.shape[1])

    def _lidar_endpoints(self, world: int) -> FloatArray | None:
        """World ``world``'s beam end points ``(N, beams, 2)`` of the last scan of the cars
        observed in the last step or reset (others' rays have length 0), as the parallel env
        draws them."""
        scan = self._obs.last_scan
        if not self.config.render_lidar or not self._obs.has_lidar or scan is None:
            return None
        states = self.core.states[world]
        ends = np.repeat(states[:, None, :2], scan.shape[2], axis=1)
        seen = self._rays[world]
        ends[seen] = lidar_endpoints(
            states[seen, :2], states[seen, 2], scan[world, seen], self.config.lidar_fov
        )
        return ends

    def close(self) -> None:
        """Release the renderers (if any)."""
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    # ------------------------------------------------------------------ helpers
    def _check_world(self, world: int) -> None:
        if (
            isinstance(world, bool)
            or not isinstance(world, int | np.integer)
            or not (0 <= world < self.num_envs)
        ):
            raise ValueError(f"world must be an int in [0, {self.num_envs}), got {world!r}")

    def _check_actions(self, actions: ArrayLikeActions) -> FloatArray:
        """``actions`` as a float64 ``(B, N, 2)`` array (the step checks that the alive cars'
        rows are finite)."""
        shape = (self.num_envs, self.n_agents, 2)
        try:
            act = np.ascontiguousarray(actions, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"actions must be a float array of shape {shape}: {exc}") from None
        if act.shape != shape:
            raise ValueError(f"actions must have shape {shape} (worlds, cars, 2), got {act.shape}")
        return act


ArrayLikeActions = Any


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
    if len(seeds) != b or not all(
        isinstance(s, int | np.integer) and not isinstance(s, bool) and s >= 0 for s in seeds
    ):
        raise ValueError(
            f"seed must be None, an int >= 0 or {b} ints >= 0 (one per world), got {seed!r}"
        )
    return [int(s) for s in seeds]


def vector_env(
    scenario: ScenarioLike = "intersection",
    num_envs: int = 1,
    render_mode: str | None = None,
    autoreset_mode: str | AutoresetMode = "next_step",
    **config: Any,
) -> DSBPVectorEnv:
    """``num_envs`` batched worlds (see ``DSBPVectorEnv`` for the full specification)."""
    return DSBPVectorEnv(
        scenario=scenario,
        num_envs=num_envs,
        render_mode=render_mode,
        autoreset_mode=autoreset_mode,
        **config,
    )
