"""dsbp_v1: several dynamic-bicycle cars drive to their goals among polygon obstacles.

This environment is the PettingZoo face of ``dsbp_env``'s physics core (``dsbp_env.core.World``).

| Import             | ``from dsbp_env import parallel_env`` (AEC: ``dsbp_env.env``)           |
|--------------------|---------------------------------------------------------------------------|
| Actions            | Continuous                                                                |
| Parallel API       | Yes                                                                       |
| Manual Control     | No                                                                        |
| Agents             | ``agents = ["car_0", ..., "car_{n-1}"]`` (n = the scenario's cars)        |
| Action Shape       | (2,)                                                                      |
| Action Values      | ``[-1, 1]^2``, or ``Box([-max_steer, 0], [max_steer, max_speed])``        |
| Observation Shape  | (6 + 3 + lidar_beams + 7 k_nearest,) = (62,) by default                   |
| Observation Values | float32, see the table in ``DSBPParallelEnv``                             |
| State Shape        | (13 n + 1,)                                                               |
| State Values       | float32, see ``DSBPParallelEnv.state``                                    |

Usage::

    import dsbp_env

    env = dsbp_env.parallel_env(scenario="intersection", render_mode="rgb_array")
    observations, infos = env.reset(seed=0)
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
    env.close()
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from dsbp_env._util.types import FloatArray
from dsbp_env.core.world import World
from dsbp_env.envs.action_types import ActionType, make_action_type
from dsbp_env.envs.config import EnvConfig
from dsbp_env.envs.infos import NO_AGENT, NO_COLLISION, agent_info, collision_name
from dsbp_env.envs.observations import Limits, ObservationBuilder
from dsbp_env.envs.rewards import REWARD_TERMS
from dsbp_env.envs.scenario_source import ScenarioLike, ScenarioSource
from dsbp_env.envs.seeds import checked_seed
from dsbp_env.envs.transition import start_poses, step_batch
from dsbp_env.errors import ConfigError
from dsbp_env.scenarios.scenario import Scenario

AgentID = str
_ONE_WORLD = np.ones(1, dtype=bool)
STATE_FIELDS: tuple[str, ...] = (
    "X",
    "Y",
    "cos_theta",
    "sin_theta",
    "v_x",
    "v_y",
    "r",
    "steer",
    "goal_x",
    "goal_y",
    "alive",
    "crashed",
    "finished",
)


class DSBPParallelEnv(ParallelEnv[AgentID, np.ndarray, np.ndarray]):
    """Cars of a ``Scenario`` drive toward their goal discs; each car is one agent.

    ## Description

    Every car is the dynamic bicycle model with linear tires (``dsbp_env.vehicle``), blended
    to the kinematic bicycle below walking speed, integrated with ``config.integrator``
    (``"rk4"``) at ``config.substep`` (0.05 s). An action is held for ``config.control_period``
    (0.1 s = 2 substeps). Collisions are exact (oriented-rectangle footprints against
    arbitrary simple polygons, the bounds and the other cars) and checked after EVERY substep.

    ## Action Space

    ``Box(2,)`` float32 per car. With ``action_type="normalized"`` (default) both entries are
    in ``[-1, 1]`` and map linearly onto the physical ranges below (-1 is the minimum, +1 the
    maximum); with ``action_type="physical"`` the action is the physical command itself:

    | index | action        | unit | min          | max          |
    |-------|---------------|------|--------------|--------------|
    | 0     | steer angle δ | rad  | -max_steer   | max_steer    |
    | 1     | speed command | m/s  | 0            | max_speed    |

    (the car's ``VehicleParams``: 0.6 rad and 20 m/s by default). The mapping is
    ``env.unwrapped.action_type`` (``NormalizedAction`` / ``PhysicalAction``,
    ``dsbp_env.envs.action_types``): ``to_physical``, ``from_physical``, ``clip`` and
    ``space``, vectorised over (..., 2) arrays with per-car bounds. Out-of-range actions are
    CLIPPED to the space. The steer angle follows its command at most ``max_steer_rate``
    (1 rad/s); ``v_x`` is driven toward the speed command at most at ``max_accel``
    (3 m/s²) / ``max_brake`` (6 m/s²), without overshoot.

    A NaN or inf action or an action of the wrong shape for a live agent, or an action for
    an agent name that is not in ``possible_agents``, raises a ValueError naming the agent.
    An action for a car that has finished (terminated or truncated) is IGNORED, as
    PettingZoo's own wrappers do; ``strict_actions=True`` makes it a ValueError instead. A
    live agent that is missing from the actions dict (or whose action is ``None``) keeps its
    previous command.

    ## Observation Space

    ``Box`` float32 per car, every part in the car's ego frame (x forward, y left); the parts
    and their order are ``config.observations``. Default layout (B = 32 beams, k = 3):

    | index        | observation                                  | unit  | min    | max   |
    |--------------|----------------------------------------------|-------|--------|-------|
    | 0            | v_x, longitudinal velocity                   | m/s   | -2 V   | 2 V   |
    | 1            | v_y, lateral velocity                        | m/s   | -2 V   | 2 V   |
    | 2            | r, yaw rate                                  | rad/s | -10    | 10    |
    | 3, 4         | cos θ, sin θ (heading in the world frame)    | -     | -1     | 1     |
    | 5            | δ, current steer angle                       | rad   | -π/2   | π/2   |
    | 6            | distance to the goal centre                  | m     | 0      | D     |
    | 7, 8         | cos, sin of the goal bearing                 | -     | -1     | 1     |
    | 9 … 8+B      | lidar distance of beam k (beam 0 ahead, CCW) | m     | 0      | range |
    | 9+B + 7j + 0 | dx of the j-th nearest other car             | m     | -D     | D     |
    | … + 1        | dy                                           | m     | -D     | D     |
    | … + 2, 3     | cos, sin of its relative heading             | -     | -1     | 1     |
    | … + 4, 5     | its relative velocity dv_x, dv_y             | m/s   | -4 V   | 4 V   |
    | … + 6        | present flag (0: empty slot, all zeros)      | -     | 0      | 1     |

    V is the largest ``max_speed`` of the cars (20 m/s by default), D the diagonal of the
    scenario bounds; values are clipped to these bounds (they are physically far out of reach
    except D for scenarios drawn per reset that are larger than the first one).
    The lidar (``lidar_beams`` = 32 beams over ``lidar_fov`` = 2π, ``lidar_range`` = 50 m)
    hits obstacles, the bounds and the other present cars. ``normalize_observations=True``
    divides speeds by ``max_speed`` and distances by ``lidar_range`` (bounds scaled alike).
    ``env.unwrapped.observation_table()`` prints the layout of the current configuration.

    ## Rewards

    Per step: ``reward_progress`` (1.0) × metres gained toward the goal centre, plus
    ``reward_goal`` (50) on reaching the goal, minus ``reward_collision`` (50) on crashing,
    minus ``reward_time`` (0.1 per second) × ``control_period``. Every term is a float in
    the info: ``info[agent]["reward_progress"]``, ``"reward_goal"``, ``"reward_collision"``,
    ``"reward_time"``.

    ## Starting State

    Each car starts at its scenario start pose (plus, if configured, a uniform jitter of
    ``±start_jitter_xy`` m and ``±start_jitter_heading`` rad drawn from ``np_random``, redrawn
    if the jittered cars collide), at its nominal speed (``start_speed="nominal"``) or at rest
    (``"zero"``), with ``v_y = r = δ = 0``. With ``scenario="procedural"`` (or a callable
    scenario factory) every reset draws a new scenario from ``np_random``.

    ## Episode End

    A car's episode ends when:

    1. Termination: it reaches its goal disc (centre within ``goal_radius`` of the goal);
       ``info[agent]["goal_reached"] = True``. With ``goal_policy="leave"`` (default) the car
       LEAVES the world (it is no longer seen and no longer collides). With ``"park"`` it
       stops there (``v_x = v_y = r = 0``) and stays as a static obstacle: the others collide
       with it (collision code 2, ``collided_with`` its index), their lidar sees it and their
       ``neighbors`` part lists it (at zero velocity); in ``state()`` it keeps its pose, with
       zero speeds and the flags alive 0, finished 1.
    2. Termination: it collides; ``info[agent]["collision"]`` is the kind code 1
       (obstacle), 2 (vehicle) or 3 (boundary), and for a vehicle,
       ``info[agent]["collided_with"]`` is the other car's index ``j`` (agent ``"car_j"``).
       With ``wreck_policy="remain"`` (default) the wreck stays as a static obstacle; with
       ``"remove"`` it disappears.
    3. Truncation: ``max_steps`` (500) control steps have passed; every remaining car is
       truncated. ``max_cycles`` (PettingZoo's name) is accepted as an alias of ``max_steps``.

    Once no agent is left, ``step({})`` returns five empty dicts until ``reset()`` (as
    wrappers such as supersuit's ``black_death_v3`` expect).

    If a car hits several things in one substep, ``vehicle`` wins over ``obstacle`` over
    ``boundary``; a collision in the substep that reaches the goal counts as a collision.

    ## Info

    ``info[agent]`` has the same keys, each with one type, at reset and at every step
    (``dsbp_env.INFO_KEYS``), so that libraries can build fixed specs from it:

    | key               | type  | meaning                                                 |
    |-------------------|-------|---------------------------------------------------------|
    | collision         | int   | collision kind code (table below), 0 if none            |
    | collided_with     | int   | index of the other car in ``possible_agents``, -1: none |
    | goal_reached      | bool  | the car reached its goal disc                           |
    | distance_to_goal  | float | distance of the car's centre to its goal centre [m]     |
    | reward_progress   | float | the reward terms of this step (0.0 at reset)            |
    | reward_goal       | float |                                                         |
    | reward_collision  | float |                                                         |
    | reward_time       | float |                                                         |

    | collision code | 0      | 1          | 2         | 3          |
    |----------------|--------|------------|-----------|------------|
    | name           | none   | obstacle   | vehicle   | boundary   |

    Names: ``dsbp_env.collision_name(code)`` (also ``env.unwrapped.collision_name``) and
    ``env.unwrapped.agent_name(index)`` (None for -1).

    ## Pickling

    The env pickles (``pickle``, ``cloudpickle``, ``copy.deepcopy``) before and after
    ``render()``: the renderer drops its pygame surfaces and module and rebuilds them on the
    next render; a copy continues the episode identically (same state and generator).

    ## Arguments

    ``parallel_env(scenario="intersection", render_mode=None, config=None, **config_kwargs)``

    * ``scenario``: a built-in name (``dsbp_env.BUILTIN_SCENARIOS``), a path to a scenario
      JSON file, a ``Scenario``, ``"procedural"`` (a new procedural scenario with
      ``n_vehicles`` cars and ``n_obstacles`` obstacles per reset) or a callable
      ``rng -> Scenario`` (a new scenario per reset; always the same number of cars).
    * ``render_mode``: ``None``, ``"rgb_array"`` (``render()`` returns an H×W×3 uint8 frame)
      or ``"human"`` (a pygame window, refreshed at every step).
    * ``config``: an ``EnvConfig`` or dict; ``config_kwargs`` override single keys (see
      ``EnvConfig`` for all keys and units; an unknown key raises a ValueError).

    ## Version History

    * v1: numeric infos with fixed keys and types (collision codes, ``collided_with``
      index, flat ``reward_<term>`` floats); actions for finished cars ignored
      (``strict_actions``); ``max_cycles`` alias; ``observation_spaces`` / ``action_spaces``
      dicts; finite state bounds; ``action_type="normalized"`` is the default (see
      CHANGELOG.md).
    * v0: initial version.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - PettingZoo's convention
        "render_modes": ["human", "rgb_array"],
        "name": "dsbp_v1",
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: ScenarioLike = "intersection",
        render_mode: str | None = None,
        config: EnvConfig | Mapping[str, Any] | None = None,
        **config_kwargs: Any,
    ) -> None:
        self.config = _make_config(config, config_kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got "
                f"{render_mode!r}"
            )
        self.render_mode = render_mode
        fps = 1.0 / self.config.control_period
        self.metadata = {
            **type(self).metadata,
            "render_fps": round(fps) if math.isclose(fps, round(fps)) else fps,
        }
        self._source = ScenarioSource(scenario, self.config)
        template = self._source.template
        cfg = self.config
        self.possible_agents: list[AgentID] = [f"car_{i}" for i in range(template.n_vehicles)]
        self._index: dict[AgentID, int] = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[AgentID] = []
        self._action_type = self._make_action_type(template)
        x0, y0, x1, y1 = template.bounds
        limits = Limits(
            speed=float(self._action_type.high[:, 1].max()),
            distance=float(math.hypot(x1 - x0, y1 - y0)),
        )
        self._obs = ObservationBuilder(cfg, limits)
        self.observation_spaces: dict[AgentID, spaces.Box] = {
            a: self._obs.space() for a in self.possible_agents
        }
        self.action_spaces: dict[AgentID, spaces.Box] = {
            a: self._action_type.space(i) for i, a in enumerate(self.possible_agents)
        }
        n = template.n_vehicles
        self.state_space = _state_space(template, limits, n)
        self.np_random: np.random.Generator | None = None
        self.np_random_seed: int | None = None
        self.world: World | None = None
        if not self._source.is_drawn:
            self.world = self._make_world(template)
        self._live = np.zeros(0, dtype=np.int64)
        self._is_live = np.zeros(n, dtype=bool)
        self._distance = np.zeros(n)
        self._steps = 0
        self._started = False
        self._overlays: tuple[Any, ...] = ()
        self._renderer: Any = None
        self._lidar_ends: FloatArray | None = None

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: AgentID) -> spaces.Box:
        """The (same) observation ``Box`` of ``agent`` on every call."""
        return self.observation_spaces[self._check_agent(agent)]

    def action_space(self, agent: AgentID) -> spaces.Box:
        """The (same) action ``Box`` of ``agent`` on every call."""
        return self.action_spaces[self._check_agent(agent)]

    @property
    def action_type(self) -> ActionType:
        """The ``ActionType`` (``PhysicalAction`` / ``NormalizedAction``) of the current
        scenario's cars: ``to_physical`` / ``from_physical`` map actions and commands."""
        return self._action_type

    @staticmethod
    def collision_name(code: int) -> str:
        """The name of an ``info["collision"]`` code (see ``dsbp_env.collision_name``)."""
        return collision_name(code)

    def agent_name(self, index: int) -> str | None:
        """The agent name of an ``info["collided_with"]`` index (None for -1)."""
        if index == NO_AGENT:
            return None
        if isinstance(index, bool) or not 0 <= index < len(self.possible_agents):
            raise ValueError(
                f"no agent index {index!r}; indices are -1 (none) or 0 .. "
                f"{len(self.possible_agents) - 1}"
            )
        return self.possible_agents[index]

    def _check_agent(self, agent: AgentID) -> AgentID:
        if agent not in self._index:
            raise ValueError(f"unknown agent {agent!r}; possible agents: {self.possible_agents}")
        return agent

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode (the template before the first reset)."""
        return self.world.scenario if self.world is not None else self._source.template

    def observation_table(self) -> str:
        """The observation layout of this configuration as a Markdown table."""
        return self._obs.table()

    # ------------------------------------------------------------------ episode
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[AgentID, np.ndarray], dict[AgentID, dict[str, Any]]]:
        """Start an episode; ``seed`` re-seeds ``np_random`` (options are accepted, unused)."""
        seed = checked_seed(seed)  # NumPy integers too
        if seed is not None or self.np_random is None:
            self.np_random, self.np_random_seed = seeding.np_random(seed)
        rng = self.np_random
        if self._source.is_drawn:
            scenario = self._source.draw(rng)
            self._check_limits(scenario)
            self.world = self._make_world(scenario)
            if self._renderer is not None:
                self._renderer.close()
                self._renderer = None
        world = self.world
        assert world is not None
        cfg = self.config
        speeds = world.nominal_speed if cfg.start_speed == "nominal" else np.zeros(world.n)
        poses = start_poses(world._core, 0, world.start_poses, world.nominal_speed, cfg, rng)
        world.reset(poses, speeds)
        self.agents = self.possible_agents[:]
        self._started = True
        self._live = np.arange(world.n)
        self._is_live = np.ones(world.n, dtype=bool)
        self._steps = 0
        self._distance = world.goal_distance()
        self._overlays = ()
        obs = self._obs.compute(world, self._live)
        self._remember_lidar()
        observations = dict(zip(self.agents, obs, strict=True))
        dist = self._distance.tolist()
        zeros = [0.0] * len(REWARD_TERMS)
        infos = {
            a: agent_info(NO_COLLISION, NO_AGENT, False, dist[i], zeros)
            for i, a in enumerate(self.agents)
        }
        if self.render_mode == "human":
            self.render()
        return observations, infos

    def step(
        self, actions: Mapping[AgentID, Any]
    ) -> tuple[
        dict[AgentID, np.ndarray],
        dict[AgentID, float],
        dict[AgentID, bool],
        dict[AgentID, bool],
        dict[AgentID, dict[str, Any]],
    ]:
        """Apply ``actions`` for one control period; returns PettingZoo's five dicts."""
        world = self.world
        if world is None or not self._started:
            raise RuntimeError("call reset() before step()")
        if not self.agents:  # episode over: empty dicts (as supersuit's black_death expects)
            self._apply_actions(actions)
            return {}, {}, {}, {}, {}
        self._apply_actions(actions)
        live = self._live
        self._steps += 1
        tr = step_batch(
            world._core,
            self.config,
            self._obs,
            self._is_live[None],
            self._distance[None],
            np.array([self._steps]),
            _ONE_WORLD,
        )
        world.record_trail()
        self._distance = tr.distance[0]
        self._remember_lidar()
        terminated = tr.terminated[0, live]
        truncated = tr.truncated[0, live]
        dicts = self._step_dicts(tr, live, terminated, truncated)
        done = terminated | truncated
        if done.any():
            keep = ~done
            self.agents = [a for a, k in zip(self.agents, keep.tolist(), strict=True) if k]
            self._live = live[keep]
            self._is_live[live[done]] = False
        if self.render_mode == "human":
            self.render()
        return dicts

    def _step_dicts(
        self, tr: Any, live: np.ndarray, terminated: np.ndarray, truncated: np.ndarray
    ) -> tuple[
        dict[AgentID, np.ndarray],
        dict[AgentID, float],
        dict[AgentID, bool],
        dict[AgentID, bool],
        dict[AgentID, dict[str, Any]],
    ]:
        """PettingZoo's five dicts of one step's ``tr`` for the cars ``live`` (before those
        that ended are dropped)."""
        world = self.world
        assert world is not None
        agents = self.agents
        observations = dict(zip(agents, tr.obs[0, live], strict=True))
        rewards = dict(zip(agents, tr.rewards[0, live].tolist(), strict=True))
        terminations = dict(zip(agents, terminated.tolist(), strict=True))
        truncations = dict(zip(agents, truncated.tolist(), strict=True))
        kinds = world.collision[live].tolist()
        others = world.collided_with[live].tolist()
        dist = self._distance[live].tolist()
        rows = tr.terms[0, live].tolist()
        goals = world.finished[live].tolist()
        infos = {
            a: agent_info(kinds[j], others[j], goals[j], dist[j], rows[j])
            for j, a in enumerate(agents)
        }
        return observations, rewards, terminations, truncations, infos

    def _apply_actions(self, actions: Mapping[AgentID, Any]) -> None:
        """Validate, clip and hold the commands of the agents named in ``actions``."""
        if not isinstance(actions, Mapping):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        world = self.world
        assert world is not None
        alive = self._is_live
        idx: list[int] = []
        rows: list[Any] = []
        for agent, action in actions.items():
            i = self._index.get(agent)
            if i is None:
                raise ValueError(
                    f"action for unknown agent {agent!r}; possible agents: {self.possible_agents}"
                )
            if not alive[i]:
                if self.config.strict_actions:
                    raise ValueError(
                        f"action for agent {agent!r}, which is no longer alive (terminated or "
                        "truncated); send actions only for the agents in env.agents"
                    )
                continue
            if action is None:
                continue
            idx.append(i)
            rows.append(action)
        if not rows:
            return
        try:
            arr = np.array(rows, dtype=np.float64)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.shape != (len(rows), 2):
            for i, a in zip(idx, rows, strict=True):
                shape = np.shape(a) if not isinstance(a, str) else "str"
                if shape != (2,):
                    raise ValueError(
                        f"action for agent {self.possible_agents[i]!r} must have shape (2,) "
                        f"(steer, speed), got {a!r}"
                    )
            raise ValueError(f"actions must be numbers of shape (2,), got {rows!r}")
        finite = np.isfinite(arr).all(axis=1)
        if not finite.all():
            j = int(np.argmin(finite))
            raise ValueError(
                f"action for agent {self.possible_agents[idx[j]]!r} is not finite: "
                f"{arr[j].tolist()}"
            )
        ix = np.array(idx)
        arr = self._action_type.to_physical(arr, ix)
        world.steer_command[ix] = arr[:, 0]
        world.speed_command[ix] = arr[:, 1]

    def state(self) -> np.ndarray:
        """Global state ``(13 n + 1,)`` float32: per car (in ``possible_agents`` order)
        X [m], Y [m], cos θ, sin θ, v_x [m/s], v_y [m/s], r [rad/s], δ [rad], goal x [m],
        goal y [m], alive, crashed, finished (flags 0/1); then the elapsed fraction
        ``steps / max_steps``. Clipped to ``state_space``: positions within the scenario
        bounds widened by their diagonal, speeds ±2 V, yaw rate ±10 rad/s, steer ±π/2 (out of
        reach for a fixed scenario)."""
        world = self.world
        if world is None:
            raise RuntimeError("call reset() before state()")
        s = world.states
        block = np.column_stack(
            (
                s[:, 0],
                s[:, 1],
                np.cos(s[:, 2]),
                np.sin(s[:, 2]),
                s[:, 3],
                s[:, 4],
                s[:, 5],
                world.steer,
                world.goal[:, 0],
                world.goal[:, 1],
                world.alive,
                world.crashed,
                world.finished,
            )
        )
        frac = min(self._steps / self.config.max_steps, 1.0)
        state = np.append(block.ravel(), frac).astype(np.float32)
        space = self.state_space
        return np.clip(state, space.low, space.high)

    # ------------------------------------------------------------------ rendering
    def set_overlays(self, overlays: Sequence[Any]) -> None:
        """Drawings (``PathOverlay`` / ``TreeOverlay``) shown by the following renders.

        A policy hands planned paths or trees here; ``reset`` clears them.
        """
        from dsbp_env.render.overlays import PathOverlay, TreeOverlay

        items = tuple(overlays)
        for ov in items:
            if not isinstance(ov, PathOverlay | TreeOverlay):
                raise TypeError(
                    f"overlays must be PathOverlay or TreeOverlay objects, got {type(ov).__name__}"
                )
        self._overlays = items

    def render(self) -> np.ndarray | None:
        """rgb_array: the current frame (H, W, 3) uint8; human: show it and return None."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "You are calling render method without specifying any render mode. You can "
                "specify the render_mode at initialization, e.g. "
                'dsbp_env.parallel_env(scenario=..., render_mode="rgb_array")'
            )
            return None
        frame = self._frame()
        if self.render_mode == "human":
            self._renderer.show(frame)
            return None
        return frame

    def _frame(self) -> np.ndarray:
        from dsbp_env.render.renderer import Renderer

        world = self.world
        if world is None:
            raise RuntimeError("call reset() before render()")
        cfg = self.config
        if self._renderer is None:
            self._renderer = Renderer(world.scenario, cfg.render_width, cfg.render_height)
        parked = world.finished & (world.goal_policy == "park")
        gone = (world.finished & ~parked) | (world.crashed & (world.wreck_policy == "remove"))
        caption = f"{world.scenario.name}  t = {world.time:.1f} s  step {self._steps}"
        return self._renderer.draw(
            world.states[:, :3],
            alive=world.alive | parked,
            trails=world.trails(),
            lidar_endpoints=self._lidar_ends if cfg.render_lidar else None,
            overlays=self._overlays,
            caption=caption,
            reached=gone,
        )

    def _remember_lidar(self) -> None:
        """Keep the beam end points of the last scan for drawing (only if they are drawn)."""
        scan = self._obs.last_scan
        if not self.config.render_lidar or not self._obs.has_lidar or scan is None:
            return
        world = self.world
        assert world is not None
        ends = np.repeat(world.states[:, None, :2], scan.shape[2], axis=1)
        ends[self._live] = world.lidar_endpoints(
            scan[0, self._live], self._live, self.config.lidar_fov
        )
        self._lidar_ends = ends

    def close(self) -> None:
        """Close the render window (if any)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ helpers
    def _make_world(self, scenario: Scenario) -> World:
        cfg = self.config
        return World(
            scenario,
            substep=cfg.substep,
            integrator=cfg.integrator,
            wreck_policy=cfg.wreck_policy,
            trail_length=cfg.trail_length,
            goal_policy=cfg.goal_policy,
        )

    def _make_action_type(self, scenario: Scenario) -> ActionType:
        return make_action_type(self.config.action_type, [v.params for v in scenario.vehicles])

    def _check_limits(self, scenario: Scenario) -> None:
        action_type = self._make_action_type(scenario)
        if self.config.action_type == "physical" and not action_type.same_bounds(self._action_type):
            raise ValueError(
                f"scenario {scenario.name!r} has other steer/speed limits than the env's action "
                "spaces; a scenario factory must keep the VehicleParams limits fixed"
            )
        self._action_type = action_type


def _state_bounds(scenario: Scenario, limits: Limits) -> tuple[FloatArray, FloatArray]:
    """Per-car low / high of the 13 state fields: positions within the scenario bounds
    widened by their diagonal D, speeds within ±2 V, yaw rate ±10 rad/s, steer ±π/2."""
    x0, y0, x1, y1 = scenario.bounds
    d, v = limits.distance, 2.0 * limits.speed
    lo = [x0 - d, y0 - d, -1, -1, -v, -v, -10.0, -math.pi / 2, x0 - d, y0 - d, 0, 0, 0]
    hi = [x1 + d, y1 + d, 1, 1, v, v, 10.0, math.pi / 2, x1 + d, y1 + d, 1, 1, 1]
    return np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)


def _state_space(scenario: Scenario, limits: Limits, n: int) -> spaces.Box:
    lo, hi = _state_bounds(scenario, limits)
    return spaces.Box(
        np.append(np.tile(lo, n), 0.0).astype(np.float32),
        np.append(np.tile(hi, n), 1.0).astype(np.float32),
        dtype=np.float32,
    )


def _make_config(
    config: EnvConfig | Mapping[str, Any] | None, overrides: dict[str, Any]
) -> EnvConfig:
    if config is None:
        base: dict[str, Any] = {}
    elif isinstance(config, EnvConfig):
        base = config.to_dict()
        base["observations"] = config.observations
    elif isinstance(config, Mapping):
        base = dict(config)
    else:
        raise ConfigError(
            f"config must be an EnvConfig, a dict or None, got {type(config).__name__}"
        )
    if "max_cycles" in overrides:  # an override of the alias replaces the base's max_steps
        base.pop("max_steps", None)
    return EnvConfig.from_dict({**base, **overrides})


def parallel_env(
    scenario: ScenarioLike = "intersection", render_mode: str | None = None, **config: Any
) -> DSBPParallelEnv:
    """The PettingZoo parallel env (see ``DSBPParallelEnv`` for the full specification)."""
    return DSBPParallelEnv(scenario=scenario, render_mode=render_mode, **config)


def raw_env(
    scenario: ScenarioLike = "intersection", render_mode: str | None = None, **config: Any
) -> Any:
    """The AEC env without PettingZoo's order-enforcing wrapper (``parallel_to_aec_wrapper``)."""
    from pettingzoo.utils.conversions import parallel_to_aec_wrapper

    return parallel_to_aec_wrapper(parallel_env(scenario, render_mode, **config))


def env(
    scenario: ScenarioLike = "intersection", render_mode: str | None = None, **config: Any
) -> Any:
    """The AEC env: ``parallel_to_aec`` of ``parallel_env`` (with order enforcing)."""
    return parallel_to_aec(parallel_env(scenario, render_mode, **config))
