"""Warm start: clone a scripted baseline into a fresh PPO policy, then let PPO improve on it.

A training config's ``warm_start`` section (null or absent: PPO from a random policy)::

    warm_start:
      policy: command_drive   # a name in wheelleg.policies.scripted.SCRIPTED_POLICIES
      baseline_kwargs: null   # keyword arguments of its class (null: its defaults)
      steps: 100000           # environment steps of the baseline recorded, all envs together
      epochs: 10              # passes of behaviour cloning over them
      log_std: -1.6           # the clone's exploration noise, log of the action std (None: keep)
      critic_steps: 100000    # PPO steps with the actor held at the clone while the critic learns
      batch_size: 256         # the cloning's minibatch, and its Adam learning rate:
      learning_rate: 1.0e-3
      dagger_rounds: 0        # DAgger: drive the clone this many times, label what it visits with
      dagger_steps: 50000     # the baseline's actions (this many steps each), refit on everything
      dagger_terrain_types: null  # Traverse: the types the rounds' episodes start on (then put back)
      smooth_weight: 0.0      # CAPS's spatial term in the fit (0: off; see clone()), on noise of
      smooth_sigma: 1.0       # this many times the randomised env's observation noise

Why: on Traverse-v0 PPO from a random policy was still on the easiest terrain level after 1.9 M
steps, its return dominated by the costs of its jerky early legs, while the scripted
:class:`~wheelleg.policies.scripted.CommandDrive` (legs at the stance, wheels and steering on the
command) crosses most of the map. A clone starts PPO where the baseline is. The critic starts
untrained, so its first advantages are noise; with the actor held for ``critic_steps`` the value
function learns the clone's returns before the policy gradient may move the clone.

The baseline runs through the training ``VecEnv`` itself, so ``VecNormalize``'s observation and
reward statistics start from the baseline's states, and the clone is fitted on observations
normalised by those statistics, as PPO will feed them. The steps are recorded in the run's
``config.yml`` (``training.warm_start``); they are not counted in the model's ``num_timesteps``.

DAgger (Ross et al. 2011): a clone fitted on the baseline's own states drifts off them, and a
baseline of sharp phases (``GentleClimb``, whose next phase waits for an action to reach its
target) is lost there: its clone matched it to an action MSE of 1e-4 on the recorded states and
climbed 10 of 30 times where the baseline climbs 30. Each round drives the clone
(deterministic) through ``dagger_steps`` steps, labels every state it visits with the baseline's
action (the baselines read the observation alone, so any state can be labelled) and refits the
clone on all the states so far.

``dagger_terrain_types`` (a Traverse env's ``terrain_types``, a type named n times drawn n times as
often) puts the rounds' episodes on the tiles where the clone needs labels; the env has its own
back for the PPO that follows. Traverse's clone of session 21 crossed stairs up of level 4 in 1 of
10 episodes where its teacher crosses 10: stopped with its rear wheels against the second of three
risers, it was labelled the front legs pressed and swung back a step further than it sent them
(the teacher's climb moves them ``climb_rate`` a step) and kept sending what it sent
(``docs/clone_labels.py``); the uniform draw of ten types gives stairs up a tenth of the rounds'
episodes. Rounds with stairs up drawn four times as often and curbs twice (``runs/tr_s22b``,
session 22) crossed those stairs in 4 of 10 and curbs of level 5 in 1 (10 before), so no shipped
config uses it yet (README, *Shipped policies*).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wheelleg.training.validation import ConfigError

DEFAULTS = {"steps": 100_000, "epochs": 10, "log_std": None, "critic_steps": 0, "batch_size": 256,
            "learning_rate": 1e-3, "dagger_rounds": 0, "dagger_steps": 50_000,
            "dagger_terrain_types": None, "baseline_kwargs": None, "smooth_weight": 0.0, "smooth_sigma": 1.0}
"""The section's defaults; ``policy`` has none."""


def actor_parameters(policy) -> list:
    """The parameters of an SB3 ``ActorCriticPolicy`` that set its action distribution: the actor's
    hidden layers, its output layer and ``log_std``. (``MlpPolicy``'s feature extractor is a flatten
    with no parameters; a shared one would belong to the critic as well.)"""
    return [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters(), policy.log_std]


def record(venv, scripted, steps: int, progress: bool = True, driver=None) -> tuple[np.ndarray, np.ndarray]:
    """(raw observations (N, obs), baseline actions (N, 10)) from ``steps`` environment steps of
    ``scripted`` (a :mod:`wheelleg.policies.scripted` policy) in ``venv``, N = ``steps`` rounded up
    to whole steps of all its envs. A ``VecNormalize`` ``venv`` updates its statistics as it goes
    (the baseline reads the raw observation, ``get_original_obs``). With ``driver`` (an SB3 model)
    the env is driven by its deterministic actions instead, the baseline's only labelling the states."""
    from tqdm.auto import tqdm

    n = venv.num_envs
    rounds = -(-steps // n)
    get_raw = getattr(venv, "get_original_obs", None)
    obs = venv.reset()
    starts = np.ones(n, dtype=bool)
    observations, actions = [], []
    who = type(scripted).__name__ if driver is None else f"the clone, labelled by {type(scripted).__name__}"
    for _ in tqdm(range(rounds), desc=f"warm start: recording {who}", unit_scale=n,
                  unit="step", disable=not progress):
        raw = get_raw() if get_raw is not None else obs
        action, _ = scripted.predict(raw, episode_start=starts)
        observations.append(np.array(raw, dtype=np.float32))
        actions.append(np.clip(action, -1.0, 1.0).astype(np.float32))
        if driver is not None:
            action, _ = driver.predict(obs, deterministic=True)
        obs, _, dones, _ = venv.step(action)
        starts = np.asarray(dones, dtype=bool)
    return np.concatenate(observations), np.concatenate(actions)


def clone(policy, observations: np.ndarray, actions: np.ndarray, epochs: int, batch_size: int = 256,
          learning_rate: float = 1e-3, seed: int = 0, smooth_weight: float = 0.0,
          smooth_sigma: float | np.ndarray = 0.1) -> float:
    """Fit the mean action of ``policy`` to ``actions`` on ``observations`` (both as the policy
    gets them: normalised), by mean squared error; returns the last epoch's mean squared error.

    ``smooth_weight`` > 0 adds CAPS's spatial term to the fit (:mod:`wheelleg.training.caps`):
    ``smooth_weight · E (μ(s) - μ(s + smooth_sigma · ε))²``, ε standard normal, in the normalised
    units the policy sees (``smooth_sigma`` a number, or one per observation entry), averaged over
    the action entries like the error. Why: a teacher's rule
    that switches at a threshold (a riser's height against ``climb_rise``) flips its label under
    the randomised scan's noise, a clone fitted to the labels alone flips with it, and its raw
    actions carry the flips as power above 5 Hz (README, *Shipped policies*)."""
    import torch

    obs = torch.as_tensor(observations, dtype=torch.float32)
    target = torch.as_tensor(actions, dtype=torch.float32)
    sigma = torch.as_tensor(smooth_sigma, dtype=torch.float32)
    params = [p for p in actor_parameters(policy) if p is not policy.log_std]
    optimizer = torch.optim.Adam(params, lr=learning_rate)
    generator = torch.Generator().manual_seed(seed)

    def mean_action(x):
        return policy.action_net(policy.mlp_extractor.forward_actor(policy.extract_features(x)))

    loss_sum = 0.0
    for _ in range(epochs):
        order = torch.randperm(len(obs), generator=generator)
        loss_sum = 0.0
        for start in range(0, len(obs), batch_size):
            idx = order[start:start + batch_size]
            batch = obs[idx]
            mean = mean_action(batch)
            error = torch.nn.functional.mse_loss(mean, target[idx])
            loss = error
            if smooth_weight:
                noise = torch.randn(batch.shape, generator=generator) * sigma
                loss = loss + smooth_weight * (mean - mean_action(batch + noise)).pow(2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            loss_sum += error.item() * len(idx)
        loss_sum /= len(obs)
    return loss_sum


def check_section(name: str, value) -> dict[str, Any] | None:
    """The checked ``warm_start`` section (defaults filled in), or None; ``ConfigError`` naming the bad key."""
    from collections.abc import Mapping

    from wheelleg.policies.scripted import SCRIPTED_POLICIES
    from wheelleg.training.validation import check_float, check_int

    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a mapping (policy, steps, epochs, log_std, critic_steps) or null, "
                          f"got {value!r}")
    unknown = sorted(set(value) - set(DEFAULTS) - {"policy"})
    if unknown:
        raise ConfigError(f"config: unknown keys {[f'{name}.{k}' for k in unknown]}; "
                          f"known: {sorted([*DEFAULTS, 'policy'])}")
    if value.get("policy") not in SCRIPTED_POLICIES:
        raise ConfigError(f"{name}.policy must be one of {sorted(SCRIPTED_POLICIES)}, got {value.get('policy')!r}")
    out = {**DEFAULTS, **value}
    kwargs = out["baseline_kwargs"]
    if kwargs is not None:
        if not isinstance(kwargs, Mapping) or not all(isinstance(k, str) for k in kwargs):
            raise ConfigError(f"{name}.baseline_kwargs must be null or a mapping of keyword arguments of "
                              f"{out['policy']}, got {kwargs!r}")
        try:  # refused now, not after the run has started
            baseline(out)
        except (TypeError, ValueError) as e:
            raise ConfigError(f"{name}.baseline_kwargs: {out['policy']} refused {dict(kwargs)!r}: {e}") from e
        out["baseline_kwargs"] = dict(kwargs)
    out["steps"] = check_int(f"{name}.steps", out["steps"], 1)
    out["epochs"] = check_int(f"{name}.epochs", out["epochs"], 1, 10_000)
    out["critic_steps"] = check_int(f"{name}.critic_steps", out["critic_steps"], 0)
    out["batch_size"] = check_int(f"{name}.batch_size", out["batch_size"], 1)
    out["dagger_rounds"] = check_int(f"{name}.dagger_rounds", out["dagger_rounds"], 0, 100)
    out["dagger_steps"] = check_int(f"{name}.dagger_steps", out["dagger_steps"], 1)
    out["learning_rate"] = check_float(f"{name}.learning_rate", out["learning_rate"], 0, 1, lo_open=True)
    out["smooth_weight"] = check_float(f"{name}.smooth_weight", out["smooth_weight"], 0, 1e3)
    out["smooth_sigma"] = check_float(f"{name}.smooth_sigma", out["smooth_sigma"], 0, 10, lo_open=True)
    if out["log_std"] is not None:
        out["log_std"] = check_float(f"{name}.log_std", out["log_std"], -10, 2)
    types = out["dagger_terrain_types"]
    if types is not None:
        if not isinstance(types, (list, tuple)) or not types or not all(isinstance(t, str) for t in types):
            raise ConfigError(f"{name}.dagger_terrain_types must be null or a non-empty list of terrain type names, "
                              f"got {types!r}")
        out["dagger_terrain_types"] = list(types)
    return out


def baseline(section: dict[str, Any]):
    """The scripted baseline of a ``warm_start`` section (checked, or as a run's config records
    it): its ``policy``'s class built with its ``baseline_kwargs``."""
    from wheelleg.policies.scripted import SCRIPTED_POLICIES

    return SCRIPTED_POLICIES[section["policy"]](**(section.get("baseline_kwargs") or {}))


def observation_noise(venv, norm) -> np.ndarray:
    """The randomised env's observation noise per entry, in the normalised units the policy sees
    (:data:`~wheelleg.envs.tasks.randomize.OBSERVATION_NOISE` per named block, over ``norm``'s
    running standard deviation; ``norm`` None: raw units): the noise the clone's smoothing draws."""
    from wheelleg.envs.tasks.randomize import noise_std

    sigma = noise_std(venv.get_attr("observation_layout", indices=[0])[0], venv.observation_space.shape[0])
    if norm is not None:
        sigma = sigma / np.sqrt(norm.obs_rms.var + norm.epsilon)
    return sigma


def _put_terrain_types(venv, per_env: list, name: str = "warm_start.dagger_terrain_types") -> list:
    """Put ``per_env[i]`` (a list of type names) on env i of ``venv``; returns what they had.
    ``ConfigError`` naming the key if the env has no terrain types or refuses them."""
    try:
        before = venv.get_attr("terrain_types")
        for i, types in enumerate(per_env):
            venv.env_method("set_terrain_types", tuple(types), indices=[i])
    except (AttributeError, ValueError, TypeError) as e:
        raise ConfigError(f"{name}: {e}") from e
    return before


def warm_start(model, spec: dict[str, Any], seed: int, progress: bool = True) -> dict[str, Any]:
    """Record the baseline of ``spec`` in ``model``'s env, clone it into ``model.policy``, set its
    ``log_std``; returns what to record in the run's config (steps, loss)."""
    import torch

    venv = model.get_env()
    focus = before = None
    if spec["dagger_terrain_types"] and spec["dagger_rounds"]:
        focus = [spec["dagger_terrain_types"]] * venv.num_envs
        # put back until the rounds: a refusal comes now, not after the recording
        before = _put_terrain_types(venv, focus)
        _put_terrain_types(venv, before)
    scripted = baseline(spec)
    raw, actions = record(venv, scripted, spec["steps"], progress)
    norm = model.get_vec_normalize_env()
    for round_ in range(spec["dagger_rounds"] + 1):
        if round_ == 1 and focus:
            _put_terrain_types(venv, focus)
        if round_:
            more_raw, more_actions = record(venv, scripted, spec["dagger_steps"], progress, driver=model)
            raw, actions = np.concatenate([raw, more_raw]), np.concatenate([actions, more_actions])
        observations = norm.normalize_obs(raw) if norm is not None else raw
        sigma = spec["smooth_sigma"] * observation_noise(venv, norm) if spec["smooth_weight"] else 0.0
        loss = clone(model.policy, observations, actions, spec["epochs"], spec["batch_size"],
                     spec["learning_rate"], seed, smooth_weight=spec["smooth_weight"], smooth_sigma=sigma)
    if before is not None:
        _put_terrain_types(venv, before)
    if spec["log_std"] is not None:
        with torch.no_grad():
            model.policy.log_std.fill_(spec["log_std"])
    model._last_obs = None  # learn() resets the envs: the recording's last episodes are not PPO's
    print(f"warm start: cloned {spec['policy']} from {len(raw)} steps, action MSE {loss:.4f}", flush=True)
    return {"policy": spec["policy"], "env_steps": int(len(raw)), "clone_mse": round(loss, 6)}


def hold_actor(model, held: bool) -> None:
    """Freeze (``held``) or free the actor's parameters: frozen ones get no gradient, so PPO's
    optimiser leaves them as they are while the critic learns.

    Held, the observation statistics of a ``VecNormalize`` env are held too: the first held call
    keeps a copy of them and each later one (at every rollout's start) puts it back. The clone was
    fitted on observations normalised with the recording's statistics, and the held actor's own
    noisy rollouts would move them from under it: StepClimb's clone of GentleClimb (action MSE
    1e-4) climbed 0 of 100 steps after 100 k held steps without this (``runs/sc_gc1``), its noisy
    rollouts falling in the three-wheel phases the baseline never falls in."""
    for p in actor_parameters(model.policy):
        p.requires_grad_(not held)
    norm = model.get_vec_normalize_env()
    if norm is None or not norm.norm_obs:
        return
    rms = norm.obs_rms
    if not held:
        model.__dict__.pop("_held_obs_stats", None)
    elif getattr(model, "_held_obs_stats", None) is None:
        model._held_obs_stats = (rms.mean.copy(), rms.var.copy(), rms.count)
    else:
        mean, var, count = model._held_obs_stats
        rms.mean, rms.var, rms.count = mean.copy(), var.copy(), count
