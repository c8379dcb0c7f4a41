"""``DSBPExpert``: the DSBP planner as an expert driver of ``DSBPParallelEnv``.

At ``reset`` it plans every car with DSBP from the cars' TRUE initial states and speeds
(privileged information: ``env.world``), with safety margins meant to cover the tracking
error (``ExpertConfig.obstacle_margin`` / ``vehicle_margin``). At every ``act`` it tracks each
live car's timed trajectory in the env's own dynamics (steer-rate limit, acceleration and
braking limits) with :class:`agents.expert.tracker.PathTracker`: pure pursuit (or Stanley)
on the path, speed from the VT profile with feedback on the progress along the path.

Verification (``verify``, default on). The planner's cars hold their speed and may jump their
steering angle; the env's cannot. So every DSBP plan is first driven by this same tracker in a
copy of the env's physics (:mod:`agents.expert.prediction`) with footprints grown by
``verify_clearance``. A plan whose prediction has a collision or a car that does not arrive is
rejected, and DSBP is called again (:func:`agents.expert.planning.plan_with_retries`: new
seed; larger obstacle margin and a slower plan for a car that hit an obstacle, larger vehicle
margin after a car-car hit). If no attempt passes, the best one is used.

Replanning (``replan``). With verification, the safety margin of the plan is the verified
clearance around the PREDICTED motion; a car's tracking error is measured against that
prediction at the same time step: sideways ``|e| + (length / 2) |sin(heading error)|``, in
all ``hypot(along, e) + (length / 2) |sin(heading error)|`` (``along``: the timing slip along
the predicted heading), and the heading error. When one exceeds ``replan_fraction *
verify_clearance`` (heading: ``max_heading_error``), or a car is still driving after its
predicted arrival, the expert replans ALL the cars still driving, from their current states
and speeds, with finished cars left out and wrecks as obstacles (at most every
``replan_cooldown`` seconds, ``max_replans`` times per episode). Without verification the
errors are taken from the plan itself (cross-track, heading and ``s - s_ref(t)``) against
``replan_fraction`` of the planner margins. A car without a timed trajectory (planning failed
even after the retries) is held at rest and triggers a new plan after the cool-down.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.expert.config import ExpertConfig
from agents.expert.planning import (
    PlanOutcome,
    PlanRequest,
    RetryHint,
    plan_request,
    plan_with_retries,
)
from agents.expert.prediction import Prediction, Predictor
from agents.expert.tracker import PathTracker, TrackingErrors, TrackingReference
from agents.policies.actions import agent_indices, physical_to_env
from agents.policies.protocol import Actions, BasePolicy, Observations, live_agents
from dsbp_env._util.types import BoolArray, FloatArray, IntArray
from dsbp_env.core.world import World
from dsbp_env.envs.action_types import ActionType
from dsbp_env.envs.parallel import DSBPParallelEnv
from planners.dsbp import DSBPResult
from planners.steer import wrap_angle
from planners.timed_trajectory import TimedTrajectory


class DSBPExpert(BasePolicy):
    """Plans with DSBP at reset, tracks the timed trajectories, replans on large deviations.

    ``act`` without a ``reset`` for the current episode (as ``dsbp_env.record_episode``
    drives a plain callable) plans first, seeded with ``config.seed``.

    Args:
        config: an ``ExpertConfig``, a dict of its fields, or None (defaults).
        **overrides: single ``ExpertConfig`` fields (unknown names raise a ValueError).

    Attributes after ``reset``: ``outcome`` (the last ``PlanOutcome``: request, DSBP result),
    ``stats`` (decisions, replans, planning and total compute seconds of the episode),
    ``replan_log`` (per replan: env time [s], the triggering car and why).
    """

    name = "dsbp"

    def __init__(
        self, config: ExpertConfig | dict[str, Any] | None = None, **overrides: Any
    ) -> None:
        if config is None:
            cfg = ExpertConfig()
        elif isinstance(config, ExpertConfig):
            cfg = config
        elif isinstance(config, dict):
            cfg = ExpertConfig.from_dict(config)
        else:
            raise TypeError(
                f"config must be an ExpertConfig, a dict or None, got {type(config).__name__}"
            )
        self.config = cfg.replace(**overrides) if overrides else cfg
        self.rng = np.random.default_rng(self.config.seed)
        self.outcome: PlanOutcome | None = None
        self.stats: dict[str, float] = {}
        self.replan_log: list[dict[str, Any]] = []
        self._tracker: PathTracker | None = None
        self._row = np.zeros(0, dtype=np.int64)  # world car -> reference row (-1: no plan)
        self._cars = np.zeros(0, dtype=np.int64)  # reference row -> world car
        self._t_plan = 0.0  # env time at which the current plan starts [s]
        self._last_replan = -np.inf
        self._paths: dict[int, FloatArray] = {}
        self._trees: dict[int, FloatArray] = {}
        self._predictor: Predictor | None = None
        self._prediction: Prediction | None = None
        self._errors: TrackingErrors | None = None
        self._world: World | None = None  # the world of the planned episode
        self._last_time = 0.0  # env time of the last reset or act [s]
        self._last_alive = np.zeros(0, dtype=bool)  # cars alive then (they never come back)

    # ------------------------------------------------------------------ protocol
    def reset(self, env: DSBPParallelEnv, seed: int | None = None) -> None:
        """Plan every car of the episode ``env`` has just started (true initial states)."""
        world = _world(env)
        self._world, self._last_time, self._last_alive = world, world.time, world.alive.copy()
        self.rng = np.random.default_rng(self.config.seed if seed is None else seed)
        self.stats = {
            "decisions": 0,
            "replans": 0,
            "plan_seconds": 0.0,
            "act_seconds": 0.0,
            "plan_attempts": 0,
        }
        self.replan_log = []
        self._last_replan = -np.inf
        self._paths, self._trees = {}, {}
        self._prediction, self._errors = None, None
        t0 = time.perf_counter()
        self._plan(world, np.flatnonzero(world.alive), env)
        self.stats["act_seconds"] += time.perf_counter() - t0
        self._publish(env)

    def act(self, observations: Observations, env: DSBPParallelEnv) -> Actions:
        """(steer, speed) for every live car, in ``env``'s action space."""
        agents = live_agents(observations, env)
        if not agents:
            return {}
        world = _world(env)
        if (
            self.outcome is None
            or world is not self._world
            or world.time < self._last_time
            or np.any(world.alive & ~self._last_alive)
        ):
            self.reset(env)  # a new episode that nobody announced (e.g. record_episode)
        self._last_time, self._last_alive = world.time, world.alive.copy()
        t0 = time.perf_counter()
        idx = agent_indices(env, agents)
        steer, speed = self._commands(world, idx, env)
        self.stats["decisions"] += 1
        self.stats["act_seconds"] += time.perf_counter() - t0
        physical = np.column_stack((steer, speed))
        return dict(zip(agents, physical_to_env(env, idx, physical), strict=True))

    def overlays(self) -> Sequence[Any]:
        """``PathOverlay`` of every car's planned path (and ``TreeOverlay`` of its IRRT tree
        when ``config.draw_trees``), in the car's colour."""
        from dsbp_env.render.overlays import PathOverlay, TreeOverlay

        items: list[Any] = []
        if self.config.draw_trees:
            items += [
                TreeOverlay(seg, width=1, vehicle=int(i))
                for i, seg in self._trees.items()
                if seg.size
            ]
        items += [PathOverlay(p, width=2, vehicle=int(i)) for i, p in self._paths.items()]
        return tuple(items)

    @property
    def trajectories(self) -> dict[int, TimedTrajectory]:
        """The timed trajectory currently tracked by each world car (plan time 0 = the env
        time of the plan, ``plan_time``)."""
        if self.outcome is None:
            return {}
        plans = self.outcome.result.plans
        cars = self.outcome.request.cars
        return {int(cars[j]): p.timing for j, p in enumerate(plans) if p.timing is not None}

    @property
    def plan_time(self) -> float:
        """Env time [s] at which the current plan starts."""
        return self._t_plan

    # ------------------------------------------------------------------ internals
    def _plan(self, world: World, cars: IntArray, env: DSBPParallelEnv) -> None:
        """Plan ``cars`` from their current states (verified if configured); new tracker."""
        cfg = self.config
        request = plan_request(world, cars)
        evaluate = None
        if cfg.verify:
            if self._predictor is None or not self._predictor.matches(world):
                self._predictor = Predictor(world, env.config.n_substeps, cfg.verify_clearance)
            steps_left = env.config.max_steps - round(world.time / env.config.control_period)

            def evaluate(result: DSBPResult) -> tuple[bool, tuple[float, ...], Any, RetryHint]:
                self._install(world, request, result)
                pred = self._predict(world, env, steps_left)
                static = pred.static_crashes()
                slow = tuple(int(j) for j in np.flatnonzero(static[request.cars]))
                hint = RetryHint(
                    1.5 if slow else 1.0, 1.5 if pred.collided("vehicle") else 1.0, slow
                )
                return pred.success, (float(pred.n_finished),), pred, hint

        outcome = plan_with_retries(request, cfg, self.rng, evaluate)
        self.outcome = outcome
        self.stats["plan_seconds"] += outcome.seconds
        self.stats["plan_attempts"] += outcome.attempts
        self._install(world, request, outcome.result)
        self._prediction = (
            outcome.evaluation if isinstance(outcome.evaluation, Prediction) else None
        )
        self._last_replan = world.time
        for j, p in enumerate(outcome.result.plans):
            car = int(request.cars[j])
            self._paths.pop(car, None)
            if p.timing is not None:
                self._paths[car] = np.asarray(p.timing.path.positions)
            if p.path_result is not None and p.path_result.tree.n_nodes >= 2:
                self._trees[car] = p.path_result.tree.segments()

    def _install(self, world: World, request: PlanRequest, result: DSBPResult) -> None:
        """Make ``result`` the tracked plan, starting now."""
        self._t_plan = world.time
        timed = [
            (int(request.cars[j]), p.timing)
            for j, p in enumerate(result.plans)
            if p.timing is not None
        ]
        self._row = np.full(world.n, -1, dtype=np.int64)
        for j, (car, _) in enumerate(timed):
            self._row[car] = j
        self._cars = np.array([c for c, _ in timed], dtype=np.int64)
        if not timed:
            self._tracker = None
            return
        cfg = self.config
        params = [world.params[c] for c, _ in timed]
        self._tracker = PathTracker(
            TrackingReference.from_trajectories([tt for _, tt in timed]),
            wheelbase=np.array([p.wheelbase for p in params]),
            understeer=np.array([p.understeer_gradient for p in params]),
            lf=np.array([p.lf for p in params]),
            max_steer=np.array([p.max_steer for p in params]),
            max_speed=np.array([p.max_speed for p in params]),
            max_reverse_speed=np.array([p.max_reverse_speed for p in params]),
            steering=cfg.steering,
            lookahead_time=cfg.lookahead_time,
            lookahead_min=cfg.lookahead_min,
            stanley_gain=cfg.stanley_gain,
            steer_preview=cfg.steer_preview,
            progress_gain=cfg.progress_gain,
            speed_preview=cfg.speed_preview,
            end_speed=cfg.end_speed,
        )

    def _predict(self, world: World, env: DSBPParallelEnv, steps_left: int) -> Prediction:
        """Drive the installed plan in the predictor's copy of the physics."""
        assert self._predictor is not None
        tracker = self._tracker.copy() if self._tracker is not None else None
        horizon = steps_left
        if tracker is not None:
            plan_steps = (
                float(tracker.ref.t_end.max()) + self.config.end_horizon
            ) / env.config.control_period
            horizon = min(steps_left, int(np.ceil(plan_steps)))
        action_type = env.unwrapped.action_type

        def commands(
            states: FloatArray, live: BoolArray, t: float
        ) -> tuple[FloatArray, FloatArray]:
            steer, speed, _ = self._all_commands(tracker, world, states, t)
            return _env_roundtrip(action_type, steer, speed)

        return self._predictor.run(world, commands, 0.0, horizon)

    def _all_commands(
        self, tracker: PathTracker | None, world: World, states: FloatArray, t: float
    ) -> tuple[FloatArray, FloatArray, TrackingErrors | None]:
        """Physical (steer, speed) (n,) of every world car at plan time ``t`` [s] (cars
        without a plan: (0, 0)), and the tracking errors of the planned cars."""
        steer = np.zeros(world.n)
        speed = np.zeros(world.n)
        if tracker is None:
            return steer, speed, None
        rows_states = states[self._cars]
        tt = np.full(self._cars.size, t)
        errors = tracker.errors(rows_states, tt)
        st, sp = tracker.commands(rows_states, tt, errors)
        steer[self._cars], speed[self._cars] = st, sp
        return steer, speed, errors

    def _commands(
        self, world: World, idx: IntArray, env: DSBPParallelEnv
    ) -> tuple[FloatArray, FloatArray]:
        """Physical (steer, speed) of world cars ``idx``; replans first if needed."""
        reason = self._replan_reason(world, idx)
        if reason is not None:
            self.replan_log.append({"time": world.time, **reason})
            self.stats["replans"] += 1
            self._plan(world, idx, env)
            self._publish(env)
        steer, speed, errors = self._all_commands(
            self._tracker, world, world.states, world.time - self._t_plan
        )
        self._errors = errors
        return steer[idx], speed[idx]

    def _replan_reason(self, world: World, idx: IntArray) -> dict[str, Any] | None:
        """Why the live cars ``idx`` need a new plan now (None: they do not)."""
        cfg = self.config
        if not cfg.replan or self.stats["replans"] >= cfg.max_replans:
            return None
        if world.time - self._last_replan < cfg.replan_cooldown - 1e-9:
            return None
        rows = self._row[idx]
        if np.any(rows < 0):
            return {"car": int(idx[np.argmax(rows < 0)]), "why": "no plan"}
        half = 0.5 * world.length[idx]
        if self._prediction is not None:
            k = round((world.time - self._t_plan) / (world.h * self._predictor.n_substeps))
            ref, ref_alive = self._prediction.at(k)
            late = ~ref_alive[idx]
            if np.any(late):  # predicted to have reached its goal by now
                return {"car": int(idx[np.argmax(late)]), "why": "late"}
            d = world.states[idx, :2] - ref[idx, :2]
            th = ref[idx, 2]
            along = d[:, 0] * np.cos(th) + d[:, 1] * np.sin(th)
            cross = -d[:, 0] * np.sin(th) + d[:, 1] * np.cos(th)
            h = wrap_angle(world.states[idx, 2] - th)
            limit = cfg.replan_fraction * cfg.verify_clearance
            side = np.abs(cross) + half * np.abs(np.sin(h))
            total = np.hypot(along, cross) + half * np.abs(np.sin(h))
            checks = (
                ("cross_track", side > limit, side),
                ("timing", total > limit, total),
                ("heading", np.abs(h) > cfg.max_heading_error, np.abs(h)),
            )
        else:
            if self._tracker is None:
                return None
            t = np.full(self._cars.size, world.time - self._t_plan)
            errors = self._tracker.errors(world.states[self._cars], t)
            e, h, p = errors.cross_track[rows], errors.heading[rows], errors.progress[rows]
            side = np.abs(e) + half * np.abs(np.sin(h))
            total = np.hypot(p, e) + half * np.abs(np.sin(h))
            checks = (
                ("cross_track", side > cfg.replan_fraction * cfg.obstacle_margin, side),
                ("timing", total > cfg.replan_fraction * cfg.vehicle_margin, total),
                ("heading", np.abs(h) > cfg.max_heading_error, np.abs(h)),
            )
        for why, bad, value in checks:
            if np.any(bad):
                j = int(np.argmax(np.where(bad, value, -np.inf)))
                return {"car": int(idx[j]), "why": why, "value": float(value[j])}
        return None

    def _publish(self, env: DSBPParallelEnv) -> None:
        """Hand the overlays to a rendering env (so recorded videos show the plan)."""
        if env.render_mode is not None:
            env.set_overlays(self.overlays())


def _env_roundtrip(
    action_type: ActionType, steer: FloatArray, speed: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The commands (n,) as the env applies them after ``physical_to_env`` (float32 actions,
    clipped; normalized ones mapped back), so that a prediction matches the env exactly."""
    a = action_type.applied(np.column_stack((steer, speed)))
    return a[:, 0], a[:, 1]


def _world(env: DSBPParallelEnv) -> World:
    world = getattr(env, "world", None)
    if not isinstance(world, World):
        raise TypeError(
            "DSBPExpert needs a dsbp_env DSBPParallelEnv after env.reset() (its .world holds "
            f"the true car states), got {type(env).__name__}"
        )
    return world
