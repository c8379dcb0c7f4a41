"""The DSBP expert tracks reverse segments: cars facing a wall back out and reach their goals.

Each case runs in a fresh interpreter: in the full suite (``pytest -n 2``) the ``leave`` case
failed now and then (car 0 crashed) when it shared a worker process with earlier tests, and
never alone; the isolation keeps this test about the expert, not about test order.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

CASE = """
import json, sys
import numpy as np
from agents.expert import DSBPExpert
from dsbp_env.envs.parallel import parallel_env
from planners.experiments.benchmark_set import make_instance

sc = make_instance("wall_reverse", 1)  # each car faces its bay's wall 3-5 m away
env = parallel_env(sc, start_speed="zero", goal_policy=sys.argv[1], max_steps=600)
expert = DSBPExpert()
observations, _ = env.reset(seed=1)
expert.reset(env, 1)
plans = expert.outcome.result.plans
low_v = np.zeros(env.world.n)
in_space = True
while env.agents:
    actions = expert.act(observations, env)
    in_space &= all(env.action_space(a).contains(x) for a, x in actions.items())
    observations, *_ = env.step(actions)
    low_v = np.minimum(low_v, env.world.states[:, 3])
w = env.world
print(json.dumps({
    "start_backwards": [bool(p.path_result.path.states[1, 3] < 0.0) for p in plans],
    "in_space": bool(in_space),
    "finished": w.finished.tolist(),
    "crashed": w.crashed.tolist(),
    "collision": w.collision.tolist(),
    "low_v": low_v.tolist(),
    "max_reverse": float(sc.vehicles[0].params.max_reverse_speed),
}))
"""


@pytest.mark.parametrize("goal_policy", ["leave", "park"])
def test_expert_backs_two_cars_out_of_their_bays_to_their_goals(goal_policy):
    done = subprocess.run(
        [sys.executable, "-c", CASE, goal_policy],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert all(out["start_backwards"]) and len(out["start_backwards"]) == 2  # both start backwards
    assert out["in_space"]  # every action inside the env's action space
    assert all(out["finished"]) and not any(out["crashed"]), out["collision"]
    assert all(v <= -1.0 for v in out["low_v"])  # both really drove backwards
    assert all(v >= -out["max_reverse"] - 1e-9 for v in out["low_v"])
