"""The Gymnasium environments: registration, API checkers, spaces, determinism, robustness, rendering."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import wheelleg  # noqa: F401  (registers the ids)
from wheelleg.envs.tasks.base import ResetNeeded
from wheelleg.envs.tasks.registry import TASKS, by_env_id
from wheelleg.envs.tasks.rewards import REMOVED_KWARGS
from wheelleg.envs.tasks.turn import PathCircle
from wheelleg.envs.robot.sensing import BASE_OBS_SIZE, OBSERVATION_LAYOUT, TERRAIN_LOOKAHEAD_M

IDS = [s.env_id for s in TASKS.values()]
INFO_SHAPES = {"attitude": (4, 2), "attitude_cmd": (4, 2), "actuator_force": (4, 2), "actuator_force_model": (4, 2)}


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id)
    check_env(env, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_spaces_and_info(env_id):
    env = gym.make(env_id)
    assert env.action_space == gym.spaces.Box(-1, 1, (10,), np.float32)
    assert env.spec.max_episode_steps == by_env_id(env_id).max_episode_steps
    obs, info = env.reset(seed=0)
    assert obs.shape == (BASE_OBS_SIZE + env.unwrapped.command_size,)
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    for key, shape in INFO_SHAPES.items():
        assert np.shape(info[key]) == shape, key
    for key in ("is_success", "x_position", "y_position", "yaw"):
        assert key in info
    parts = [k for k in info if k.startswith("reward_")]
    assert parts == [f"reward_{name}" for name in env.unwrapped.reward_weights]
    # gravity in the trunk frame is the first observation: a unit vector pointing down-ish
    assert np.linalg.norm(obs[:3]) == pytest.approx(1.0)
    assert obs[2] < -0.9
    env.close()


def test_fresh_interpreter_make_with_module_prefix():
    code = ("import gymnasium as gym; e = gym.make('wheelleg:WheelLeg/StepClimb-v0'); "
            "o, _ = e.reset(seed=0); print(o.shape[0], e.unwrapped.wheel_radius)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "MUJOCO_GL": "egl"})
    n, radius = out.stdout.split()
    assert int(n) == BASE_OBS_SIZE + 2 and float(radius) == pytest.approx(0.1)


def test_make_vec_and_subproc_workers():
    envs = gym.make_vec("WheelLeg/Turn-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=3)
    assert obs.shape == (2, BASE_OBS_SIZE + 3)
    envs.step(envs.action_space.sample())
    envs.close()

    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("wheelleg:WheelLeg/StepClimb-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv,
                        vec_env_kwargs={"start_method": "forkserver"})
    obs = venv.reset()
    obs, rew, done, infos = venv.step(np.zeros((2, 10), np.float32))
    assert obs.shape == (2, BASE_OBS_SIZE + 2) and len(infos) == 2
    heights = venv.env_method("set_step_height_range", (0.1, 0.1))
    assert heights == [None, None]
    venv.close()


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_episode_bit_for_bit(env_id):
    def rollout():
        env = gym.make(env_id)
        obs, _ = env.reset(seed=123)
        env.action_space.seed(7)
        trace = [obs]
        for _ in range(40):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            trace.append(np.append(obs, r))
            if term or trunc:
                obs, _ = env.reset()
                trace.append(obs)
        env.close()
        return trace

    a, b = rollout(), rollout()
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    # and another seed gives another episode
    env = gym.make(env_id)
    o1, _ = env.reset(seed=123)
    o2, _ = env.reset(seed=124)
    assert not np.array_equal(o1, o2)


def test_bad_actions():
    env = gym.make("WheelLeg/StepClimb-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.array([np.nan] + [0.0] * 9, np.float32))
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.array([0.0] * 9 + [np.inf], np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(8, np.float32))
    _, _, _, _, info = env.step(np.array([3.0, -2.0] + [0.0] * 8, np.float32))
    assert info["action_clipped"] == 2
    _, _, _, _, info = env.step(np.zeros(10, np.float32))
    assert info["action_clipped"] == 0


def test_actions_map_onto_targets_as_the_action_table_says():
    """The compiled action map against the table of ``wheelleg_env``, written out in numpy (with
    the wheel drives' acceleration ramp out of the way: its own test is in test_randomize.py)."""
    from dataclasses import replace

    from wheelleg.envs.robot.params import RobotParams

    P = RobotParams()
    P = replace(P, actuators=replace(P.actuators, wheel_accel_max=1e9))
    env = gym.make("WheelLeg/StepClimb-v0", robot_params=P)
    u = env.unwrapped
    env.reset(seed=0)
    seen = {}
    command = u.commander.command

    def spy(data, alpha, beta):
        seen["alpha"], seen["beta"] = np.array(alpha), np.array(beta)
        return command(data, alpha, beta)

    u.commander.command = spy
    P = u.params
    (a_lo, a_hi), (b_lo, b_hi), a_mid = P.leg.alpha_limits, P.leg.beta_limits, P.stance_alpha
    rng = np.random.default_rng(1)
    for action in [np.full(10, -1.0), np.zeros(10), np.full(10, 1.0), *rng.uniform(-1.5, 1.5, (20, 10))]:
        _, _, terminated, truncated, info = env.step(action.astype(np.float32))
        c = np.clip(action.astype(np.float32).astype(np.float64), -1.0, 1.0)
        lift, swing = c[0:8:2], c[1:8:2]
        alpha = np.where(lift >= 0, a_mid + lift * (a_hi - a_mid), a_mid + lift * (a_mid - a_lo))
        beta = u.robot.side * np.where(swing >= 0, swing * b_hi, -swing * b_lo)
        np.testing.assert_allclose(seen["alpha"], alpha, rtol=0, atol=1e-15)
        np.testing.assert_allclose(seen["beta"], beta, rtol=0, atol=1e-15)
        np.testing.assert_allclose(u.data.ctrl[u.robot.act_diff], c[8:10] * P.actuators.wheel_speed_max, atol=1e-12)
        assert info["action_clipped"] == int(np.count_nonzero(np.abs(action.astype(np.float32)) > 1.0))
        if terminated or truncated:
            env.reset()
    assert np.allclose(seen["alpha"], alpha)  # the loop ran


def test_diverging_simulation_ends_the_episode_with_a_flag():
    env = gym.make("WheelLeg/StepClimb-v0")
    obs0, _ = env.reset(seed=0)
    u = env.unwrapped
    u.data.qvel[:] = 1e12  # blow the state up
    obs, reward, terminated, truncated, info = env.step(np.zeros(10, np.float32))
    assert terminated and info["diverged"]
    assert np.all(np.isfinite(obs))


def test_observation_slices_read_what_the_layout_says():
    """Every slice of the documented layout against MjData read the plain numpy way."""
    env = gym.make("WheelLeg/StepClimb-v0")
    u = env.unwrapped
    env.reset(seed=4, options={"step_height": 0.1, "step_distance": 0.15})
    rng = np.random.default_rng(0)
    for k in range(60):
        action = rng.uniform(-1, 1, 10).astype(np.float32)
        obs, _, terminated, truncated, _ = env.step(action)
        d, r, P = u.data, u.robot, u.params
        R = d.xmat[r.trunk_body].reshape(3, 3)  # trunk -> world
        side = r.side
        expected = {
            "gravity": R.T @ np.array([0.0, 0.0, -1.0]),
            "angular_velocity": d.qvel[3:6],
            "linear_velocity": R.T @ d.qvel[0:3],
            "attitude": np.stack([d.qpos[r.qpos_alpha], side * d.qpos[r.qpos_beta]], axis=-1).ravel(),
            "attitude_rate": np.stack([d.qvel[r.dof_alpha], side * d.qvel[r.dof_beta]], axis=-1).ravel(),
            "wheel_speed": side * d.qvel[r.dof_wheel],
            "effort": np.stack([d.actuator_force[r.act_screw] / P.actuators.screw_force_max,
                                d.actuator_force[r.act_drive] / P.actuators.drive_torque_max], axis=-1).ravel(),
            "previous_action": np.clip(action, -1, 1),
        }
        wheel = d.site_xpos[r.site_p]
        ahead = wheel[:, :1] + np.array(TERRAIN_LOOKAHEAD_M)[None]
        expected["terrain"] = (u.terrain.height_at(ahead, wheel[:, 1:2]) - wheel[:, 2:3]).ravel()
        assert set(expected) == set(OBSERVATION_LAYOUT)
        for name, sl in OBSERVATION_LAYOUT.items():
            np.testing.assert_allclose(obs[sl], expected[name], rtol=1e-12, atol=1e-12, err_msg=name)
        assert obs.shape == (BASE_OBS_SIZE + 2,)
        if terminated or truncated:
            env.reset()


def test_step_climb_difficulty_and_command():
    env = gym.make("WheelLeg/StepClimb-v0", step_height_range=(0.08, 0.08))
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    assert u.step_height == pytest.approx(0.08)
    assert obs[-2] == pytest.approx(0.08)
    obs, _ = env.reset(options={"step_height_range": (0.15, 0.15)})
    assert u.step_height == pytest.approx(0.15)
    obs, _ = env.reset(options={"step_height": 0.12, "step_distance": 0.3})
    assert u.step_height == pytest.approx(0.12) and obs[-1] == pytest.approx(0.3 + u.wheel_radius, abs=0.02)
    u.set_step_height_range((0.05, 0.06))
    env.reset()
    assert 0.05 <= u.step_height <= 0.06
    with pytest.raises(ValueError, match="step_height_range"):
        u.set_step_height_range((0.1, 0.05))
    # the terrain observation sees the step ahead, and agrees with a ray cast in MuJoCo
    obs, _ = env.reset(options={"step_height": 0.12, "step_distance": 0.05})
    terrain = obs[OBSERVATION_LAYOUT["terrain"]].reshape(4, len(TERRAIN_LOOKAHEAD_M))
    P = u.data.site_xpos[u.robot.site_p]
    geomid = np.zeros(1, np.int32)
    for leg in range(4):
        for j, ahead in enumerate(TERRAIN_LOOKAHEAD_M):
            start = np.array([P[leg, 0] + ahead, P[leg, 1], 2.0])
            ground_only = np.array([1, 0, 0, 0, 0, 0], np.uint8)  # geom group 0: floor and blocks
            dist = mujoco.mj_ray(u.model, u.data, start, np.array([0, 0, -1.0]), ground_only, 1, -1, geomid)
            ground = 2.0 - dist
            assert terrain[leg, j] == pytest.approx(ground - P[leg, 2], abs=1e-9)
    assert terrain[:2].max() == pytest.approx((0.12 - P[:2, 2]).max(), abs=1e-9)  # the front wheels see the step


def test_step_climb_success_and_fall_are_detected():
    env = gym.make("WheelLeg/StepClimb-v0")
    _force_success(env)  # on top of the step, past its edge
    _, reward, terminated, _, info = env.step(np.zeros(10, np.float32))
    # the episode runs on after success, and the bonus is paid once
    assert info["is_success"] and not terminated and info["reward_success"] > 0
    _, _, terminated, _, info = env.step(np.zeros(10, np.float32))
    assert info["is_success"] and not terminated and info["reward_success"] == 0.0
    # with end_on_success the success ends it, as before 0.5
    env = gym.make("WheelLeg/StepClimb-v0", end_on_success=True)
    _force_success(env)
    _, _, terminated, _, info = env.step(np.zeros(10, np.float32))
    assert info["is_success"] and terminated and info["reward_success"] > 0
    with pytest.raises(ResetNeeded, match="success"):
        env.step(np.zeros(10, np.float32))
    _force_fall(env)
    _, _, terminated, _, info = env.step(np.zeros(10, np.float32))
    assert terminated and info["fell"] and not info["is_success"] and info["reward_fall"] < 0


def _trunk_contacts_with_step(u):
    """x of each contact MuJoCo reports between the trunk and the step's box, m past the edge."""
    step = u.model.geom("block0").id
    return [c.pos[0] - u.step_edge_x for c in u.data.contact[:u.data.ncon]
            if {c.geom1, c.geom2} == {u.robot.trunk_geom, step}]


def _pose_trunk(u, xyz, pitch):
    """Trunk at ``xyz`` (m), pitched by ``pitch`` (rad, negative: nose up), legs at the stance; contacts computed."""
    u.robot.set_stance(u.data, u.params.stance_alpha, trunk_xyz=xyz, trunk_quat=(np.cos(pitch / 2), 0, np.sin(pitch / 2), 0))
    mujoco.mj_forward(u.model, u.data)


def test_step_climb_trunk_on_the_step_top_is_a_fall_and_on_its_edge_is_not():
    env = gym.make("WheelLeg/StepClimb-v0")
    env.reset(seed=0, options={"step_height": 0.2, "step_distance": 0.2})
    u = env.unwrapped
    hx, _, hz = u.model.geom_size[u.robot.trunk_geom]
    h, edge = u.step_height, u.step_edge_x
    # nose up by 0.3 rad, the underside 1 mm into the step's corner: the climb's edge contact
    pitch = -0.3
    R = np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0], [-np.sin(pitch), 0, np.cos(pitch)]])
    centre = np.array([edge, 0.0, h]) - R @ np.array([0.0, 0.0, -hz + 0.001])
    _pose_trunk(u, centre, pitch)
    on_edge = _trunk_contacts_with_step(u)
    assert on_edge and max(abs(x) for x in on_edge) < 2e-3  # MuJoCo's contact is the corner line
    assert not u._fallen()
    # lying level on the top, 1 mm into it, its rear end 0.1 m past the edge (runs/sc12's parking)
    _pose_trunk(u, (edge + 0.1 + hx, 0.0, h + hz - 0.001), 0.0)
    on_top = _trunk_contacts_with_step(u)
    assert on_top and min(on_top) > 0.05
    assert u._fallen()


def test_a_fall_on_the_step_that_would_be_a_success_is_a_fall():
    # on top of the step (the success pose) with the trunk tilted past fall_tilt_rad
    env = gym.make("WheelLeg/StepClimb-v0", fall_tilt_rad=0.02)
    _force_success(env)
    u = env.unwrapped
    u._update_task_state()
    assert u._is_success()  # up there: the task's own test passes
    roll = 0.05
    u.data.qpos[3:7] = [np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0]
    _, reward, terminated, _, info = env.step(np.zeros(10, np.float32))
    assert terminated and info["fell"]
    assert not info["is_success"] and info["reward_success"] == 0.0 and info["reward_fall"] < 0


def test_reward_weights_set_during_training_pay_as_if_given_at_construction():
    # the setter path (a training's env_schedule, under the cost ramp) against the kwarg path
    a = gym.make("WheelLeg/Turn-v0", randomize=False)
    b = gym.make("WheelLeg/Turn-v0", randomize=False, reward_weights={"effort": -2.0, "drift": -3.0})
    a.unwrapped.set_regularisation_scale(0.5)
    a.unwrapped.set_reward_weights({"effort": -4.0, "drift": -3.0})  # effort ramped: -4 x 0.5; drift is not
    rng = np.random.default_rng(0)
    a.reset(seed=5, options={"turn_angle": 1.0})
    b.reset(seed=5, options={"turn_angle": 1.0})
    for _ in range(20):
        action = rng.uniform(-1, 1, 10).astype(np.float32)
        _, ra, *_, ia = a.step(action)
        _, rb, *_, ib = b.step(action)
        assert ia["reward_effort"] == pytest.approx(ib["reward_effort"], rel=1e-12)
        assert ia["reward_drift"] == pytest.approx(ib["reward_drift"], rel=1e-12)
    assert ib["reward_effort"] < 0 and ib["reward_drift"] <= 0
    with pytest.raises(ValueError, match="nope"):
        a.unwrapped.set_reward_weights({"nope": 1.0})
    with pytest.raises(ValueError, match="max_yaw_rate"):
        a.unwrapped.set_max_yaw_rate(-1.0)
    a.unwrapped.set_max_yaw_rate(0.4)
    assert a.unwrapped.max_yaw_rate == 0.4


def test_turn_info_and_radius():
    # the circle fit recovers a known radius and gives 0 for no motion
    t = np.linspace(0, 1.5, 50)
    c = PathCircle([0.3, 0.0])
    for ti in t[1:]:
        c.add([0.3 * np.cos(ti), 0.3 * np.sin(ti)])
    assert c.radius() == pytest.approx(0.3, rel=1e-9)
    assert PathCircle([1.0, 2.0]).radius() == 0.0
    # noisy arcs anywhere in the plane: the running-sum fit equals numpy's least squares
    rng = np.random.default_rng(1)
    for _ in range(5):
        t = np.sort(rng.uniform(0, rng.uniform(0.5, 6), 40))
        pts = rng.uniform(-1, 1, 2) + rng.uniform(0.01, 2) * np.stack([np.cos(t), np.sin(t)], 1)
        pts += rng.normal(0, 0.002, pts.shape)
        c = PathCircle(pts[0])
        for q in pts[1:]:
            c.add(q)
        rel = pts - pts[0]
        p = np.linalg.lstsq(np.c_[rel, np.ones(len(rel))], (rel ** 2).sum(1), rcond=None)[0]
        assert c.radius() == pytest.approx(np.sqrt(p[2] + p[:2] @ p[:2] / 4), rel=1e-9)
    env = gym.make("WheelLeg/Turn-v0", max_yaw_rate=None)
    obs, _ = env.reset(seed=0, options={"turn_angle": np.pi})
    assert obs[-3] == pytest.approx(np.pi)
    _, _, _, _, info = env.step(np.zeros(10, np.float32))
    for key in ("yaw", "yaw_change", "yaw_rate_rad_s", "turn_radius_m", "distance_from_start_m"):
        assert np.isfinite(info[key])
    # the turn term pays yaw progress towards the commanded side and charges turning away
    u = env.unwrapped
    u._progress = 0.0
    # the last one 0.858 rad past the target: overshooting undoes progress like turning back
    for yaw, paid in ((-0.2, -0.2), (0.5, 0.7), (4.0, (np.pi - (4.0 - np.pi)) - 0.5)):
        u._yaw_unwrapped = u._start_yaw + yaw
        u._update_task_state()
        assert u._reward_turn() == pytest.approx(paid)
    assert not u._is_success()  # past the target by more than heading_tolerance
    info = {}
    reward = u._sum_rewards(info)
    assert info["reward_turn"] == pytest.approx(u.reward_weights["turn"] * ((np.pi - (4.0 - np.pi)) - 0.5))
    u._yaw_unwrapped = u._start_yaw + np.pi + 0.05  # within the tolerance, near the start: success
    u._update_task_state()
    assert u._is_success() == (u._distance_m <= u.success_radius)
    assert reward == sum(info.values())
    # with the default commanded peak yaw rate, progress faster than it is not paid
    capped = gym.make("WheelLeg/Turn-v0").unwrapped
    capped.reset(seed=0, options={"turn_angle": np.pi})
    capped._progress = 0.0
    capped._yaw_unwrapped = capped._start_yaw + 0.5  # 0.5 rad in one 20 ms step: 25 rad/s
    capped._update_task_state()
    assert capped._reward_turn() == pytest.approx(capped.max_yaw_rate * capped.dt)
    capped._yaw_unwrapped = capped._start_yaw + 0.5 - 0.2  # turning away costs in full
    capped._update_task_state()
    assert capped._reward_turn() == pytest.approx(-0.2)
    # the start point in the trunk's heading frame: put the trunk 0.2 m east of its start, facing
    # north; the start (west of it) is then 0.2 m to its left (heading-frame y = +0.2)
    u = env.unwrapped
    x0, y0 = u._start_xy
    u.data.qpos[0:2] = [x0 + 0.2, y0]
    u.data.qpos[3:7] = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]  # yaw +90 degrees
    u._yaw_unwrapped = np.pi / 2
    np.testing.assert_allclose(u._command()[1:], [0.0, 0.2], atol=1e-12)


def _force_fall(env):
    """Reset and turn the trunk upside down: the next step is a fall."""
    env.reset(seed=1)
    u = env.unwrapped
    u.data.qpos[3:7] = [0.0, 1.0, 0.0, 0.0]
    u.data.qpos[2] = 0.5


def _force_success(env):
    """Reset and put the robot where the next step is a success."""
    u = env.unwrapped
    task = by_env_id(env.spec.id).name
    if task == "step_climb":
        env.reset(seed=0, options={"step_height": 0.05, "step_distance": 0.2})
        u.robot.set_stance(u.data, u.params.stance_alpha,
                           trunk_xyz=(u.step_edge_x + 0.6, 0.0, u.params.nominal_ride_height + 0.05 + 0.002))
        u.commander.reset(u.data)
    elif task == "traverse":  # on the flat tile's border ring: its features crossed
        env.reset(seed=0, options={"terrain_type": "flat", "level": 0})
        (cx, cy), m = u.terrain_map.tile_center(0, "flat"), u.map_params
        u.robot.set_stance(u.data, u.params.stance_alpha, trunk_xyz=(cx + m.tile_size / 2 - m.border / 2, cy,
                                                                     u.params.nominal_ride_height + 0.002))
        u.commander.reset(u.data)
    else:
        env.reset(seed=0, options={"turn_angle": 0.3})
        yaw = u._start_yaw + 0.32  # turned to the target (within heading_tolerance) on the spot
        u.data.qpos[3:7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]


def _seeded_reward_trace(env_id, steps=40, **kwargs):
    """(rewards, per-step {reward_<name>: value}, terminated flags) of seeded random steps, with a
    forced fall at step 10 and a forced success at step 25."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=5)
    rng = np.random.default_rng(5)
    rewards, parts, ends = [], [], []
    for k in range(steps):
        if k in (10, 25):
            (_force_fall if k == 10 else _force_success)(env)
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 10).astype(np.float32))
        rewards.append(reward)
        parts.append({k: v for k, v in info.items() if k.startswith("reward_")})
        ends.append(terminated)
        if terminated or truncated:
            env.reset()
    env.close()
    return rewards, parts, ends


@pytest.mark.parametrize("env_id", IDS)
def test_reward_is_the_sum_of_its_reported_terms(env_id):
    rewards, parts, _ = _seeded_reward_trace(env_id)
    names = gym.make(env_id).unwrapped.reward_weights
    for reward, terms in zip(rewards, parts):
        assert list(terms) == [f"reward_{n}" for n in names]
        assert reward == sum(terms.values())
    assert parts[10]["reward_fall"] < 0
    # Traverse pays nothing for success (it is the evaluation's measure), so its term is 0 there
    success = gym.make(env_id).unwrapped.reward_weights["success"]
    assert parts[25]["reward_success"] == success if env_id.endswith("Traverse-v0") else parts[25]["reward_success"] > 0


@pytest.mark.parametrize("env_id", IDS)
def test_a_weight_scales_exactly_its_own_term(env_id):
    defaults = gym.make(env_id).unwrapped.reward_weights
    base_rewards, base, base_ends = _seeded_reward_trace(env_id)
    for name, weight in defaults.items():
        _, scaled, ends = _seeded_reward_trace(env_id, reward_weights={name: 2 * weight})
        assert ends == base_ends  # the episode itself does not depend on the weights
        key = f"reward_{name}"
        for b, s in zip(base, scaled):
            assert s[key] == 2 * b[key], name
            assert {k: v for k, v in s.items() if k != key} == {k: v for k, v in b.items() if k != key}, name
    # a zero weight reports its term as 0 and leaves the rest
    _, zeroed, _ = _seeded_reward_trace(env_id, reward_weights={"effort": 0.0})
    assert all(z["reward_effort"] == 0.0 for z in zeroed) and any(b["reward_effort"] != 0.0 for b in base)
    assert [z["reward_action_rate"] for z in zeroed] == [b["reward_action_rate"] for b in base]


@pytest.mark.parametrize("env_id", IDS)
def test_reward_weights_are_checked(env_id):
    cls = type(gym.make(env_id).unwrapped)
    with pytest.raises(ValueError, match=r"'efort'.*known terms: \[.*'effort'"):
        gym.make(env_id, reward_weights={"efort": -1.0})
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError, match="'fall'.*finite"):
            gym.make(env_id, reward_weights={"fall": bad})
    env = gym.make(env_id, reward_weights={"fall": -3.0})
    assert env.unwrapped.reward_weights["fall"] == -3.0
    assert cls.default_reward_weights["fall"] == -10.0  # the defaults are not touched
    with pytest.raises(TypeError, match="no_such_kwarg"):
        gym.make(env_id, no_such_kwarg=1)


@pytest.mark.parametrize("old", sorted(REMOVED_KWARGS))
def test_removed_reward_kwargs_say_what_replaces_them(old):
    term, sign = REMOVED_KWARGS[old]
    env_id = "WheelLeg/Turn-v0" if term in ("turn", "drift") else "WheelLeg/StepClimb-v0"
    with pytest.raises(TypeError, match=rf"{old}= was removed.*reward_weights=\{{'{term}': {sign * 3.0}\}}"):
        gym.make(env_id, **{old: 3.0})


@pytest.mark.parametrize("env_id", IDS)
def test_default_weights_are_in_the_docstrings(env_id):
    cls = type(gym.make(env_id).unwrapped)
    for name, weight in cls.default_reward_weights.items():
        # the term's own module, or the task's where it changes a shared term's default
        docs = (sys.modules[getattr(cls, f"_reward_{name}").__module__].__doc__, sys.modules[cls.__module__].__doc__)
        assert any(f"``{name}`` (default {weight:g})" in doc for doc in docs), name


@pytest.mark.parametrize("env_id", IDS)
def test_termination_does_not_need_any_reward_term(env_id):
    off = {name: 0.0 for name in gym.make(env_id).unwrapped.reward_weights}
    env = gym.make(env_id, reward_weights=off)
    _force_fall(env)
    _, reward, terminated, _, info = env.step(np.zeros(10, np.float32))
    assert terminated and info["fell"] and reward == 0.0
    env = gym.make(env_id, reward_weights=off, end_on_success=True)
    _force_success(env)
    _, reward, terminated, _, info = env.step(np.zeros(10, np.float32))
    assert terminated and info["is_success"] and not info["fell"] and reward == 0.0
    assert all(v == 0.0 for k, v in info.items() if k.startswith("reward_"))


@pytest.mark.parametrize("mode", ["rgb_array", "depth_array"])
def test_headless_rendering(mode):
    env = gym.make("WheelLeg/StepClimb-v0", render_mode=mode, width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape[:2] == (120, 160)
    if mode == "rgb_array":
        assert frame.shape[2] == 3 and frame.std() > 5  # not a blank image
    else:
        assert np.ptp(frame) > 0
    env.close()


def test_the_default_camera_follows_the_trunk():
    """Gymnasium's renderer turns the default camera into a free one at every frame; the env keeps
    it on the trunk: the distance to what the image centre shows is about the camera's 2.2 m
    wherever the robot stands (with the free camera left at the start, it was the floor behind)."""
    env = gym.make("WheelLeg/StepClimb-v0", render_mode="depth_array", width=96, height=72,
                   step_height_range=(0.05, 0.05), step_distance_range=(3.0, 3.0))
    env.reset(seed=0)
    u = env.unwrapped
    extent = u.model.stat.extent
    near, far = u.model.vis.map.znear * extent, u.model.vis.map.zfar * extent

    def centre_distance():  # the depth buffer (0..1) to metres
        d = float(env.render()[36, 48])
        return near / (1.0 - d * (1.0 - near / far))

    first = centre_distance()
    u.robot.set_stance(u.data, u.params.stance_alpha, trunk_xyz=(-2.0, 1.5, u.params.nominal_ride_height))
    u.commander.reset(u.data)
    env.step(np.zeros(10, np.float32))
    moved = centre_distance()
    assert 0.5 < first < 2.3 and moved == pytest.approx(first, abs=0.1), (first, moved)
    env.close()


def test_the_trunk_contact_test_reads_every_contact_of_mjdata():
    """The contact test's compiled entry point (``_touching``, behind the falls) reads MjData's
    contact list, strided views of its contact structs, as the list reads in Python: for every
    geom in contact, against each geom of the model, beyond three x."""
    env = gym.make("WheelLeg/Traverse-v0", terrain_types=("flat",))
    env.reset(seed=0)
    u = env.unwrapped
    x, y = u.data.qpos[:2]
    u.robot.set_stance(u.data, u.params.stance_alpha, trunk_xyz=(x, y, 0.02))  # trunk and wheels on the ground
    c = u.data.contact
    contacts = [(int(g0), int(g1), float(px)) for (g0, g1), px in zip(c.geom, c.pos[:, 0])]
    assert len({g for g0, g1, _ in contacts for g in (g0, g1)}) > 4, contacts  # several contacts, many pairs
    for a in sorted({g for g0, g1, _ in contacts for g in (g0, g1)}):
        for b in range(u.model.ngeom):
            for x_past in (-math.inf, x, x + 0.3):
                expected = any({g0, g1} == {a, b} and px > x_past for g0, g1, px in contacts)
                assert u._touching_entry(c.geom, c.pos, u.data.ncon, a, np.array([b]), x_past) == expected, (a, b)
