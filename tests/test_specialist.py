"""The StepClimb specialist on Traverse (policies/specialist.py): its step command read off the
height scan, against a hand-made scan and against the terrain's own heights along the heading."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import wheelleg  # noqa: F401
from wheelleg.envs.robot.sensing import BASE_OBS_SIZE
from wheelleg.envs.robot.terrain_map import SCAN_SHAPE, SCAN_X
from wheelleg.policies.specialist import BEHIND_M, RISE_M, SHIPPED, StepClimbSpecialist, step_command


def _scan(centre):
    grid = np.tile(np.asarray(centre, float)[:, None], (1, SCAN_SHAPE[1]))
    return grid.reshape(-1)


def test_a_rise_on_the_centre_line_is_the_edge_and_its_height():
    ground = np.full(len(SCAN_X), -0.3)
    ground[SCAN_X >= 0.55] += 0.12  # a 0.12 m step whose edge lies between x = 0.5 and 0.6
    height, distance, seen = step_command(_scan(ground), front_x=0.22, last_height=0.05)
    assert seen and height == pytest.approx(0.12) and distance == pytest.approx(0.55 - 0.22)
    # a drop is not a step up; nothing in view keeps the last height, the edge behind
    drop = np.full(len(SCAN_X), -0.3)
    drop[SCAN_X >= 0.55] -= 0.12
    assert step_command(_scan(drop), 0.22, 0.12) == (0.12, BEHIND_M, False)
    small = np.full(len(SCAN_X), -0.3)
    small[SCAN_X >= 0.55] += 0.5 * RISE_M
    assert not step_command(_scan(small), 0.22, 0.05)[2]


def test_on_a_curb_tile_the_edge_read_off_the_scan_is_where_the_ground_rises():
    env = gym.make("WheelLeg/Traverse-v0", randomize=False, reset_noise_scale=0.0)
    obs, _ = env.reset(seed=0, options={"terrain_type": "step_up", "level": 6, "heading": 0.0})
    u = env.unwrapped
    height, distance, seen = step_command(obs[BASE_OBS_SIZE + 2:], 0.22, 0.05)
    # the reference: the terrain's heights along the heading at 1 mm, from the trunk
    x0, y0, yaw = float(u.data.qpos[0]), float(u.data.qpos[1]), u._yaw_unwrapped
    s = np.arange(0.0, 1.0, 0.001)
    z = u.terrain_map.height_at(x0 + s * np.cos(yaw), y0 + s * np.sin(yaw))
    rise = int(np.argmax(np.diff(z) > RISE_M))
    assert seen and np.diff(z)[rise] > RISE_M
    assert height == pytest.approx(float(z[rise + 1] - z[rise]), abs=0.005)
    assert distance + 0.22 == pytest.approx(s[rise], abs=0.051)  # the scan's spacing, 0.1 m


def test_the_specialist_runs_the_shipped_step_climb_policy_on_traverse():
    env = gym.make("WheelLeg/Traverse-v0", randomize=False)
    policy = StepClimbSpecialist()
    obs, _ = env.reset(seed=1, options={"terrain_type": "step_up", "level": 2})
    mine = policy.step_climb_observation(obs, 0, start=True)
    assert mine.shape == (BASE_OBS_SIZE + 2,) and np.array_equal(mine[:BASE_OBS_SIZE], obs[:BASE_OBS_SIZE])
    action, _ = policy.predict(obs)
    assert action.shape == (10,) and np.all(np.abs(action) <= 1)
    # the shipped policy, loaded apart, gives the same action for the StepClimb observation (what it
    # does there is its capability: the gentle climb's clones, made at 0.15-0.20 m, do not climb
    # this 0.07 m curb on Traverse, where 0.6's RL policy drove ahead)
    from wheelleg.training.evaluate import load_policy

    model, venv, _, _ = load_policy(SHIPPED, {"randomize": False})
    expected, _ = model.predict(venv.normalize_obs(mine[None]), deterministic=True)
    venv.close()
    np.testing.assert_allclose(action, expected[0], atol=1e-6)
