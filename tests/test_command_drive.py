"""The Traverse baseline ``scripted:command_drive``: its actions follow the observed command, it
drives and turns the way the command asks, and evaluate's summary and table report the Traverse
metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wheelleg.envs.robot.sensing import BASE_OBS_SIZE
from wheelleg.policies.scripted import SCRIPTED_POLICIES, CommandDrive
from wheelleg.training import evaluate

OBS_SIZE = BASE_OBS_SIZE + 2 + 165
SWINGS = [1, 3, 5, 7]  # fl, fr, rl, rr
# the default robot, written out here: wheel radius 0.1 m, differential speed limit 20 rad/s,
# wheels 0.22 m ahead of and behind the trunk centre at the stance, swing limits ±0.7 rad
RADIUS, WHEEL_SPEED_MAX, WHEELBASE, SWING_MAX = 0.10, 20.0, 0.44, 0.7


def obs_with(speed: float, yaw_rate: float) -> np.ndarray:
    obs = np.random.default_rng(0).normal(size=OBS_SIZE)  # whatever the rest says, only the command counts
    obs[BASE_OBS_SIZE:BASE_OBS_SIZE + 2] = speed, yaw_rate
    return obs


def act(speed: float, yaw_rate: float) -> np.ndarray:
    action, state = CommandDrive().predict(obs_with(speed, yaw_rate))
    assert state is None and action.shape == (10,)
    return action


def test_it_is_registered_as_command_drive():
    assert SCRIPTED_POLICIES["command_drive"] is CommandDrive


def test_the_zero_command_is_the_zero_action():
    np.testing.assert_array_equal(act(0.0, 0.0), np.zeros(10))


def test_a_forward_command_drives_both_differentials_at_its_wheel_speed():
    a = act(0.5, 0.0)
    # 0.5 m/s on 0.1 m wheels = 5 rad/s = 0.25 of the 20 rad/s limit
    assert a[8] == a[9] == pytest.approx(0.25)
    np.testing.assert_array_equal(a[:8], np.zeros(8))  # legs at the stance, wheels straight
    assert act(-1.0, 0.0)[8] == pytest.approx(-0.5)
    assert act(5.0, 0.0)[8] == act(5.0, 0.0)[9] == 1.0  # past the limit: clipped
    assert act(-5.0, 0.0)[9] == -1.0


def test_a_left_yaw_command_swings_the_wheels_the_way_that_turns_left():
    a = act(0.5, 0.5)
    # FourWheelSteer: swings (s, -s, -s, s) with s > 0 driving forward turn right; left is s < 0
    assert a[1] < 0 and a[3] > 0 and a[5] > 0 and a[7] < 0
    # the steer angle of a four-wheel-steered turn of radius v / w: tan(delta) = w L / (2 v)
    expected = math.atan(0.5 * WHEELBASE / (2 * 0.5)) / SWING_MAX
    np.testing.assert_allclose(a[SWINGS], [-expected, expected, expected, -expected], rtol=1e-6)
    np.testing.assert_allclose(act(0.5, -0.5)[SWINGS], -a[SWINGS], rtol=1e-6)  # right: the mirror image
    np.testing.assert_allclose(act(-0.5, 0.5)[SWINGS], -a[SWINGS], rtol=1e-6)  # backwards: flipped
    assert a[0] == a[2] == a[4] == a[6] == 0.0


def test_the_steer_angle_uses_a_floor_speed_and_stays_within_the_swing_limits():
    # standing still, the turn is steered as at 0.2 m/s
    slow = act(0.0, 0.2)
    assert slow[1] == pytest.approx(-math.atan(0.2 * WHEELBASE / (2 * 0.2)) / SWING_MAX, rel=1e-6)
    assert slow[8] == slow[9] == 0.0
    sharp = act(0.5, 50.0)  # atan -> 1.55 rad, past the 0.7 rad limit
    np.testing.assert_allclose(sharp[SWINGS], [-1, 1, 1, -1])


def test_a_batch_is_acted_on_row_by_row():
    obs = np.stack([obs_with(0.5, 0.0), obs_with(0.0, 0.0), obs_with(0.5, 0.5)])
    actions, _ = CommandDrive().predict(obs, episode_start=np.array([True, True, True]))
    assert actions.shape == (3, 10)
    np.testing.assert_array_equal(actions[0], act(0.5, 0.0))
    np.testing.assert_array_equal(actions[1], np.zeros(10))
    np.testing.assert_array_equal(actions[2], act(0.5, 0.5))


@pytest.mark.parametrize("command", [(0.5, 0.5), (0.5, -0.5)])
def test_in_the_env_it_turns_the_way_the_command_asks(command):
    import gymnasium as gym

    env = gym.make("wheelleg:WheelLeg/Traverse-v0", terrain_types=("flat",), start_level=0, curriculum=False)
    policy = CommandDrive()
    obs, _ = env.reset(seed=3, options={"command": command})
    assert tuple(obs[env.unwrapped.observation_layout["command"]]) == command
    speeds, yaw_rates = [], []
    for t in range(150):  # 3 s
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        assert not (terminated or truncated), info
        if t >= 50:  # after the start-up
            speeds.append(info["forward_speed"])
            yaw_rates.append(info["yaw_rate"])
    env.close()
    assert np.mean(speeds) == pytest.approx(command[0], abs=0.1)
    assert np.mean(yaw_rates) == pytest.approx(command[1], abs=0.15)  # the sign above all


FLAT_FORWARD = {"terrain_types": ["flat"], "start_level": 0, "curriculum": False, "speed_range": [0.5, 0.5],
                "yaw_rate_range": [0.0, 0.0], "zero_command_prob": 0.0, "end_on_success": True}


def test_evaluate_reports_the_traverse_metrics_and_the_robot_drives(capsys):
    summary = evaluate.evaluate_dir("scripted:command_drive", episodes=2, seed=0, task="traverse",
                                    env_kwargs=FLAT_FORWARD)
    assert summary["env_id"] == "WheelLeg/Traverse-v0" and len(summary["per_episode"]) == 2
    for key in ("terrain_level_mean", "speed_tracking_rms", "yaw_rate_tracking_rms", "success_by_type"):
        assert key in summary, key
    assert summary["terrain_level_mean"] == 0.0
    # it drives at the commanded 0.5 m/s, straight: standing still would be an RMS error of 0.5,
    # stance_drive's 0.8 m/s one of about 0.3; the start from rest costs some
    assert summary["speed_tracking_rms"] < 0.15, summary["per_episode"]
    assert summary["yaw_rate_tracking_rms"] < 0.1, summary["per_episode"]
    assert set(summary["success_by_type"]) == {"flat"} and len(summary["success_by_type"]["flat"]) == 1
    assert summary["success_by_type"]["flat"][0] == summary["success_rate"]
    for episode in summary["per_episode"]:
        assert episode["terrain_type"] == "flat" and episode["terrain_level"] == 0
    evaluate.print_table(summary)
    out = capsys.readouterr().out
    assert "speed_tracking_rms" in out
    assert ["success_by_type[flat]", f"{summary['success_rate']:.2f}"] in [l.split() for l in out.splitlines()]


def test_print_table_gives_a_line_per_success_group(capsys):
    summary = {"env_id": "WheelLeg/Traverse-v0", "policy_dir": "somewhere", "env_kwargs": {}, "episodes": 7,
               "success_rate": 0.5, "mean_return": 1.25, "terrain_level_mean": 1.5,
               "success_by_type": {"stairs_up": [1.0, 0.8, None], "ditch": [None, 0.25, 0.0]}}
    evaluate.print_table(summary)
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line.split()[1:] for line in lines if line.strip().startswith("success_by_type")}
    assert rows == {"success_by_type[stairs_up]": ["1.00", "0.80", "n/a"],
                    "success_by_type[ditch]": ["n/a", "0.25", "0.00"]}
    assert lines.index(next(l for l in lines if "success_by_type[stairs_up]" in l)) < \
        lines.index(next(l for l in lines if "success_by_type[ditch]" in l))  # in the summary's order
    assert any(l.split() == ["terrain_level_mean", "1.5"] for l in lines)
    # a task without success_by tables prints none
    evaluate.print_table({"env_id": "WheelLeg/Turn-v0", "policy_dir": "x", "env_kwargs": {}, "success_rate": 1.0})
    assert "success_by" not in capsys.readouterr().out
