"""CAPS: smooth policies by regularising the policy's mean action (Mysore et al., ICRA 2021).

"Regularizing Action Policies for Smooth Control with Reinforcement Learning" adds two losses to
the policy objective, on the deterministic action μ(s) (the Gaussian's mean, before the env's clip):

* temporal: ``λ_T · E ||μ(s_t) - μ(s_{t+1})||₂`` over consecutive states of one episode: the action
  should change little from one control step to the next;
* spatial: ``λ_S · E ||μ(s) - μ(s̃)||₂`` with ``s̃ ~ N(s, σ_S²)``: nearby states should get nearby
  actions (here in the units the policy sees: VecNormalize's standardised observations).

A third loss, not in the paper, keeps the mean inside the action bounds:

* bound: ``λ_B · E Σ_i max(|μ_i(s)| - b, 0)²`` over the rollout's states, ``b`` = ``caps_bound_at``:
  a mean at or past the clip is a pinned joint or wheel (``action_saturation_frac``), and the
  clip hides from PPO how far past it the mean has gone. The env's ``action_bound`` reward term
  charges the same excess on the *sampled* action, and so taxes the exploration noise of every
  entry whose mean is merely large (E max(x - 0.9, 0)² = 0.028 for x ~ N(0.8, 0.31²): one such
  entry cost 0.56 a second at weight -200 over 0.9, and StepClimb learned no step above 0.12 m in
  0.7 M steps, runs/sc8, against 0.18 m for 0.6's config, whose action_bound was -20 over 0.95).

And a fourth, a prior on the policy's structure rather than a smoothing (Yu, Turk and Liu,
"Learning Symmetric and Low-Energy Locomotion", SIGGRAPH 2018):

* symmetry: ``λ_M · E ||μ(s) - M_a μ(M_s s)||₂`` over the rollout's states, with ``M_s``, ``M_a``
  the robot's left-right mirror of an observation and an action (``env.unwrapped.mirror``,
  :mod:`wheelleg.envs.robot.mirror`): a left turn should be the mirror image of a right one.
  Unlike the others it is neither ramped nor held by ``after`` (it does not charge a motion, and
  it halves what PPO has to find); Turn's 0.6 policy, trained without it, turned left at 1.1 rad/s
  and right at 0.39 rad/s. A task that starts mirror-symmetric (StepClimb) keeps a symmetric
  policy symmetric: both front wheels must lift at once. Measured, it held both tasks back, from
  the start and added late (the README's training section); the shipped configs leave it off.

And, instead of the loss, the same prior as data (Mittal, Rudin, Hutter and Garg, "Symmetry
Considerations for Learning Task Symmetric Robot Policies", ICRA 2024):

* mirrored rollouts (``caps.mirror_rollouts``): every update also learns from the rollout's mirror
  image, ``(M_s s, M_a a)`` with the same advantage and return (the task's reward is mirror
  invariant, which ``tests/test_mirror.py`` measures), its old log-probability and value taken
  from the policy before the update. The minibatch doubles, so the number of gradient steps per
  update stays. A policy that turns left well is shown its own left turns as right ones; nothing
  pulls it onto its mirror image where that costs return, as the loss does. The image is
  off-policy by as much as the policy is asymmetric (``train/mirror_gap``: its mean
  log-probability less the rollout's own), and an image sample far out in the Gaussian's tail is
  left out (:data:`MIRROR_MAX_GAP`; ``train/mirror_far`` is their share).

Unlike an ``action_rate`` reward, these act on the mean directly: a reward on the sampled action
also charges the exploration noise (2σ² per entry whatever the mean does), which mostly teaches
PPO to stop exploring.

:class:`CapsPPO` is SB3's PPO with the losses added to every minibatch's gradient. SB3's
``PPO.train`` has no hook for an extra loss; every minibatch ends in ``policy.optimizer.step()``,
so :meth:`CapsPPO.train` wraps that one call for its duration: the CAPS loss of a minibatch of
state pairs drawn from the same rollout is back-propagated into the gradients PPO just computed,
the sum is clipped to ``max_grad_norm`` again, and the step is taken. The pairs come from the
rollout buffer before SB3 flattens it: (t, t+1) of one env, skipping the pairs across an
episode's end.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch as th
from stable_baselines3 import PPO

DEFAULTS = {"temporal": 0.3, "spatial": 0.3, "sigma": 0.05, "bound": 0.0, "bound_at": 0.9, "symmetry": 0.0,
            "mirror_rollouts": False}
"""The weights of a config's ``caps`` section where it leaves a key out (λ_T, λ_S, σ_S, λ_B, b, λ_M,
and whether the rollouts are mirrored)."""
MIRROR_MAX_GAP = 5.0
"""An image sample whose log-probability under the policy is more than this below its own sample's
(nats) is left out of the update (its own sample stands in for it): far out in the Gaussian's tail,
a small step of the mean moves its PPO ratio by orders of magnitude. Without the cut, runs from
scratch on Turn (``runs/tu16``) and from 0.6's Turn policy (``runs/tu15``) overflowed the ratio
and the mean action went NaN after 0.6 M and 0.13 M steps."""
NORM_EPS = 1e-12
"""Added under the square root of the L2 norms: ``||0||`` has no gradient."""


def _norm(x: th.Tensor) -> th.Tensor:
    """Per row L2 norm, (B, n) -> (B,), smooth at 0."""
    return th.sqrt((x * x).sum(dim=-1) + NORM_EPS)


def bound_loss(mu: th.Tensor, bound_at: float) -> th.Tensor:
    """L_B: the batch mean of Σ_i max(|μ_i| - b, 0)², (B, actions) -> ()."""
    excess = th.relu(mu.abs() - bound_at)
    return (excess * excess).sum(dim=-1).mean()


class CapsLoss(NamedTuple):
    """What :func:`caps_terms` returns: the loss to add, and each term's unweighted value."""

    total: th.Tensor
    temporal: float
    spatial: float
    bound: float
    symmetry: float


class TorchMirror:
    """The left-right mirror in the units the policy sees: ``observation(s)`` of standardised
    observations (B, obs) (VecNormalize's ``(x - mean) / sqrt(var + eps)``, clipped; without
    ``stats`` raw ones), ``action(mu)`` of actions (B, 10). ``mirror``: the env's
    :class:`~wheelleg.envs.robot.mirror.Mirror`; ``stats``: (mean, var, eps, clip) or None."""

    def __init__(self, mirror, stats=None, device="cpu"):
        def t(x):
            return th.as_tensor(np.asarray(x), dtype=th.float32, device=device)

        self.obs_index = th.as_tensor(np.asarray(mirror.obs_index), dtype=th.long, device=device)
        self.action_index = th.as_tensor(np.asarray(mirror.action_index), dtype=th.long, device=device)
        self.obs_sign, self.action_sign = t(mirror.obs_sign), t(mirror.action_sign)
        self.stats = None
        if stats is not None:
            mean, var, eps, clip = stats
            self.stats = (t(mean), th.sqrt(t(var) + float(eps)), float(clip))

    def observation(self, s: th.Tensor) -> th.Tensor:
        if self.stats is None:
            return s[:, self.obs_index] * self.obs_sign
        mean, std, clip = self.stats
        raw = s * std + mean
        return th.clamp((raw[:, self.obs_index] * self.obs_sign - mean) / std, -clip, clip)

    def action(self, mu: th.Tensor) -> th.Tensor:
        return mu[:, self.action_index] * self.action_sign


def symmetry_loss(mean_action, s: th.Tensor, mirror: TorchMirror, mu: th.Tensor | None = None) -> th.Tensor:
    """L_M: the batch mean of ||μ(s) - M_a μ(M_s s)||₂, (B, obs) -> (); ``mu``: μ(s) if known."""
    mu = mean_action(s) if mu is None else mu
    return _norm(mu - mirror.action(mean_action(mirror.observation(s)))).mean()


def mirrored_buffer(buffer, mirror: TorchMirror, policy):
    """A RolloutBuffer of twice the envs: ``buffer``'s own, then its mirror image (observations
    ``M_s s``, actions ``M_a a``, the same advantages, returns and episode starts), with the mirror
    half's values and log-probabilities those of ``policy`` now (``evaluate_actions``); where an
    image's log-probability is more than :data:`MIRROR_MAX_GAP` below its own sample's, the own
    sample stands in for it. ``buffer`` is a full SB3 RolloutBuffer of Box observations, not yet
    flattened by ``get()``."""
    from stable_baselines3.common.buffers import RolloutBuffer

    n_steps, n_envs = buffer.buffer_size, buffer.n_envs
    out = RolloutBuffer(n_steps, buffer.observation_space, buffer.action_space, device=buffer.device,
                        gae_lambda=buffer.gae_lambda, gamma=buffer.gamma, n_envs=2 * n_envs)

    own_obs, own_act = (x.reshape(n_steps * n_envs, -1) for x in (buffer.observations, buffer.actions))

    def tensor(x):
        return th.as_tensor(x, dtype=th.float32, device=policy.device)

    with th.no_grad():
        obs_m, act_m = mirror.observation(tensor(own_obs)), mirror.action(tensor(own_act))
        values, log_prob, _ = policy.evaluate_actions(obs_m, act_m)
    obs_m, act_m = obs_m.cpu().numpy(), act_m.cpu().numpy()
    values, log_prob = values.flatten().cpu().numpy(), log_prob.flatten().cpu().numpy()
    own_lp = buffer.log_probs.reshape(-1)
    gap = log_prob - own_lp
    far = ~(gap >= -MIRROR_MAX_GAP)  # (a NaN gap is far too)
    obs_m[far], act_m[far] = own_obs[far], own_act[far]
    values[far], log_prob[far] = buffer.values.reshape(-1)[far], own_lp[far]

    def both(own, image):
        return np.concatenate([own, np.asarray(image, dtype=own.dtype).reshape(own.shape)], axis=1)

    out.observations = both(buffer.observations, obs_m)
    out.actions = both(buffer.actions, act_m)
    out.values = both(buffer.values, values)
    out.log_probs = both(buffer.log_probs, log_prob)
    for name in ("rewards", "advantages", "returns", "episode_starts"):
        setattr(out, name, both(getattr(buffer, name), getattr(buffer, name)))
    out.pos, out.full = n_steps, True
    out.mirror_gap = float(np.mean(gap[~far])) if not far.all() else float("nan")
    """The kept image's mean log-probability under the policy less the rollout's own, nats: 0 for a
    policy that is its own mirror image, below 0 as far as the image is off-policy."""
    out.mirror_far = float(np.mean(far))
    """The share of image samples left out (more than :data:`MIRROR_MAX_GAP` below their own)."""
    return out


def caps_terms(mean_action, s: th.Tensor, s_next: th.Tensor, temporal: float, spatial: float, sigma: float,
               bound: float, bound_at: float, scale: float = 1.0, symmetry: float = 0.0,
               mirror: TorchMirror | None = None) -> CapsLoss:
    """scale (λ_T L_T + λ_S L_S + λ_B L_B) + λ_M L_M, and each L, on a batch of state pairs (s_t,
    s_{t+1}), each (B, obs), with ``mean_action`` the differentiable μ, (B, obs) -> (B, actions),
    and ``mirror`` (needed for a symmetry weight). A zero weight skips its loss (and its random
    draws). What both trainers add: :class:`CapsPPO` and RLlib's learner
    (:mod:`wheelleg.training.rllib_caps`)."""
    if symmetry and mirror is None:
        raise ValueError("caps.symmetry needs the task's mirror (env.unwrapped.mirror); this task has none")
    if not scale:  # the ramp or caps.after holds the smoothing losses: skip them (and their draws)
        temporal = spatial = bound = 0.0
    mu = mean_action(s)
    zero = mu.new_zeros(())
    l_t = _norm(mu - mean_action(s_next)).mean() if temporal else zero
    l_s = _norm(mu - mean_action(s + sigma * th.randn_like(s))).mean() if spatial else zero
    l_b = bound_loss(mu, bound_at) if bound else zero
    l_m = symmetry_loss(mean_action, s, mirror, mu) if symmetry else zero
    total = scale * (temporal * l_t + spatial * l_s + bound * l_b) + symmetry * l_m
    return CapsLoss(total, l_t.item(), l_s.item(), l_b.item(), l_m.item())


class CapsFactors(NamedTuple):
    """What :func:`caps_factors` returns."""

    scale: float
    """The factor on the temporal, spatial and bound weights."""
    bound_on: bool
    symmetry_on: bool


def caps_factors(caps: dict | None, ramp_scale: float, steps: int) -> CapsFactors:
    """The CAPS schedule at ``steps`` environment steps: the cost curriculum's factor from
    ``caps.after`` steps on (0 before), the bound loss from ``caps.bound_after`` on, the symmetry
    loss (unscaled) from ``caps.symmetry_after`` on."""
    caps = caps or {}
    return CapsFactors(ramp_scale if steps >= caps.get("after", 0) else 0.0, steps >= caps.get("bound_after", 0),
                       steps >= caps.get("symmetry_after", 0))


class CapsPPO(PPO):
    """PPO with CAPS temporal and spatial smoothness losses (see the module docstring).

    Args:
        caps_temporal: λ_T, weight of the temporal loss (mean L2 distance of consecutive mean
            actions, action units). [>= 0]
        caps_spatial: λ_S, weight of the spatial loss. [>= 0]
        caps_sigma: σ_S, standard deviation of the state perturbation of the spatial loss, in the
            policy's observation units (standardised when VecNormalize is on). [> 0]
        caps_bound: λ_B, weight of the bound loss (summed over the action's entries). [>= 0]
        caps_bound_at: b, the |mean action| from which the bound loss charges, action units. [(0, 1]]
        caps_symmetry: λ_M, weight of the symmetry loss. [>= 0]
        caps_mirror_rollouts: learn from each rollout's mirror image too (:func:`mirrored_buffer`).
        *args, **kwargs: :class:`stable_baselines3.PPO`'s.
    """

    def __init__(self, *args, caps_temporal: float = DEFAULTS["temporal"], caps_spatial: float = DEFAULTS["spatial"],
                 caps_sigma: float = DEFAULTS["sigma"], caps_bound: float = DEFAULTS["bound"],
                 caps_bound_at: float = DEFAULTS["bound_at"], caps_symmetry: float = DEFAULTS["symmetry"],
                 caps_mirror_rollouts: bool = DEFAULTS["mirror_rollouts"], **kwargs):
        for name, value, low_open in (("caps_temporal", caps_temporal, False), ("caps_spatial", caps_spatial, False),
                                      ("caps_sigma", caps_sigma, True), ("caps_bound", caps_bound, False),
                                      ("caps_bound_at", caps_bound_at, True), ("caps_symmetry", caps_symmetry, False)):
            if not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0 or (low_open and value == 0):
                raise ValueError(f"{name} must be a finite number {'>' if low_open else '>='} 0, got {value!r}")
        if not isinstance(caps_mirror_rollouts, bool):
            raise ValueError(f"caps_mirror_rollouts must be true or false, got {caps_mirror_rollouts!r}")
        if caps_bound_at > 1:
            raise ValueError(f"caps_bound_at must be at most 1 (the action's bound), got {caps_bound_at!r}")
        self.caps_temporal, self.caps_spatial, self.caps_sigma = float(caps_temporal), float(caps_spatial), \
            float(caps_sigma)
        self.caps_bound, self.caps_bound_at = float(caps_bound), float(caps_bound_at)
        self.caps_symmetry = float(caps_symmetry)
        self.caps_mirror_rollouts = caps_mirror_rollouts
        self.caps_symmetry_on = True
        """Whether the symmetry loss counts (``train``'s ``caps.symmetry_after`` turns it on late)."""
        self.caps_bound_on = True
        """Whether the bound loss counts (``train``'s ``caps.bound_after`` turns it on late)."""
        self.caps_scale = 1.0
        """A factor on the temporal, spatial and bound weights, for a curriculum (``train``'s
        ``regularisation_ramp`` and ``caps.after``); at 0, and without symmetry, the update is plain PPO's."""
        self._caps_log: list[CapsLoss] = []
        self._mirror = None
        super().__init__(*args, **kwargs)

    def torch_mirror(self) -> TorchMirror:
        """The task's mirror (``env.unwrapped.mirror`` of the first training env) in the policy's
        units now: through the VecNormalize statistics of this moment, if the observations are
        standardised. ValueError if the task defines none."""
        if self._mirror is None:
            mirror = self.env.get_attr("mirror", indices=[0])[0]
            if mirror is None:
                raise ValueError(f"caps.symmetry: {self.env.get_attr('spec', indices=[0])[0].id} defines no "
                                 "left-right mirror (the task's command_mirror); set caps.symmetry to 0")
            self._mirror = mirror
        norm = self.get_vec_normalize_env()
        stats = None
        if norm is not None and norm.norm_obs:
            stats = (norm.obs_rms.mean, norm.obs_rms.var, norm.epsilon, norm.clip_obs)
        return TorchMirror(self._mirror, stats, self.device)

    def mean_action(self, obs: th.Tensor) -> th.Tensor:
        """μ(obs): the Gaussian's mean, differentiable, (B, obs) -> (B, actions)."""
        return self.policy.get_distribution(obs).distribution.mean

    def _pairs(self) -> tuple[th.Tensor, th.Tensor]:
        """(s_t, s_{t+1}) of the rollout, each (P, obs): consecutive steps of one env in one episode."""
        buf = self.rollout_buffer
        obs, starts = buf.observations, buf.episode_starts  # (n_steps, n_envs, ...) before get() flattens them
        same_episode = starts[1:] == 0
        t, e = np.nonzero(same_episode)
        return (th.as_tensor(obs[t, e], dtype=th.float32, device=self.device),
                th.as_tensor(obs[t + 1, e], dtype=th.float32, device=self.device))

    def caps_loss(self, s: th.Tensor, s_next: th.Tensor, mirror: TorchMirror | None = None) -> CapsLoss:
        """:func:`caps_terms` on a batch of state pairs, each (B, obs), with this model's weights."""
        return caps_terms(self.mean_action, s, s_next, self.caps_temporal, self.caps_spatial, self.caps_sigma,
                          self.caps_bound if self.caps_bound_on else 0.0, self.caps_bound_at, self.caps_scale,
                          self.caps_symmetry if self.caps_symmetry_on else 0.0, mirror)

    def bound_loss(self, mu: th.Tensor) -> th.Tensor:
        """L_B of the mean actions ``mu`` (:func:`bound_loss`)."""
        return bound_loss(mu, self.caps_bound_at)

    def train(self) -> None:
        if not self.caps_mirror_rollouts or self.rollout_buffer.generator_ready:
            return self._train()
        own, batch_size = self.rollout_buffer, self.batch_size
        self.rollout_buffer = mirrored_buffer(own, self.torch_mirror(), self.policy)
        self.logger.record("train/mirror_gap", self.rollout_buffer.mirror_gap)
        self.logger.record("train/mirror_far", self.rollout_buffer.mirror_far)
        self.batch_size = 2 * batch_size
        try:
            self._train()
        finally:
            self.rollout_buffer, self.batch_size = own, batch_size

    def _train(self) -> None:
        # off (a zero weight or scale) is plain PPO exactly: not even the random draws of the losses
        scaled = (self.caps_temporal or self.caps_spatial or self.caps_bound) and self.caps_scale
        symmetry = self.caps_symmetry and self.caps_symmetry_on
        if not (scaled or symmetry) or self.rollout_buffer.generator_ready:
            return super().train()
        s, s_next = self._pairs()
        mirror = self.torch_mirror() if symmetry else None
        optimizer = self.policy.optimizer
        real_step = optimizer.step
        batch = min(self.batch_size, len(s))
        self._caps_log = []

        def step(closure=None):
            if batch:
                pick = th.randint(len(s), (batch,), device=self.device)
                terms = self.caps_loss(s[pick], s_next[pick], mirror)
                if terms.total.requires_grad:  # not while the actor is held (training/warm_start.py)
                    terms.total.backward()  # onto the gradients of PPO's loss for this minibatch
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self._caps_log.append(terms)
            return real_step(closure)

        optimizer.step = step
        try:
            super().train()
        finally:
            del optimizer.step  # back to the class's method
        if self._caps_log:
            for name in CapsLoss._fields[1:]:
                self.logger.record(f"train/caps_{name}", float(np.mean([getattr(t, name) for t in self._caps_log])))
