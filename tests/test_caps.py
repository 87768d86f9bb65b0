"""CAPS (training/caps.py): the losses are what the paper defines, on the right state pairs, and
they make the policy smoother than plain PPO on the same seed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from wheelleg.training.caps import CapsPPO


def _model(**caps):
    return CapsPPO("MlpPolicy", gym.make("Pendulum-v1"), n_steps=64, batch_size=32, n_epochs=2, seed=0,
                   device="cpu", **caps)


def test_the_losses_are_the_mean_l2_distances_of_the_mean_actions():
    model = _model(caps_temporal=1.0, caps_spatial=0.0)
    rng = np.random.default_rng(0)
    s, s_next = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    # the reference: SB3's own deterministic prediction (the untrained actions stay inside the bounds,
    # so its clip changes nothing), distances in numpy
    a, a_next = model.predict(s, deterministic=True)[0], model.predict(s_next, deterministic=True)[0]
    assert np.all(np.abs(a) < 2) and np.all(np.abs(a_next) < 2)  # Pendulum's bound: no clip
    expected = np.mean(np.linalg.norm(a - a_next, axis=1))
    loss, lt, ls, lb = model.caps_loss(th.as_tensor(s, dtype=th.float32), th.as_tensor(s_next, dtype=th.float32))
    assert lt == pytest.approx(expected, rel=1e-3) and ls == 0.0 and lb == 0.0
    assert float(loss) == pytest.approx(expected, rel=1e-3)
    # the spatial loss of a zero perturbation is zero, and it grows with sigma
    model.caps_temporal, model.caps_spatial = 0.0, 1.0
    model.caps_sigma = 1e-12
    assert model.caps_loss(th.as_tensor(s, dtype=th.float32), th.as_tensor(s, dtype=th.float32))[2] < 1e-3
    model.caps_sigma = 1.0
    assert model.caps_loss(th.as_tensor(s, dtype=th.float32), th.as_tensor(s, dtype=th.float32))[2] > 1e-3


def test_pairs_stay_inside_one_episode():
    model = _model()
    buf = model.rollout_buffer
    buf.reset()
    n_steps, n_envs = buf.buffer_size, buf.n_envs
    obs = np.arange(n_steps * n_envs * 3, dtype=np.float32).reshape(n_steps, n_envs, 3)
    buf.observations[:] = obs
    buf.episode_starts[:] = 0
    buf.episode_starts[10, 0] = buf.episode_starts[40, 0] = 1  # new episodes begin at steps 10 and 40
    s, s_next = model._pairs()
    assert len(s) == n_steps - 1 - 2  # every consecutive pair but the two across an episode's start
    pairs = {(float(a[0]), float(b[0])) for a, b in zip(s, s_next)}
    assert (float(obs[9, 0, 0]), float(obs[10, 0, 0])) not in pairs
    assert (float(obs[10, 0, 0]), float(obs[11, 0, 0])) in pairs


def test_bad_weights_name_the_argument():
    for kwargs, name in (({"caps_temporal": -1.0}, "caps_temporal"), ({"caps_spatial": float("nan")}, "caps_spatial"),
                         ({"caps_sigma": 0.0}, "caps_sigma")):
        with pytest.raises(ValueError, match=name):
            _model(**kwargs)


def _temporal_change(model, steps=400):
    env = gym.make("Pendulum-v1")
    obs, _ = env.reset(seed=123)
    actions = []
    for _ in range(steps):
        a = model.predict(obs, deterministic=True)[0]
        actions.append(a)
        obs, _, term, trunc, _ = env.step(a)
        if term or trunc:
            obs, _ = env.reset()
    return float(np.mean(np.abs(np.diff(np.array(actions), axis=0))))


def test_caps_makes_the_policy_smoother_than_plain_ppo_on_the_same_seed():
    plain = _model(caps_temporal=0.0, caps_spatial=0.0).learn(3000)
    smooth = _model(caps_temporal=5.0, caps_spatial=5.0, caps_sigma=0.3).learn(3000)
    optimizer = smooth.policy.optimizer
    assert "step" not in vars(optimizer)  # the wrapper is gone after train()
    change_plain, change_smooth = _temporal_change(plain), _temporal_change(smooth)
    assert change_smooth < 0.5 * change_plain, (change_smooth, change_plain)


def test_the_bound_loss_is_the_squared_excess_of_the_mean_past_the_bound():
    model = _model(caps_temporal=0.0, caps_spatial=0.0, caps_bound=2.0, caps_bound_at=0.5)
    mu = th.tensor([[0.2, -0.7], [1.5, 0.5], [-0.4, 0.0]])
    # by hand: (0.7-0.5)² ; (1.5-0.5)² + 0 ; 0  -> the batch mean of the row sums
    assert float(model.bound_loss(mu)) == pytest.approx((0.04 + 1.0 + 0.0) / 3, rel=1e-6)
    rng = np.random.default_rng(1)
    s = th.as_tensor(rng.normal(size=(40, 3)), dtype=th.float32)
    a = model.predict(s.numpy(), deterministic=True)[0]  # SB3's own mean action (inside Pendulum's ±2)
    expected = np.mean(np.sum(np.maximum(np.abs(a) - 0.5, 0.0) ** 2, axis=1))
    loss, lt, ls, lb = model.caps_loss(s, s)
    assert float(loss) == pytest.approx(2.0 * expected, rel=1e-4, abs=1e-9) and lt == ls == 0.0
    assert lb == pytest.approx(expected, rel=1e-4, abs=1e-9)


def test_the_bound_loss_pulls_a_pinned_mean_inside_the_bound():
    """A policy whose mean sits past the bound: a few bound-only gradient steps bring it inside,
    and entries already inside are left where they were."""
    model = _model(caps_temporal=0.0, caps_spatial=0.0, caps_bound=1.0, caps_bound_at=0.5)
    with th.no_grad():
        model.policy.action_net.bias.fill_(1.5)  # Pendulum's one action: mean about 1.5
    s = th.as_tensor(np.random.default_rng(2).normal(size=(64, 3)), dtype=th.float32)
    before = model.mean_action(s).detach()
    optimizer = th.optim.SGD(model.policy.parameters(), lr=0.1)
    for _ in range(200):
        optimizer.zero_grad()
        model.caps_loss(s, s)[0].backward()
        optimizer.step()
    after = model.mean_action(s).detach()
    assert float(before.abs().min()) > 1.0 and float(after.abs().max()) < 0.6


def test_bad_bound_settings_name_the_argument():
    for kwargs, name in (({"caps_bound": -1.0}, "caps_bound"), ({"caps_bound_at": 0.0}, "caps_bound_at"),
                         ({"caps_bound_at": 1.5}, "caps_bound_at")):
        with pytest.raises(ValueError, match=name):
            _model(**kwargs)
