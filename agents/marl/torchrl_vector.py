"""A TorchRL ``EnvBase`` over ``dsbp_env.vector_env``: ``batch_size=[B]``, one group of cars.

    from agents.marl.torchrl_vector import DSBPTorchRLVectorEnv
    from torchrl.envs.utils import check_env_specs

    env = DSBPTorchRLVectorEnv("intersection", num_envs=64, max_steps=200)
    env.set_seed(0)
    check_env_specs(env)
    td = env.rollout(100, break_when_any_done=False)   # td batch (64, 100)

The layout follows TorchRL's ``VmasEnv`` (extra ``marl``, TorchRL 0.11):

| key                                   | shape        | dtype   | meaning                       |
|---------------------------------------|--------------|---------|-------------------------------|
| ``("agents", "observation")``         | (B, N, D)    | float32 | per car, as ``vector_env``    |
| ``("agents", "mask")``                | (B, N)       | bool    | car acts in the next step     |
| ``"state"``                           | (B, 13 N + 1)| float32 | ``vector_env.state()``        |
| ``("agents", "action")``              | (B, N, 2)    | float32 | per car, as ``vector_env``    |
| ``("agents", "reward")``              | (B, N, 1)    | float32 | ``vector_env`` rewards        |
| ``("agents", "done" / "terminated" / "truncated")`` | (B, N, 1) | bool | car has ended (sticky) |
| ``"done" / "terminated" / "truncated"`` | (B, 1)     | bool    | world has no alive car left   |

A car that has ended (goal, crash or time limit) stays ``done`` and masked (``mask`` False)
until its world is reset; its observation and reward are then zero and its actions ignored
(``vector_env``'s black death). With ``info=True`` the group also holds ``("agents", "info")``:
``goal_reached`` (bool) and ``collision`` (int64, the env's code) of the last step, per car
(all False / 0 after a reset). A world's episode ends when its last car ends: root ``done``;
``truncated`` if a car of that episode was truncated by the time limit, else ``terminated``.

Resets are TorchRL's: the vector env's own autoreset is never used. A partial reset (the
``"_reset"`` mask, ``(B, 1)``) resets exactly the masked worlds, each continuing its own
random generator, which is what ``vector_env(..., autoreset_mode="same_step")`` does when a
world ends; so for the same seed and actions the rewards of a rollout equal that vector env's
step for step (the tests check it). ``set_seed(s)`` makes the next full reset
``vector_env.reset(seed=s)`` (world b gets seed ``s + b``); later full resets continue each
world's generator; without any seed the first reset draws fresh OS entropy. Stepping a world
that is done without resetting it raises a RuntimeError naming the world.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.marl.extras import require

_common = require("torchrl.envs", "marl")
_data = require("torchrl.data", "marl")
_tensordict = require("tensordict", "marl")
torch = require("torch", "marl")

import dsbp_env  # noqa: E402  (after the optional imports, so a missing library is named first)

TensorDict = _tensordict.TensorDict
Bounded, Categorical, Composite, Unbounded = (
    _data.Bounded,
    _data.Categorical,
    _data.Composite,
    _data.Unbounded,
)
GROUP = "agents"


class DSBPTorchRLVectorEnv(_common.EnvBase):
    """``num_envs`` dsbp worlds as one TorchRL env with ``batch_size=[num_envs]``.

    ``DSBPTorchRLVectorEnv(scenario="intersection", num_envs=1, **config)``: ``scenario`` and
    ``config`` as for ``dsbp_env.vector_env``. The spec layout is the module docstring's.
    """

    def __init__(
        self, scenario: Any = "intersection", num_envs: int = 1, info: bool = False, **config: Any
    ) -> None:
        vec = dsbp_env.vector_env(
            scenario=scenario, num_envs=num_envs, autoreset_mode="next_step", **config
        )
        super().__init__(
            batch_size=torch.Size([vec.num_envs]), device="cpu", allow_done_after_reset=True
        )
        self.vector_env = vec
        self.info = bool(info)
        b, n = vec.num_envs, vec.n_agents
        self._goal = np.zeros((b, n), dtype=bool)
        self._collision = np.zeros((b, n), dtype=np.int64)
        self._pending_seed: int | None = None
        self._ended_term = np.zeros((b, n), dtype=bool)
        self._ended_trunc = np.zeros((b, n), dtype=bool)
        self._last_obs = np.zeros((b, n, vec.obs_dim), dtype=np.float32)
        self._make_specs()

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        vec = self.vector_env
        b, n = vec.num_envs, vec.n_agents
        self.observation_spec = self._observation_spec(b, n)
        self.full_action_spec = Composite(
            {
                GROUP: Composite(
                    {
                        "action": _box(
                            (b, n, 2),
                            np.broadcast_to(vec.action_low, (b, n, 2)),
                            np.broadcast_to(vec.action_high, (b, n, 2)),
                        )
                    },
                    shape=(b, n),
                )
            },
            shape=(b,),
        )
        self.full_reward_spec = Composite(
            {
                GROUP: Composite(
                    {"reward": Unbounded(shape=(b, n, 1), dtype=torch.float32)}, shape=(b, n)
                )
            },
            shape=(b,),
        )
        self.full_done_spec = self._done_spec(b, n)

    def _observation_spec(self, b: int, n: int) -> Any:
        """Per car ``observation``, ``mask`` (and with ``info`` its goal and collision), and
        the world's ``state``."""
        vec = self.vector_env
        obs_space, state_space = vec.observation_space, vec.single_state_space
        group = (b, n)
        cars = {
            "observation": _box((b, n, vec.obs_dim), obs_space.low, obs_space.high),
            "mask": Categorical(2, shape=group, dtype=torch.bool),
        }
        if self.info:
            cars["info"] = Composite(
                {
                    "goal_reached": Categorical(2, shape=group, dtype=torch.bool),
                    "collision": Categorical(4, shape=group, dtype=torch.int64),
                },
                shape=group,
            )
        return Composite(
            {
                GROUP: Composite(cars, shape=group),
                "state": _box((b, state_space.shape[0]), state_space.low, state_space.high),
            },
            shape=(b,),
        )

    @staticmethod
    def _done_spec(b: int, n: int) -> Any:
        """``done`` / ``terminated`` / ``truncated`` per world and per car."""
        flags = ("done", "terminated", "truncated")
        return Composite(
            {
                **{k: Categorical(2, shape=(b, 1), dtype=torch.bool) for k in flags},
                GROUP: Composite(
                    {k: Categorical(2, shape=(b, n, 1), dtype=torch.bool) for k in flags},
                    shape=(b, n),
                ),
            },
            shape=(b,),
        )

    # ------------------------------------------------------------------ TorchRL API
    def _set_seed(self, seed: int | None) -> None:
        self._pending_seed = None if seed is None else int(seed)

    def _reset(self, tensordict: Any = None, **kwargs: Any) -> Any:
        vec = self.vector_env
        worlds = self._worlds_to_reset(tensordict)
        if self._pending_seed is not None or not vec.started:
            obs, _ = vec.reset(seed=self._pending_seed)
            self._pending_seed = None
            self._last_obs = obs
            worlds = np.ones(vec.num_envs, dtype=bool)
        elif worlds.any():
            self._reset_worlds(worlds)
        self._ended_term[worlds] = False
        self._ended_trunc[worlds] = False
        self._goal = np.zeros_like(self._goal)
        self._collision = np.zeros_like(self._collision)
        return self._output(None)

    def _step(self, tensordict: Any) -> Any:
        vec = self.vector_env
        waiting = np.flatnonzero(vec.needs_reset)
        if waiting.size:
            raise RuntimeError(
                f"world {int(waiting[0])} is done: reset it (the '_reset' mask) "
                "before stepping it again"
            )
        actions = tensordict.get((GROUP, "action")).detach().cpu().numpy()
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        self._last_obs = obs
        self._goal, self._collision = infos["goal_reached"], infos["collision"]
        self._ended_term |= terminated
        self._ended_trunc |= truncated
        return self._output(rewards)

    # ------------------------------------------------------------------ helpers
    def _worlds_to_reset(self, tensordict: Any) -> np.ndarray:
        b = self.vector_env.num_envs
        if tensordict is None or "_reset" not in tensordict.keys():
            return np.ones(b, dtype=bool)
        return tensordict.get("_reset").reshape(b).cpu().numpy().astype(bool)

    def _reset_worlds(self, worlds: np.ndarray) -> None:
        """Reset the ``worlds`` (B,) of the vector env from their own generators."""
        self._last_obs = self.vector_env.reset_worlds(worlds, self._last_obs)

    def _output(self, rewards: np.ndarray | None) -> Any:
        vec = self.vector_env
        alive = vec.alive
        car_done = self._ended_term | self._ended_trunc
        ended = ~alive.any(axis=1)
        truncated = ended & self._ended_trunc.any(axis=1)
        group = {
            "observation": torch.from_numpy(self._last_obs.copy()),
            "mask": torch.from_numpy(alive),
            "done": torch.from_numpy(car_done[..., None].copy()),
            "terminated": torch.from_numpy(self._ended_term[..., None].copy()),
            "truncated": torch.from_numpy(self._ended_trunc[..., None].copy()),
        }
        if self.info:
            group["info"] = TensorDict(
                {
                    "goal_reached": torch.from_numpy(np.asarray(self._goal, dtype=bool).copy()),
                    "collision": torch.from_numpy(np.asarray(self._collision, dtype=np.int64)),
                },
                batch_size=alive.shape,
            )
        if rewards is not None:
            group["reward"] = torch.from_numpy(rewards.astype(np.float32)[..., None])
        b, n = alive.shape
        return TensorDict(
            {
                GROUP: TensorDict(group, batch_size=(b, n)),
                "state": torch.from_numpy(vec.state()),
                "done": torch.from_numpy(ended[:, None].copy()),
                "terminated": torch.from_numpy((ended & ~truncated)[:, None].copy()),
                "truncated": torch.from_numpy(truncated[:, None].copy()),
            },
            batch_size=(b,),
        )


def _box(shape: tuple[int, ...], low: Any, high: Any) -> Any:
    """A float32 ``Bounded`` spec (``Unbounded`` if a bound is infinite)."""
    low = np.broadcast_to(np.asarray(low, dtype=np.float32), shape)
    high = np.broadcast_to(np.asarray(high, dtype=np.float32), shape)
    if not (np.isfinite(low).all() and np.isfinite(high).all()):
        return Unbounded(shape=shape, dtype=torch.float32)
    return Bounded(
        torch.from_numpy(low.copy()),
        torch.from_numpy(high.copy()),
        shape=shape,
        dtype=torch.float32,
    )
