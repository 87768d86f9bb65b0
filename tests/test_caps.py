"""CAPS (training/caps.py): the losses are what the paper defines, on the right state pairs, and
they make the policy smoother than plain PPO on the same seed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import wheelleg  # noqa: F401
from wheelleg.envs.robot.mirror import Mirror
from wheelleg.training.caps import MIRROR_MAX_GAP, CapsPPO, TorchMirror, caps_terms, mirrored_buffer, symmetry_loss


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
    terms = model.caps_loss(th.as_tensor(s, dtype=th.float32), th.as_tensor(s_next, dtype=th.float32))
    assert terms.temporal == pytest.approx(expected, rel=1e-3) and terms.spatial == terms.bound == terms.symmetry == 0.0
    assert float(terms.total) == pytest.approx(expected, rel=1e-3)
    # the spatial loss of a zero perturbation is zero, and it grows with sigma
    model.caps_temporal, model.caps_spatial = 0.0, 1.0
    model.caps_sigma = 1e-12
    assert model.caps_loss(th.as_tensor(s, dtype=th.float32), th.as_tensor(s, dtype=th.float32)).spatial < 1e-3
    model.caps_sigma = 1.0
    assert model.caps_loss(th.as_tensor(s, dtype=th.float32), th.as_tensor(s, dtype=th.float32)).spatial > 1e-3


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
    terms = model.caps_loss(s, s)
    assert float(terms.total) == pytest.approx(2.0 * expected, rel=1e-4, abs=1e-9)
    assert terms.temporal == terms.spatial == 0.0
    assert terms.bound == pytest.approx(expected, rel=1e-4, abs=1e-9)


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
        model.caps_loss(s, s).total.backward()
        optimizer.step()
    after = model.mean_action(s).detach()
    assert float(before.abs().min()) > 1.0 and float(after.abs().max()) < 0.6


def test_bad_bound_settings_name_the_argument():
    for kwargs, name in (({"caps_bound": -1.0}, "caps_bound"), ({"caps_bound_at": 0.0}, "caps_bound_at"),
                         ({"caps_bound_at": 1.5}, "caps_bound_at")):
        with pytest.raises(ValueError, match=name):
            _model(**kwargs)


# ------------------------------------------------------------------------------ symmetry
def _toy_mirror(rng, n_obs=6, n_act=4):
    """A random signed permutation that is its own inverse, on observations and on actions."""
    def involution(n):
        index = np.arange(n)
        pairs = rng.permutation(n)[: 2 * (n // 4)].reshape(-1, 2)
        for i, j in pairs:
            index[i], index[j] = j, i
        sign = np.ones(n)
        flip = rng.random(n) < 0.4
        for i in range(n):  # a pair flips together, so that mirroring twice is the identity
            sign[i] = sign[index[i]] = -1.0 if flip[min(i, index[i])] else 1.0
        return index, sign
    (oi, os), (ai, as_) = involution(n_obs), involution(n_act)
    return Mirror(oi, os, ai, as_)


def test_the_symmetry_loss_is_zero_for_a_mirror_symmetric_policy_and_not_otherwise():
    rng = np.random.default_rng(0)
    m = _toy_mirror(rng)
    W = th.as_tensor(rng.normal(size=(6, 4)), dtype=th.float32)
    tm = TorchMirror(m)

    def f(s):
        return th.tanh(s @ W)

    def symmetric(s):  # f(s) + M_a f(M_s s): its own mirror image, since both maps are involutions
        return f(s) + tm.action(f(tm.observation(s)))

    s = th.as_tensor(rng.normal(size=(100, 6)), dtype=th.float32)
    assert float(symmetry_loss(symmetric, s, tm)) < 1e-6
    # the reference for the asymmetric one: the definition written out in numpy
    a = np.tanh(s.numpy() @ W.numpy())
    a_m = np.tanh(m.observation(s.numpy()) @ W.numpy())
    expected = np.mean(np.linalg.norm(a - m.action(a_m), axis=1))
    assert float(symmetry_loss(f, s, tm)) == pytest.approx(expected, rel=1e-5) and expected > 0.1
    with pytest.raises(ValueError, match="symmetry"):
        caps_terms(f, s, s, 0.0, 0.0, 0.05, 0.0, 0.9, symmetry=1.0, mirror=None)


def test_the_mirror_of_standardised_observations_is_the_standardised_mirror():
    rng = np.random.default_rng(1)
    m = _toy_mirror(rng)
    mean, var, eps, clip = rng.normal(size=6), rng.uniform(0.5, 2.0, 6), 1e-8, 10.0
    raw = rng.normal(size=(20, 6))

    def standardise(x):
        return np.clip((x - mean) / np.sqrt(var + eps), -clip, clip)

    tm = TorchMirror(m, (mean, var, eps, clip))
    got = tm.observation(th.as_tensor(standardise(raw), dtype=th.float32)).numpy()
    assert np.allclose(got, standardise(m.observation(raw)), atol=1e-5)


def _asymmetry(model, states, tm):
    with th.no_grad():
        return float(symmetry_loss(model.mean_action, states, tm))


def test_the_symmetry_loss_makes_the_turn_policy_its_own_mirror_image():
    """CapsPPO on Turn-v0: with the symmetry weight its policy's left-right asymmetry falls far
    below that of plain PPO on the same seed (raw observations, so that the mirror is exact)."""
    def model(symmetry):
        env = gym.make("WheelLeg/Turn-v0", randomize=False)
        return CapsPPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=4, seed=0, device="cpu",
                       caps_temporal=0.0, caps_spatial=0.0, caps_symmetry=symmetry, learning_rate=1e-3)

    plain, sym = model(0.0).learn(384), model(5.0).learn(384)
    tm = sym.torch_mirror()
    env = gym.make("WheelLeg/Turn-v0", randomize=False)
    obs = [env.reset(seed=k)[0] for k in range(32)]
    states = th.as_tensor(np.array(obs), dtype=th.float32)
    # (the fresh policy is near symmetric: SB3's last layer starts at gain 0.01; PPO's updates break it)
    asym_plain, asym_sym = _asymmetry(plain, states, tm), _asymmetry(sym, states, tm)
    assert asym_plain > 0.05 and asym_sym < 0.3 * asym_plain, (asym_sym, asym_plain)
    assert sym._caps_log and all(t.symmetry > 0 for t in sym._caps_log)


# ------------------------------------------------------------------------------ mirrored rollouts
def _turn_model(**caps):
    env = gym.make("WheelLeg/Turn-v0", randomize=False)
    return CapsPPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=4, seed=0, device="cpu",
                   caps_temporal=0.0, caps_spatial=0.0, learning_rate=1e-3, **caps)


def _start_observations(n_steps: int, n_envs: int) -> np.ndarray:
    """Turn-v0's first observations of seeds 0, 1, ..., as a rollout (n_steps, n_envs, obs)."""
    probe = gym.make("WheelLeg/Turn-v0", randomize=False)
    return np.array([probe.reset(seed=k)[0] for k in range(n_steps * n_envs)]).reshape(n_steps, n_envs, -1)


def _rollout_buffer(model, obs, actions, log_probs, rng, starts=None):
    """An SB3 RolloutBuffer holding ``obs``, ``actions`` (n_steps, n_envs, .) and the own samples'
    ``log_probs`` (n_steps, n_envs), with random rewards and values, its returns and advantages
    computed."""
    from stable_baselines3.common.buffers import RolloutBuffer

    n_steps, n_envs = actions.shape[:2]
    buf = RolloutBuffer(n_steps, model.env.observation_space, model.env.action_space, device="cpu", n_envs=n_envs)
    starts = np.zeros((n_steps, n_envs), bool) if starts is None else starts
    for t in range(n_steps):
        buf.add(obs[t], actions[t], rng.normal(size=n_envs), starts[t], th.as_tensor(rng.normal(size=n_envs)),
                th.as_tensor(log_probs[t]))
    buf.compute_returns_and_advantage(th.as_tensor(rng.normal(size=n_envs)), np.zeros(n_envs))
    return buf


def _log_density(model, obs, act) -> np.ndarray:
    """log N(act; mu(obs), sigma^2) per row, the diagonal Gaussian written out (the reference for
    SB3's ``evaluate_actions``)."""
    with th.no_grad():
        mean = model.mean_action(th.as_tensor(obs, dtype=th.float32)).numpy()
    std = np.exp(model.policy.log_std.detach().numpy())
    return (-0.5 * ((act - mean) / std) ** 2 - np.log(std) - 0.5 * np.log(2 * np.pi)).sum(axis=1)


def test_the_mirrored_buffer_holds_the_rollout_and_its_mirror_image():
    """Against the numpy mirror of the robot (envs/robot/mirror.py) and the diagonal Gaussian's
    log-density written out: the own half unchanged, the image half mirrored, with the same
    advantages and returns, and the policy's own log-probabilities and values of the image."""
    model = _turn_model()
    mirror = model.env.get_attr("mirror")[0]
    n_steps, n_envs = 16, 3
    rng = np.random.default_rng(0)
    obs = _start_observations(n_steps, n_envs)
    obs += rng.normal(0.0, 0.3, obs.shape)  # off the start pose, so that the mirror moves things
    buf = _rollout_buffer(model, obs, rng.normal(0.0, 0.3, (n_steps, n_envs, 10)),
                          rng.normal(-9.5, 0.5, (n_steps, n_envs)), rng, starts=rng.random((n_steps, n_envs)) < 0.1)
    out = mirrored_buffer(buf, model.torch_mirror(), model.policy)

    assert out.n_envs == 2 * n_envs and out.full and out.pos == n_steps
    for name in ("observations", "actions", "values", "log_probs", "advantages", "returns", "episode_starts"):
        assert np.array_equal(getattr(out, name)[:, :n_envs], getattr(buf, name)), name
    for name in ("advantages", "returns", "episode_starts"):
        assert np.array_equal(getattr(out, name)[:, n_envs:], getattr(buf, name)), name
    flat_obs, flat_act = buf.observations.reshape(-1, obs.shape[-1]), buf.actions.reshape(-1, 10)
    image_obs, image_act = mirror.observation(flat_obs), mirror.action(flat_act)
    assert np.allclose(out.observations[:, n_envs:].reshape(flat_obs.shape), image_obs, atol=1e-5)
    assert np.allclose(out.actions[:, n_envs:].reshape(-1, 10), image_act, atol=1e-6)
    assert not np.allclose(image_obs, flat_obs)  # the mirror does move them
    with th.no_grad():
        values = model.policy.predict_values(th.as_tensor(image_obs, dtype=th.float32)).numpy().ravel()
    log_density = _log_density(model, image_obs, image_act)
    assert np.allclose(out.log_probs[:, n_envs:].reshape(-1), log_density, rtol=1e-4, atol=1e-3)
    assert np.allclose(out.values[:, n_envs:].reshape(-1), values, atol=1e-5)
    gap = log_density - buf.log_probs.reshape(-1)
    assert np.all(gap > -MIRROR_MAX_GAP) and out.mirror_far == 0.0  # this rollout's image is all near
    assert out.mirror_gap == pytest.approx(np.mean(gap), rel=1e-4)


def test_an_image_far_out_in_the_tail_is_left_out_and_its_own_sample_stands_in():
    """Image actions many standard deviations from the policy's mean at the mirrored state (here:
    actions of +-6 for a mean near 0 and a std of 1) are replaced by their own samples, the rest
    mirrored; which ones, by the Gaussian's log-density written out."""
    model = _turn_model()
    mirror = model.env.get_attr("mirror")[0]
    n_steps, n_envs = 8, 2
    rng = np.random.default_rng(1)
    obs = _start_observations(n_steps, n_envs)
    actions = rng.normal(0.0, 0.5, (n_steps, n_envs, 10))
    actions[::2] = 6.0 * np.sign(actions[::2])  # every other step: far in the tail, on both sides
    buf = _rollout_buffer(model, obs, actions, np.full((n_steps, n_envs), -12.0), rng)  # the own log-probs
    image_obs, image_act = mirror.observation(obs.reshape(-1, obs.shape[-1])), mirror.action(actions.reshape(-1, 10))
    far = _log_density(model, image_obs, image_act) < -12.0 - MIRROR_MAX_GAP
    assert far.any() and not far.all()
    out = mirrored_buffer(buf, model.torch_mirror(), model.policy)
    got_act = out.actions[:, n_envs:].reshape(-1, 10)
    assert np.allclose(got_act[far], actions.reshape(-1, 10)[far])
    assert np.allclose(got_act[~far], image_act[~far], atol=1e-6)
    assert np.allclose(out.log_probs[:, n_envs:].reshape(-1)[far], -12.0)
    assert out.mirror_far == pytest.approx(far.mean())


def test_mirrored_rollouts_make_the_turn_policy_nearer_its_own_mirror_image():
    """CapsPPO on Turn-v0, the same seed: learning from each rollout's mirror image too leaves the
    policy far nearer its own mirror image than plain PPO's, and the update keeps its minibatch
    count (the batch doubles with the data) and its own buffer."""
    plain, mirrored = _turn_model().learn(384), _turn_model(caps_mirror_rollouts=True).learn(384)
    assert mirrored.rollout_buffer.n_envs == 1 and mirrored.batch_size == 64
    assert mirrored.logger.name_to_value["train/n_updates"] == plain.logger.name_to_value["train/n_updates"]
    tm = mirrored.torch_mirror()
    env = gym.make("WheelLeg/Turn-v0", randomize=False)
    states = th.as_tensor(np.array([env.reset(seed=k)[0] for k in range(32)]), dtype=th.float32)
    asym_plain, asym_mirrored = _asymmetry(plain, states, tm), _asymmetry(mirrored, states, tm)
    assert asym_plain > 0.05 and asym_mirrored < 0.5 * asym_plain, (asym_mirrored, asym_plain)


def test_mirrored_rollouts_are_refused_unless_a_bool():
    with pytest.raises(ValueError, match="caps_mirror_rollouts"):
        _turn_model(caps_mirror_rollouts=1)
