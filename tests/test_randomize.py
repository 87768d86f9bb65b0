"""Domain randomisation, the action filter and the regularisation reward terms."""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import wheelleg  # noqa: F401
from wheelleg.envs.robot.sensing import OBSERVATION_LAYOUT
from wheelleg.envs.tasks.randomize import OBSERVATION_NOISE, Randomization


def rollout(env, seed, steps=40, action_seed=1):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    out = [obs]
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(rng.uniform(-0.5, 0.5, 10).astype(np.float32))
        out.append(obs)
        if term or trunc:
            break
    return np.array(out)


def test_a_seeded_randomised_episode_is_reproducible():
    a = rollout(gym.make("WheelLeg/StepClimb-v0", randomize=True), seed=3)
    b = rollout(gym.make("WheelLeg/StepClimb-v0", randomize=True), seed=3)
    c = rollout(gym.make("WheelLeg/StepClimb-v0", randomize=True), seed=4)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_draws_stay_in_their_ranges_and_do_not_accumulate():
    env = gym.make("WheelLeg/Turn-v0", randomize=True).unwrapped
    m, trunk = env.model, env.robot.trunk_body
    nominal_trunk = env._randomizer._nominal["body_mass"][trunk]
    nominal_legs = env._randomizer._nominal["body_mass"][env._randomizer._leg_bodies]
    c = Randomization()
    masses, frictions, strengths, latencies = [], [], [], []
    for seed in range(40):
        env.reset(seed=seed)
        d = env._randomizer.draw
        masses.append(m.body_mass[trunk] - nominal_trunk)
        frictions.append(m.geom_friction[env.robot.wheel_geoms[0], 0])
        strengths.append(env.commander.motors.table["strength"].copy())
        latencies.append(d.latency_substeps)
        massive = nominal_legs > 0  # the chains' joint frames are massless bodies
        scale = m.body_mass[env._randomizer._leg_bodies][massive] / nominal_legs[massive]
        assert np.all((scale >= c.link_mass_scale[0] - 1e-12) & (scale <= c.link_mass_scale[1] + 1e-12))
    assert min(masses) >= c.payload_kg[0] - 1e-9 and max(masses) <= c.payload_kg[1] + 1e-9
    assert np.mean(masses) == pytest.approx(np.mean(c.payload_kg), abs=0.6)  # not drifting off
    assert min(frictions) >= c.friction[0] and max(frictions) <= c.friction[1]
    s = np.array(strengths)
    assert s.min() >= c.motor_strength[0] and s.max() <= c.motor_strength[1] and s.std() > 0.02
    assert set(latencies) <= set(range(0, env.frame_skip + 1)) and len(set(latencies)) > 2
    # off again: the nominal robot
    plain = gym.make("WheelLeg/Turn-v0").unwrapped
    plain.reset(seed=0)
    assert plain.model.body_mass[trunk] == nominal_trunk


def test_latency_delays_the_response_by_whole_substeps():
    """With 20 ms of latency (all five 4 ms substeps but the last), the legs answer a lift later."""
    def lift(latency):
        env = gym.make("WheelLeg/StepClimb-v0", reset_noise_scale=0.0,
                       randomize={"latency_s": (latency, latency), "friction": (1.0, 1.0), "payload_kg": (0.0, 0.0),
                                  "link_mass_scale": (1.0, 1.0), "motor_strength": (1.0, 1.0), "push_speed_m_s": 0.0,
                                  "noise_scale": 0.0}).unwrapped
        env.reset(seed=0)
        a = np.zeros(10, np.float32)
        a[0] = 1.0  # lift the front-left wheel
        env.step(a)
        return env.data.qvel[env.robot.dof_alpha[0]], env._randomizer.draw.latency_substeps
    v0, n0 = lift(0.0)
    v1, n1 = lift(0.02)
    assert n0 == 0 and n1 == 5
    assert v0 > 0.5 and abs(v1) < 0.5 * v0


def test_pushes_kick_the_trunk():
    env = gym.make("WheelLeg/Turn-v0", randomize={"push_interval_s": (0.1, 0.1), "push_speed_m_s": 0.5}).unwrapped
    env.reset(seed=1)
    for _ in range(20):
        env.step(np.zeros(10, np.float32))
    log = env._randomizer.draw.push_log
    assert len(log) >= 2 and all(0 <= speed <= 0.5 for _, speed, _ in log)


def test_observation_noise_has_the_documented_scale_per_channel():
    env = gym.make("WheelLeg/StepClimb-v0", randomize={"noise_scale": 1.0}).unwrapped
    env.reset(seed=0)
    samples = np.array([env._randomizer.noise(OBSERVATION_LAYOUT, env.observation_space.shape[0], env.np_random)
                        for _ in range(4000)])
    for name, sl in OBSERVATION_LAYOUT.items():
        assert samples[:, sl].std() == pytest.approx(OBSERVATION_NOISE[name], rel=0.05, abs=1e-12), name
    assert np.all(samples[:, sl.stop:] == 0)  # the command is exact


def test_action_filter_is_a_first_order_low_pass():
    hz = 2.0
    env = gym.make("WheelLeg/Turn-v0", action_filter_hz=hz).unwrapped
    env.reset(seed=0)
    gain = 1 - math.exp(-2 * math.pi * hz * env.dt)
    a = np.zeros(10, np.float32)
    a[8:] = 1.0
    prev = OBSERVATION_LAYOUT["previous_action"]
    for k in range(1, 6):
        obs, *_ = env.step(a)
        np.testing.assert_allclose(obs[prev][8:], 1 - (1 - gain) ** k, rtol=1e-12)


@pytest.mark.parametrize("hz", [None, 4.0])
def test_action_slew_caps_the_executed_legs_step_only(hz):
    """With ``action_slew`` the executed leg entries (0-7) move at most that much a step, at the
    filter's own pace while its step is smaller; the wheel entries keep the filter alone."""
    slew = 0.05
    env = gym.make("WheelLeg/Turn-v0", action_filter_hz=hz, action_slew=slew).unwrapped
    env.reset(seed=0)
    gain = 1.0 if hz is None else 1 - math.exp(-2 * math.pi * hz * env.dt)
    a = np.full(10, 0.25, np.float32)  # exact in float32
    prev = OBSERVATION_LAYOUT["previous_action"]
    legs, wheels, seen = np.zeros(8), np.zeros(2), []
    for _ in range(12):
        obs, *_ = env.step(a)
        seen.append(obs[prev][0])
        legs += np.clip(gain * (0.25 - legs), -slew, slew)  # the closed form, step by step
        wheels += gain * (0.25 - wheels)
        np.testing.assert_allclose(obs[prev][:8], legs, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(obs[prev][8:], wheels, rtol=1e-12)
    assert seen[0] == pytest.approx(slew)  # both filters' first step is larger than the slew
    if hz is None:
        assert seen[3] < 0.25 and seen[4] == pytest.approx(0.25)  # 0.25 / slew = 5 steps


def test_regularisation_terms_read_what_they_say():
    weights = {"action_smoothness": -1.0, "motor_power": -1.0, "wheel_impact": -1.0, "roll_pitch_rate": -1.0,
               "motor_saturation": -1.0}
    env = gym.make("WheelLeg/StepClimb-v0", reward_weights=weights, wheel_impact_threshold=0.2).unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, 10).astype(np.float32) for _ in range(3)]
    for a in actions:
        _, _, term, _, info = env.step(a)
        assert not term
    a2, a1, a0 = (np.clip(np.asarray(x, float), -1, 1) for x in actions[::-1])
    dt, weight = env.dt, env.robot_weight_n
    assert info["reward_action_smoothness"] == pytest.approx(-np.mean((a2 - 2 * a1 + a0) ** 2) * dt, rel=1e-9)
    assert info["reward_motor_power"] == pytest.approx(-info["motor_power_elec"].sum() / weight * dt, rel=1e-9)
    excess = np.maximum(info["wheel_normal_force"] / weight - 0.2, 0).sum()
    assert info["reward_wheel_impact"] == pytest.approx(-excess * dt, rel=1e-9, abs=1e-15)
    w = info["trunk_angular_velocity"]
    assert info["reward_roll_pitch_rate"] == pytest.approx(-(w[0] ** 2 + w[1] ** 2) * dt, rel=1e-9)
    assert info["reward_motor_power"] < 0
    at_limit = float(max(info["motor_load"][:8]) >= 0.98)
    assert info["reward_motor_saturation"] == pytest.approx(-at_limit * dt, abs=1e-15)


def test_a_copied_randomised_env_continues_bit_for_bit():
    import copy
    import pickle

    env = gym.make("WheelLeg/StepClimb-v0", randomize=True).unwrapped
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step(rng.uniform(-0.3, 0.3, 10).astype(np.float32))
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    actions = [rng.uniform(-0.3, 0.3, 10).astype(np.float32) for _ in range(15)]
    ref = [env.step(a)[0] for a in actions]
    for c in copies:
        assert c.commander.motors is c._randomizer.commander.motors  # draws land on the motors in use
        np.testing.assert_array_equal([c.step(a)[0] for a in actions], ref)
    env.reset(seed=3)  # the copies' model is their own: a new draw on the original leaves them be
    assert not np.shares_memory(copies[0].model.body_mass, env.model.body_mass)


def test_action_bound_charges_the_raw_action_past_the_bound():
    env = gym.make("WheelLeg/Turn-v0", reward_weights={"action_bound": -2.0}, action_bound=0.8).unwrapped
    env.reset(seed=0)
    raw = np.array([3.0, -1.5, 0.85, -0.8, 0.0, 0.5, -0.81, 0.79, 1.0, -2.0], np.float32)
    _, _, _, _, info = env.step(raw)
    excess = [2.2, 0.7, 0.05, 0.0, 0.0, 0.0, 0.01, 0.0, 0.2, 1.2]  # |raw| - 0.8 where positive, by hand
    expected = -2.0 * np.mean(np.square(excess)) * env.dt
    assert info["reward_action_bound"] == pytest.approx(expected, rel=1e-6)
    assert info["action_clipped"] > 0  # the robot got the clipped action: the charge is on the raw one


def test_roll_pitch_excess_charges_only_the_speed_above_the_limit():
    env = gym.make("WheelLeg/StepClimb-v0", reward_weights={"roll_pitch_excess": -1.0},
                   roll_pitch_rate_limit=1.0).unwrapped
    env.reset(seed=0)
    for wx, wy, expected in ((0.6, 0.8, 0.0), (1.2, 1.6, 1.0), (-3.0, 0.0, 4.0)):  # |w| 1, 2, 3 rad/s
        env.data.qvel[3:6] = (wx, wy, 5.0)  # the yaw rate is not the bar's, nor the charge's
        assert env._reward_roll_pitch_excess() == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert "roll_pitch_excess" in env.regularisation_terms


def test_yaw_rate_excess_charges_only_above_the_cap():
    env = gym.make("WheelLeg/Turn-v0", reward_weights={"yaw_rate_excess": -1.0}, max_yaw_rate=1.5).unwrapped
    env.reset(seed=0, options={"turn_angle": 3.0})
    u = env
    for spin, expected in ((1.0, 0.0), (2.5, 1.0), (-3.5, 4.0)):
        u.data.qvel[3:6] = [0.0, 0.0, spin]  # trunk frame; the trunk starts level, so this is the yaw rate
        u._update_task_state()
        assert u._yaw_rate == pytest.approx(spin, rel=1e-2)
        assert u._reward_yaw_rate_excess() == pytest.approx((max(abs(u._yaw_rate) - 1.5, 0.0)) ** 2, rel=1e-9)
        assert u._reward_yaw_rate_excess() == pytest.approx(expected, rel=0.05, abs=1e-3)


def test_early_end_charges_the_time_a_fall_cuts_off():
    env = gym.make("WheelLeg/StepClimb-v0", reward_weights={"early_end": -3.0})
    u = env.unwrapped
    env.reset(seed=0)
    for _ in range(20):
        _, _, term, _, info = env.step(np.zeros(10, np.float32))
        assert not term and info["reward_early_end"] == 0.0
    u.robot.set_stance(u.data, u.params.stance_alpha, trunk_xyz=(0.0, 0.0, 0.02))  # trunk on the floor
    _, _, term, _, info = env.step(np.zeros(10, np.float32))
    limit = env.spec.max_episode_steps * u.dt  # 10 s, read from the registration
    assert term and info["fell"]
    assert info["reward_early_end"] == pytest.approx(-3.0 * (limit - 21 * u.dt), rel=1e-9)
    direct = type(u)(reward_weights={"early_end": -1.0})  # no gym.make: the task registry's limit
    assert direct._time_limit_s() == pytest.approx(limit)


def test_climb_is_paid_at_most_at_the_climb_rate():
    env = gym.make("WheelLeg/StepClimb-v0", max_climb_rate=0.1).unwrapped
    env.reset(seed=0, options={"step_height": 0.1, "step_distance": 0.3})
    env._update_task_state()
    site = env.robot.site_p
    lowest = min(env.data.site_xpos[s, 2] for s in site)
    env.data.qpos[2] += 0.05  # the whole robot 5 cm up in one step: 2.5 m/s
    mujoco.mj_kinematics(env.model, env.data)
    env._update_task_state()
    assert min(env.data.site_xpos[s, 2] for s in site) == pytest.approx(lowest + 0.05, abs=1e-9)
    assert env._reward_climb() == pytest.approx(0.1 * env.dt, rel=1e-12)  # 2 mm paid, 48 mm not


def test_regularisation_scale_scales_only_the_costs_of_motion():
    weights = {"effort": -1.0, "action_rate": -1.0, "motor_power": -1.0, "action_bound": -1.0, "early_end": -1.0}
    envs = [gym.make("WheelLeg/StepClimb-v0", reward_weights=weights).unwrapped for _ in range(2)]
    envs[1].set_regularisation_scale(0.25)
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1.2, 1.2, 10).astype(np.float32) for _ in range(5)]
    infos = []
    for env in envs:
        env.reset(seed=4)
        infos.append([env.step(a)[4] for a in actions])
    for full, scaled in zip(*infos):
        for name in ("effort", "action_rate", "motor_power", "action_bound"):
            assert scaled[f"reward_{name}"] == pytest.approx(0.25 * full[f"reward_{name}"], rel=1e-12, abs=1e-18)
        for name in ("progress", "climb", "success", "fall", "early_end"):  # what the task asks: whole
            assert scaled[f"reward_{name}"] == full[f"reward_{name}"]
    assert infos[0][-1]["reward_effort"] < 0
    with pytest.raises(ValueError, match="regularisation scale"):
        envs[0].set_regularisation_scale(1.5)


def test_held_terms_are_paid_nothing_until_released():
    weights = {"effort": -1.0, "action_rate": -1.0, "roll_pitch_rate": -1.0, "early_end": -1.0}
    env = gym.make("WheelLeg/StepClimb-v0", reward_weights=weights).unwrapped
    rng = np.random.default_rng(1)
    actions = [rng.uniform(-1.2, 1.2, 10).astype(np.float32) for _ in range(5)]

    def run(*args):
        env.set_regularisation_scale(*args)
        env.reset(seed=5)
        return [env.step(a)[4] for a in actions]

    full, held, released = run(0.5), run(0.5, ["action_rate"]), run(0.5, [])
    for a, b, c in zip(full, held, released):
        assert b["reward_action_rate"] == 0.0 != a["reward_action_rate"]  # held: nothing paid
        assert b["reward_effort"] == a["reward_effort"] and b["reward_roll_pitch_rate"] == a["reward_roll_pitch_rate"]
        assert c["reward_action_rate"] == a["reward_action_rate"]  # released: at the ramp's scale again
    with pytest.raises(ValueError, match="held.*progress"):
        env.set_regularisation_scale(1.0, ["progress"])  # what the task asks is never held
    with pytest.raises(TypeError, match="held"):
        env.set_regularisation_scale(1.0, "effort")


def test_latency_shifts_the_set_point_ramp_by_whole_substeps():
    """A command with ``latency`` substeps of delay leaves the servo set-points, at the end of its
    period, where the undelayed ramp stood ``latency`` substeps before its end: (5 - latency) / 5 of
    the way along its linear ramp (a whole period of delay: at its start)."""
    from wheelleg.policies.scripted import standing_robot

    def end_of_period(latency, delayed):
        robot, data, cmd = standing_robot()
        cmd.command(data, robot.params.stance_alpha + 0.4, 0.2)
        if delayed:
            cmd.advance(data, 5, latency=latency, hold_ctrl={int(a): 0.0 for a in robot.act_diff})
        else:  # the reference: the undelayed ramp, stepped by hand for 5 - latency substeps
            cmd.start_period(data, 5)
            cmd.motors.step(data, 5 - latency)
        return data.act[cmd._setpoint_adr].copy()
    ends = {n: end_of_period(n, True) for n in range(6)}
    for n, end in ends.items():
        np.testing.assert_allclose(end, end_of_period(n, False), rtol=0, atol=1e-12)
        np.testing.assert_allclose(end - ends[5], (5 - n) / 5 * (ends[0] - ends[5]), rtol=0, atol=1e-12)
    assert np.max(np.abs(ends[0] - ends[5])) > 0.01  # the ramp does move the set-points
    robot, data, cmd = standing_robot()
    with pytest.raises(ValueError, match="latency"):
        cmd.advance(data, 5, latency=6)


def test_the_wheel_speed_set_point_ramps_at_the_drives_acceleration_limit():
    env = gym.make("WheelLeg/Turn-v0").unwrapped  # flat ground: nothing to crash into
    env.reset(seed=0)
    a_max = env.params.actuators.wheel_accel_max  # rad/s²
    target = env.params.actuators.wheel_speed_max
    a = np.zeros(10, np.float32)
    a[8:] = 1.0  # full speed ahead at once
    set_points = []
    for _ in range(int(target / (a_max * env.dt)) + 3):
        env.step(a)
        set_points.append(env.data.ctrl[env.robot.act_diff].copy())
    set_points = np.array(set_points)
    steps = np.arange(1, len(set_points) + 1)
    expected = np.minimum(a_max * env.dt * steps, target)  # a linear ramp, by hand
    np.testing.assert_allclose(set_points, np.stack([expected, expected], 1), rtol=1e-12)
    a[8:] = -1.0  # and back down at the same rate
    env.step(a)
    np.testing.assert_allclose(env.data.ctrl[env.robot.act_diff], target - a_max * env.dt, rtol=1e-12)


def test_hold_pays_stillness_on_the_top_only():
    env = gym.make("WheelLeg/StepClimb-v0", reward_weights={"hold": 1.0}).unwrapped
    env.reset(seed=0, options={"step_height": 0.1, "step_distance": 0.3})
    env.data.qvel[:] = 0.0
    env._success = False  # still before the step: nothing to hold
    assert env._reward_hold() == 0.0
    env._success = True
    # trunk speed over the ground (world x, y) and yaw rate, against their 1/e scales written out
    for vx, vy, wz, expected in ((0.0, 0.0, 0.0, 1.0), (0.06, 0.08, 0.0, math.exp(-1.0)),
                                 (0.0, 0.0, -0.3, math.exp(-1.0)), (0.1, 0.0, 0.6, math.exp(-5.0))):
        env.data.qvel[[0, 1, 5]] = (vx, vy, wz)
        env.data.qvel[2:5] = (0.3, 0.5, 0.5)  # climbing, rolling and pitching are not the hold's to judge
        assert env._reward_hold() == pytest.approx(expected, rel=1e-12)


def test_hold_is_paid_per_second_after_a_real_success():
    # a robot placed on the top, standing: the step's own success test, then the per-second scaling
    env = gym.make("WheelLeg/StepClimb-v0", reward_weights={"hold": 2.0}, randomize=False)
    u = env.unwrapped
    env.reset(seed=0, options={"step_height": 0.05, "step_distance": 0.3})
    _, _, _, _, info = env.step(np.zeros(10, np.float32))
    assert not info["is_success"] and info["reward_hold"] == 0.0
    top = u.step_edge_x + u.params.trunk.length  # the rear wheels well past the edge
    u.robot.set_stance(u.data, u.params.stance_alpha, trunk_xyz=(top, 0.0, 0.05 + u.params.nominal_ride_height))
    for _ in range(25):  # let it settle onto the top
        _, _, term, _, info = env.step(np.zeros(10, np.float32))
    assert info["is_success"] and not term
    v = u.data.qvel
    still = math.exp(-(v[0] ** 2 + v[1] ** 2) / 0.1**2 - (v[5] / 0.3) ** 2)
    assert still > 0.5 and info["reward_hold"] == pytest.approx(2.0 * still * u.dt, rel=1e-9)


def test_remaining_charges_bill_the_time_a_success_cuts_off_at_the_mean_rate():
    weights = {"remaining_charges": -1.0, "effort": -0.5, "action_rate": -0.5, "success": 0.0}
    env = gym.make("WheelLeg/StepClimb-v0", end_on_success=True, reward_weights=weights, randomize=False)
    u = env.unwrapped
    env.reset(seed=0, options={"step_height": 0.05, "step_distance": 0.3})
    rng = np.random.default_rng(0)
    paid = []  # what the charges cost, step by step, read off info
    for _ in range(30):
        _, _, term, _, info = env.step(rng.uniform(-0.3, 0.3, 10).astype(np.float32))
        assert not term and info["reward_remaining_charges"] == 0.0  # not at a success
        paid.append(info["reward_effort"] + info["reward_action_rate"])
    top = u.step_edge_x + u.params.trunk.length  # the robot put on the top: the next step succeeds
    u.robot.set_stance(u.data, u.params.stance_alpha, trunk_xyz=(top, 0.0, 0.05 + u.params.nominal_ride_height))
    _, reward, term, _, info = env.step(np.zeros(10, np.float32))
    assert term and info["is_success"]
    left = env.spec.max_episode_steps - 31  # 10 s at 50 Hz, 31 steps taken
    assert info["reward_remaining_charges"] == pytest.approx(np.mean(paid) * left, rel=1e-9)
    assert info["reward_remaining_charges"] < 0.0
    assert reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")), rel=1e-12)
    # without end_on_success the episode runs on and pays its charges as they come
    env2 = gym.make("WheelLeg/StepClimb-v0", reward_weights=weights, randomize=False)
    env2.reset(seed=0, options={"step_height": 0.05, "step_distance": 0.3})
    u2 = env2.unwrapped
    env2.step(np.zeros(10, np.float32))
    u2.robot.set_stance(u2.data, u2.params.stance_alpha, trunk_xyz=(top, 0.0, 0.05 + u2.params.nominal_ride_height))
    _, _, term, _, info = env2.step(np.zeros(10, np.float32))
    assert info["is_success"] and not term and info["reward_remaining_charges"] == 0.0
