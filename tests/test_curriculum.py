"""StepClimb's step-height curriculum rule (training/curriculum.py), which both trainers apply:
promotions worked out by hand from the rule's statement in the config's comments."""

from __future__ import annotations

import pytest

from wheelleg.training.curriculum import StepHeightCurriculum, final_env_kwargs, level_means, saved_value, schedule_due

SPEC = {"success_threshold": 0.7, "window": 100, "increment": 0.01, "max_height": 0.12}


def test_it_promotes_only_on_a_full_window_at_the_threshold():
    rule = StepHeightCurriculum(SPEC, (0.05, 0.10))
    assert rule.active and rule.window == 100
    assert not rule.promote(1.0, 99)  # one episode short of the window
    assert not rule.promote(0.69, 100)  # below the threshold
    assert not rule.promote(None, 100)  # no outcome recorded
    assert rule.range == [0.05, 0.10]
    assert rule.promote(0.7, 100)  # at the threshold
    assert rule.range == [0.05, 0.11]
    assert rule.promote(0.9, 250)
    assert rule.range == [0.05, 0.12]
    assert not rule.promote(1.0, 100)  # at max_height: it stays
    assert rule.range == [0.05, 0.12]


def test_the_last_increment_stops_at_max_height():
    rule = StepHeightCurriculum({**SPEC, "increment": 0.015}, (0.05, 0.11))
    assert rule.promote(1.0, 100) and rule.range == [0.05, 0.12]  # not 0.125


def test_the_range_is_saved_and_restored():
    rule = StepHeightCurriculum(SPEC, (0.05, 0.10))
    rule.promote(1.0, 100)
    saved = rule.state()
    assert saved == {"step_height_range": [0.05, 0.11]}
    fresh = StepHeightCurriculum(SPEC, (0.05, 0.10))
    fresh.restore(saved)
    assert fresh.range == [0.05, 0.11]
    fresh.restore({})  # a checkpoint of a run without the curriculum leaves the range alone
    assert fresh.range == [0.05, 0.11]


@pytest.mark.parametrize("spec, start", [(None, (0.05, 0.10)), (SPEC, None), ({}, (0.05, 0.10))])
def test_without_a_spec_or_a_range_it_never_promotes(spec, start):
    rule = StepHeightCurriculum(spec, start)
    assert not rule.active and rule.window == 0 and rule.range is None
    assert not rule.promote(1.0, 10_000)
    rule.restore({"step_height_range": [0.05, 0.2]})
    assert rule.range is None


def test_the_cost_ramp_rises_linearly_and_releases_held_terms_at_their_step():
    from wheelleg.training.curriculum import cost_ramp

    spec = {"start": 0.2, "steps": 1000, "after": {"roll_pitch_excess": 1500, "action_bound": 500}}
    assert cost_ramp(None, 10) is None
    assert cost_ramp(spec, 0) == (0.2, ("action_bound", "roll_pitch_excess"))
    assert cost_ramp(spec, 500) == (pytest.approx(0.6), ("roll_pitch_excess",))  # released at its step
    assert cost_ramp(spec, 2000) == (1.0, ())
    assert cost_ramp({"start": 0.5, "steps": 10}, 5) == (0.75, ())


def test_level_means_leave_out_envs_not_yet_placed():
    state = {"terrain_level": [2, None, 4, 3], "other": [None, None]}
    assert level_means(state) == {"curriculum/terrain_level_mean": pytest.approx(3.0)}
    assert level_means({}) == {}


def test_a_resumed_run_with_more_envs_takes_the_saved_values_in_turn():
    saved = [5, None, 7]
    assert [saved_value(saved, k) for k in range(5)] == [5, None, 7, 5, None]
    assert saved_value([], 0) is None


def test_the_schedule_is_due_by_steps_and_the_final_kwargs_merge_every_stage():
    schedule = {100: {"max_yaw_rate": 1.0}, 50: {"reward_weights": {"drift": -5.0}}, 300: {"max_yaw_rate": 0.5}}
    assert schedule_due(schedule, 49, set()) == []
    assert schedule_due(schedule, 120, set()) == [(50, schedule[50]), (100, schedule[100])]  # in order
    assert schedule_due(schedule, 120, {50}) == [(100, schedule[100])]
    assert schedule_due(None, 10**9, set()) == []
    config = {"env_kwargs": {"max_yaw_rate": 1.5, "reward_weights": {"turn": 2.0, "drift": -20.0}},
              "env_schedule": schedule}
    assert final_env_kwargs(config) == {"max_yaw_rate": 0.5, "reward_weights": {"turn": 2.0, "drift": -5.0}}
    assert final_env_kwargs({"env_kwargs": None}) == {}
