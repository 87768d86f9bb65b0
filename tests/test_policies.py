"""The policies shipped in policies/: they load, climb a modest step, and make half turns."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from wheelleg.envs.robot.params import RobotParams
from wheelleg.training import evaluate

POLICIES = Path(__file__).resolve().parents[1] / "policies"


def shipped(task: str) -> Path:
    path = POLICIES / task
    if not (path / "model.zip").exists():
        pytest.skip(f"no shipped policy in {path} (see the open training issue)")
    return path


def test_step_climb_policy_climbs_a_modest_step():
    summary = evaluate.evaluate_dir(shipped("step_climb"), episodes=5, seed=777,
                                    env_kwargs={"step_height_range": [0.08, 0.08]})
    assert summary["success_rate"] >= 0.8, summary["per_episode"]


def test_turn_policy_makes_half_turns_on_a_small_radius():
    trunk_length = RobotParams().trunk.length
    summary = evaluate.evaluate_dir(shipped("turn"), episodes=4, seed=777,
                                    env_kwargs={"turn_angle_range": [math.pi, math.pi]})
    assert summary["success_rate"] >= 0.75, summary["per_episode"]
    assert summary["yaw_rate_rad_s"] >= 0.5 and summary["turn_radius_m"] <= 0.25 * trunk_length, summary


def test_evaluate_writes_a_video(tmp_path):
    out = tmp_path / "climb.mp4"
    evaluate.main([str(shipped("step_climb")), "--episodes", "1", "--seed", "7", "--video", str(out)])
    assert out.stat().st_size > 10_000
