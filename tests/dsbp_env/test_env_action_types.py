"""The env's ActionType: spaces, clipping and the physical <-> normalized maps, per car."""

from __future__ import annotations

import numpy as np
import pytest

import dsbp_env
from dsbp_env.envs.action_types import (
    NormalizedAction,
    PhysicalAction,
    make_action_type,
    physical_bounds,
)
from dsbp_env.vehicle.params import VehicleParams

PARAMS = [VehicleParams(), VehicleParams(max_steer=0.4, max_speed=10.0)]


def test_bounds_come_from_each_cars_vehicle_params():
    low, high = physical_bounds(PARAMS)
    np.testing.assert_array_equal(low, [[-0.6, 0.0], [-0.4, 0.0]])
    np.testing.assert_array_equal(high, [[0.6, 20.0], [0.4, 10.0]])
    phys = PhysicalAction.from_params(PARAMS)
    assert phys.space(1).low.tolist() == pytest.approx([-0.4, 0.0])
    assert NormalizedAction.from_params(PARAMS).space(1).high.tolist() == [1.0, 1.0]


@pytest.mark.parametrize("cls", [PhysicalAction, NormalizedAction])
def test_round_trip_and_clipping_vectorised_over_leading_dims(cls):
    at = cls.from_params(PARAMS)
    rng = np.random.default_rng(0)
    physical = rng.uniform(at.low, at.high, size=(5, 2, 2))  # (..., n, 2) with cars=None
    np.testing.assert_allclose(at.to_physical(at.from_physical(physical)), physical, atol=1e-12)
    wild = physical * 3.0 - 1.0
    clipped = at.to_physical(at.clip(at.from_physical(wild)))
    assert (clipped >= at.low - 1e-12).all() and (clipped <= at.high + 1e-12).all()
    # per-car selection: car 1 only
    one = at.from_physical(physical[:, 1], cars=np.full(5, 1))
    np.testing.assert_allclose(one, at.from_physical(physical)[:, 1])


def test_normalized_maps_ends_and_centre_linearly():
    at = NormalizedAction.from_params(PARAMS)
    u = np.array([[-1.0, -1.0], [1.0, 1.0], [0.0, 0.0]])
    np.testing.assert_allclose(
        at.to_physical(u, cars=[1, 1, 1]), [[-0.4, 0.0], [0.4, 10.0], [0.0, 5.0]]
    )
    np.testing.assert_allclose(at.to_physical([[2.0, -3.0]], cars=[0]), [[0.6, 0.0]])
    np.testing.assert_allclose(at.from_normalized([[0.3, 2.0]], cars=[0]), [[0.3, 1.0]])
    np.testing.assert_allclose(
        PhysicalAction.from_params(PARAMS).from_normalized([[0.0, 0.0]], cars=[1]), [[0.0, 5.0]]
    )


def test_reverse_gear_only_changes_the_bounds():
    low, high = physical_bounds(PARAMS)
    low[:, 1] = -5.0  # a reverse option: negative speed bound
    at = NormalizedAction(low, high)
    np.testing.assert_allclose(at.to_physical([[0.0, -1.0]], cars=[0]), [[0.0, -5.0]])
    assert PhysicalAction(low, high).space(0).low[1] == -5.0


def test_bad_bounds_and_names_raise():
    with pytest.raises(ValueError, match="high >= low"):
        PhysicalAction([[0.0, 1.0]], [[0.0, 0.0]])
    with pytest.raises(ValueError, match="unknown action type 'polar'"):
        make_action_type("polar", PARAMS)


@pytest.mark.parametrize("kind", ["physical", "normalized"])
def test_env_applies_its_action_type(kind):
    env = dsbp_env.parallel_env("intersection", action_type=kind)
    env.reset(seed=0)
    at = env.unwrapped.action_type
    assert at.name == kind and at.n == 4
    for i, a in enumerate(env.possible_agents):
        assert env.action_space(a) == at.space(i)
    physical = np.array([[0.3, 7.0], [-0.2, 3.0], [0.0, 0.0], [0.7, 25.0]])
    actions = at.from_physical(physical).astype(np.float32)
    env.step(dict(zip(env.agents, actions, strict=True)))
    applied = at.applied(physical)
    np.testing.assert_array_equal(env.world.steer_command, applied[:, 0])
    np.testing.assert_array_equal(env.world.speed_command, applied[:, 1])
    assert applied[3].tolist() == pytest.approx([0.6, 20.0])  # clipped


def test_single_car_and_aec_expose_the_action_type():
    import gymnasium

    single = gymnasium.make("dsbp_env/SingleCar-v0", scenario="slalom")
    at = single.unwrapped.action_type
    assert at.name == "normalized" and at.n == 1 and single.action_space == at.space(0)
    assert single.unwrapped.collision_name(3) == "boundary"
    aec = dsbp_env.env("intersection", action_type="physical")
    assert aec.unwrapped.action_type.name == "physical"


@pytest.mark.parametrize("cls", [PhysicalAction, NormalizedAction])
def test_compiled_mapping_equals_the_numpy_formulas_bit_for_bit(cls):
    """Oracle: ``min(max(x, lo), hi)`` and ``lo + 0.5 (clip(u, -1, 1) + 1) (hi - lo)``,
    NaN kept, infinities clipped, over leading dimensions and per-car selections."""
    at = cls.from_params([*PARAMS, VehicleParams(max_reverse_speed=2.0)])
    lo, hi = at.low, at.high
    rng = np.random.default_rng(1)
    x = rng.uniform(-30.0, 30.0, size=(7, 3, 2))
    x[0, 0] = [np.nan, np.inf]
    x[1, 2] = [-np.inf, -0.0]
    x[2, 1] = [-1.0, 1.0]

    def clip(v, a, b):
        return np.minimum(np.maximum(v, a), b)

    def oracle(v, a, b):
        if cls is PhysicalAction:
            return clip(v, a, b)
        return a + 0.5 * (clip(v, -1.0, 1.0) + 1.0) * (b - a)

    cars = np.array([2, 0, 1, 1, 0, 2, 2])
    for got, want in (
        (at.to_physical(x), oracle(x, lo, hi)),
        (at.to_physical(x[:, 1], cars), oracle(x[:, 1], lo[cars], hi[cars])),
        (at.to_physical(x[3, 0], 1), oracle(x[3, 0], lo[1], hi[1])),
        (at.to_physical(x[4, 0]), oracle(x[4, 0], lo, hi)),  # one action for every car
    ):
        assert got.shape == want.shape and got.dtype == np.float64
        assert got.tobytes() == want.tobytes()
    unit = clip(x, -1.0, 1.0) if cls is NormalizedAction else clip(x, lo, hi)
    assert at.clip(x).tobytes() == unit.tobytes()
    with pytest.raises(ValueError):
        at.to_physical(np.zeros((3, 3)))
