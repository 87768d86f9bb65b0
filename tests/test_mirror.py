"""The left-right mirror of observations and actions (envs/robot/mirror.py) against the physics:
from a symmetric start, the robot driven by an action sequence and a second one driven by the
mirrored sequence observe each other's mirror images."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import wheelleg  # noqa: F401
from wheelleg.envs.robot.mirror import LEG_MIRROR, action_mirror, base_mirror
from wheelleg.envs.robot.sensing import BASE_OBS_SIZE, OBSERVATION_LAYOUT
from wheelleg.envs.robot.terrain_map import SCAN_Y

NOMINAL = {"reset_noise_scale": 0.0, "randomize": False}


def _pair(env_id, options, mirrored_options=None, **kwargs):
    a = gym.make(env_id, **NOMINAL, **kwargs)
    b = gym.make(env_id, **NOMINAL, **kwargs)
    oa, _ = a.reset(seed=0, options=options)
    ob, _ = b.reset(seed=0, options=mirrored_options or options)
    return a, b, oa, ob


def _drive(a, b, steps, seed, scale=0.6):
    """Random smooth actions to ``a``, their mirror to ``b``; the largest gap between b's observation
    and the mirror of a's, per observation entry, over the steps."""
    m = a.unwrapped.mirror
    rng = np.random.default_rng(seed)
    act = np.zeros(10)
    worst = np.zeros(a.observation_space.shape[0])
    scale_obs = np.zeros_like(worst)
    for _ in range(steps):
        act = np.clip(0.8 * act + 0.2 * rng.uniform(-1, 1, 10) * 2 * scale, -1, 1)
        oa, *_ = a.step(act.astype(np.float32))
        ob, *_ = b.step(m.action(act).astype(np.float32))
        worst = np.maximum(worst, np.abs(ob - m.observation(oa)))
        scale_obs = np.maximum(scale_obs, np.abs(oa))
    return worst, scale_obs


def test_the_maps_are_involutions_and_permutations():
    for index, sign in (base_mirror(), action_mirror()):
        assert sorted(index) == list(range(len(index)))  # a permutation
        assert np.array_equal(index[index], np.arange(len(index)))  # twice is the identity
        assert np.array_equal(sign[index] * sign, np.ones(len(index)))
    assert LEG_MIRROR == (1, 0, 3, 2)
    # gravity's y, the yaw rate and the roll rate change sign; the legs' blocks swap fl <-> fr
    index, sign = base_mirror()
    g, w = OBSERVATION_LAYOUT["gravity"], OBSERVATION_LAYOUT["angular_velocity"]
    assert list(sign[g]) == [1, -1, 1] and list(sign[w]) == [-1, 1, -1]
    att = OBSERVATION_LAYOUT["attitude"].start
    assert list(index[att:att + 4]) == [att + 2, att + 3, att, att + 1]


@pytest.mark.parametrize("seed", [1, 2])
def test_step_climb_mirrored_actions_give_the_mirrored_observations(seed):
    a, b, oa, ob = _pair("WheelLeg/StepClimb-v0", {"step_height": 0.12, "step_distance": 0.2})
    m = a.unwrapped.mirror
    assert np.allclose(ob, m.observation(oa), atol=1e-9)  # the start is symmetric
    worst, size = _drive(a, b, 60, seed)  # 1.2 s: onto the step and up
    assert size[OBSERVATION_LAYOUT["angular_velocity"]].max() > 0.2  # it did move
    assert worst.max() < 1e-6, np.argmax(worst)  # MuJoCo mirrors it to round-off (1e-13 here)


def test_turn_mirrored_actions_and_the_opposite_command_give_the_mirrored_observations():
    a, b, oa, ob = _pair("WheelLeg/Turn-v0", {"turn_angle": 1.2}, {"turn_angle": -1.2})
    m = a.unwrapped.mirror
    assert np.allclose(ob, m.observation(oa), atol=1e-9)
    worst, size = _drive(a, b, 60, 3)
    assert abs(a.unwrapped.yaw_change) > 0.02
    assert worst.max() < 1e-6, np.argmax(worst)  # MuJoCo mirrors it to round-off (1e-13 here)


def test_traverse_scan_and_command_mirror():
    assert np.allclose(SCAN_Y, -SCAN_Y[::-1])  # the grid is symmetric, so a reversal is its mirror
    env = gym.make("WheelLeg/Traverse-v0", **NOMINAL)
    obs, _ = env.reset(seed=0, options={"terrain_type": "flat", "level": 0, "command": (0.5, 0.4)})
    m = env.unwrapped.mirror
    mo = m.observation(obs)
    assert mo[BASE_OBS_SIZE] == obs[BASE_OBS_SIZE] and mo[BASE_OBS_SIZE + 1] == -obs[BASE_OBS_SIZE + 1]
    assert np.array_equal(m.observation(mo), obs)
