"""Motion-quality metrics (training/metrics.py): each on a constructed episode with a known value,
their plumbing through evaluate's callback, and the scripted baselines run through evaluate."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from wheelleg.envs.tasks.registry import TASKS
from wheelleg.training import metrics as m
from wheelleg.training.evaluate import _Episodes

DT = 0.02  # the env's 50 Hz control
T = 500  # 10 s: whole periods of 1, 5 and 10 Hz


def sine(freq_hz: float, amplitude: float = 0.5, n: int = T) -> np.ndarray:
    return amplitude * np.sin(2 * np.pi * freq_hz * DT * np.arange(n))


def actions_with(column: np.ndarray, entry: int = 3) -> np.ndarray:
    """(len, 10) actions: ``column`` in one entry, the others constant (no power, no change)."""
    a = np.full((len(column), 10), 0.2)
    a[:, entry] = column
    return a


# ---------------------------------------------------------------------------- action metrics
def test_hf_share_of_sines():
    assert m.action_hf_share(actions_with(sine(10.0)), DT) == pytest.approx(1.0, abs=1e-9)
    assert m.action_hf_share(actions_with(sine(1.0)), DT) == pytest.approx(0.0, abs=1e-9)
    # equal power at 1 and 10 Hz in two entries: half above 5 Hz
    a = actions_with(sine(1.0))
    a[:, 7] = sine(10.0)
    assert m.action_hf_share(a, DT) == pytest.approx(0.5, abs=1e-9)
    # power weights: amplitude 0.6 at 10 Hz and 0.3 at 1 Hz in one entry: 0.36 / (0.36 + 0.09)
    assert m.action_hf_share(actions_with(sine(10.0, 0.6) + sine(1.0, 0.3)), DT) == pytest.approx(0.8, abs=1e-9)
    # the 5 Hz bin itself counts as low
    assert m.action_hf_share(actions_with(sine(5.0)), DT) == pytest.approx(0.0, abs=1e-9)
    assert m.action_hf_share(actions_with(sine(6.0)), DT) == pytest.approx(1.0, abs=1e-9)


def test_hf_share_removes_the_mean_and_is_zero_for_a_constant():
    assert m.action_hf_share(np.full((T, 10), 0.7), DT) == 0.0
    assert m.action_hf_share(actions_with(0.5 + sine(1.0, 0.4)), DT) == pytest.approx(0.0, abs=1e-9)
    # the 25 Hz Nyquist alternation is all high frequency
    assert m.action_hf_share(actions_with(0.3 * (-1.0) ** np.arange(T)), DT) == pytest.approx(1.0)


def test_action_change_mean_of_a_ramp():
    # one entry ramping 0.01 per step, nine constant: mean |Δa| over 10 entries = 0.001
    assert m.action_change_mean(actions_with(-0.5 + 0.01 * np.arange(100))) == pytest.approx(0.001)
    # entries 0..9 ramping at rates 0.001 .. 0.010 per step: mean 0.0055
    a = np.outer(np.arange(50), 0.001 * np.arange(1, 11))
    assert m.action_change_mean(a) == pytest.approx(0.0055)
    # the clipped action: a ramp 0.5 -> 1.4 in steps of 0.1 moves 0.5 over its 9 changes in [-1, 1]
    assert m.action_change_mean(actions_with(0.5 + 0.1 * np.arange(10), entry=0)) == pytest.approx(0.5 / 9 / 10)
    assert m.action_change_mean(np.zeros((1, 10))) is None


def test_action_saturation_frac():
    a = np.zeros((4, 10))
    a[0, 0], a[1, 9], a[2, 5], a[3, 2] = 1.5, -0.995, 0.99, 0.98  # the first three saturated, not 0.98
    assert m.action_saturation_frac(a) == pytest.approx(3 / 40)
    assert m.action_saturation_frac(np.ones((7, 10))) == 1.0


# ---------------------------------------------------------------------------- motor and body metrics
def test_effort_at_limit_counts_the_leg_motors_only():
    load = np.full((10, 10), 0.5)
    load[0, 0] = 0.98  # a screw at its limit
    load[1, 7] = 1.3  # a RUPU drive past it
    load[1, 3] = 0.99  # the same step: counted once
    load[2, 8] = load[3, 9] = 1.0  # the differentials are not leg motors
    load[4, 5] = 0.9799
    assert m.effort_at_limit_frac(load) == pytest.approx(2 / 10)


def test_peaks_work_energy_temperature():
    weight = 200.0
    wheel = np.full((5, 4), 50.0)
    wheel[3, 2] = 300.0
    assert m.peak_wheel_force_weights(wheel, weight) == pytest.approx(1.5)
    omega = np.zeros((5, 3))
    omega[1] = [3.0, 4.0, 0.0]
    omega[2] = [0.0, 0.0, 9.0]  # yaw rate: not a roll/pitch rate
    assert m.peak_roll_pitch_rate(omega) == pytest.approx(5.0)
    mech = np.zeros((50, 10))
    mech[:, 0], mech[:, 1] = 10.0, -30.0  # 10 W of positive work for 1 s; braking not subtracted
    assert m.mech_work_j(mech, DT) == pytest.approx(10.0)
    elec = np.full((50, 10), 2.0)  # 20 W for 1 s
    assert m.elec_energy_j(elec, DT) == pytest.approx(20.0)
    temp = np.full((5, 10), 25.0)
    temp[4, 6] = 71.5
    assert m.max_motor_temperature_c(temp) == 71.5


def test_cost_of_transport():
    assert m.cost_of_transport(400.0, 200.0, 0.5) == pytest.approx(4.0)
    assert m.cost_of_transport(400.0, 200.0, 0.01) is None
    assert m.cost_of_transport(400.0, 200.0, -0.3) is None
    assert m.cost_of_transport(None, 200.0, 0.5) is None


def synthetic_info(t: int, x: float) -> dict:
    """The info contract of the motor model, with known values."""
    return {"motor_load": np.full(10, 0.99 if t % 4 == 0 else 0.5), "motor_power_mech": np.full(10, 1.0),
            "motor_power_elec": np.full(10, 5.0), "motor_temperature": np.full(10, 30.0 + t),
            "wheel_normal_force": np.full(4, 40.0 + t), "trunk_angular_velocity": np.array([0.0, 0.1 * t, 2.0]),
            "x_position": x, "reset_x_position": 0.1}


def test_motion_metrics_accumulates_an_episode():
    mm = m.MotionMetrics(DT, robot_weight_n=100.0, transport=True)
    for t in range(20):
        mm.add(np.full(10, 0.055 * t), synthetic_info(t, x=0.1 + 0.05 * (t + 1)))
    r = mm.result()
    assert list(r) == list(m.METRIC_KEYS)
    assert r["effort_at_limit_frac"] == pytest.approx(5 / 20)
    assert r["action_saturation_frac"] == pytest.approx(2 / 20)  # 0.99 and 1.045 (clipped to 1)
    assert r["action_change_mean"] == pytest.approx((18 * 0.055 + 0.01) / 19)  # the last change clipped
    assert r["peak_wheel_force_weights"] == pytest.approx(59.0 / 100.0)
    assert r["peak_roll_pitch_rate"] == pytest.approx(1.9)
    assert r["mech_work_j"] == pytest.approx(20 * 10 * 1.0 * DT)
    assert r["elec_energy_j"] == pytest.approx(20 * 10 * 5.0 * DT)  # 20 J
    assert r["cost_of_transport"] == pytest.approx(20.0 / (100.0 * 1.0))  # x from 0.1 at the reset to 1.1
    assert r["max_motor_temperature_c"] == 49.0
    assert all(v is None or math.isfinite(v) for v in r.values())


def test_motion_metrics_without_the_motor_model_or_transport():
    mm = m.MotionMetrics(DT, 100.0, transport=False)
    for t in range(5):
        mm.add(np.zeros(10), {"x_position": float(t)})
    r = mm.result()
    for key in ("effort_at_limit_frac", "peak_wheel_force_weights", "peak_roll_pitch_rate", "mech_work_j",
                "elec_energy_j", "cost_of_transport", "max_motor_temperature_c"):
        assert r[key] is None, key
    assert r["action_saturation_frac"] == 0.0 and r["action_change_mean"] == 0.0 and r["action_hf_share"] == 0.0
    # a task that reports it, but the robot has not moved: None, not a division by ~0
    still = m.MotionMetrics(DT, 100.0, transport=True)
    for t in range(5):
        still.add(np.zeros(10), {**synthetic_info(t, 0.105)})
    assert still.result()["cost_of_transport"] is None


def test_mean_ignoring_none_and_the_transport_tasks():
    assert m.mean_ignoring_none([1.0, None, 3.0]) == 2.0
    assert m.mean_ignoring_none([None, None]) is None
    assert m.reports_transport(TASKS["step_climb"]) and not m.reports_transport(TASKS["turn"])


def test_evaluate_callback_splits_episodes_at_the_auto_reset():
    """Two episodes through evaluate's callback: the last step's info is still its episode's."""
    spec = TASKS["step_climb"]
    cb = _Episodes(spec, video=False, dt=DT, robot_weight_n=100.0)
    for episode, (n, level) in enumerate([(4, 1.0), (6, 0.0)]):
        for t in range(n):
            info = {**synthetic_info(t, 0.1 + 0.1 * (t + 1)), "step_height_m": 0.1, "step_height_wheel_radii": 1.0,
                    "episode_return": 1.0, "is_success": True}
            info["motor_temperature"] = np.full(10, 20.0 + 10 * episode + t)
            actions = np.full((1, 10), level if t == n - 1 else 0.0)
            cb({"info": info, "done": t == n - 1, "actions": actions, "i": 0, "env": None}, {})
    first, second = cb.rows
    assert first["steps"] == 4 and second["steps"] == 6
    assert first["max_motor_temperature_c"] == 23.0 and second["max_motor_temperature_c"] == 35.0
    assert first["action_saturation_frac"] == pytest.approx(1 / 4) and second["action_saturation_frac"] == 0.0
    assert first["cost_of_transport"] == pytest.approx(4 * 10 * 5.0 * DT / (100.0 * 0.4))


# ---------------------------------------------------------------------------- scripted baselines
def test_scripted_actions_are_the_baselines():
    from wheelleg.policies.scripted import FourWheelSteer, StanceDrive

    obs = np.zeros((2, 62))
    actions, state = StanceDrive().predict(obs)
    assert state is None and actions.shape == (2, 10)
    np.testing.assert_allclose(actions[0], [0] * 8 + [0.4, 0.4])
    steer = FourWheelSteer()
    obs[0, 59], obs[1, 59] = 1.0, -1.0  # the yaw still to go: left, right
    actions, _ = steer.predict(obs, episode_start=np.array([True, True]))
    np.testing.assert_allclose(actions[0], [0, -1, 0, 1, 0, 1, 0, -1, 0.3, 0.3], atol=1e-7)
    np.testing.assert_allclose(actions[1], [0, 1, 0, -1, 0, -1, 0, 1, 0.3, 0.3], atol=1e-7)
    # the steer is held through the episode, even when the command changes sign
    obs[0, 59] = -0.5
    np.testing.assert_allclose(steer.predict(obs, episode_start=np.array([False, False]))[0][0], actions[0])


def test_four_wheel_steer_turns_the_commanded_way():
    import gymnasium as gym

    from wheelleg.policies.scripted import FourWheelSteer

    env = gym.make("wheelleg:WheelLeg/Turn-v0")
    for angle in (1.0, -1.0):
        policy, start = FourWheelSteer(), True
        obs, _ = env.reset(seed=0, options={"turn_angle": angle})
        for _ in range(50):
            action, _ = policy.predict(obs[None], episode_start=np.array([start]))
            obs, *_, info = env.step(action[0])
            start = False
        assert np.sign(info["yaw_change"]) == np.sign(angle) and abs(info["yaw_change"]) > 0.5, info["yaw_change"]
    env.close()


def test_k_turn_shuttles_with_the_steer_reversed():
    """Unit check of the K-turn's rule on hand-made observations (BASE_OBS_SIZE = 59: the yaw to go,
    then the start point in the heading frame, x ahead; the previous action at 37-46)."""
    from wheelleg.policies.scripted import KTurn

    k = KTurn(swing=0.63, wheel_speed=4.0, reach=0.02, slew=2.0)  # slew 2: no slew, the targets themselves
    obs = np.zeros((1, 62))
    obs[0, 59] = 1.0  # left
    s = 0.63 / 0.7
    left_forward = [0, -s, 0, s, 0, s, 0, -s, 0.2, 0.2]
    np.testing.assert_allclose(k.predict(obs, episode_start=np.array([True]))[0][0], left_forward, atol=1e-6)
    obs[0, 60] = -0.03  # the start 3 cm behind: the trunk is past the reach ahead, so back up, steer reversed
    back = k.predict(obs, episode_start=np.array([False]))[0][0]
    np.testing.assert_allclose(back, [0, s, 0, -s, 0, -s, 0, s, -0.2, -0.2], atol=1e-6)
    obs[0, 60] = 0.0  # inside the reach, after driving forward: on forward
    np.testing.assert_allclose(k.predict(obs, episode_start=np.array([False]))[0][0], left_forward, atol=1e-6)
    obs[0, 37:47] = back  # ... and after backing up (the executed action, in the observation): on back
    np.testing.assert_allclose(k.predict(obs, episode_start=np.array([False]))[0][0], back, atol=1e-6)
    obs[0, 60] = 0.03  # 3 cm behind the start: forward again
    np.testing.assert_allclose(k.predict(obs, episode_start=np.array([False]))[0][0], left_forward, atol=1e-6)
    obs[0, 37:47] = 0.0
    obs[0, 59] = 0.01  # within done_tol of the target: stop
    np.testing.assert_allclose(k.predict(obs, episode_start=np.array([False]))[0][0], np.zeros(10), atol=1e-7)
    obs[0, 59] = 1.0
    obs[0, 37:47] = back  # backing up, now 3 cm behind: the slew turns the executed action round 0.15 a step
    slewed = KTurn(slew=0.15).predict(obs, episode_start=np.array([False]))[0][0]
    np.testing.assert_allclose(slewed - back, np.clip(np.array(left_forward) - back, -0.15, 0.15), atol=1e-6)


def test_k_turn_turns_on_the_spot_in_the_env():
    """The physics, measured from outside the policy: a commanded quarter turn, either way, is made
    with the trunk's path inside a few centimetres, which a steady four-wheel steer (0.31 m) is not."""
    import gymnasium as gym

    from wheelleg.policies.scripted import KTurn

    env = gym.make("wheelleg:WheelLeg/Turn-v0", action_filter_hz=4.0)
    for angle in (math.pi / 2, -math.pi / 2):
        policy, start = KTurn(), True
        obs, _ = env.reset(seed=3, options={"turn_angle": angle})
        x0 = env.unwrapped.data.qpos[:2].copy()
        far = 0.0
        for _ in range(300):
            action, _ = policy.predict(obs[None], episode_start=np.array([start]))
            obs, _, term, trunc, info = env.step(action[0])
            far = max(far, float(np.hypot(*(env.unwrapped.data.qpos[:2] - x0))))
            start = False
            if term or trunc:
                break
        assert info["is_success"], (angle, info["yaw_change"])
        assert abs(info["yaw_change"] - angle) < 0.1 and far < 0.12, (info["yaw_change"], far)
        assert info["turn_radius_m"] < 0.08, info["turn_radius_m"]
    env.close()


def test_evaluate_runs_a_scripted_baseline(tmp_path, capsys):
    from wheelleg.training import evaluate

    out = tmp_path / "eval.json"
    evaluate.main(["scripted:stance_drive", "--task", "step_climb", "--episodes", "2", "--seed", "5", "--json",
                   str(out), "--env-kwargs", '{"step_height_range": [0.05, 0.05]}'])
    printed = capsys.readouterr().out
    summary = json.loads(out.read_text())
    assert summary["env_id"] == "WheelLeg/StepClimb-v0" and summary["success_rate"] == 1.0
    for key in m.METRIC_KEYS:
        assert key in summary and all(key in e for e in summary["per_episode"]), key
        assert key in printed, key
    # the fixed action: no saturation, no change, no power at all
    assert summary["action_saturation_frac"] == 0.0 and summary["action_change_mean"] == 0.0
    assert summary["action_hf_share"] == 0.0
    with pytest.raises(SystemExit, match="--task"):
        evaluate.evaluate_dir("scripted:stance_drive", episodes=1)
    with pytest.raises(SystemExit, match="unknown scripted"):
        evaluate.evaluate_dir("scripted:moonwalk", episodes=1, task="turn")


def test_a_scripted_baseline_takes_keyword_arguments_after_its_name():
    from wheelleg.policies.scripted import StanceDrive, TerrainDrive
    from wheelleg.training.evaluate import scripted_policy

    drive = scripted_policy("scripted:terrain_drive{side_columns: [0.25, 0.5], climb_rate: 0.1}")
    assert isinstance(drive, TerrainDrive) and drive.side_columns == (0.25, 0.5) and drive.climb_rate == 0.1
    assert scripted_policy('scripted:stance_drive{"wheel_speed": 4.0}').action[8] == pytest.approx(
        StanceDrive(wheel_speed=4.0).action[8]) != StanceDrive().action[8]
    for name, match in [("scripted:terrain_drive{climb_rate: 0}", "climb_rate"),
                        ("scripted:terrain_drive{moonwalk: 1}", "moonwalk"),
                        ("scripted:terrain_drive{climb_rate: [}", "YAML"),
                        ("scripted:terrain_drive{1: 2}", "mapping of names"),
                        ("scripted:moonwalk{climb_rate: 0.1}", "unknown scripted")]:
        with pytest.raises(SystemExit, match=match):
            scripted_policy(name)
    from wheelleg.training import evaluate

    name = 'scripted:stance_drive{"wheel_speed": 4.0}'
    summary = evaluate.evaluate_dir(name, episodes=1, seed=5, task="step_climb",
                                    env_kwargs={"step_height_range": [0.05, 0.05]})
    assert summary["env_id"] == "WheelLeg/StepClimb-v0" and summary["policy_dir"] == name


def test_metrics_of_the_real_env():
    """Once the environment's info has the motor model: every metric is a finite number."""
    from wheelleg.training import evaluate

    summary = evaluate.evaluate_dir("scripted:stance_drive", episodes=1, seed=11, task="step_climb",
                                    env_kwargs={"step_height_range": [0.05, 0.05]})
    if summary["effort_at_limit_frac"] is None:
        pytest.skip('the environment\'s info has no "motor_load" yet (the motor model)')
    episode = summary["per_episode"][0]
    for key in m.METRIC_KEYS:
        assert episode[key] is not None and math.isfinite(episode[key]), key
        assert summary[key] == pytest.approx(episode[key]), key
    assert 0.0 <= episode["effort_at_limit_frac"] <= 1.0
    assert episode["peak_wheel_force_weights"] > 0.2  # four wheels carry the weight
    assert episode["elec_energy_j"] >= episode["mech_work_j"] > 0.0  # no motor is more than 100 % efficient
    assert episode["max_motor_temperature_c"] > 0.0


def test_gentle_climb_phases_follow_the_observation():
    """Unit check of GentleClimb's phase rule on hand-made observations (BASE_OBS_SIZE = 59: the
    step's height, then the front wheels' distance to its edge; the previous action at 37-46, in
    pairs (lift, swing) per leg fl, fr, rl, rr, then the differentials; terrain at 47-58, the
    rear wheels' 0.1 m readings at 53 and 56)."""
    from wheelleg.policies.scripted import GentleClimb

    g = GentleClimb(filter_hz=None)
    obs = np.zeros(61)
    prev = obs[37:47]  # a view: writing it sets the observation's previous action
    obs[59], obs[60] = 0.2, 0.3
    obs[47:59] = -0.1  # the flat, a wheel radius below every wheel centre
    assert g.phase(obs) == "approach"
    obs[60] = 0.1  # at the face
    steps = [(None, "lift_fl"), ((0, 0.5), "lift_fl"), ((0, 0.9), "swing_fl"), ((1, 0.95), "lower_fl"),
             ((0, 0.55), "lift_fr"), ((2, 0.9), "swing_fr"), ((3, 0.95), "lower_fr"), ((2, 0.55), "roll_on")]
    for change, phase in steps:
        if change:
            prev[change[0]] = change[1]
        assert g.phase(obs) == phase, (change, g.phase(obs))
        if phase == "lift_fr" and change == (0, 0.55):
            obs[60] = -0.08  # the left wheel set down far over the edge: the right one still comes next
            assert g.phase(obs) == "lift_fr"
            obs[60] = 0.1
    # hysteresis: a clone's actions a little off the script's do not send a leg back a part
    prev[2:4] = 0.7, 0.9  # lowering the front right, its swing drifted under FORWARD: still lowering
    assert g.phase(obs) == "lower_fr"
    prev[2:4] = 0.85, 0.6  # mid-swing, its lift drifted under LIFTED: still swinging
    assert g.phase(obs) == "swing_fr"
    prev[2:4] = 0.6, 0.2  # a lift under HELD with the swing not begun: lifting
    assert g.phase(obs) == "lift_fr"
    prev[2:4] = 0.55, 0.95
    prev[[4, 6]], prev[[5, 7]] = -0.5, 0.9  # the front phases' rear legs
    obs[60] = -0.1  # the front wheels past the edge
    assert g.phase(obs) == "level"
    prev[[4, 6]] = -0.95
    obs[60] = 0.0  # levelling, the distance back over d_level: still levelling
    assert g.phase(obs) == "level"
    obs[56] = 0.1  # the step 0.1 m ahead of the right rear wheel
    assert g.phase(obs) == "swing"
    obs[56] = -0.1
    prev[[5, 7]] = 0.3  # the rear swing on its way back, the step out of sight: still swinging
    assert g.phase(obs) == "swing"
    prev[[5, 7]] = -0.95
    assert g.phase(obs) == "lift"
    # the rear hips' x past the edge is -d - h sin(beta_front) - 2 hip_x (h 0.25 m, hip_x 0.22 m,
    # swing action 1 = 0.7 rad): front legs straight, d = -0.34 puts them at -0.10 m, 0.05 m short
    # of hip_place (-0.05) ...
    obs[60] = -0.34
    prev[[4, 6]] = g.rear_lifted  # 0.7: lifted clear, not all the way (the trunk would lie on a lower step)
    assert g.phase(obs) == "lift"
    prev[[5, 7]] = -0.88  # lifted, the rear swing drifted forward: still lifting, not placing
    assert g.phase(obs) == "lift"
    prev[[5, 7]] = -0.95
    prev[[1, 3]] = -0.9  # ... swung back 0.9, 0.25 sin(0.63) = 0.147 m, past it: place
    assert g.phase(obs) == "place"
    # placing: the rear wheels come forward `rate` a step (no filter: gain 1) and stay up meanwhile
    prev[8:] = 0.3
    a = g.predict(obs, episode_start=np.array([False]))[0]
    np.testing.assert_allclose(a[[5, 7]], -0.95 + 0.04, atol=1e-6)
    np.testing.assert_allclose(a[[4, 6]], 0.7, atol=1e-6)
    np.testing.assert_allclose(a[8:], 0.3 - 0.04, atol=1e-6)
    prev[[5, 7]] = 0.5  # forward: now down
    a = g.predict(obs, episode_start=np.array([False]))[0]
    np.testing.assert_allclose(a[[4, 6]], 0.7 - 0.04, atol=1e-6)
    # through a 4 Hz filter the step is divided by its gain, so the executed action moves `rate`
    b = GentleClimb(filter_hz=4.0).predict(obs, episode_start=np.array([False]))[0]
    gain = 1 - math.exp(-2 * math.pi * 4.0 * 0.02)
    np.testing.assert_allclose(prev[4] + gain * (b[4] - prev[4]), 0.7 - 0.04, atol=1e-6)


def test_gentle_climb_climbs_two_wheel_radii_slowly():
    """The physics, measured from outside the policy: a 0.20 m step (two wheel radii) is climbed,
    every wheel and the trunk ending on the top (the env's own success test, checked against the
    MjData here), with the trunk turning slower than StepClimb's 2 rad/s bar and no action entry
    saturated, on grippy ground and on slippery (friction 0.5, where rolling the front wheels up the
    face fails); the legs locked at the stance (StanceDrive) do not get up at all."""
    import gymnasium as gym

    from wheelleg.envs.tasks.step_climb import on_top_of_step
    from wheelleg.policies.scripted import GentleClimb, StanceDrive

    slippery = {"friction": (0.5, 0.5), "payload_kg": (0.0, 0.0), "payload_offset_m": 0.0, "link_mass_scale": (1, 1),
                "motor_strength": (1, 1), "latency_s": (0, 0), "push_speed_m_s": 0.0, "noise_scale": 0.0}
    for policy, randomize, climbs in ((GentleClimb(), None, True), (GentleClimb(), slippery, True),
                                      (StanceDrive(), None, False)):
        env = gym.make("wheelleg:WheelLeg/StepClimb-v0", step_height_range=(0.2, 0.2), action_filter_hz=4.0,
                       randomize=randomize)
        obs, _ = env.reset(seed=3)
        e, start, peak, saturated, steps, on_top = env.unwrapped, True, 0.0, 0, 0, False
        while True:
            action, _ = policy.predict(obs[None], episode_start=np.array([start]))
            obs, _, term, trunc, info = env.step(action[0])
            start, steps = False, steps + 1
            peak = max(peak, float(np.hypot(*e.data.qvel[3:5])))
            saturated += int(np.sum(np.abs(action[0]) >= 0.99))
            on_top = on_top or on_top_of_step(e.robot, e.data, e.step_edge_x, e.step_height)
            if term or trunc:
                break
        assert on_top == climbs and info["is_success"] == climbs, (type(policy).__name__, info["x_position"])
        if climbs:
            assert not info["fell"] and trunc, info
            assert peak < 2.0 and saturated / (10 * steps) < 0.05, (peak, saturated / (10 * steps))
        env.close()


@pytest.mark.parametrize("height", [0.08, 0.15])
def test_gentle_climb_climbs_lower_steps(height):
    """Below two radii too: a 0.08 m step rolled up at the stance (``roll``), a 0.15 m one climbed
    in the phases with the rear wheels lifted only part way, so that the trunk stays on the corner
    (lifted all the way it lay down on the top, a fall); every wheel ends on the top."""
    import gymnasium as gym

    from wheelleg.envs.tasks.step_climb import on_top_of_step
    from wheelleg.policies.scripted import GentleClimb

    env = gym.make("wheelleg:WheelLeg/StepClimb-v0", step_height_range=(height, height), action_filter_hz=4.0,
                   end_on_success=True)
    obs, _ = env.reset(seed=3)
    e, policy, phases, on_top = env.unwrapped, GentleClimb(), set(), False
    while True:
        phases.add(policy.phase(obs))
        obs, _, term, trunc, info = env.step(policy.action_for(obs, 0, False))
        on_top = on_top or on_top_of_step(e.robot, e.data, e.step_edge_x, e.step_height)
        if term or trunc:
            break
    assert on_top and info["is_success"] and not info["fell"], (height, phases, info["x_position"])
    assert (phases == {"roll"}) == (height <= policy.roll_height), phases
    env.close()


def test_trunk_clears_less_than_two_wheel_radii():
    """Why GentleClimb rides the step's corner: with every leg pressed fully down (the lowest lift),
    the trunk's underside is 0.17-0.19 m above the lowest point of the tilted wheels' rims, less
    than a 0.20 m step, where at the stance it is 0.11-0.13 m. The rim's lowest point is found
    from the wheel geoms' own axes in MjData: a disc of radius r whose axle has vertical
    component a_z reaches r·sqrt(1 - a_z²) below its centre."""
    import mujoco

    from wheelleg.policies.scripted import standing_robot

    robot, data, _ = standing_robot()
    p, m = robot.params, robot.model
    wheels = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
              and abs(m.geom_size[g, 0] - p.wheel.radius) < 1e-9]
    assert len(wheels) == 4
    clearances = []
    for alpha in (p.stance_alpha, p.leg.alpha_limits[0]):
        robot.set_stance(data, alpha)
        mujoco.mj_forward(m, data)
        axle_z = data.geom_xmat[wheels].reshape(-1, 3, 3)[:, 2, 2]
        rim = data.geom_xpos[wheels, 2] - p.wheel.radius * np.sqrt(1 - axle_z ** 2)
        underside = data.xpos[robot.trunk_body, 2] - p.trunk.height / 2  # level trunk
        clearances.append(underside - rim.min())
    assert 0.11 < clearances[0] < 0.13 and 0.17 < clearances[1] < 0.19 < 0.2, clearances
