"""agents.marl.torchrl_vector: TorchRL's check_env_specs, and a 50-step random rollout whose
shapes, masks, rewards and states match dsbp_env.vector_env (same_step autoreset) driven by the
same seed and actions, across episode ends and partial resets."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.utils import check_env_specs  # noqa: E402

import dsbp_env  # noqa: E402
from agents.marl.torchrl_vector import GROUP, DSBPTorchRLVectorEnv  # noqa: E402

SCENARIO, B, MAX_STEPS, STEPS, SEED = "obstacle_rich", 4, 40, 50, 3


def test_check_env_specs() -> None:
    env = DSBPTorchRLVectorEnv(SCENARIO, num_envs=B, max_steps=MAX_STEPS)
    check_env_specs(env, seed=0)
    assert env.batch_size == torch.Size([B])


def _rollout() -> tuple[DSBPTorchRLVectorEnv, object]:
    env = DSBPTorchRLVectorEnv(SCENARIO, num_envs=B, max_steps=MAX_STEPS)
    env.set_seed(SEED)
    torch.manual_seed(SEED)
    return env, env.rollout(STEPS, break_when_any_done=False)


def test_rollout_shapes_and_finite_values() -> None:
    env, td = _rollout()
    n, d = env.vector_env.n_agents, env.vector_env.obs_dim
    assert td.batch_size == torch.Size([B, STEPS])
    nxt = td["next"]
    assert nxt[GROUP, "observation"].shape == (B, STEPS, n, d)
    assert td[GROUP, "action"].shape == (B, STEPS, n, 2)
    assert nxt[GROUP, "reward"].shape == (B, STEPS, n, 1)
    assert nxt[GROUP, "done"].shape == (B, STEPS, n, 1)
    assert nxt["done"].shape == (B, STEPS, 1)
    assert nxt["state"].shape == (B, STEPS, 13 * n + 1)
    for key in ((GROUP, "observation"), (GROUP, "reward"), "state"):
        assert bool(torch.isfinite(nxt[key]).all())
    car_done = nxt[GROUP, "done"].squeeze(-1)
    assert torch.equal(car_done, ~nxt[GROUP, "mask"])  # done exactly when masked
    # a world ends with its last car
    assert torch.equal(nxt["done"].squeeze(-1), car_done.all(-1))
    assert torch.equal(nxt["done"], nxt["terminated"] | nxt["truncated"])
    world_done = nxt["done"].squeeze(-1)  # (B, STEPS)
    assert bool(world_done.any(-1).all())  # every world ended at least once (max_steps 40)
    assert bool((world_done.any(0) & ~world_done.all(0)).any())  # and some alone: partial resets
    assert bool((car_done.any(-1) & ~car_done.all(-1)).any())  # some cars ended earlier
    was_done = ~td[GROUP, "mask"]
    assert float(nxt[GROUP, "reward"].squeeze(-1)[was_done].abs().sum()) == 0.0


def test_rollout_equals_the_vector_env() -> None:
    _, td = _rollout()
    vec = dsbp_env.vector_env(SCENARIO, num_envs=B, max_steps=MAX_STEPS, autoreset_mode="same_step")
    obs, _ = vec.reset(seed=SEED)
    for t in range(STEPS):
        np.testing.assert_array_equal(td[GROUP, "observation"][:, t].numpy(), obs)
        np.testing.assert_array_equal(td["state"][:, t].numpy(), vec.state())
        actions = td[GROUP, "action"][:, t].numpy()
        obs, rewards, terms, truncs, infos = vec.step(actions)
        nxt = td["next"][:, t]
        np.testing.assert_array_equal(
            nxt[GROUP, "reward"].squeeze(-1).numpy(), rewards.astype(np.float32)
        )
        ended = infos["_final_obs"]
        final = np.where(ended[:, None, None], infos["final_obs"], obs)
        np.testing.assert_array_equal(nxt[GROUP, "observation"].numpy(), final)
        np.testing.assert_array_equal(nxt["done"].squeeze(-1).numpy(), ended)
        assert nxt[GROUP, "terminated"].squeeze(-1).numpy()[terms].all()  # sticky flags
        assert nxt[GROUP, "truncated"].squeeze(-1).numpy()[truncs].all()
        live = nxt[GROUP, "mask"].numpy()
        np.testing.assert_array_equal(live[~ended], infos["alive"][~ended])
        if not ended.any():  # after an ending, vec.state() is the new episode's
            np.testing.assert_array_equal(nxt["state"].numpy(), vec.state())


def test_stepping_a_done_world_without_reset_is_refused() -> None:
    env = DSBPTorchRLVectorEnv("intersection", num_envs=2, max_steps=2)
    td = env.reset()
    td = env.rand_step(td)
    td = env.rand_step(td["next"].exclude("done", "terminated", "truncated"))
    assert bool(td["next", "done"].all())
    with pytest.raises(RuntimeError, match="world 0 is done"):
        env.rand_step(td["next"])
