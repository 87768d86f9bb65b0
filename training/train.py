"""Train PPO (Stable-Baselines3) on a wheelleg task, on CPU.

    python -m wheelleg.training.train --task step_climb                      # training/configs/step_climb.yml
    python -m wheelleg.training.train --task turn --set n_timesteps=500000 --seed 3
    python -m wheelleg.training.train --resume runs/step_climb_s0           # continue after Ctrl-C or a kill

A run writes one folder (default ``runs/<task>_s<seed>``) holding everything a later evaluation
needs, none of it read with pickle: ``policy.pt`` and ``normalization.npz`` (the policy folder
format of :mod:`wheelleg.training.policy_io`), ``config.yml`` (the exact resolved config, with the
environment's id, version and spaces and the ``policy_architecture``), ``progress.csv`` and
``learning_curve.png`` (appended across resumes: the curve covers the whole run), TensorBoard
event files, ``checkpoints/rl_model_<steps>_steps/`` (see :mod:`wheelleg.training.run_folder`:
written atomically, ``complete.json`` last), and ``eval.json`` (the evaluation summary of the final
policy).

A folder that already holds a run is refused unless ``--resume`` (continue it from its newest
complete checkpoint; one written by another env id or seed is refused) or ``--overwrite`` (empty it
first). A task's env-side curriculum (:attr:`~wheelleg.envs.tasks.registry.TaskSpec.curriculum_state`:
Traverse's per-env ``terrain_level``) is logged at each rollout's end as ``curriculum/<name>_mean``,
saved per env in each checkpoint's ``state.json`` (``curriculum_state``) and set back on
``--resume``. Ctrl-C saves a checkpoint and exits with status 130. A run folder written by SB3's own
checkpoints (``rl_model_<steps>_steps.zip``) resumes only with ``--trust-pickle``. Every config key
and flag is checked first (:mod:`wheelleg.training.validation`). The tasks and their config files
come from :data:`wheelleg.envs.tasks.registry.TASKS`. A config's ``warm_start`` section clones a
scripted baseline into the fresh policy before PPO (:mod:`wheelleg.training.warm_start`).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
from collections import deque
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from wheelleg.envs.tasks.registry import TASKS, by_env_id
from wheelleg.training import run_folder
from wheelleg.training.curriculum import StepHeightCurriculum, cost_ramp, level_means, saved_value, schedule_due
from wheelleg.training.policy_io import (PolicyFormatError, architecture, atomic_write,
                                         load_stats, normalization_stats, normalized, pickle_refused, write_policy)
from wheelleg.training.validation import SEED_MAX, ConfigError, check_int, policy_kwargs, seed_flag, \
    validate_config
from wheelleg.training.warm_start import hold_actor, warm_start

PPO_KEYS = ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "learning_rate", "clip_range",
            "ent_coef", "vf_coef", "max_grad_norm", "target_kl", "policy_kwargs")
FROZEN_ON_RESUME = ("env_id", "policy", "policy_kwargs", "normalize")
"""Config keys a resumed run must keep: the checkpoint's network and statistics depend on them."""
USER_ERRORS = run_folder.USER_ERRORS
_policy_kwargs = policy_kwargs


# ------------------------------------------------------------------------------ config
def _read_yaml(path: Path, what: str):
    try:
        return yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f"{what} {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{what} {path} is not valid YAML: {exc}") from None


def load_config(task: str | None = None, path: str | os.PathLike | None = None) -> dict[str, Any]:
    """The YAML hyperparameters of a task (shipped under training/configs) or of a file."""
    if path is None:
        if task not in TASKS:
            raise ConfigError(f"unknown task {task!r}; choose one of {sorted(TASKS)}")
        return yaml.safe_load(resources.files("wheelleg.training").joinpath("configs", TASKS[task].config_file)
                              .read_text())
    config = _read_yaml(Path(path), "--config")
    if not isinstance(config, dict):
        raise ConfigError(f"--config {path} must hold a mapping of keys to values, got {type(config).__name__}")
    return config


def apply_overrides(config: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """``key=value`` (dotted keys reach into dicts, values parsed as YAML) applied in order."""
    config = json.loads(json.dumps(config))  # deep copy of plain data
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or not key or "" in key.split("."):
            raise ConfigError(f"--set expects key=value, got {item!r}")
        node = config
        *parents, leaf = key.split(".")
        for k in parents:
            node = node.setdefault(k, {}) if isinstance(node, dict) else None
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item!r}: {k!r} is not a mapping")
        try:
            node[leaf] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise ConfigError(f"--set {item!r}: the value is not YAML: {exc}") from None
    return config


# ------------------------------------------------------------------------------ environments
def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)


def make_env_fn(env_id: str, env_kwargs: dict[str, Any], rank: int, seed: int):
    def _init():
        import gymnasium as gym
        from stable_baselines3.common.monitor import Monitor

        _worker_init()
        env = gym.make(f"wheelleg:{env_id}", **env_kwargs)
        env = Monitor(env, info_keywords=("is_success",))
        env.reset(seed=seed + rank)
        env.action_space.seed(seed + rank)
        return env

    return _init


def make_vec_env(env_id: str, env_kwargs: dict[str, Any], n_envs: int, seed: int, subproc: bool = True):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [make_env_fn(env_id, env_kwargs, i, seed) for i in range(n_envs)]
    if subproc and n_envs > 1:
        return SubprocVecEnv([run_folder.ignoring_sigint(fn) for fn in fns], start_method="forkserver")
    return DummyVecEnv(fns)


# ------------------------------------------------------------------------------ callbacks
CHECKPOINT_PREFIX = run_folder.CHECKPOINT_PREFIX
_SB3_CHECKPOINT = re.compile(rf"{CHECKPOINT_PREFIX}_(\d+)_steps\.zip")
EVAL_SEED = 10_000
"""Episode i of every periodic evaluation uses seed EVAL_SEED + i, so that evaluations compare."""


def sb3_checkpoint_files(model_zip: Path) -> tuple[Path, Path, Path]:
    """(model .zip, VecNormalize .pkl, curriculum state .json) of a checkpoint written by SB3's
    ``CheckpointCallback`` (wheelleg before the safe format; read only with trust_pickle)."""
    steps = _SB3_CHECKPOINT.fullmatch(model_zip.name)
    if steps is None:
        raise PolicyFormatError(f"{model_zip} is not an SB3 checkpoint ({CHECKPOINT_PREFIX}_<steps>_steps.zip)")
    return tuple(model_zip.with_name(f"{CHECKPOINT_PREFIX}_{kind}{steps.group(1)}_steps.{ext}")
                 for kind, ext in (("", "zip"), ("vecnormalize_", "pkl"), ("state_", "json")))


def newest_sb3_checkpoint(folder: Path) -> tuple[Path, Path, Path] | None:
    found = {int(m.group(1)): p for p in folder.glob(f"{CHECKPOINT_PREFIX}_*_steps.zip")
             if (m := _SB3_CHECKPOINT.fullmatch(p.name))}
    return sb3_checkpoint_files(found[max(found)]) if found else None


def newest_checkpoint(folder: Path) -> Path:
    """The newest complete checkpoint folder under ``folder`` (``RUN/checkpoints``)."""
    return run_folder.newest_complete(folder)[0]


def _callbacks(config, run_dir: Path, model, eval_env_fn):
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    from wheelleg.training.caps import caps_factors
    from wheelleg.training.evaluate import MEASURED_KWARGS

    class Checkpoint(BaseCallback):
        """A checkpoint (:func:`wheelleg.training.run_folder.write_checkpoint`) whenever the
        environment steps pass a multiple of ``freq``; :meth:`save` also saves on demand (Ctrl-C)."""

        def __init__(self, freq: int):
            super().__init__()
            self.freq, self._saved_at = freq, model.num_timesteps

        def _on_step(self) -> bool:
            if model.num_timesteps // self.freq > self._saved_at // self.freq:
                self.save()
            return True

        def save(self, interrupted: bool = False) -> Path:
            norm = model.get_vec_normalize_env()
            self._saved_at = model.num_timesteps
            state = {"num_timesteps": model.num_timesteps, "n_updates": model._n_updates,
                     "curriculum": curriculum.rule.state(), "curriculum_state": env_state.state(query=not interrupted)}
            return run_folder.write_checkpoint(
                run_dir / "checkpoints", model.num_timesteps, model.policy,
                normalization_stats(norm) if norm is not None else None, state,
                {k: config[k] for k in (*run_folder.IDENTITY, "wheelleg_version")})

    class Curriculum(BaseCallback):
        """StepClimb's step-height curriculum (:class:`~wheelleg.training.curriculum.StepHeightCurriculum`)
        judged on SB3's ``ep_success_buffer`` (sized by ``stats_window_size``), at every step."""

        # kept: SB3 records the outcomes (ep_success_buffer), but nothing in SB3 changes the env from them

        def __init__(self, rule: StepHeightCurriculum):
            super().__init__()
            self.rule = rule

        def _on_training_start(self) -> None:
            if self.rule.active:
                self.training_env.env_method("set_step_height_range", tuple(self.rule.range))

        def _on_step(self) -> bool:
            if not self.rule.active:
                return True
            outcomes = self.model.ep_success_buffer
            if outcomes and self.rule.promote(float(np.mean(outcomes)), len(outcomes)):
                self.training_env.env_method("set_step_height_range", tuple(self.rule.range))
                outcomes.clear()
            self.logger.record("curriculum/step_height_max_m", self.rule.range[1])
            return True

    class CurriculumState(BaseCallback):
        """The env-side curriculum of the task (:attr:`TaskSpec.curriculum_state`, e.g. Traverse's
        ``terrain_level``): at each rollout's end, the mean over the training envs of each attribute
        as ``curriculum/<name>_mean`` (envs whose value is still None left out); :meth:`state` gives
        the per-env values for the checkpoints, :meth:`restore` sets them back (``set_<name>``)."""

        def __init__(self, names: tuple[str, ...]):
            super().__init__()
            self.names = tuple(names)
            self._last: dict[str, list] = {}

        def _read(self) -> dict[str, list]:
            venv = model.get_env()
            return {name: [v.item() if hasattr(v, "item") else v for v in venv.get_attr(name)]
                    for name in self.names}

        def state(self, query: bool = True) -> dict[str, list]:
            """``{name: [value of env 0, 1, ...]}`` now, or the last values read (``query=False``, or
            if the envs cannot answer). After a Ctrl-C the workers' pipes may still hold the reply
            to the interrupted step, which a query would read as the attribute (an array): the
            interrupt's checkpoint takes the values read at the last rollout's end."""
            if not self.names:
                return {}
            if query:
                try:
                    read = self._read()
                    if all(v is None or isinstance(v, (int, float)) for vs in read.values() for v in vs):
                        self._last = read
                except (EOFError, BrokenPipeError, ConnectionError):  # workers gone (a kill)
                    pass
            return dict(self._last)

        def restore(self, saved: dict[str, list] | None) -> None:
            """Set each env's attributes to ``saved`` (from :meth:`state`; env i takes entry i, modulo
            its length when the resumed run has more envs); names this task does not have are ignored."""
            venv = model.get_env()
            for name in self.names:
                values = list((saved or {}).get(name) or [])
                if not values:
                    continue
                for i in range(venv.num_envs):
                    value = saved_value(values, i)
                    if value is not None:
                        venv.env_method(f"set_{name}", value, indices=[i])
                print(f"curriculum: {name} restored to {values}", flush=True)

        def _on_rollout_end(self) -> None:
            for key, mean in level_means(self.state()).items():
                self.logger.record(key, mean)

        def _on_step(self) -> bool:
            return True

    class RegularisationRamp(BaseCallback):
        """The cost curriculum (:func:`~wheelleg.training.curriculum.cost_ramp`): at each rollout's
        start, the regularisation terms of the training envs (``set_regularisation_scale``, the
        ``after`` terms held at 0 until their step) and the CAPS losses get the ramp's factor (the
        CAPS losses only from ``caps.after`` steps on, its bound loss from ``caps.bound_after``, its
        symmetry loss from ``caps.symmetry_after``; :func:`~wheelleg.training.caps.caps_factors`)."""

        def __init__(self, spec: dict | None, caps: dict | None):
            super().__init__()
            self.spec, self.caps = spec, caps

        def _on_rollout_start(self) -> None:
            ramp = cost_ramp(self.spec, self.model.num_timesteps)
            scale = 1.0 if ramp is None else ramp[0]
            if ramp is not None:
                self.training_env.env_method("set_regularisation_scale", *ramp)
                self.logger.record("train/regularisation_scale", scale)
                self.logger.record("train/regularisation_held", len(ramp[1]))
            if hasattr(self.model, "caps_scale"):
                f = caps_factors(self.caps, scale, self.model.num_timesteps)
                self.model.caps_scale, self.model.caps_bound_on, self.model.caps_symmetry_on = f

        def _on_step(self) -> bool:
            return True

    class EnvSchedule(BaseCallback):
        """The config's ``env_schedule`` (:func:`~wheelleg.training.curriculum.schedule_due`): at
        each rollout's start, every stage now due is sent to the training envs and the evaluation
        env (``set_<kwarg>(value)``; the evaluation env not the kwargs it is measured without,
        ``MEASURED_KWARGS``), and logged as ``train/env_stage``."""

        def __init__(self, schedule: dict | None, eval_env=None):
            super().__init__()
            self.schedule, self.eval_env, self.applied = schedule, eval_env, set()

        def _on_rollout_start(self) -> None:
            envs = [(venv, venv is self.eval_env) for venv in (self.training_env, self.eval_env) if venv is not None]
            for at, settings in schedule_due(self.schedule, self.model.num_timesteps, self.applied):
                for venv, measured in envs:
                    for key, value in settings.items():
                        if not (measured and key in MEASURED_KWARGS):
                            venv.env_method(f"set_{key}", value)
                self.applied.add(at)
                print(f"env_schedule: from {at:,} steps {settings}", flush=True)
            if self.schedule:
                self.logger.record("train/env_stage", len(self.applied))

        def _on_step(self) -> bool:
            return True

    class ActorHold(BaseCallback):
        """The warm start's critic warm-up (:mod:`wheelleg.training.warm_start`): the actor held at
        its clone until ``steps`` environment steps, checked at each rollout's start (so a resumed
        run holds it exactly as long)."""

        def __init__(self, steps: int):
            super().__init__()
            self.steps = steps

        def _on_rollout_start(self) -> None:
            if self.steps:
                hold_actor(self.model, self.model.num_timesteps < self.steps)

        def _on_step(self) -> bool:
            return True

    class EpisodeEnds(BaseCallback):
        """How the training's episodes end, over the last ``window`` that ended: the share a
        constraint ended (:mod:`wheelleg.envs.tasks.constraints`, ``info["constraint_end"]``) and
        the share that fell, logged at each rollout's end as ``rollout/constraint_end_rate`` and
        ``rollout/fall_rate``."""

        def __init__(self, window: int = 100):
            super().__init__()
            self.ends: deque[tuple[bool, bool]] = deque(maxlen=window)

        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"]):
                if done:
                    self.ends.append((bool(info.get("constraint_end")), bool(info.get("fell"))))
            return True

        def _on_rollout_end(self) -> None:
            if self.ends:
                constraint, fell = np.mean(np.array(self.ends, dtype=float), axis=0)
                self.logger.record("rollout/constraint_end_rate", float(constraint))
                self.logger.record("rollout/fall_rate", float(fell))

    class FixedSeedEval(EvalCallback):
        """SB3's EvalCallback (logs ``eval/mean_reward``, ``eval/success_rate``) on the same episodes each time."""

        def _on_step(self) -> bool:
            self.eval_env.seed(EVAL_SEED)  # used by the next reset only: the one that starts an evaluation
            return super()._on_step()

    curriculum = Curriculum(StepHeightCurriculum(config.get("curriculum"),
                                                 (config.get("env_kwargs") or {}).get("step_height_range")))
    env_state = CurriculumState(by_env_id(config["env_id"]).curriculum_state)
    freq = config["eval_freq"]
    evaluate = FixedSeedEval(eval_env_fn(), n_eval_episodes=config["eval_episodes"],
                             eval_freq=max(freq // config["n_envs"], 1) if freq else 0, verbose=0)
    ramp = RegularisationRamp(config.get("regularisation_ramp"), config.get("caps"))
    hold = ActorHold((config.get("warm_start") or {}).get("critic_steps", 0))
    stages = EnvSchedule(config.get("env_schedule"), evaluate.eval_env)
    return Callbacks(Checkpoint(config["checkpoint_freq"]), curriculum, env_state, stages, ramp, evaluate, hold,
                     EpisodeEnds())


class Callbacks(NamedTuple):
    """The training's callbacks by name (:func:`_callbacks`), in the order ``learn`` runs them."""

    checkpoint: Any
    curriculum: Any
    env_state: Any
    stages: Any
    ramp: Any
    evaluate: Any
    hold: Any
    ends: Any


# ------------------------------------------------------------------------------ outputs
def plot_learning_curve(run_dir: Path) -> Path | None:
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = run_dir / "progress.csv"
    if not path.exists():
        return None
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return None

    def series(key):
        pts = [(float(r["time/total_timesteps"]), float(r[key])) for r in rows if r.get(key) not in (None, "")]
        return np.array(pts).T if pts else None

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, keys, label in ((axes[0], ["rollout/ep_rew_mean", "eval/mean_reward"], "episode return"),
                            (axes[1], ["rollout/success_rate", "eval/success_rate"], "success rate")):
        for key in keys:
            s = series(key)
            if s is not None:
                ax.plot(s[0], s[1], label=key)
        ax.set_xlabel("environment steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    s = series("curriculum/step_height_max_m")
    if s is not None:
        twin = axes[1].twinx()
        twin.plot(s[0], s[1], color="grey", ls="--")
        twin.set_ylabel("curriculum max step height (m)")
    env_curricula = [k for k in rows[0] if k.startswith("curriculum/") and k.endswith("_mean")]
    if env_curricula and s is None:  # the env-side curriculum (e.g. Traverse's terrain level)
        twin = axes[1].twinx()
        for key in env_curricula:
            c = series(key)
            if c is not None:
                twin.plot(c[0], c[1], ls="--", label=key)
        twin.set_ylabel("curriculum (mean over the envs)")
    fig.suptitle(run_dir.name)
    fig.tight_layout()
    out = run_dir / "learning_curve.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def env_signature(env_id: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """What an evaluation must match: id, version, observation and action shapes."""
    import gymnasium as gym

    try:
        env = gym.make(f"wheelleg:{env_id}", **env_kwargs)
    except (TypeError, ValueError) as exc:  # an unknown or out-of-range kwarg of the env
        raise ConfigError(f"env_kwargs {json.dumps(env_kwargs)} do not fit {env_id}: {exc}") from None
    sig = {"env_id": env_id, "wheelleg_version": __import__("wheelleg").__version__,
           "observation_shape": list(env.observation_space.shape), "action_shape": list(env.action_space.shape)}
    env.close()
    return sig


def _write_config(run_dir: Path, config: dict[str, Any]) -> None:
    atomic_write(run_dir / "config.yml", yaml.safe_dump(config, sort_keys=False).encode())


# ------------------------------------------------------------------------------ resume
def _resume_point(run_dir: Path, config: dict[str, Any], trust_pickle: bool):
    """("safe", checkpoint folder) of the newest complete checkpoint of this run, or ("sb3", files)
    of an SB3 checkpoint (pickle: only with ``trust_pickle``)."""
    recorded = _read_yaml(run_dir / "config.yml", "--resume")
    for key in (*FROZEN_ON_RESUME, "seed"):
        if key in recorded and recorded[key] != config.get(key):
            raise ConfigError(f"--resume {run_dir}: {key} = {config.get(key)!r}, but the run was started with "
                              f"{key} = {recorded[key]!r}; a checkpoint continues only its own run")
    checkpoints = run_dir / "checkpoints"
    if run_folder.checkpoints_newest_first(checkpoints):
        folder, marker = run_folder.newest_complete(checkpoints)
        run_folder.check_identity(folder, marker, config)
        return "safe", folder
    sb3 = newest_sb3_checkpoint(checkpoints)
    if sb3 is None:
        raise run_folder.CheckpointError(f"--resume {run_dir}: no checkpoint under {checkpoints}")
    if not trust_pickle:
        raise pickle_refused(sb3[0], "a checkpoint")
    return "sb3", sb3


def algorithm(config: dict[str, Any]):
    """(algorithm class, its extra kwargs): SB3's PPO, or :class:`~wheelleg.training.caps.CapsPPO`
    when the config has a ``caps`` section (``temporal``, ``spatial``, ``sigma``, and ``after``: the
    environment steps before the losses start, plain PPO until then)."""
    caps = config.get("caps")
    if not caps:
        from stable_baselines3 import PPO

        return PPO, {}
    from wheelleg.training.caps import CapsPPO

    return CapsPPO, {f"caps_{k}": v for k, v in caps.items() if k not in ("after", "bound_after", "symmetry_after")}


def _build_model(config, venv, seed: int, start, trust_pickle: bool):
    """(PPO model, its VecEnv, resumed state or None): new, or loaded from ``start`` (:func:`_resume_point`)."""
    from stable_baselines3.common.vec_env import VecNormalize

    algo, caps_kwargs = algorithm(config)
    if start and start[0] == "sb3":
        model_zip, norm_pkl, state_json = start[1]
        if norm_pkl.exists():
            venv = VecNormalize.load(str(norm_pkl), venv)
        model = algo.load(model_zip, env=venv, device="cpu")  # keeps the saved stats_window_size
        print(f"resuming from {model_zip} (SB3 pickle, trusted) at {model.num_timesteps} steps", flush=True)
        return model, venv, json.loads(state_json.read_text()) if state_json.exists() else None
    normalize = config.get("normalize", True)
    if normalize and start:
        venv = normalized(venv, load_stats(start[1] / "normalization.npz"), training=True)
    elif normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=config["gamma"])
    kwargs = {k: config[k] for k in PPO_KEYS if k in config}
    kwargs["policy_kwargs"] = policy_kwargs(kwargs.get("policy_kwargs"))
    # the curriculum judges SB3's ep_success_buffer, whose length is stats_window_size
    window = (config.get("curriculum") or {}).get("window", 100)
    model = algo(config["policy"], venv, seed=seed, device="cpu", verbose=0, stats_window_size=window,
                 **caps_kwargs, **kwargs)
    if not start:
        return model, venv, None
    state = run_folder.read_checkpoint(start[1], model, normalize)
    print(f"resuming from {start[1]} at {model.num_timesteps} steps", flush=True)
    return model, venv, state


# ------------------------------------------------------------------------------ main
def train(config: dict[str, Any], run_dir: str | os.PathLike, seed: int, resume: bool = False,
          progress_bar: bool = True, overwrite: bool = False, trust_pickle: bool = False) -> Path:
    """Train (or with ``resume`` continue) the run in ``run_dir``; see the module docstring.

    ``ValueError`` (:class:`~wheelleg.training.validation.ConfigError` and the run-folder errors)
    for a bad config or seed, a folder that holds another run, or no checkpoint to resume;
    ``SystemExit(130)`` after saving a checkpoint on Ctrl-C.
    """
    import torch

    seed = check_int("seed", seed, 0, SEED_MAX)
    config = validate_config(config)
    if config.get("seed", seed) != seed:  # e.g. --set seed=5: the seed argument would win silently
        raise ConfigError(f"config seed = {config['seed']} differs from the seed argument {seed}; use --seed")
    run_dir = Path(run_dir)
    torch.set_num_threads(1)
    env_id, env_kwargs = config["env_id"], dict(config.get("env_kwargs") or {})
    config = {**config, "seed": seed, **env_signature(env_id, env_kwargs)}
    # everything is checked before prepare(): --overwrite empties the folder
    run_folder.prepare(run_dir, resume, overwrite)
    start = _resume_point(run_dir, config, trust_pickle) if resume else None

    venv = make_vec_env(env_id, env_kwargs, config["n_envs"], seed)
    try:
        model, venv, state = _build_model(config, venv, seed, start, trust_pickle)
        arch = architecture(model.policy, model.get_vec_normalize_env() is not None)
        if resume and config.get("policy_architecture", arch) != arch:
            raise PolicyFormatError(f"--resume {run_dir}: the checkpoint's network {arch} differs from "
                                    f"config.yml's {config['policy_architecture']}")
        config["policy_architecture"] = arch
        _write_config(run_dir, config)
        return _learn(config, run_dir, seed, model, venv, state, resume, progress_bar)
    finally:
        run_folder.close_env(venv)


def _learn(config, run_dir: Path, seed: int, model, venv, state, resume: bool, progress_bar: bool) -> Path:
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    from wheelleg.training.evaluate import MEASURED_KWARGS, eval_vec_env, evaluate_dir

    env_id, env_kwargs = config["env_id"], dict(config.get("env_kwargs") or {})
    logger = configure(str(run_dir), ["stdout", "tensorboard"])
    logger.output_formats.append(run_folder.appending_csv(run_dir / "progress.csv"))
    model.set_logger(logger)

    def eval_env_fn():
        # EvalCallback copies the training statistics into a VecNormalize at the same place
        env = eval_vec_env(make_env_fn(env_id, {**env_kwargs, **MEASURED_KWARGS}, 0, seed + EVAL_SEED))
        return VecNormalize(env, training=False, norm_reward=False) if model.get_vec_normalize_env() else env

    callbacks = _callbacks(config, run_dir, model, eval_env_fn)
    checkpoint, curriculum, env_state = callbacks.checkpoint, callbacks.curriculum, callbacks.env_state
    if state:
        curriculum.rule.restore(state.get("curriculum"))
    if state and state.get("curriculum_state"):
        # before learn(): its first reset of the envs already starts from the restored state
        env_state.restore(state["curriculum_state"])
    t0 = time.time()
    if config.get("warm_start") and not resume:
        try:
            config["training"] = {"warm_start": warm_start(model, config["warm_start"], seed, progress_bar)}
        except KeyboardInterrupt:
            raise SystemExit(f"\ninterrupted in the warm start, before the first checkpoint: nothing to resume; "
                             f"start the run again (--overwrite)") from None
        _write_config(run_dir, config)
    remaining = config["n_timesteps"] - model.num_timesteps
    if remaining <= 0:
        print(f"the checkpoint has {model.num_timesteps} steps, n_timesteps is {config['n_timesteps']}: "
              f"nothing left to train, writing the final policy", flush=True)
    try:
        with run_folder.stop_signals():
            if remaining > 0:
                model.learn(remaining, callback=list(callbacks),
                            progress_bar=progress_bar, reset_num_timesteps=not resume, tb_log_name="tb")
    except KeyboardInterrupt:
        run_folder.save_interrupted(lambda: checkpoint.save(interrupted=True), run_dir)
    minutes = (time.time() - t0) / 60
    norm = model.get_vec_normalize_env()
    write_policy(run_dir, model.policy, normalization_stats(norm) if norm is not None else None)
    warm = (config.get("training") or {}).get("warm_start")
    config["training"] = {**({"warm_start": warm} if warm else {}),
                          "env_steps": int(model.num_timesteps), "wall_minutes_this_session": round(minutes, 2),
                          "final_step_height_range": curriculum.rule.range,
                          "final_curriculum_state": env_state.state(),
                          "success_window_episodes": model.ep_success_buffer.maxlen}
    _write_config(run_dir, config)
    plot_learning_curve(run_dir)
    evaluate_dir(run_dir, episodes=config["eval_episodes"], seed=seed + 20_000, json_out=run_dir / "eval.json")
    return run_dir


def add_run_arguments(parser: argparse.ArgumentParser, run_dir: str) -> None:
    """The flags every trainer takes (this one and :mod:`wheelleg.training.rllib`): the task, its
    config and overrides, the seed and the run folder (``run_dir``: its default, for the help)."""
    parser.add_argument("--task", choices=sorted(TASKS), help="the task (default step_climb)")
    parser.add_argument("--config", help="a YAML file instead of the task's shipped config")
    # "extend": a second --set adds to the first (with nargs alone the last --set replaced the others)
    parser.add_argument("--set", nargs="*", action="extend", default=[], metavar="KEY=VALUE",
                        help="override config entries (dotted keys reach into mappings); repeatable")
    parser.add_argument("--seed", type=seed_flag, help=f"0..{SEED_MAX} (default 0; --resume: the run's)")
    parser.add_argument("--run-dir", help=f"output folder (default {run_dir})")
    parser.add_argument("--resume", metavar="RUN_DIR", help="continue a run from its newest complete checkpoint")
    parser.add_argument("--overwrite", action="store_true", help="empty an existing run folder first")


def make_parser() -> argparse.ArgumentParser:
    """The command line of :func:`main`; ``--task`` offers the tasks of the registry."""
    parser = argparse.ArgumentParser(description="Train PPO on a wheelleg task (CPU).")
    add_run_arguments(parser, "runs/<task>_s<seed>")
    parser.add_argument("--trust-pickle", action="store_true",
                        help="allow --resume from SB3 .zip/.pkl checkpoints (unpickling runs code they carry)")
    parser.add_argument("--no-progress-bar", action="store_true")
    return parser


def _resolve(parser, args) -> tuple[dict[str, Any], Path, int]:
    """(config, run folder, seed) of the command line."""
    if not args.resume:
        task = args.task or "step_climb"
        config = apply_overrides(load_config(task, args.config), args.set)
        if args.task and args.config and config.get("env_id") != TASKS[task].env_id:
            parser.error(f"--task {task} is {TASKS[task].env_id}, but --config {args.config} has env_id "
                         f"{config.get('env_id')!r}")
        seed = 0 if args.seed is None else args.seed
        return config, Path(args.run_dir or f"runs/{task}_s{seed}"), seed
    for flag, value in (("--task", args.task), ("--config", args.config), ("--run-dir", args.run_dir),
                        ("--overwrite", args.overwrite)):
        if value:
            parser.error(f"{flag} does not go with --resume: the run folder's config.yml decides")
    run_dir = Path(args.resume)
    recorded = _read_yaml(run_dir / "config.yml", "--resume")
    if not isinstance(recorded, dict):
        raise ConfigError(f"--resume {run_dir}: config.yml is not a mapping")
    seed = recorded.get("seed", 0)
    if args.seed is not None and args.seed != seed:
        parser.error(f"--seed {args.seed} does not match the run's seed {seed} (config.yml of {run_dir})")
    config = apply_overrides(recorded, args.set)
    for key in FROZEN_ON_RESUME:  # before anything is built from them
        if config.get(key) != recorded.get(key):
            parser.error(f"--resume {run_dir}: --set {key}={config.get(key)!r}, but the run was started with "
                         f"{key} = {recorded.get(key)!r}; a checkpoint continues only its own run")
    return config, run_dir, seed


def main(argv: list[str] | None = None) -> None:
    parser = make_parser()
    args = parser.parse_args(argv)
    try:
        config, run_dir, seed = _resolve(parser, args)
        out = train(config, run_dir, seed, resume=bool(args.resume), progress_bar=not args.no_progress_bar,
                    overwrite=args.overwrite, trust_pickle=args.trust_pickle)
    except USER_ERRORS as exc:
        parser.error(str(exc))
    except KeyboardInterrupt:  # outside learn(): during set-up or the final evaluation
        print("\ninterrupted (outside training: no checkpoint written)", file=sys.stderr, flush=True)
        raise SystemExit(130) from None
    print(f"run folder: {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
