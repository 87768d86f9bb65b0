"""Constraints as terminations: the probability rule, the checks, and the episodes they end."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wheelleg  # noqa: F401
from wheelleg.envs.tasks.constraints import Constraint, parse_constraints, termination_probability

ALWAYS = {"limit": -1.0, "span": 1.0}
"""Every measure is >= 0, so a limit of -1 with a span of 1 is violated in full at every step."""


def test_probability_rises_linearly_from_the_limit_to_p_max():
    c = Constraint(limit=2.0, span=0.5, p_max=0.4)
    for measure, expected in [(0.0, 0.0), (2.0, 0.0), (2.125, 0.1), (2.25, 0.2), (2.5, 0.4), (9.0, 0.4)]:
        assert c.probability(measure) == pytest.approx(expected, abs=1e-12), measure


def test_the_largest_probability_counts_times_the_scale():
    cs = parse_constraints({"roll_pitch_rate": {"limit": 1.0, "span": 1.0, "p_max": 0.5},
                            "wheel_force": {"limit": 2.0, "span": 1.0, "p_max": 0.2}})
    p, which = termination_probability(cs, {"roll_pitch_rate": 1.5, "wheel_force": 9.0}, scale=0.5)
    assert (p, which) == (pytest.approx(0.125), "roll_pitch_rate")  # 0.25 against 0.2, times 0.5
    assert termination_probability(cs, {"roll_pitch_rate": 0.5, "wheel_force": 1.0}) == (0.0, "")


@pytest.mark.parametrize("option, words", [
    ({"trunk_rate": {"limit": 1, "span": 1, "p_max": 0.1}}, "unknown constraint 'trunk_rate'"),
    ({"wheel_force": {"limit": 1, "span": 1}}, "constraints['wheel_force'] must be a mapping with exactly"),
    ({"wheel_force": {"limit": 1, "span": 1, "p_max": 0.1, "p": 1}}, "exactly limit, span and p_max"),
    ({"wheel_force": {"limit": 1, "span": 0.0, "p_max": 0.1}}, "['span'] must be > 0"),
    ({"wheel_force": {"limit": 1, "span": 1, "p_max": 1.5}}, "['p_max'] must be in [0, 1]"),
    ({"wheel_force": {"limit": math.nan, "span": 1, "p_max": 0.1}}, "['limit'] must be a finite number"),
    ({"wheel_force": {"limit": True, "span": 1, "p_max": 0.1}}, "['limit'] must be a finite number"),
])
def test_bad_constraints_name_the_entry(option, words):
    with pytest.raises(ValueError) as err:
        gym.make("WheelLeg/StepClimb-v0", constraints=option)
    assert words in str(err.value)


def _episode(env, seed, steps=60):
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    rewards, info = [], {}
    for _ in range(steps):
        _, r, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, 10))
        rewards.append(r)
        if term or trunc:
            break
    return rewards, info, term


def test_a_full_violation_ends_the_first_step_and_pays_the_constraint_term_only():
    env = gym.make("WheelLeg/StepClimb-v0", reward_weights={"early_end": -2.0, "constraint": -3.0},
                   constraints={"motor_load": {**ALWAYS, "p_max": 1.0}})
    rewards, info, term = _episode(env, seed=0)
    assert len(rewards) == 1 and term and not info["fell"]
    assert info["constraint_end"] == "motor_load" and info["constraint_p"] == 1.0
    assert info["reward_constraint"] == -3.0
    assert info["reward_early_end"] == 0.0  # a fall's price; a constraint end is not a fall


def test_episode_lengths_are_geometric_in_p():
    """With p per step the episode's length is geometric: mean 1 / p (here 4 steps, ± 0.3 over 400)."""
    env = gym.make("WheelLeg/Turn-v0", constraints={"roll_pitch_rate": {**ALWAYS, "p_max": 0.25}})
    lengths = [len(_episode(env, seed=s, steps=200)[0]) for s in range(400)]
    assert np.mean(lengths) == pytest.approx(4.0, abs=0.3)
    assert min(lengths) == 1


def test_seeded_draws_repeat_and_leave_the_robots_draws_alone():
    kw = dict(randomize=True, reward_weights={"early_end": -1.0})
    cons = {"wheel_force": {**ALWAYS, "p_max": 0.1}}
    a = _episode(gym.make("WheelLeg/StepClimb-v0", constraints=cons, **kw), seed=5)
    b = _episode(gym.make("WheelLeg/StepClimb-v0", constraints=cons, **kw), seed=5)
    assert a[0] == b[0]
    # p_max 0 draws and never ends: the episode, pushes and all, is the one without constraints
    none = _episode(gym.make("WheelLeg/StepClimb-v0", **kw), seed=5)
    zero = _episode(gym.make("WheelLeg/StepClimb-v0", constraints={"wheel_force": {**ALWAYS, "p_max": 0.0}}, **kw),
                    seed=5)
    assert zero[0] == none[0] and len(none[0]) == 60


def test_the_regularisation_scale_scales_the_probability():
    env = gym.make("WheelLeg/StepClimb-v0", constraints={"roll_pitch_rate": {**ALWAYS, "p_max": 0.8}})
    env.unwrapped.set_regularisation_scale(0.25)
    _, info, _ = _episode(env, seed=1, steps=1)
    assert info["constraint_p"] == pytest.approx(0.2)
    env.unwrapped.set_regularisation_scale(0.0)
    rewards, _, term = _episode(env, seed=1)
    assert len(rewards) == 60 and not term


def test_measures_are_what_the_metrics_read():
    env = gym.make("WheelLeg/StepClimb-v0", constraints={"wheel_force": {"limit": 99.0, "span": 1.0, "p_max": 1.0}})
    u = env.unwrapped
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(30):
        _, _, term, _, info = env.step(rng.uniform(-0.5, 0.5, 10))
        m = u._constraint_measures(info)
        w = info["trunk_angular_velocity"]
        assert m["roll_pitch_rate"] == pytest.approx(math.hypot(w[0], w[1]))
        assert m["wheel_force"] == pytest.approx(info["wheel_normal_force"].max() / u.robot_weight_n)
        assert m["motor_load"] == pytest.approx(info["motor_load"][:8].max())
        if term:
            break


def test_a_policy_is_measured_without_its_constraints(tmp_path):
    """A config whose constraints would end every episode at its first step: evaluation drops them."""
    import shutil

    import yaml

    from wheelleg.training.evaluate import load_policy

    folder = tmp_path / "policy"
    shutil.copytree(Path(wheelleg.__file__).parent / "policies" / "step_climb", folder)
    config = yaml.safe_load((folder / "config.yml").read_text())
    config["env_kwargs"]["constraints"] = {"motor_load": {**ALWAYS, "p_max": 1.0}}
    (folder / "config.yml").write_text(yaml.safe_dump(config))
    policy, venv, _, kwargs = load_policy(folder)
    try:
        assert kwargs["constraints"] is None and venv.get_attr("constraints") == [{}]
        obs = venv.reset()
        for _ in range(5):
            obs, _, done, _ = venv.step(policy.predict(obs, deterministic=True)[0])
            assert not done[0]
    finally:
        venv.close()


def test_constraints_set_during_an_episode_act_from_the_next_step():
    env = gym.make("WheelLeg/Turn-v0")
    env.reset(seed=4)
    for _ in range(3):
        *_, term, _, info = env.step(np.zeros(10))
        assert not term and "constraint_end" not in info
    env.unwrapped.set_constraints({"wheel_force": {**ALWAYS, "p_max": 1.0}})
    *_, term, _, info = env.step(np.zeros(10))
    assert term and info["constraint_end"] == "wheel_force"
    env.reset(seed=4)
    env.unwrapped.set_constraints(None)
    *_, term, _, info = env.step(np.zeros(10))
    assert not term and env.unwrapped.constraints == {}
    with pytest.raises(ValueError, match="unknown constraint"):
        env.unwrapped.set_constraints({"speed": {**ALWAYS, "p_max": 1.0}})
