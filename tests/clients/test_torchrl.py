"""TorchRL's PettingZooWrapper over the parallel env: specs check, and rollouts where the
episode ends with the first car (default) or with the last one (done_on_any=False)."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import dsbp_env  # noqa: E402
from dsbp_env.envs.infos import COLLISION_KIND_NAMES, INFO_KEYS  # noqa: E402


def test_wrapper_specs_and_default_rollout() -> None:
    env = PettingZooWrapper(dsbp_env.parallel_env("intersection", max_steps=40), seed=0)
    check_env_specs(env, seed=0)
    assert set(env.observation_spec["car", "info"].keys()) == set(INFO_KEYS)
    td = env.rollout(40, break_when_any_done=True)
    done_any = td["next", "car", "done"].squeeze(-1).any(-1)
    # default done_on_any: the episode ends at the first step where any car is done
    assert td["next", "done"].squeeze(-1).tolist() == done_any.tolist()
    assert int(td["next", "done"].sum()) <= 1
    env.close()


def test_rollout_until_the_last_car_with_done_on_any_false() -> None:
    env = PettingZooWrapper(
        dsbp_env.parallel_env("intersection", max_steps=80),
        seed=1,
        use_mask=True,
        done_on_any=False,
    )
    check_env_specs(env, seed=1)
    td = env.rollout(200, break_when_any_done=False)  # actions for finished cars are sent too
    car_done = td["next", "car", "done"].squeeze(-1)
    env_done = td["next", "done"].squeeze(-1)
    assert bool(env_done.any())
    assert torch.equal(env_done, car_done.all(-1))  # the episode ends with the last car
    assert bool((car_done.any(-1) & ~car_done.all(-1)).any())  # some cars finished earlier
    mask = td["next", "car", "mask"]  # False from the step on which a car finishes
    finished_before = ~td["car", "mask"]
    assert bool(finished_before.any())
    assert not bool(mask[finished_before].any())  # a finished car stays masked
    rewards = td["next", "car", "reward"].squeeze(-1)
    assert float(rewards[finished_before].abs().sum()) == 0.0  # and earns nothing more
    assert float(rewards[~mask & ~finished_before].abs().min()) > 0  # its last reward counts
    info = td["next", "car", "info"]
    assert set(info["collision"][mask].long().unique().tolist()) <= set(
        range(len(COLLISION_KIND_NAMES))
    )
    assert int(info["collided_with"].min()) >= -1 and int(info["collided_with"].max()) < 4
    env.close()
