"""The warm start (training/warm_start.py): the clone acts like its baseline on states it never
saw, the critic warm-up leaves the actor alone and only it, and a bad section is a clear error."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import wheelleg  # noqa: F401  (registers the ids)
from wheelleg.policies.scripted import CommandDrive
from wheelleg.training import train
from wheelleg.training.evaluate import policy_callable
from wheelleg.training.validation import ConfigError, validate_config
from wheelleg.training.warm_start import actor_parameters, hold_actor

TINY = ["n_envs=2", "n_steps=64", "batch_size=64", "n_epochs=1", "eval_freq=0", "eval_episodes=1",
        "checkpoint_freq=128", "env_kwargs.randomize=false"]


def _disagreement(act, seeds=(900, 901), steps=60) -> float:
    """Mean squared difference between ``act`` and CommandDrive on the states CommandDrive visits
    in fresh Traverse episodes (seeds the warm start did not record), with the task config's
    action filter and slew (the recorded states' previous actions moved through them)."""
    kwargs = {k: train.load_config("traverse")["env_kwargs"].get(k) for k in ("action_filter_hz", "action_slew")}
    env = gym.make("WheelLeg/Traverse-v0", randomize=False, **kwargs)
    baseline, errors = CommandDrive(), []
    for seed in seeds:
        obs, _ = env.reset(seed=seed, options={"command": (0.8, 0.6)})
        for t in range(steps):
            target = baseline.action_for(obs, 0, t == 0)
            errors.append(np.mean((np.clip(act(obs), -1, 1) - target) ** 2))
            obs, *_ = env.step(target)
    env.close()
    return float(np.mean(errors))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two 256-step Traverse runs from seed 1, with and without the warm start; the actor held
    throughout the warm-started one (critic_steps > n_timesteps), so its final policy is the clone."""
    root = tmp_path_factory.mktemp("warm")
    section = "warm_start={policy: command_drive, steps: 3000, epochs: 30, log_std: -2.0, critic_steps: 100000}"
    for name, extra in (("cloned", [section]), ("plain", ["warm_start=null"])):
        train.main(["--task", "traverse", "--seed", "1", "--run-dir", str(root / name), "--no-progress-bar",
                    "--set", "n_timesteps=256", *TINY, *extra])
    return root


def test_the_clone_acts_like_its_baseline_on_unseen_states(runs):
    cloned = _disagreement(policy_callable(str(runs / "cloned"))[0])
    plain = _disagreement(policy_callable(str(runs / "plain"))[0])
    zero = _disagreement(lambda obs: np.zeros(10))
    assert plain > 0.5 * zero  # a fresh policy is about the zero action: far from the baseline
    assert cloned < 0.25 * zero, (cloned, zero)  # 0.17 from 3,000 steps (0.7.0)


def test_the_run_records_the_warm_start(runs):
    import yaml

    recorded = yaml.safe_load((runs / "cloned" / "config.yml").read_text())["training"]["warm_start"]
    assert recorded["policy"] == "command_drive" and recorded["env_steps"] == 3000
    assert 0 <= recorded["clone_mse"] < 0.05
    assert "warm_start" not in yaml.safe_load((runs / "plain" / "config.yml").read_text())["training"]
    # the clone's exploration noise is the section's log_std (held, so not moved by PPO)
    weights = torch.load(runs / "cloned" / "policy.pt", weights_only=True)
    assert torch.allclose(weights["log_std"], torch.full((10,), -2.0))


@pytest.mark.parametrize("caps", [False, True])
def test_holding_the_actor_freezes_it_and_only_it(caps):
    from stable_baselines3 import PPO

    from wheelleg.training.caps import CapsPPO

    algo, kwargs = (CapsPPO, {"caps_temporal": 0.1, "caps_bound": 1.0}) if caps else (PPO, {})
    model = algo("MlpPolicy", gym.make("WheelLeg/Turn-v0"), n_steps=64, batch_size=64, n_epochs=2, seed=0,
                 device="cpu", **kwargs)
    actor = [p.detach().clone() for p in actor_parameters(model.policy)]
    critic = [p.detach().clone() for p in model.policy.value_net.parameters()]
    hold_actor(model, True)
    model.learn(64)
    assert all(torch.equal(a, p) for a, p in zip(actor, actor_parameters(model.policy)))
    assert not all(torch.equal(c, p) for c, p in zip(critic, model.policy.value_net.parameters()))
    hold_actor(model, False)
    model.learn(64)
    assert not all(torch.equal(a, p) for a, p in zip(actor, actor_parameters(model.policy)))


def test_holding_the_actor_holds_the_observation_statistics_it_was_cloned_on():
    """Held, each rollout starts from the statistics the first hold saw (the clone's), however the
    held rollouts moved them; released, they follow the rollouts again."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("WheelLeg/Turn-v0")]))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(64)  # some statistics to start from
    rms = venv.obs_rms
    hold_actor(model, True)
    cloned = (rms.mean.copy(), rms.var.copy(), rms.count)
    model.learn(64, reset_num_timesteps=False)
    assert rms.count > cloned[2] and not np.allclose(rms.mean, cloned[0])  # the rollout moved them
    hold_actor(model, True)  # the next rollout's start
    np.testing.assert_array_equal(rms.mean, cloned[0])
    np.testing.assert_array_equal(rms.var, cloned[1])
    assert rms.count == cloned[2]
    hold_actor(model, False)
    model.learn(64, reset_num_timesteps=False)
    hold_actor(model, False)
    assert rms.count > cloned[2] and not np.allclose(rms.mean, cloned[0])


def test_dagger_rounds_drive_the_clone_and_label_its_states_with_the_baseline(monkeypatch):
    """A DAgger round records ``dagger_steps`` more states, visited by the clone's own actions and
    labelled with the baseline's: the env gets the clone's actions, the fit the baseline's."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from wheelleg.training import warm_start as ws

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("WheelLeg/Turn-v0")]))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=0, device="cpu")
    sent, fitted = [], []
    step = venv.step
    monkeypatch.setattr(venv, "step", lambda a: (sent.append(np.array(a)), step(a))[1])
    clone = ws.clone
    monkeypatch.setattr(ws, "clone", lambda policy, obs, act, *args, **kw: (fitted.append(act.copy()),
                                                                              clone(policy, obs, act, *args, **kw))[1])
    spec = ws.check_section("warm_start", {"policy": "k_turn", "steps": 40, "epochs": 2, "dagger_rounds": 1,
                                           "dagger_steps": 30})
    out = ws.warm_start(model, spec, seed=0, progress=False)
    assert out["env_steps"] == 70 and len(fitted) == 2 and len(fitted[1]) == 70
    np.testing.assert_array_equal(fitted[1][:40], fitted[0])  # the first recording, then the round's
    # the first 40 steps sent the baseline's actions (its labels); the round's 30 sent the clone's
    np.testing.assert_allclose(np.concatenate(sent[:40]), fitted[0], atol=1e-6)
    driven = np.concatenate(sent[40:])
    assert not np.allclose(driven, fitted[1][40:], atol=1e-3)


@pytest.mark.parametrize("section, names", [
    ({"steps": 10}, "warm_start.policy"),
    ({"policy": "nope"}, "warm_start.policy"),
    ({"policy": "command_drive", "steps": 0}, "warm_start.steps"),
    ({"policy": "command_drive", "epochs": 1.5}, "warm_start.epochs"),
    ({"policy": "command_drive", "log_std": "low"}, "warm_start.log_std"),
    ({"policy": "command_drive", "critic_steps": -1}, "warm_start.critic_steps"),
    ({"policy": "command_drive", "dagger_rounds": -1}, "warm_start.dagger_rounds"),
    ({"policy": "command_drive", "dagger_steps": 0}, "warm_start.dagger_steps"),
    ({"policy": "command_drive", "sample": 3}, "warm_start.sample"),
    ({"policy": "command_drive", "dagger_terrain_types": "stairs_up"}, "warm_start.dagger_terrain_types"),
    ({"policy": "command_drive", "dagger_terrain_types": []}, "warm_start.dagger_terrain_types"),
    ({"policy": "terrain_drive", "baseline_kwargs": [("ramp", False)]}, "warm_start.baseline_kwargs"),
    ({"policy": "terrain_drive", "baseline_kwargs": {"no_such": 1}}, "warm_start.baseline_kwargs"),
    ({"policy": "terrain_drive", "baseline_kwargs": {"ramp": "no"}}, "warm_start.baseline_kwargs"),
    ({"policy": "command_drive", "smooth_weight": -0.1}, "warm_start.smooth_weight"),
    ({"policy": "command_drive", "smooth_sigma": 0}, "warm_start.smooth_sigma"),
    ("command_drive", "warm_start"),
])
def test_a_bad_section_names_its_key(section, names):
    config = train.load_config("traverse")
    with pytest.raises(ConfigError, match=names.replace(".", r"\.")):
        validate_config({**config, "warm_start": section})


def test_dagger_terrain_types_hold_for_the_rounds_only(monkeypatch):
    """The teacher's own recording starts on the env's types, the DAgger rounds on the section's,
    and the env has its own back afterwards (the PPO that follows trains on those)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from wheelleg.training import warm_start as ws

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("WheelLeg/Traverse-v0", terrain_types=("flat", "rough"))] * 2))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=0, device="cpu")
    started = []
    record = ws.record

    def spy(v, scripted, steps, progress=True, driver=None):
        out = record(v, scripted, steps, progress, driver)
        started.append((driver is not None, {e.unwrapped._tile.type_name for e in v.venv.envs}))
        return out

    monkeypatch.setattr(ws, "record", spy)
    spec = ws.check_section("warm_start", {"policy": "terrain_drive", "steps": 4, "epochs": 1, "dagger_rounds": 2,
                                           "dagger_steps": 4, "dagger_terrain_types": ["ditch"]})
    ws.warm_start(model, spec, seed=0, progress=False)
    assert started[0][0] is False and started[0][1] <= {"flat", "rough"}
    assert [s for s in started[1:]] == [(True, {"ditch"}), (True, {"ditch"})]
    assert venv.get_attr("terrain_types") == [("flat", "rough")] * 2


def test_dagger_terrain_types_on_an_env_without_them_name_the_key():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from wheelleg.training import warm_start as ws

    model = PPO("MlpPolicy", DummyVecEnv([lambda: gym.make("WheelLeg/Turn-v0")]), n_steps=64, batch_size=64,
                device="cpu")
    spec = ws.check_section("warm_start", {"policy": "k_turn", "steps": 4, "epochs": 1, "dagger_rounds": 1,
                                           "dagger_steps": 4, "dagger_terrain_types": ["ditch"]})
    with pytest.raises(ConfigError, match=r"warm_start\.dagger_terrain_types"):
        ws.warm_start(model, spec, seed=0, progress=False)


def test_baseline_kwargs_reach_the_baseline(monkeypatch):
    """The recording's baseline is built with the section's ``baseline_kwargs``."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from wheelleg.policies import scripted
    from wheelleg.training import warm_start as ws

    built = []
    monkeypatch.setitem(scripted.SCRIPTED_POLICIES, "terrain_drive",
                        lambda **kw: built.append(kw) or scripted.TerrainDrive(**kw))
    model = PPO("MlpPolicy", DummyVecEnv([lambda: gym.make("WheelLeg/Traverse-v0")]), n_steps=64, batch_size=64,
                device="cpu")
    spec = ws.check_section("warm_start", {"policy": "terrain_drive", "steps": 4, "epochs": 1,
                                           "baseline_kwargs": {"ramp": False}})
    ws.warm_start(model, spec, seed=0, progress=False)
    assert built[-1] == {"ramp": False}


def _step_policy():
    """A fresh 2-input MLP policy and a dataset whose label is a step of input 0 (+-0.5 at 0), the
    shape of a teacher's rule at a threshold."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    space = gym.spaces.Box(-np.inf, np.inf, (2,))
    torch.manual_seed(0)
    policy = ActorCriticPolicy(space, gym.spaces.Box(-1, 1, (1,)), lambda _: 1e-3, net_arch=[64, 64])
    x = np.random.default_rng(0).uniform(-1, 1, (2000, 2)).astype(np.float32)
    return policy, x, np.where(x[:, :1] > 0, 0.5, -0.5).astype(np.float32)


def _mean(policy, x) -> torch.Tensor:
    """The policy's mean action on ``x`` by a plain forward pass."""
    with torch.no_grad():
        return policy.action_net(policy.mlp_extractor.forward_actor(policy.extract_features(torch.as_tensor(x))))


def _noise_response(policy, x, sigma) -> float:
    """E (mu(x) - mu(x + sigma eps))^2 of the policy's mean action."""
    g = torch.Generator().manual_seed(1)
    x = torch.as_tensor(x)
    return float((_mean(policy, x) - _mean(policy, x + torch.as_tensor(sigma) * torch.randn(x.shape, generator=g)))
                 .pow(2).mean())


def test_the_clones_smoothing_makes_a_step_label_less_sensitive_to_noise():
    """With ``smooth_weight`` the fit trades error for a smaller response to noise of
    ``smooth_sigma``: across the step the clone's action moves less under that noise (measured
    directly), at a larger error; the error it reports is the squared error alone."""
    from wheelleg.training.warm_start import clone

    sigma = np.array([0.2, 0.0], np.float32)  # the second input is noise-free, as previous_action is
    plain, x, y = _step_policy()
    err_plain = clone(plain, x, y, epochs=100, seed=0)
    smooth, *_ = _step_policy()
    err_smooth = clone(smooth, x, y, epochs=100, seed=0, smooth_weight=1.0, smooth_sigma=sigma)
    near = x[np.abs(x[:, 0]) < 0.2]
    assert _noise_response(smooth, near, sigma) < 0.5 * _noise_response(plain, near, sigma)
    assert err_smooth > err_plain
    assert err_smooth == pytest.approx(float(np.mean((_mean(smooth, x).numpy() - y) ** 2)), rel=0.2)  # not the sum


def test_the_clones_smoothing_off_is_the_plain_fit():
    """smooth_weight 0 draws no noise: the fit is the plain one, weight for weight."""
    from wheelleg.training.warm_start import clone

    a, x, y = _step_policy()
    b, *_ = _step_policy()
    clone(a, x, y, epochs=2, seed=0)
    clone(b, x, y, epochs=2, seed=0, smooth_weight=0.0, smooth_sigma=0.3)
    for p, q in zip(a.parameters(), b.parameters()):
        torch.testing.assert_close(p, q, rtol=0, atol=0)


def test_the_smoothing_noise_is_the_envs_observation_noise_in_normalised_units():
    """observation_noise: OBSERVATION_NOISE per block of the env's layout, over VecNormalize's std."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from wheelleg.envs.tasks.randomize import OBSERVATION_NOISE
    from wheelleg.training.warm_start import observation_noise

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("WheelLeg/Traverse-v0")]))
    venv.obs_rms.var[:] = 4.0
    sigma = observation_noise(venv, venv)
    layout = venv.get_attr("observation_layout")[0]
    assert sigma.shape == venv.observation_space.shape
    np.testing.assert_allclose(sigma[layout["wheel_speed"]], OBSERVATION_NOISE["wheel_speed"] / 2, rtol=1e-6)
    np.testing.assert_allclose(sigma[layout["height_scan"]], OBSERVATION_NOISE["height_scan"] / 2, rtol=1e-6)
    assert not sigma[layout["previous_action"]].any()
    raw = observation_noise(venv, None)
    np.testing.assert_allclose(raw[layout["terrain"]], OBSERVATION_NOISE["terrain"])
