"""Train PPO with RLlib (Ray) on a wheelleg task, on one machine or across a Ray cluster.

    pip install "wheelleg[ray]"
    python -m wheelleg.training.rllib --task step_climb                            # a local Ray instance
    python -m wheelleg.training.rllib --task turn --address auto --env-runners 8 --envs-per-runner 2
    python -m wheelleg.training.rllib --task traverse --address 10.0.0.5:6379 --set n_timesteps=500000
    python -m wheelleg.training.rllib --resume runs/step_climb_rllib_s0             # after Ctrl-C

``--address``: ``local`` (default: start a Ray instance on this machine, stopped at the end),
``auto`` (the cluster that ``ray start`` runs on this machine, or ``RAY_ADDRESS``) or ``HOST:PORT``
of a head node's GCS (``ray start --head --port=PORT``). Every node needs wheelleg installed: the
env runners import it to build the environments, which are registered for Ray with
``ray.tune.register_env`` under their Gymnasium ids (Gymnasium's own registry lives in one process
and does not reach the remote workers). ``--env-runners N`` (default: ``n_envs`` of the config,
at most the cluster's CPUs; 0 samples in this process) Ray actors of one CPU each step
``--envs-per-runner M`` (default: the config's ``n_envs`` divided among the runners, rounded up,
so that the run steps as many environments as the SB3 trainer) environments each.

PPO runs on RLlib's current API stack (RLModule, Learner, EnvRunner, ConnectorV2), with the
hyperparameters of the same YAML files as :mod:`wheelleg.training.train`
(``training/configs/<task>.yml``, ``--config``, ``--set key=value``) mapped as in
:func:`ppo_hyperparameters` and :func:`model_config`: ``n_steps * n_envs`` environment steps per
iteration (whatever the runner layout), ``batch_size`` per minibatch, ``n_epochs`` passes, no KL
penalty and no value clipping (as in SB3), an MLP of ``net_arch`` (tanh) for the policy and another
for the value function, and a state-independent log standard deviation starting at
``log_std_init``. The same ``env_kwargs`` reach every environment (``randomize`` included).
``normalize: true`` standardises observations with RLlib's ``MeanStdFilter`` (clipped at 10, as
VecNormalize; its statistics are merged over the runners and saved in the checkpoints) and
rewards with Gymnasium's ``NormalizeReward`` in each environment (its statistics start afresh on
resume); returns are reported unnormalised. ``regularisation_ramp`` is applied at each
iteration's start, and StepClimb's step-height ``curriculum`` after each iteration, by the rule
of :mod:`wheelleg.training.curriculum` (the SB3 trainer's), judged on the episodes ended since its
last promotion; an env-side curriculum (Traverse's ``terrain_level``) runs inside the environments.
Both are logged (``curriculum/...``, in the progress line too) and saved in the checkpoints, and
``--resume`` sets them back. ``caps`` adds the SB3 trainer's CAPS losses to the learner's
(:mod:`wheelleg.training.rllib_caps`), under the same schedule. A new policy starts from SB3's
orthogonal initialisation (:func:`initialise`). Not supported yet, and named in a note at the
start: ``warm_start`` and the periodic evaluations (``eval_freq``).

A run writes one folder (default ``runs/<task>_rllib_s<seed>``): ``config.yml`` (the resolved
config, the environment's id, version and spaces, the ``policy_architecture``, and an ``rllib``
section with the RLlib settings it was mapped to), ``progress.csv`` and TensorBoard files with
SB3's key names (``time/total_timesteps``, ``rollout/ep_rew_mean``, ``rollout/success_rate``,
``time/fps``, ``train/...``), ``learning_curve.png``, ``checkpoints/rllib_<steps>_steps/`` (RLlib's
``save_to_path``, the policy as below, then ``complete.json`` with the sha256 of every file, written
last: a checkpoint cut short has none and is skipped by ``--resume``) every ``--checkpoint-every``
iterations (default: ``checkpoint_freq`` environment steps), at the end and on Ctrl-C (exit status
130), and at the end ``policy.pt`` and ``normalization.npz``: the policy in the format of
:mod:`wheelleg.training.policy_io` (RLlib's module has SB3's layers: :func:`sb3_state_dict`;
checked against RLlib's forward pass each time it is written), so that ``evaluate``, ``export``,
``bars`` and ``capability`` read the run folder or any of its checkpoints, without Ray or pickle.
RLlib's own checkpoint files hold pickles: resume only runs you made yourself. Each iteration prints one
line: iteration, environment steps, steps per second of that iteration, the mean unnormalised
return and success rate of the last 100 episodes (of this session) and the minutes so far.

A folder that already holds a run is refused unless ``--resume`` or ``--overwrite``. Bad flags and
config values stop with exit status 2 and a message naming them, and so do an ``--address`` where
no Ray cluster answers and ``--env-runners`` above the cluster's CPUs. Without Ray the command says
``pip install "wheelleg[ray]"`` and exits with status 1. This module imports without Ray.
"""

from __future__ import annotations

import argparse
import functools
import json
import logging
import math
import os
import re
import socket
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any

from wheelleg.envs.tasks.registry import TASKS, by_env_id
from wheelleg.training import run_folder, train as sb3_train
from wheelleg.training.curriculum import StepHeightCurriculum, cost_ramp, level_means, saved_value
from wheelleg.training.policy_io import WEIGHTS, PolicyFormatError, atomic_write, fsync_dir, sha256
from wheelleg.training.validation import ConfigError, check_int, int_flag, policy_kwargs, validate_config

INSTALL_HINT = 'pip install "wheelleg[ray]"'
CHECKPOINT_PREFIX = "rllib"
CHECKPOINT_DIR = re.compile(rf"{CHECKPOINT_PREFIX}_(\d+)_steps")
COMPLETE = run_folder.COMPLETE
STATE = "wheelleg_state.json"
SECTION = "rllib"
"""The key of config.yml under which a run records its RLlib settings (and that marks an RLlib run)."""
NOT_SUPPORTED = {"warm_start": "the scripted baseline's clone is written for SB3's policy",
                 "caps.symmetry": "the mirror loss is wired into SB3's trainer only",
                 "caps.mirror_rollouts": "the mirrored rollouts are wired into SB3's trainer only",
                 "env_schedule": "its stages are sent by SB3's trainer only"}
"""Config sections the RLlib trainer ignores (named in a note when they are set)."""
OBS_CLIP = 10.0
"""Standardised observations are clipped to +-this, as VecNormalize's ``clip_obs``."""
SUCCESS_WINDOW = 100
"""Episodes over which the mean return and success rate are taken (SB3's stats_window_size)."""
RETURN_KEY, SUCCESS_KEY = "wheelleg/episode_return", "wheelleg/success_rate"
USER_ERRORS = sb3_train.USER_ERRORS


class RayMissing(RuntimeError):
    """Ray (RLlib) is not installed."""


class AddressError(ConfigError):
    """No Ray cluster answers at ``--address``, or it has too few CPUs for ``--env-runners``."""


def require_ray():
    """The ``ray`` module, or :class:`RayMissing` saying how to install it."""
    try:
        import ray
        import ray.rllib  # noqa: F401 - ray without its RLlib dependencies fails here
    except ImportError as exc:
        raise RayMissing(f"RLlib training needs Ray: {INSTALL_HINT} ({exc})") from None
    return ray


# ------------------------------------------------------------------------------ config mapping
def ppo_hyperparameters(config: dict[str, Any]) -> dict[str, Any]:
    """``PPOConfig.training`` kwargs of an SB3-style config (SB3's defaults where a key is absent).

    One local Learner, so the per-learner batch is the whole iteration's ``n_steps * n_envs``.
    RLlib's PPO adds a KL penalty and clips the value loss at 10 by default; SB3's has neither."""
    return {"train_batch_size_per_learner": config["n_steps"] * config["n_envs"],
            "minibatch_size": config["batch_size"],
            "num_epochs": config.get("n_epochs", 10),
            "gamma": config["gamma"],
            "lambda_": config.get("gae_lambda", 0.95),
            "lr": config.get("learning_rate", 3e-4),
            "clip_param": config.get("clip_range", 0.2),
            "entropy_coeff": config.get("ent_coef", 0.0),
            "vf_loss_coeff": config.get("vf_coef", 0.5),
            "grad_clip": config.get("max_grad_norm", 0.5),
            "grad_clip_by": "global_norm",  # SB3's clip_grad_norm_ over all parameters
            "use_kl_loss": False,
            "vf_clip_param": math.inf}


def model_config(config: dict[str, Any]) -> tuple[dict[str, Any], float]:
    """(``DefaultModelConfig`` kwargs, initial log std) of the config's ``policy_kwargs``.

    SB3's MlpPolicy: separate tanh MLPs for policy and value, linear output layers, and a log
    standard deviation that does not depend on the state (RLlib's ``free_log_std``). RLlib's default
    module has one ``fcnet_hiddens`` for both networks, so ``net_arch`` pi and vf must agree."""
    kwargs = policy_kwargs(config.get("policy_kwargs"))
    arch = kwargs.get("net_arch", [64, 64])  # SB3's default for MlpPolicy
    pi, vf = (arch["pi"], arch["vf"]) if isinstance(arch, dict) else (arch, arch)
    if list(pi) != list(vf):
        raise ConfigError(f"policy_kwargs.net_arch: the RLlib trainer needs the same layers for pi and vf, "
                          f"got pi={pi}, vf={vf}")
    return ({"fcnet_hiddens": list(pi), "fcnet_activation": "tanh", "head_fcnet_hiddens": [],
             "vf_share_layers": False, "free_log_std": True},
            float(kwargs.get("log_std_init", 0.0)))


def ignored_sections(config: dict[str, Any]) -> list[str]:
    """The config sections that are set but not supported here, with why."""
    def setting(key):  # "a.b": config["a"]["b"]
        value = config
        for part in key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        return value

    return [f"{key} ({why})" for key, why in NOT_SUPPORTED.items() if setting(key)]


# ------------------------------------------------------------------------------ environments
def make_env(env_id: str, context) -> Any:
    """The environment of one env-runner slot (what ``register_env`` calls, on any node).

    ``context`` is RLlib's ``EnvContext``: the ``env_config`` of :func:`algorithm_config`."""
    import gymnasium as gym
    import torch

    torch.set_num_threads(1)  # one CPU per env runner: torch must not spread over the node's cores
    env = gym.make(f"wheelleg:{env_id}", **dict(context.get("env_kwargs") or {}))
    # inside the reward normalisation: the episode's own return is what is reported
    env = gym.wrappers.RecordEpisodeStatistics(env)
    if context.get("normalize_reward"):
        env = gym.wrappers.NormalizeReward(env, gamma=context["gamma"])
    return env


def register_envs() -> None:
    """Register every task's id for Ray (after ``ray.init``: the registry is kept by the cluster,
    under the job's id)."""
    import ray
    from ray.tune.registry import _global_registry, register_env

    # the registry keeps the job id of the process's first connection: after a ray.shutdown() and
    # a new ray.init() (a second run in one process: the tests, a notebook) it would register
    # under the old job, where the new job's env runners do not look
    if getattr(_global_registry, "_prefix", None) != ray.get_runtime_context().get_job_id():
        _global_registry._prefix = None
    for spec in TASKS.values():
        register_env(spec.env_id, functools.partial(make_env, spec.env_id))


def observation_filter(env=None, spaces=None, device=None):
    """The env-to-module connector of a normalised run: running mean/std of the observations."""
    from ray.rllib.connectors.env_to_module.mean_std_filter import MeanStdFilter

    return MeanStdFilter(clip_by_value=OBS_CLIP)


def on_episode_end(*, episode, metrics_logger, **_) -> None:
    """Log the finished episode's unnormalised return and outcome (RLlib callback, in the runner)."""
    info = episode.get_infos(-1) or {}
    if "episode" in info:  # RecordEpisodeStatistics, at the last step
        metrics_logger.log_value(RETURN_KEY, float(info["episode"]["r"]), reduce="mean", window=SUCCESS_WINDOW)
    if "is_success" in info:
        metrics_logger.log_value(SUCCESS_KEY, float(info["is_success"]), reduce="mean", window=SUCCESS_WINDOW)


# ------------------------------------------------------------------------------ Ray
def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """Refuse a ``HOST:PORT`` where nothing listens: ``ray.init`` would retry for minutes."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise AddressError(f"--address {address!r}: expected local, auto or HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise AddressError(f"--address {address}: no Ray cluster answers there ({exc.strerror or exc}); "
                           f"start one with `ray start --head --port={port}` on {host}, "
                           f"or use --address local") from None


def connect(address: str) -> int:
    """``ray.init`` for ``--address``; the cluster's CPUs."""
    ray = require_ray()
    if address == "local":
        # a new instance even when RAY_ADDRESS names another; its dashboard is not needed
        ray.init(address="local", include_dashboard=False, logging_level=logging.WARNING)
    else:
        if address != "auto":
            _check_reachable(address)
        try:
            ray.init(address=address, logging_level=logging.WARNING)
        except ConnectionError as exc:
            raise AddressError(f"--address {address}: {exc}") from None
    return int(ray.cluster_resources().get("CPU", 0))


def check_env_runners(env_runners: int, cpus: int, address: str) -> None:
    """Each env runner takes one CPU: more than the cluster has would wait forever for a place."""
    if env_runners > cpus:
        raise AddressError(f"--env-runners {env_runners}: more env runners than the {cpus} CPUs of the Ray "
                           f"cluster at --address {address} (each takes one CPU); use at most {cpus}")


def env_runner_nodes(algo) -> list[str]:
    """The Ray node id of each remote env runner (of this process when it samples itself)."""
    import ray

    if algo.env_runner_group.num_remote_env_runners() == 0:
        return [ray.get_runtime_context().get_node_id()]
    return list(algo.env_runner_group.foreach_env_runner(
        lambda runner: __import__("ray").get_runtime_context().get_node_id(), local_env_runner=False))


# ------------------------------------------------------------------------------ algorithm
def algorithm_config(config: dict[str, Any], seed: int, env_runners: int, envs_per_runner: int):
    """The ``PPOConfig`` of a run (new API stack)."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    normalize = config.get("normalize", True)
    env_config = {"env_kwargs": dict(config.get("env_kwargs") or {}), "normalize_reward": normalize,
                  "gamma": config["gamma"]}
    model, _ = model_config(config)
    algo = (PPOConfig()
            .environment(config["env_id"], env_config=env_config)
            .env_runners(num_env_runners=env_runners, num_envs_per_env_runner=envs_per_runner,
                         env_to_module_connector=observation_filter if normalize else None)
            .training(**ppo_hyperparameters(config))
            .rl_module(model_config=DefaultModelConfig(**model))
            .callbacks(on_episode_end=on_episode_end)
            .debugging(seed=seed))
    if config.get("caps"):  # the CAPS losses in the learner, on (s_t, s_{t+1}) pairs of the train batch
        from wheelleg.training.rllib_caps import CapsPPOTorchLearner, learner_connector

        algo = algo.learners(learner_class=CapsPPOTorchLearner, learner_connector=learner_connector)
    return algo


def set_caps(algo, caps: dict[str, Any] | None, scale: float, bound_on: bool) -> None:
    """The CAPS section and this iteration's factors on the learner (a no-op without CAPS)."""
    if not caps:
        return

    def put(learner):
        learner.caps, learner.caps_scale, learner.caps_bound_on = dict(caps), scale, bound_on

    on_learner(algo, put)


def on_learner(algo, func):
    """``func(learner)`` on the run's one Learner (local or remote); its result, or its error raised."""
    (call,) = list(algo.learner_group.foreach_learner(func))
    return call.get()


def initialise(algo, log_std: float) -> None:
    """SB3's initialisation of a new policy: orthogonal weights (gain sqrt 2 in the hidden layers,
    0.01 for the action head, 1 for the value head), zero biases, and the free log std at
    ``log_std`` (SB3's ``log_std_init``). RLlib's defaults (Xavier-style layers, log std 0) start
    from a far noisier policy."""
    import torch

    def fill(learner):
        with torch.no_grad():
            for module in learner.module.values():
                for name, layer in module.named_modules():
                    if isinstance(layer, torch.nn.Linear):
                        gain = 0.01 if name.startswith("pi.") else 1.0 if name.startswith("vf.") else math.sqrt(2)
                        torch.nn.init.orthogonal_(layer.weight, gain=gain)
                        torch.nn.init.zeros_(layer.bias)
                module.pi.log_std.fill_(log_std)

    on_learner(algo, fill)
    algo.env_runner_group.sync_weights(from_worker_or_learner_group=algo.learner_group, inference_only=True)


def env_steps(algo) -> int:
    """Environment steps sampled over the whole run (restored with a checkpoint)."""
    from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

    return int(algo.metrics.peek((ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME), default=0))


def call_envs(algo, method: str, *args) -> list[list[Any]]:
    """``method(*args)`` on every environment of every env runner (a plain attribute's value when
    ``method`` is not callable and no args are given); per runner, in runner order, the results of
    its environments."""

    def call(runner):
        if getattr(runner, "env", None) is None:  # the driver's runner has none when others sample
            return None
        return list(runner.env.unwrapped.call(method, *args))  # the SyncVectorEnv under RLlib's wrapper

    return [r for r in algo.env_runner_group.foreach_env_runner(call, local_env_runner=True) if r is not None]


def set_regularisation_scale(algo, scale: float, held: tuple[str, ...] = ()) -> None:
    """``set_regularisation_scale`` on every environment of every env runner."""
    call_envs(algo, "set_regularisation_scale", scale, held)


def env_curriculum_state(algo, names: tuple[str, ...]) -> dict[str, list]:
    """The env-side curriculum (:attr:`TaskSpec.curriculum_state`, e.g. Traverse's ``terrain_level``)
    of every environment, runner by runner: ``{name: [value, ...]}``, as the SB3 trainer saves it."""
    def plain(v):
        return v.item() if hasattr(v, "item") else v

    return {name: [plain(v) for values in call_envs(algo, name) for v in values] for name in names}


def restore_env_curriculum(algo, saved: dict[str, list] | None) -> None:
    """Set each environment's curriculum attributes back (``set_<name>``): environment k, counted
    runner by runner, takes entry k of the saved list, modulo its length when the resumed run has
    more environments."""
    for name, values in (saved or {}).items():
        values = list(values or [])
        if not values:
            continue

        def set_(runner, name=name, values=values):
            if getattr(runner, "env", None) is None:
                return
            envs = runner.env.unwrapped.envs
            first = max(runner.worker_index - 1, 0) * len(envs)
            for j, env in enumerate(envs):
                value = saved_value(values, first + j)
                if value is not None:
                    getattr(env.unwrapped, f"set_{name}")(value)

        algo.env_runner_group.foreach_env_runner(set_, local_env_runner=True)
        print(f"curriculum: {name} restored to {values}", flush=True)


# ------------------------------------------------------------------------------ policy folders
def sb3_state_dict(state: dict[str, Any]) -> dict[str, Any]:
    """The ``state_dict`` of SB3's ``ActorCriticPolicy`` holding the weights of RLlib's default PPO
    module (``vf_share_layers=False``, ``free_log_std``): the same layers under other names, the
    linear layers of each part in their order (both Sequentials are Linear, Tanh, Linear, Tanh...)."""
    def linears(prefix: str) -> list[tuple[Any, Any]]:
        index = sorted(int(k[len(prefix):].split(".")[0]) for k in state
                       if k.startswith(prefix) and k.endswith(".weight"))
        return [(state[f"{prefix}{i}.weight"], state[f"{prefix}{i}.bias"]) for i in index]

    out = {"log_std": state["pi.log_std"]}
    for sb3, rl in (("mlp_extractor.policy_net", "encoder.actor_encoder.net.mlp."),
                    ("mlp_extractor.value_net", "encoder.critic_encoder.net.mlp.")):
        for j, (weight, bias) in enumerate(linears(rl)):
            out[f"{sb3}.{2 * j}.weight"], out[f"{sb3}.{2 * j}.bias"] = weight, bias
    for sb3, rl in (("action_net", "pi.net.mlp."), ("value_net", "vf.net.mlp.")):
        (weight, bias), = linears(rl)  # the heads are linear (head_fcnet_hiddens=[])
        out[f"{sb3}.weight"], out[f"{sb3}.bias"] = weight, bias
    return out


def sb3_policy(algo, config: dict[str, Any], observation_space, action_space, samples: int = 64):
    """The trained RLlib policy as the SB3 ``ActorCriticPolicy`` of the project's policy folders
    (what ``evaluate``, ``export``, ``bars`` and ``capability`` read), checked on ``samples``
    standardised observations against RLlib's own forward pass (mean and log std of every action)."""
    import numpy as np
    import torch
    from ray.rllib.core import DEFAULT_MODULE_ID

    from wheelleg.training.policy_io import FORMAT, build_policy

    model, log_std_init = model_config(config)
    arch = {"format": FORMAT, "policy_class": "ActorCriticPolicy",
            "net_arch": {"pi": model["fcnet_hiddens"], "vf": model["fcnet_hiddens"]}, "activation_fn": "Tanh",
            "log_std_init": log_std_init, "share_features_extractor": True,
            "observation_shape": list(observation_space.shape), "action_shape": list(action_space.shape),
            "normalize": bool(config.get("normalize", True))}
    obs = np.random.default_rng(0).normal(size=(samples, *observation_space.shape)).astype(np.float32)

    def read(learner):
        module = learner.module[DEFAULT_MODULE_ID]
        with torch.no_grad():
            out = module.forward_inference({"obs": torch.as_tensor(obs)})["action_dist_inputs"]
        return {k: v.detach().cpu().clone() for k, v in module.state_dict().items()}, out.cpu().numpy()

    state, rllib_out = on_learner(algo, read)
    policy = build_policy(arch, observation_space, action_space)
    policy.load_state_dict(sb3_state_dict(state))  # strict: every SB3 tensor, each of its shape
    with torch.no_grad():
        dist = policy.get_distribution(torch.as_tensor(obs)).distribution
    n = action_space.shape[0]
    errors = (np.abs(dist.mean.numpy() - rllib_out[:, :n]).max(),
              np.abs(np.log(dist.stddev.numpy()) - rllib_out[:, n:]).max())
    # float32 through two implementations of the same layers: 1e-4 is far above their rounding and
    # far below a wrong mapping (a swapped or transposed layer moves the mean by O(0.1))
    if not max(errors) <= 1e-4:
        raise PolicyFormatError(f"the SB3 policy converted from RLlib's module does not reproduce its actions "
                                f"(largest difference of the mean {errors[0]:.3g}, of the log std {errors[1]:.3g})")
    return policy


def observation_stats(algo, gamma: float) -> dict[str, Any] | None:
    """The ``MeanStdFilter`` statistics as the ``normalization.npz`` arrays of a policy folder, or
    None for a run without normalisation. The filter divides by ``std + 1e-6`` (float32); stored as
    ``obs_var`` = that squared with ``epsilon`` 0, VecNormalize's ``sqrt(var + epsilon)`` is the
    same divisor. Reward statistics stay in the envs (``norm_reward`` false: evaluation needs none)."""
    import numpy as np
    from ray.rllib.utils.filter import RunningStat
    from ray.rllib.utils.numpy import SMALL_NUMBER

    connectors = algo.get_state(components=["env_runner"])["env_runner"].get("env_to_module_connector") or {}
    if "MeanStdFilter" not in connectors:
        return None
    agent = connectors["MeanStdFilter"][None]
    (stat,) = [RunningStat.from_state(s) for s in agent["running_stats"]]
    scale = (stat.std + SMALL_NUMBER).astype(np.float64)
    return {"obs_mean": np.asarray(stat.mean, np.float64), "obs_var": scale ** 2,
            "obs_count": np.float64(stat.n), "ret_mean": np.float64(0.0), "ret_var": np.float64(1.0),
            "ret_count": np.float64(0.0), "clip_obs": np.float64(agent["clip_by_value"]),
            "clip_reward": np.float64(OBS_CLIP), "epsilon": np.float64(0.0), "gamma": np.float64(gamma),
            "norm_obs": np.bool_(True), "norm_reward": np.bool_(False)}


class PolicyWriter:
    """Writes the policy folder files (:func:`sb3_policy`, :func:`observation_stats`) of a run."""

    def __init__(self, config: dict[str, Any]):
        import gymnasium as gym

        env = gym.make(f"wheelleg:{config['env_id']}", **dict(config.get("env_kwargs") or {}))
        self.spaces = (env.observation_space, env.action_space)
        env.close()
        self.config = config

    def policy(self, algo):
        """(SB3 policy, normalisation statistics or None) of ``algo`` now."""
        stats = observation_stats(algo, self.config["gamma"]) if self.config.get("normalize", True) else None
        return sb3_policy(algo, self.config, *self.spaces), stats

    def architecture(self, algo) -> dict[str, Any]:
        from wheelleg.training.policy_io import architecture

        policy, stats = self.policy(algo)
        return architecture(policy, stats is not None)

    def write(self, algo, folder: Path, warn_only: bool = False) -> dict[str, str]:
        """``policy.pt`` (and ``normalization.npz``) in ``folder``; their sha256 by name. With
        ``warn_only`` a policy that fails its check is left out with a warning instead of stopping
        the run (a checkpoint: RLlib's own files still resume it)."""
        from wheelleg.training.policy_io import write_policy

        try:
            return write_policy(folder, *self.policy(algo))
        except PolicyFormatError as exc:
            if not warn_only:
                raise
            print(f"warning: {folder} without {WEIGHTS}: {exc}", file=sys.stderr, flush=True)
            return {}


# ------------------------------------------------------------------------------ checkpoints
def checkpoints_newest_first(checkpoints: Path) -> list[Path]:
    """RLlib checkpoint folders under ``checkpoints``, most steps first."""
    return run_folder.checkpoints_newest_first(checkpoints, CHECKPOINT_PREFIX)


def _files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file() and p.name != COMPLETE)


def write_checkpoint(algo, run_dir: Path, identity: dict[str, Any], iteration: int,
                     writer: PolicyWriter, curricula: dict[str, Any] | None = None) -> Path:
    """``checkpoints/rllib_<steps>_steps/``: RLlib's files, the policy in the policy-folder format
    (``policy.pt``, ``normalization.npz``: what ``evaluate`` reads), then ``complete.json`` last. A
    stop signal that arrives meanwhile waits for the write to end (:func:`run_folder.deferred_stop`)."""
    with run_folder.deferred_stop():
        steps = env_steps(algo)
        folder = run_dir / "checkpoints" / f"{CHECKPOINT_PREFIX}_{steps}_steps"
        folder.mkdir(parents=True, exist_ok=True)
        for stale in (COMPLETE, WEIGHTS):  # rewriting the same steps: incomplete until the marker is back
            (folder / stale).unlink(missing_ok=True)
        algo.save_to_path(str(folder.resolve()))  # RLlib takes a URI: a relative path has no scheme
        writer.write(algo, folder, warn_only=True)
        # the curricula under the SB3 trainer's keys ("curriculum", "curriculum_state")
        atomic_write(folder / STATE, json.dumps({"num_timesteps": steps, "iteration": iteration,
                                                 **(curricula or {})}).encode())
        hashes = {}
        for path in _files(folder):  # RLlib writes in place: make its files durable before the marker
            with open(path, "rb") as fh:
                os.fsync(fh.fileno())
            hashes[str(path.relative_to(folder))] = sha256(path)
        atomic_write(folder / COMPLETE, json.dumps({**identity, "num_timesteps": steps, "files": hashes},
                                                   indent=1).encode())
        fsync_dir(folder.parent)
        return folder


def incomplete_reason(folder: Path) -> str | None:
    """Why the RLlib checkpoint ``folder`` is not whole, or None if it is (its marker must list the state)."""
    return run_folder.incomplete_reason(folder, STATE)


def newest_complete(run_dir: Path) -> tuple[Path, dict[str, Any]]:
    """(folder, ``complete.json``) of the newest whole checkpoint; the ones skipped are named."""
    return run_folder.newest_complete(run_dir / "checkpoints", prefix=CHECKPOINT_PREFIX, required=STATE, what="RLlib")


# ------------------------------------------------------------------------------ logs
def _mean(result: dict, key: str):
    value = result.get("env_runners", {}).get(key)
    return None if value is None or not math.isfinite(float(value)) else float(value)


class EpisodeWindow:
    """The mean of a per-episode value over the last ``size`` episodes, from each iteration's mean
    and episode count: RLlib's windowed metrics are reduced, and emptied, once per iteration, so an
    iteration in which no episode ended has none (SB3's ``ep_info_buffer`` spans iterations)."""

    def __init__(self, size: int = SUCCESS_WINDOW):
        self.size, self.parts = size, deque()

    def add(self, mean: float | None, count: int) -> float | None:
        """Take one iteration's (mean, episodes); the mean over the last ``size`` episodes, or None."""
        if mean is not None and count > 0:
            self.parts.append((mean, count))
        while self.parts and sum(n for _, n in self.parts) - self.parts[0][1] >= self.size:
            self.parts.popleft()  # the newer iterations alone hold the window
        return self.mean

    @property
    def count(self) -> int:
        """Episodes in the window (at most ``size``)."""
        return int(min(sum(n for _, n in self.parts), self.size))

    @property
    def mean(self) -> float | None:
        """The mean over the last ``size`` episodes, or None before any."""
        total = weight = 0.0
        for part_mean, n in reversed(self.parts):  # newest first; the oldest may count in part
            take = min(n, self.size - weight)
            total, weight = total + part_mean * take, weight + take
        return total / weight if weight else None


def log_iteration(logger, result: dict, steps: int, iteration: int, scale: float | None,
                  windows: dict[str, EpisodeWindow], curriculum: dict[str, float] | None = None,
                  elapsed_s: float | None = None) -> dict[str, Any]:
    """Record one iteration under SB3's key names (progress.csv, TensorBoard), with ``curriculum``'s
    ``curriculum/...`` values and the session's seconds so far (``time/time_elapsed``, as SB3's);
    what was recorded."""
    learner = result.get("learners", {}).get("default_policy", {})
    seconds = float(result.get("time_this_iter_s") or 0.0)
    episodes = int(result.get("env_runners", {}).get("num_episodes", 0) or 0)
    row = {"time/iterations": iteration, "time/total_timesteps": steps, "time/time_elapsed": elapsed_s,
           "time/fps": result.get("env_runners", {}).get("num_env_steps_sampled", 0) / max(seconds, 1e-9),
           **{name: windows.setdefault(name, EpisodeWindow()).add(_mean(result, key), episodes)
              for name, key in (("rollout/ep_rew_mean", RETURN_KEY), ("rollout/success_rate", SUCCESS_KEY),
                                ("rollout/ep_len_mean", "episode_len_mean"))},
           "train/policy_gradient_loss": learner.get("policy_loss"), "train/value_loss": learner.get("vf_loss"),
           "train/entropy_loss": None if learner.get("entropy") is None else -float(learner["entropy"]),
           "train/explained_variance": learner.get("vf_explained_var"),
           "train/learning_rate": learner.get("default_optimizer_learning_rate"),
           "train/regularisation_scale": scale,
           **{f"train/{k}": learner.get(k) for k in ("caps_temporal", "caps_spatial", "caps_bound")},
           **(curriculum or {})}
    row = {k: float(v) for k, v in row.items() if v is not None}
    for key, value in row.items():
        logger.record(key, value)
    logger.dump(step=steps)
    return row


def progress_line(row: dict[str, Any], minutes: float) -> str:
    ret, success = row.get("rollout/ep_rew_mean"), row.get("rollout/success_rate")
    levels = "".join(f"  {key.removeprefix('curriculum/')} {value:.3g}"
                     for key, value in row.items() if key.startswith("curriculum/"))
    return (f"iteration {int(row['time/iterations']):5d}  env steps {int(row['time/total_timesteps']):>11,d}  "
            f"{row['time/fps']:7.0f} steps/s  mean return {'n/a' if ret is None else f'{ret:9.2f}'}  "
            f"success {'n/a' if success is None else f'{100 * success:5.1f} %'}{levels}  ({minutes:.1f} min)")


# ------------------------------------------------------------------------------ main
def train(config: dict[str, Any], run_dir: str | os.PathLike, seed: int, *, address: str = "local",
          env_runners: int | None = None, envs_per_runner: int | None = None, checkpoint_every: int | None = None,
          resume: bool = False, overwrite: bool = False) -> dict[str, Any]:
    """Train (or with ``resume`` continue) the RLlib run in ``run_dir``; see the module docstring.

    Returns ``{"run_dir", "env_steps", "iterations", "checkpoint", "env_runner_nodes"}``.
    ``ValueError`` (ConfigError, AddressError, the run-folder errors) for what the user can fix,
    :class:`RayMissing` without Ray, ``SystemExit(130)`` after saving a checkpoint on Ctrl-C."""
    ray = require_ray()
    seed = check_int("seed", seed, 0, sb3_train.SEED_MAX)
    if envs_per_runner is not None:
        envs_per_runner = check_int("--envs-per-runner", envs_per_runner, 1, 1024)
    config = validate_config({k: v for k, v in config.items() if k != SECTION})
    if config.get("seed", seed) != seed:
        raise ConfigError(f"config seed = {config['seed']} differs from the seed argument {seed}; use --seed")
    model_config(config)  # a net_arch RLlib cannot build is refused before anything starts
    run_dir = Path(run_dir)
    env_id, env_kwargs = config["env_id"], dict(config.get("env_kwargs") or {})
    config = {**config, "seed": seed, **sb3_train.env_signature(env_id, env_kwargs)}
    # what can be refused without Ray is refused before it starts (these calls change nothing)
    if address == "local" and env_runners is not None:
        check_env_runners(env_runners, os.cpu_count() or 1, address)
    if resume or (run_dir.is_dir() and any(run_dir.iterdir()) and not overwrite):
        run_folder.prepare(run_dir, resume, overwrite)
    start = None
    if resume:
        start, marker = newest_complete(run_dir)
        run_folder.check_identity(start, marker, config)
    cpus = connect(address)
    try:
        env_runners = min(config["n_envs"], cpus) if env_runners is None else env_runners
        check_env_runners(env_runners, cpus, address)
        if envs_per_runner is None:  # the config's n_envs environments in all, as the SB3 trainer steps
            envs_per_runner = max(1, math.ceil(config["n_envs"] / max(env_runners, 1)))
        # everything is checked before prepare(): --overwrite empties the folder
        run_folder.prepare(run_dir, resume, overwrite)
        for note in ignored_sections(config):
            print(f"note: not supported by the RLlib trainer yet, ignored: {note}", file=sys.stderr, flush=True)
        register_envs()
        algo = algorithm_config(config, seed, env_runners, envs_per_runner).build_algo()
        try:
            return _run(config, run_dir, algo, start, address, env_runners, envs_per_runner, checkpoint_every)
        finally:
            algo.stop()
    finally:
        ray.shutdown()


def _run(config, run_dir: Path, algo, start, address, env_runners, envs_per_runner,
         checkpoint_every) -> dict[str, Any]:
    from stable_baselines3.common.logger import configure

    from wheelleg.training.caps import caps_factors

    ray_version = __import__("ray").__version__
    hyper = ppo_hyperparameters(config)
    model, log_std_init = model_config(config)
    rule = StepHeightCurriculum(config.get("curriculum"), (config.get("env_kwargs") or {}).get("step_height_range"))
    names = by_env_id(config["env_id"]).curriculum_state
    if start is None:
        initialise(algo, log_std_init)
    else:
        algo.restore_from_path(str(start.resolve()))
        print(f"resuming from {start} at {env_steps(algo)} steps", flush=True)
        saved = json.loads((start / STATE).read_text())
        rule.restore(saved.get("curriculum"))
        restore_env_curriculum(algo, {k: v for k, v in (saved.get("curriculum_state") or {}).items() if k in names})
    if rule.active:
        call_envs(algo, "set_step_height_range", tuple(rule.range))
    iteration = int(algo.iteration or 0)
    every = checkpoint_every or max(1, config["checkpoint_freq"] // hyper["train_batch_size_per_learner"])
    nodes = env_runner_nodes(algo)
    print(f"Ray {ray_version} at {address}: {env_runners} env runners x {envs_per_runner} envs on "
          f"{len(set(nodes))} node(s); {hyper['train_batch_size_per_learner']} env steps per iteration, "
          f"a checkpoint every {every} iterations", flush=True)
    identity = {k: config[k] for k in (*run_folder.IDENTITY, "wheelleg_version")}
    writer = PolicyWriter(config)
    arch = writer.architecture(algo)
    if config.get("policy_architecture", arch) != arch:
        raise PolicyFormatError(f"--resume {run_dir}: the checkpoint's network {arch} differs from "
                                f"config.yml's {config['policy_architecture']}")
    config["policy_architecture"] = arch
    config[SECTION] = {"ray_version": ray_version, "address": address, "env_runners": env_runners,
                       "envs_per_runner": envs_per_runner, "checkpoint_every": every, "ppo": hyper,
                       "model": {**model, "log_std_init": log_std_init},
                       "ignored": [s.split(" ")[0] for s in ignored_sections(config)]}
    sb3_train._write_config(run_dir, config)

    logger = configure(str(run_dir), ["tensorboard"])
    logger.output_formats.append(run_folder.appending_csv(run_dir / "progress.csv"))
    t0, saved_at = time.time(), (env_steps(algo) if start else None)
    windows: dict[str, EpisodeWindow] = {}  # over the episodes of this session
    judged = EpisodeWindow(rule.window or SUCCESS_WINDOW)  # the outcomes since the last promotion
    checkpoint = start

    def curricula(env_state: dict[str, list] | None = None) -> dict[str, Any]:
        """What a checkpoint saves of the curricula; ``env_state``: the envs' values already read."""
        return {"curriculum": rule.state(),
                "curriculum_state": env_curriculum_state(algo, names) if env_state is None else env_state}

    try:
        with run_folder.stop_signals():
            while env_steps(algo) < config["n_timesteps"]:
                ramp = cost_ramp(config.get("regularisation_ramp"), env_steps(algo))
                scale = None if ramp is None else ramp[0]
                if ramp is not None:
                    set_regularisation_scale(algo, *ramp)
                factors = caps_factors(config.get("caps"), 1.0 if scale is None else scale, env_steps(algo))
                set_caps(algo, config.get("caps"), factors.scale, factors.bound_on)
                result = algo.train()
                iteration += 1
                levels = {}
                if rule.active:
                    judged.add(_mean(result, SUCCESS_KEY), int(result.get("env_runners", {}).get("num_episodes", 0) or 0))
                    if rule.promote(judged.mean, judged.count):
                        call_envs(algo, "set_step_height_range", tuple(rule.range))
                        judged = EpisodeWindow(rule.window)
                    levels["curriculum/step_height_max_m"] = rule.range[1]
                env_state = env_curriculum_state(algo, names)  # one query an iteration, logged and saved
                levels.update(level_means(env_state))
                row = log_iteration(logger, result, env_steps(algo), iteration, scale, windows, levels,
                                    time.time() - t0)
                print(progress_line(row, (time.time() - t0) / 60), flush=True)
                if iteration % every == 0:
                    checkpoint = write_checkpoint(algo, run_dir, identity, iteration, writer, curricula(env_state))
                    saved_at = env_steps(algo)
    except KeyboardInterrupt:
        run_folder.save_interrupted(lambda: write_checkpoint(algo, run_dir, identity, iteration, writer, curricula()),
                                    run_dir)
    finally:
        logger.close()
    if saved_at != env_steps(algo):  # the final state, unless the last iteration saved it already
        checkpoint = write_checkpoint(algo, run_dir, identity, iteration, writer, curricula())
    writer.write(algo, run_dir)  # the final policy: a run folder that evaluate and export read
    config["training"] = {"env_steps": env_steps(algo), "iterations": iteration,
                          "wall_minutes_this_session": round((time.time() - t0) / 60, 2),
                          "env_runner_nodes": sorted(set(nodes)),
                          "final_step_height_range": rule.range,
                          "final_curriculum_state": env_curriculum_state(algo, names)}
    sb3_train._write_config(run_dir, config)
    sb3_train.plot_learning_curve(run_dir)
    return {"run_dir": run_dir, "env_steps": env_steps(algo), "iterations": iteration, "checkpoint": checkpoint,
            "env_runner_nodes": nodes}


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description="Train PPO with RLlib (Ray) on a wheelleg task.")
    sb3_train.add_run_arguments(parser, "runs/<task>_rllib_s<seed>")
    parser.add_argument("--address", help="local (default; --resume: the run's), auto or HOST:PORT of a Ray cluster")
    parser.add_argument("--env-runners", type=int_flag(0, 100_000),
                        help="Ray actors that sample, one CPU each (default: n_envs, at most the cluster's CPUs)")
    parser.add_argument("--envs-per-runner", type=int_flag(1, 1024),
                        help="environments per env runner (default: n_envs / env runners, rounded up)")
    parser.add_argument("--checkpoint-every", type=int_flag(1), metavar="N",
                        help="iterations between checkpoints (default: checkpoint_freq env steps)")
    return parser


def _flags(args, recorded: dict[str, Any]) -> dict[str, Any]:
    """The Ray settings: the flags, else (``--resume``) those the run was started with."""
    def pick(flag, key, default):
        return flag if flag is not None else recorded.get(key, default)

    return {"address": pick(args.address, "address", "local"),
            "env_runners": pick(args.env_runners, "env_runners", None),
            "envs_per_runner": pick(args.envs_per_runner, "envs_per_runner", None),
            "checkpoint_every": args.checkpoint_every}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = make_parser()
    args = parser.parse_args(argv)
    if not args.resume and not args.run_dir:
        args.run_dir = f"runs/{args.task or 'step_climb'}_rllib_s{args.seed or 0}"
    try:
        require_ray()
        config, run_dir, seed = sb3_train._resolve(parser, args)
        recorded = config.pop(SECTION, None)
        if args.resume and recorded is None:
            parser.error(f"--resume {run_dir}: not an RLlib run (config.yml has no {SECTION} section); "
                         f"continue it with python -m wheelleg.training.train --resume {run_dir}")
        out = train(config, run_dir, seed, resume=bool(args.resume), overwrite=args.overwrite,
                    **_flags(args, recorded if args.resume else {}))
    except RayMissing as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    except USER_ERRORS as exc:
        parser.error(str(exc))
    except KeyboardInterrupt:  # outside the training loop: set-up, connecting, building the runners
        print("\ninterrupted (outside training: no checkpoint written)", file=sys.stderr, flush=True)
        raise SystemExit(130) from None
    print(f"run folder: {out['run_dir']}")
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
