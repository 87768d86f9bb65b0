"""The policies shipped in policies/: they load, climb a step, make half turns and cross stairs and a ditch, smoothly.

The motion bars here are loose enough for a few episodes, and tight enough that the policies of
wheelleg 0.4 fail them: those saturated 31-39 % of their action entries, changed their actions by
0.25 a step and had a leg motor at its envelope in every step.

They load through the safe loader; a folder still in SB3's pickle format (model.zip, until
``python -m wheelleg.training.policy_io convert policies/<task> --trust-pickle`` has been run on
it) is loaded with ``trust_pickle=True``: these files are the project's own."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from wheelleg.envs.robot.params import RobotParams
from wheelleg.envs.tasks.registry import TASKS
from wheelleg.training import evaluate, policy_io

POLICIES = Path(__file__).resolve().parents[1] / "policies"


def shipped(task: str) -> tuple[Path, bool]:
    """(folder, whether it is in SB3's pickle format) of a shipped policy."""
    path = POLICIES / task
    if (path / policy_io.WEIGHTS).exists():
        return path, False
    if (path / policy_io.SB3_MODEL).exists():
        return path, True
    pytest.skip(f"no shipped policy in {path} (see the open training issue)")


def evaluate_shipped(task: str, **kwargs):
    path, sb3 = shipped(task)
    return evaluate.evaluate_dir(path, trust_pickle=sb3, **kwargs)


def test_step_climb_policy_climbs_smoothly():
    # at the bar's height, 0.20 m (the clone of the scripted gentle climb over 0.15-0.20 m, session 16: 99 of
    # 100 on seeds 1000-1099)
    summary = evaluate_shipped("step_climb", episodes=5, seed=777, env_kwargs={"step_height_range": [0.2, 0.2]})
    assert summary["success_rate"] >= 0.8, summary["per_episode"]
    # the issue's motion bars, with room for five episodes: 0.4's policy had a leg motor at its
    # envelope in every step and changed its action by 0.27 a step; 0.6's (a climb on momentum)
    # held 17 % of its entries at their end and pitched its trunk at 2.27 rad/s
    assert summary["effort_at_limit_frac"] <= 0.05, summary
    assert summary["action_saturation_frac"] <= 0.05, summary
    assert summary["action_change_mean"] <= 0.05, summary
    assert summary["peak_roll_pitch_rate"] <= 2.0, summary


def test_turn_policy_makes_half_turns_on_a_small_radius():
    trunk_length = RobotParams().trunk.length
    summary = evaluate_shipped("turn", episodes=4, seed=777, env_kwargs={"turn_angle_range": [math.pi, math.pi]})
    assert summary["success_rate"] >= 0.75, summary["per_episode"]
    # the bar's radius, 0.10 trunk lengths, with room for four episodes (0.7's policy: 0.051 m over 100)
    assert summary["turning_yaw_rate_rad_s"] >= 0.5 and summary["turn_radius_m"] <= 0.12 * trunk_length, summary
    assert summary["peak_yaw_rate_rad_s"] <= 1.5, summary  # the 0.4 policy spun at 3.5 rad/s on average
    assert summary["effort_at_limit_frac"] <= 0.05, summary  # 0.4: 0.996; 0.5: 0.67; 0.6: 0.021
    # the pinned steering lock of 0.6's policy (28 % of its entries) fails this
    assert summary["action_saturation_frac"] <= 0.05, summary
    assert summary["action_change_mean"] <= 0.05, summary


def _traverse_tile(terrain_type: str, level: int, episodes: int = 3):
    """The shipped Traverse policy on one tile at 1 m/s straight ahead, as ``capability`` pins it."""
    return evaluate_shipped("traverse", episodes=episodes, seed=9000, env_kwargs={
        "terrain_types": [terrain_type], "start_level": level, "curriculum": False, "speed_range": [1.0, 1.0],
        "yaw_rate_range": [0.0, 0.0], "zero_command_prob": 0.0, "end_on_success": True})


@pytest.mark.parametrize("terrain_type, level", [("stairs_up", 3), ("stairs_down", 5), ("ditch", 5)])
def test_traverse_policy_crosses_stairs_and_a_ditch_smoothly(terrain_type, level):
    # stairs of 0.093 m up and 0.129 m down, a trench 0.19 m wide (its teacher, the terrain drive: 10 of 10 each)
    summary = _traverse_tile(terrain_type, level)
    assert summary["success_rate"] >= 2 / 3, summary["per_episode"]
    assert summary["action_saturation_frac"] <= 0.05, summary
    assert summary["action_change_mean"] <= 0.05, summary
    assert summary["effort_at_limit_frac"] <= 0.1, summary


def test_traverse_policy_stops_short_of_a_curb_it_cannot_climb():
    # a 0.19 m curb (level 7): the command drive's robot slams into it at speed and falls; the
    # teacher, and its clone, stop short of it
    summary = _traverse_tile("step_up", 7, episodes=2)
    # no success and no fall: each episode runs to its time limit
    steps = TASKS["traverse"].max_episode_steps
    assert summary["success_rate"] == 0.0 and all(e["steps"] == steps for e in summary["per_episode"]), summary
    assert summary["peak_wheel_force_weights_worst"] <= 2.0, summary


@pytest.mark.parametrize("task", sorted(TASKS))
def test_summary_has_the_metrics_of_the_task(task):
    spec = TASKS[task]
    summary = evaluate_shipped(task, episodes=2, seed=3)
    assert summary["env_id"] == spec.env_id and len(summary["per_episode"]) == 2
    for key in ("success_rate", "episodes", "seed", "mean_return", *spec.episode_metrics):
        assert math.isfinite(summary[key]), key
    for key in spec.episode_metrics:  # the summary is the mean over the episodes
        assert summary[key] == pytest.approx(sum(e[key] for e in summary["per_episode"]) / 2)
    if spec.best_success:
        metric, name = spec.best_success
        ok = [e[metric] for e in summary["per_episode"] if e["success"]]
        assert summary[name] == (max(ok) if ok else 0.0)
    assert summary["mean_return"] == pytest.approx(sum(e["return"] for e in summary["per_episode"]) / 2)
    for key in evaluate.WORST_KEYS:  # the worst episode's value, beside the mean
        assert summary[f"{key}_worst"] == max(e[key] for e in summary["per_episode"])


def test_evaluate_writes_a_video(tmp_path):
    out = tmp_path / "climb.mp4"
    path, sb3 = shipped("step_climb")
    evaluate.main([str(path), "--episodes", "1", "--seed", "7", "--video", str(out), *["--trust-pickle"] * sb3])
    assert out.stat().st_size > 10_000
