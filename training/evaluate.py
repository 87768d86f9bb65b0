"""Evaluate a saved policy (a run folder or a ``policies/`` folder).

    python -m wheelleg.training.evaluate POLICY_DIR --episodes N --seed S \\
        [--env-kwargs JSON] [--json OUT] [--video OUT.mp4] [--stochastic]

e.g. ``python -m wheelleg.training.evaluate policies/step_climb --episodes 100 --seed 1000
--env-kwargs '{"step_height_range": [0.12, 0.12]}' --json eval.json``.

The folder holds ``policy.pt``, ``normalization.npz`` and ``config.yml`` (written by
``wheelleg.training.train``; the format of :mod:`wheelleg.training.policy_io`, read without
pickle); a run folder without a final ``policy.pt`` (an interrupted run) is evaluated at its newest
complete checkpoint, and ``RUN/checkpoints/rl_model_<steps>_steps`` at that one (the same for a run
of :mod:`wheelleg.training.rllib`, whose checkpoints ``rllib_<steps>_steps`` hold the policy in
this format beside RLlib's files). SB3's
``model.zip``/``vecnormalize.pkl`` (and checkpoint ``.zip``) are read only with ``--trust-pickle``:
unpickling runs whatever code the files carry. A folder whose config says it was trained with
normalisation but that lacks the statistics is refused, and so is a policy saved for another
environment id or wheelleg version, or for other observation or action sizes, with a message
saying which. Bad flags (``--episodes 0``, ``--seed -1``, ``--env-kwargs '[1]'``) exit with status 2. Episode i uses
seed ``seed + i``. The summary has ``success_rate``, ``episodes``, ``seed``, ``mean_return``,
``per_episode``, the mean over the episodes of each ``episode_metrics`` entry of the task's
:class:`~wheelleg.envs.tasks.registry.TaskSpec` (StepClimb: ``step_height_m``,
``step_height_wheel_radii``; Turn: ``turn_radius_m``, ``yaw_rate_rad_s``; Traverse:
``terrain_level_mean``, ``speed_tracking_rms``, ``yaw_rate_tracking_rms``), its ``best_success``
key if it has one (StepClimb: ``highest_climbed_m``), its ``success_by`` tables (Traverse:
``success_by_type``, the success rate per terrain type and level), and the motion-quality metrics of
:mod:`wheelleg.training.metrics` (``METRIC_KEYS``: per episode, and their mean over the episodes
that have a value; ``None`` where no episode has one).

A scripted baseline of :mod:`wheelleg.policies.scripted` runs through the same loop, without
normalisation: ``POLICY_DIR`` = ``scripted:<name>`` (``scripted:stance_drive``,
``scripted:four_wheel_steer``, ``scripted:command_drive``) with ``--task``, e.g. ``python -m wheelleg.training.evaluate
scripted:stance_drive --task step_climb --episodes 20 --seed 1000``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from wheelleg.envs.tasks.registry import TASKS, TaskSpec, by_env_id
from wheelleg.training import run_folder
from wheelleg.training.curriculum import final_env_kwargs
from wheelleg.training.policy_io import SB3_MODEL, WEIGHTS, PolicyFiles, PolicyFormatError, normalized, \
    read_policy, safe_files, sb3_files
from wheelleg.training.validation import ConfigError, check_int, int_flag, json_object_flag, output_file, seed_flag, \
    SEED_MAX
from wheelleg.training.metrics import METRIC_KEYS, MotionMetrics, env_constants, mean_ignoring_none, \
    reports_transport

SCRIPTED = "scripted:"
"""Prefix of a scripted baseline's name in place of a policy folder."""

REDUCE = {"last": lambda v: v[-1], "mean": np.mean, "mean_abs": lambda v: np.mean(np.abs(v)),
          "max": np.max, "max_abs": lambda v: np.max(np.abs(v)), "rms": lambda v: np.sqrt(np.mean(np.square(v)))}
"""The reductions of :data:`wheelleg.envs.tasks.registry.REDUCTIONS`: a list of per-step values -> one number."""


MEASURED_KWARGS = {"constraints": None}
"""Env kwargs a policy is measured with whatever its config says: constraints as terminations
(:mod:`wheelleg.envs.tasks.constraints`) are a training signal, and an episode they end at random
would count as a failure that the robot did not make."""
WORST_KEYS = ("peak_wheel_force_weights", "peak_roll_pitch_rate", "max_motor_temperature_c", "effort_at_limit_frac")
"""Motion metrics the summary also gives for the worst episode, as ``<key>_worst`` (the largest value)."""


class PolicyMismatch(SystemExit):
    """A saved policy does not fit the environment it is asked to run in."""


class ConsecutiveSeeds(gym.Wrapper):
    """A reset with a seed starts there; each later reset without one takes the previous seed + 1.

    VecEnvs reset finished episodes themselves, without a seed; this keeps "episode i uses seed +
    i" under SB3's ``evaluate_policy``. Each step's ``info["episode_return"]`` is the return so far
    summed in float64 (the VecEnv hands rewards on as float32, Monitor rounds to 1e-6), and
    ``info["reset_x_position"]`` the trunk x at the episode's reset (m; the cost of transport's start).
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self._next_seed: int | None = None
        self._return = 0.0
        self._x0: float | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        seed = self._next_seed if seed is None else seed
        self._next_seed = None if seed is None else seed + 1
        self._return = 0.0
        obs, info = self.env.reset(seed=seed, options=options)
        self._x0 = info.get("x_position")
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._return += float(reward)
        extra = {"episode_return": self._return}
        if self._x0 is not None:
            extra["reset_x_position"] = self._x0
        return obs, reward, terminated, truncated, {**info, **extra}


def eval_vec_env(env_fn):
    """The 1-env ``DummyVecEnv`` of ``env_fn()`` (a Gymnasium env), with :class:`ConsecutiveSeeds`."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: ConsecutiveSeeds(env_fn())])


def policy_files(path: str | os.PathLike) -> PolicyFiles:
    """The files of a policy: a folder's final ones, else (a run interrupted) its newest complete
    checkpoint's; a checkpoint folder ``RUN/checkpoints/rl_model_<steps>_steps``; or SB3's pickle
    files (``model.zip``, a checkpoint ``.zip``), which :func:`load_policy` reads only when trusted."""
    from wheelleg.training import rllib
    from wheelleg.training.train import newest_sb3_checkpoint, sb3_checkpoint_files

    d = Path(path)
    if d.suffix == ".zip":
        model_zip, norm_pkl, _ = sb3_checkpoint_files(d)
        return PolicyFiles(model_zip, norm_pkl, d.parent.parent / "config.yml", pickle=True)
    if d.is_dir() and run_folder.CHECKPOINT_DIR.fullmatch(d.name):
        reason = run_folder.incomplete_reason(d)
        if reason:
            raise PolicyFormatError(f"checkpoint {d} is incomplete: {reason}")
        return safe_files(d, d.parent.parent / "config.yml")
    if d.is_dir() and rllib.CHECKPOINT_DIR.fullmatch(d.name):  # RLlib's: policy.pt beside RLlib's files
        reason = rllib.incomplete_reason(d)
        if reason:
            raise PolicyFormatError(f"checkpoint {d} is incomplete: {reason}")
        return safe_files(d, d.parent.parent / "config.yml")
    if (d / WEIGHTS).exists():
        return safe_files(d)
    if (d / SB3_MODEL).exists():
        return sb3_files(d)
    checkpoints = d / "checkpoints"
    if run_folder.checkpoints_newest_first(checkpoints):
        return safe_files(run_folder.newest_complete(checkpoints)[0], d / "config.yml")
    if rllib.checkpoints_newest_first(checkpoints):  # an interrupted RLlib run (training/rllib.py)
        return safe_files(rllib.newest_complete(d)[0], d / "config.yml")
    sb3 = newest_sb3_checkpoint(checkpoints)
    if sb3 is not None:
        return PolicyFiles(sb3[0], sb3[1], d / "config.yml", pickle=True)
    raise PolicyFormatError(f"{d} is not a policy folder: {WEIGHTS} is missing (and no checkpoint)")


def load_policy(policy_dir: str | os.PathLike, env_kwargs: dict[str, Any] | None = None, render: bool = False,
                trust_pickle: bool = False):
    """(policy, evaluation VecEnv, config, env_kwargs) of a saved policy (see :func:`policy_files`),
    checked against the environment; the policy is SB3's ``ActorCriticPolicy`` (``predict``).

    The safe format is read without pickle (:func:`wheelleg.training.policy_io.read_policy`); SB3's
    ``.zip``/``.pkl`` only with ``trust_pickle``. The VecEnv (see :func:`eval_vec_env`) is wrapped
    in the saved normalisation statistics, frozen and with raw rewards; a folder whose config says it
    was normalised but lacks the statistics is refused. The version-and-shape check is written here
    because SB3 compares spaces only: a policy saved by other physics (another wheelleg version)
    with the same spaces would load silently.
    """
    from wheelleg.training.train import env_signature

    d = Path(policy_dir)
    files = policy_files(d)
    for path in (files.weights, files.config):
        if not path.exists():
            raise PolicyFormatError(f"{d} is not a policy folder: {path.name} is missing")
    config = yaml.safe_load(files.config.read_text())
    if not isinstance(config, dict) or "env_id" not in config:
        raise PolicyFormatError(f"{files.config} is not a policy config (a mapping with env_id)")
    # the environment the training ended on: env_kwargs with its env_schedule's stages
    kwargs = {**final_env_kwargs(config), **MEASURED_KWARGS, **(env_kwargs or {})}
    now = env_signature(config["env_id"], kwargs)
    for key in ("wheelleg_version", "observation_shape", "action_shape"):
        if key in config and config[key] != now[key]:
            raise PolicyMismatch(f"policy in {d} was saved for {key} = {config[key]}, but the environment "
                                 f"has {now[key]}; retrain it, or evaluate with the matching wheelleg version")
    mode = {"render_mode": "rgb_array"} if render else {}
    venv = eval_vec_env(lambda: gym.make(f"wheelleg:{config['env_id']}", **kwargs, **mode))
    try:
        policy, stats = read_policy(files, config, venv.observation_space, venv.action_space, trust_pickle)
    except BaseException:
        venv.close()
        raise
    return policy, (normalized(venv, stats) if stats is not None else venv), config, kwargs


def scripted_policy(name: str):
    """The baseline that ``scripted:<name>`` names (:data:`wheelleg.policies.scripted.SCRIPTED_POLICIES`),
    built with the keyword arguments of a YAML/JSON mapping written after the name, if any:
    ``scripted:terrain_drive{side_columns: [0.25, 0.5]}`` is ``TerrainDrive(side_columns=[0.25, 0.5])``."""
    from wheelleg.policies.scripted import SCRIPTED_POLICIES

    short = name[len(SCRIPTED):] if name.startswith(SCRIPTED) else name
    short, brace, rest = short.partition("{")
    kwargs = {}
    if brace:
        try:
            kwargs = yaml.safe_load(brace + rest)
        except yaml.YAMLError as e:
            raise SystemExit(f"scripted:{short}: its keyword arguments {brace + rest!r} are not a YAML mapping: {e}")
        if not isinstance(kwargs, dict) or not all(isinstance(k, str) for k in kwargs):
            raise SystemExit(f"scripted:{short}: its keyword arguments must be a mapping of names, got {brace + rest!r}")
    if short not in SCRIPTED_POLICIES:
        raise SystemExit(f"unknown scripted policy {short!r}; known: {sorted(SCRIPTED_POLICIES)}")
    try:
        return SCRIPTED_POLICIES[short](**kwargs)
    except (TypeError, ValueError) as e:
        raise SystemExit(f"scripted:{short} refused its keyword arguments {kwargs!r}: {e}") from e


def load_scripted(name: str, task: str | None, env_kwargs: dict[str, Any] | None = None, render: bool = False):
    """(policy, evaluation VecEnv, config, env_kwargs) of a scripted baseline: ``name`` =
    ``scripted:<name>`` (with keyword arguments, :func:`scripted_policy`), run on ``task`` (a
    :data:`~wheelleg.envs.tasks.registry.TASKS` name) without normalisation."""
    policy = scripted_policy(name)
    if task not in TASKS:
        raise SystemExit(f"a scripted policy needs --task, one of {sorted(TASKS)} (got {task!r})")
    kwargs = dict(env_kwargs or {})
    mode = {"render_mode": "rgb_array"} if render else {}
    venv = eval_vec_env(lambda: gym.make(f"wheelleg:{TASKS[task].env_id}", **kwargs, **mode))
    return policy, venv, {"env_id": TASKS[task].env_id}, kwargs


def load_any(policy_dir, task: str | None, env_kwargs: dict[str, Any] | None = None, render: bool = False,
             trust_pickle: bool = False):
    """(policy, evaluation VecEnv, config, env_kwargs) of a policy folder (:func:`load_policy`) or of
    ``scripted:<name>`` on ``task`` (:func:`load_scripted`); a folder whose env id is not ``task``'s
    (when given) is refused with :class:`PolicyMismatch`."""
    if str(policy_dir).startswith(SCRIPTED):
        return load_scripted(str(policy_dir), task, env_kwargs, render=render)
    model, venv, config, kwargs = load_policy(policy_dir, env_kwargs, render=render, trust_pickle=trust_pickle)
    if task is not None and TASKS[task].env_id != config["env_id"]:
        venv.close()
        raise PolicyMismatch(f"--task {task} is {TASKS[task].env_id}, but {policy_dir} is a policy for "
                             f"{config['env_id']}")
    return model, venv, config, kwargs


class _Episodes:
    """``evaluate_policy``'s callback: the per-step values of the task's metrics and the motion
    metrics (:class:`~wheelleg.training.metrics.MotionMetrics`), grouped by episode."""

    def __init__(self, spec: TaskSpec, video: bool, dt: float, robot_weight_n: float):
        self.spec, self.rows, self._steps = spec, [], []
        self.frames: list[np.ndarray] | None = [] if video else None
        self._new_motion = lambda: MotionMetrics(dt, robot_weight_n, reports_transport(spec))
        self._motion = self._new_motion()

    def __call__(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        info, done = locals_["info"], locals_["done"]
        self._steps.append([info[k] for _, k, _ in self.spec.metric_sources()])
        # the info of an episode's last step is still that episode's (the auto-reset comes after)
        self._motion.add(np.asarray(locals_["actions"])[locals_["i"]], info)
        # on the last step the VecEnv has already reset the env: that frame is the next episode's
        if self.frames is not None and not self.rows and not done:
            self.frames.append(locals_["env"].get_images()[0])
        if not done:
            return
        values = np.array(self._steps, dtype=float).T
        row = {"return": info["episode_return"], "success": bool(info.get("is_success", False)),
               "steps": len(self._steps)}
        for (key, _, how), v in zip(self.spec.metric_sources(), values):
            row[key] = float(REDUCE[how](v))
        for group, index in self.spec.success_by.values():
            row[group], row[index] = info[group], int(info[index])
        row.update(self._motion.result())
        self.rows.append(row)
        self._steps, self._motion = [], self._new_motion()


def run_episodes(model, venv, spec: TaskSpec, episodes: int, seed: int, deterministic: bool = True,
                 video: str | None = None) -> dict[str, Any]:
    """Run ``episodes`` episodes on ``venv`` (from :func:`load_policy`; episode i uses seed + i) and summarise them.

    ``video``: an MP4 path for the first episode (``venv`` made with ``render=True``).
    """
    from stable_baselines3.common.evaluation import evaluate_policy

    episodes_cb = _Episodes(spec, video is not None, *env_constants(venv.unwrapped.envs[0]))
    venv.seed(seed)
    evaluate_policy(model, venv, n_eval_episodes=episodes, deterministic=deterministic, warn=False,
                    callback=episodes_cb)
    rows = episodes_cb.rows
    if video is not None and episodes_cb.frames:
        import imageio

        imageio.mimsave(video, episodes_cb.frames, fps=venv.get_attr("metadata")[0].get("render_fps", 50))
    summary: dict[str, Any] = {"episodes": episodes, "seed": seed,
                               "success_rate": float(np.mean([r["success"] for r in rows])),
                               "mean_return": float(np.mean([r["return"] for r in rows]))}
    for key in spec.episode_metrics:
        summary[key] = float(np.mean([r[key] for r in rows]))
    for key, (group, index) in spec.success_by.items():
        summary[key] = success_table(rows, group, index)
    if spec.best_success:
        metric, name = spec.best_success
        summary[name] = float(max((r[metric] for r in rows if r["success"]), default=0.0))
    for key in METRIC_KEYS:
        summary[key] = mean_ignoring_none(r[key] for r in rows)
    for key in WORST_KEYS:  # a bar on the worst episode, not only the mean
        values = [r[key] for r in rows if r[key] is not None]
        summary[f"{key}_worst"] = float(max(values)) if values else None
    summary["per_episode"] = rows
    return summary


def success_table(rows: list[dict[str, Any]], group: str, index: int | str) -> dict[str, list[float | None]]:
    """``{group value: [success rate at index 0, 1, ..., the largest index seen]}`` over episode
    rows (None where no episode of that group had that index)."""
    top = max((r[index] for r in rows), default=-1)
    table: dict[str, list[float | None]] = {}
    for name in dict.fromkeys(r[group] for r in rows):
        cells = [[r["success"] for r in rows if r[group] == name and r[index] == i] for i in range(top + 1)]
        table[name] = [float(np.mean(c)) if c else None for c in cells]
    return table


def evaluate_dir(policy_dir, episodes: int = 20, seed: int = 0, env_kwargs: dict | None = None,
                 json_out: str | os.PathLike | None = None, video: str | None = None,
                 deterministic: bool = True, task: str | None = None, trust_pickle: bool = False,
                 randomize: bool = False) -> dict[str, Any]:
    """The summary of ``episodes`` (>= 1) episodes of a saved policy, or of a scripted one on ``task``
    (see the module docstring); also written to ``json_out``. ``trust_pickle``: see :func:`load_policy`.
    ``randomize``: on randomised robots; by default the nominal robot, whatever the policy was
    trained on (``env_kwargs={"randomize": ...}`` says the same and wins)."""
    check_int("episodes", episodes, 1)
    check_int("seed", seed, 0, SEED_MAX)
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ConfigError(f"env_kwargs must be a dict, got {env_kwargs!r}")
    env_kwargs = {"randomize": bool(randomize), **(env_kwargs or {})}
    model, venv, config, kwargs = load_any(policy_dir, task, env_kwargs, render=video is not None,
                                           trust_pickle=trust_pickle)
    spec = by_env_id(config["env_id"])
    summary = run_episodes(model, venv, spec, episodes, seed, deterministic, video)
    venv.close()
    summary = {"policy_dir": str(policy_dir), "env_id": config["env_id"], "env_kwargs": kwargs, **summary}
    if json_out:
        Path(json_out).write_text(json.dumps(summary, indent=2))
    return summary


def policy_callable(policy: str, task: str | None = None, env_kwargs: dict[str, Any] | None = None,
                    trust_pickle: bool = False):
    """(``obs -> action`` for one raw observation, env id, env kwargs) of a saved or scripted policy:
    for scripts that step an env themselves (docs/episode_figures.py); normalisation included; the
    nominal robot unless ``env_kwargs`` asks for ``randomize``."""
    env_kwargs = {"randomize": False, **(env_kwargs or {})}
    if str(policy).startswith(SCRIPTED):
        model, venv, config, kwargs = load_scripted(str(policy), task, env_kwargs)
    else:
        model, venv, config, kwargs = load_policy(policy, env_kwargs, trust_pickle=trust_pickle)
    normalize = getattr(venv, "normalize_obs", lambda o: o)
    venv.close()

    def act(obs):
        return model.predict(normalize(np.asarray(obs)[None]), deterministic=True)[0][0]

    return act, config["env_id"], kwargs


def print_table(summary: dict[str, Any]) -> None:
    """The summary's headline numbers, one a line: the common ones, the task's metrics and the
    motion metrics (``n/a`` where none); then the task's :attr:`~TaskSpec.success_by` tables, one
    line per group with its success rate at index 0, 1, ... (``success_by_type[stairs_up]  1.00
    0.80 n/a``: per terrain level, ``n/a`` where no episode ran)."""
    spec = by_env_id(summary["env_id"])
    keys = ["success_rate", "episodes", "mean_return", *spec.episode_metrics, *(spec.best_success or ())[1:],
            *METRIC_KEYS, *(f"{k}_worst" for k in WORST_KEYS)]
    print(f"{summary['env_id']}  {summary['policy_dir']}  env_kwargs={json.dumps(summary['env_kwargs'])}")
    for k in keys:
        v = summary.get(k)
        print(f"  {k:<32} {v:.4g}" if isinstance(v, float) else f"  {k:<32} {'n/a' if v is None else v}")
    for key in spec.success_by:
        for group, rates in (summary.get(key) or {}).items():
            cells = " ".join("n/a " if r is None else f"{r:.2f}" for r in rates)
            print(f"  {f'{key}[{group}]':<32} {cells}".rstrip())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Evaluate a saved wheelleg policy.")
    parser.add_argument("policy_dir", help="a policy folder, a checkpoint, or scripted:<name> (with --task)")
    parser.add_argument("--task", choices=sorted(TASKS), help="the task of a scripted:<name> policy")
    parser.add_argument("--episodes", type=int_flag(1), default=20, help="episodes, >= 1")
    parser.add_argument("--seed", type=seed_flag, default=1000, help=f"seed of episode 0, 0..{SEED_MAX}")
    parser.add_argument("--env-kwargs", type=json_object_flag, default={}, help="JSON object of environment kwargs")
    parser.add_argument("--json", type=output_file, help="write the summary here")
    parser.add_argument("--video", type=output_file, help="write an MP4 of the first episode here")
    parser.add_argument("--stochastic", action="store_true", help="sample actions instead of the mean")
    parser.add_argument("--trust-pickle", action="store_true",
                        help="allow SB3 model.zip/vecnormalize.pkl (unpickling runs code they carry)")
    parser.add_argument("--randomize", action="store_true",
                        help="evaluate on randomised robots (the env's randomize=True; draws from each episode's "
                             "seed); without it, the nominal robot, whatever the policy was trained on")
    args = parser.parse_args(argv)
    if args.video:
        os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        summary = evaluate_dir(args.policy_dir, args.episodes, args.seed, args.env_kwargs, args.json, args.video,
                               deterministic=not args.stochastic, task=args.task, trust_pickle=args.trust_pickle,
                               randomize=args.randomize)
    except run_folder.USER_ERRORS as exc:
        parser.error(str(exc))
    print_table(summary)


if __name__ == "__main__":
    main(sys.argv[1:])
