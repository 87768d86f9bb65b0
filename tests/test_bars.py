"""training/bars.py: the bar checks, the minutes of a resumed run, and bars that name real summary keys."""

from __future__ import annotations

import json

import pytest

from wheelleg.envs.tasks.registry import MOTION_BARS, TASKS
from wheelleg.training import bars, evaluate


def test_check_bars_compares_each_value_and_fails_a_missing_one():
    summary = {"a": 0.9, "b": 0.05, "c": 0.051, "d": None, "t": 120.0}
    spec = {"a": (">=", 0.9), "b": ("<=", 0.05), "c": ("<=", 0.05), "d": ("<=", 1.0), "e": (">=", 0.0),
            "t": ("<", 120.0)}
    result = bars.check_bars(summary, spec)
    assert {k: r["passed"] for k, r in result.items()} == {"a": True, "b": True, "c": False, "d": False, "e": False,
                                                            "t": False}
    assert result["c"] == {"value": 0.051, "op": "<=", "limit": 0.05, "passed": False}


def test_training_minutes_add_up_over_resumed_sessions(tmp_path):
    rows = ["time/total_timesteps,time/time_elapsed,rollout/ep_rew_mean",
            "1000,60,1", "2000,120,1", ",,",  # an evaluation row without times
            "3000,30,1", "4000,90,1"]  # resumed: SB3's clock starts again
    (tmp_path / "progress.csv").write_text("\n".join(rows) + "\n")
    minutes = bars.training_minutes(tmp_path)
    assert minutes == {1000: 1.0, 2000: 2.0, 3000: 2.5, 4000: 3.5}
    assert bars.minutes_at(minutes, 2500) == 2.5 and bars.minutes_at(minutes, 5000) is None


def test_the_deployable_bars_are_the_issue_s_numbers():
    assert MOTION_BARS["effort_at_limit_frac"] == ("<=", 0.05)
    assert MOTION_BARS["peak_wheel_force_weights"] == ("<=", 2.0)
    assert MOTION_BARS["peak_wheel_force_weights_worst"] == ("<=", 3.0)
    assert TASKS["step_climb"].bars["success_rate"] == (">=", 0.9)
    assert TASKS["step_climb"].bar_env_kwargs["step_height_range"] == [0.2, 0.2]
    assert TASKS["step_climb"].randomized_bars["success_rate"] == (">=", 0.8)
    assert TASKS["turn"].bars["turn_radius_m"] == ("<=", pytest.approx(0.06))  # 0.10 of the 0.6 m trunk
    assert TASKS["turn"].randomized_bars["success_rate"] == (">=", 0.85)


@pytest.mark.parametrize("task, policy", [("step_climb", "scripted:stance_drive"), ("turn", "scripted:four_wheel_steer")])
def test_every_bar_names_a_key_of_the_evaluation_summary(task, policy):
    spec = TASKS[task]
    summary = evaluate.evaluate_dir(policy, episodes=1, seed=0, task=task, env_kwargs=dict(spec.bar_env_kwargs))
    for key in (*spec.bars, *spec.randomized_bars):
        assert summary.get(key) is not None, key
    result = bars.check_bars(summary, spec.bars)
    assert not all(r["passed"] for r in result.values())  # the scripted baselines do not reach them


def test_bars_of_a_scripted_baseline_need_its_task(tmp_path, capsys):
    out = tmp_path / "bars.json"
    bars.main(["scripted:k_turn", "--task", "turn", "--env-kwargs", '{"action_filter_hz": 4.0}', "--episodes", "2",
               "--seed", "1000", "--json", str(out)])
    result = json.loads(out.read_text())
    assert set(result["bars"]) == set(TASKS["turn"].bars)
    assert result["summary"]["env_kwargs"]["action_filter_hz"] == 4.0
    assert result["bars"]["action_saturation_frac"]["value"] == 0.0  # 0.9 of the steering lock
    with pytest.raises(SystemExit):
        bars.main(["scripted:k_turn", "--episodes", "1"])
    assert "needs --task" in capsys.readouterr().err
