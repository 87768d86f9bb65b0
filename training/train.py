"""Train PPO (Stable-Baselines3) on a wheelleg task, on CPU.

    python -m wheelleg.training.train --task step_climb                      # training/configs/step_climb.yml
    python -m wheelleg.training.train --task turn --set n_timesteps=500000 --seed 3
    python -m wheelleg.training.train --resume runs/step_climb_s0           # continue after Ctrl-C

A run writes one folder (default ``runs/<task>_s<seed>``) holding everything a later evaluation
needs: ``model.zip``, ``vecnormalize.pkl``, ``config.yml`` (the exact resolved config, with the
environment's id, version and spaces), ``progress.csv`` and ``learning_curve.png``, TensorBoard
event files, ``checkpoints/`` (SB3's ``CheckpointCallback``: ``rl_model_<steps>_steps.zip``,
``rl_model_vecnormalize_<steps>_steps.pkl``, and ``rl_model_state_<steps>_steps.json`` with the
curriculum state), and ``eval.json`` (the evaluation summary of the final policy). Ctrl-C saves a
checkpoint; ``--resume`` continues from the newest one. The tasks and their config files come from
:data:`wheelleg.envs.tasks.registry.TASKS`.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import re
import sys
import time
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from wheelleg.envs.tasks.registry import TASKS

PPO_KEYS = ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "learning_rate", "clip_range",
            "ent_coef", "vf_coef", "max_grad_norm", "policy_kwargs")


# ------------------------------------------------------------------------------ config
def load_config(task: str | None = None, path: str | os.PathLike | None = None) -> dict[str, Any]:
    """The YAML hyperparameters of a task (shipped under training/configs) or of a file."""
    if path is None:
        if task not in TASKS:
            raise SystemExit(f"unknown task {task!r}; choose one of {sorted(TASKS)}")
        text = resources.files("wheelleg.training").joinpath("configs", TASKS[task].config_file).read_text()
    else:
        text = Path(path).read_text()
    return yaml.safe_load(text)


def apply_overrides(config: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """``key=value`` (dotted keys reach into dicts, values parsed as YAML) applied in order."""
    config = json.loads(json.dumps(config))  # deep copy of plain data
    for item in overrides:
        if "=" not in item:
            raise SystemExit(f"--set expects key=value, got {item!r}")
        key, value = item.split("=", 1)
        node = config
        *parents, leaf = key.split(".")
        for k in parents:
            node = node.setdefault(k, {})
        node[leaf] = yaml.safe_load(value)
    return config


def _policy_kwargs(value) -> dict:
    if not value:
        return {}
    if isinstance(value, dict):
        return value
    # RL Zoo writes "dict(net_arch=...)"; evaluate it with nothing but dict available
    return eval(compile(ast.parse(value, mode="eval"), "<policy_kwargs>", "eval"), {"__builtins__": {}}, {"dict": dict})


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
        return SubprocVecEnv(fns, start_method="forkserver")
    return DummyVecEnv(fns)


# ------------------------------------------------------------------------------ callbacks
CHECKPOINT_PREFIX = "rl_model"
"""``name_prefix`` of SB3's ``CheckpointCallback``: ``checkpoints/rl_model_<steps>_steps.zip`` etc."""
_CHECKPOINT_ZIP = re.compile(rf"{CHECKPOINT_PREFIX}_(\d+)_steps\.zip")
EVAL_SEED = 10_000
"""Episode i of every periodic evaluation uses seed EVAL_SEED + i, so that evaluations compare."""


def checkpoint_files(model_zip: Path) -> tuple[Path, Path, Path]:
    """(model .zip, VecNormalize .pkl, curriculum state .json) of the checkpoint ``model_zip``."""
    steps = _CHECKPOINT_ZIP.fullmatch(model_zip.name)
    if steps is None:
        raise SystemExit(f"{model_zip} is not a checkpoint ({CHECKPOINT_PREFIX}_<steps>_steps.zip)")
    return tuple(model_zip.with_name(f"{CHECKPOINT_PREFIX}_{kind}{steps.group(1)}_steps.{ext}")
                 for kind, ext in (("", "zip"), ("vecnormalize_", "pkl"), ("state_", "json")))


def newest_checkpoint(folder: Path) -> tuple[Path, Path, Path]:
    """:func:`checkpoint_files` of the checkpoint with the most environment steps in ``folder``."""
    found = {int(m.group(1)): p for p in folder.glob(f"{CHECKPOINT_PREFIX}_*_steps.zip")
             if (m := _CHECKPOINT_ZIP.fullmatch(p.name))}
    if not found:
        raise SystemExit(f"no checkpoint under {folder}")
    return checkpoint_files(found[max(found)])


def _callbacks(config, run_dir: Path, eval_env_fn):
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

    class Checkpoint(CheckpointCallback):
        """SB3's checkpoint (model + VecNormalize) every ``freq`` environment steps, plus the
        curriculum state that ``--resume`` restores; :meth:`save` also saves on demand (Ctrl-C)."""

        def __init__(self, freq: int):
            super().__init__(max(freq // config["n_envs"], 1), str(run_dir / "checkpoints"),
                             name_prefix=CHECKPOINT_PREFIX, save_vecnormalize=True)

        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                super()._on_step()
                Path(self._checkpoint_path("state_", "json")).write_text(json.dumps(
                    {"num_timesteps": self.num_timesteps, "curriculum": curriculum.state()}))
            return True

        def save(self) -> Path:
            calls, self.n_calls = self.n_calls, 0  # 0 is a multiple of save_freq: save now
            self._on_step()
            self.n_calls = calls
            return Path(self._checkpoint_path(extension="zip"))

    class Curriculum(BaseCallback):
        """Raise StepClimb's upper step height while the success rate of the last ``window`` episodes
        (SB3's ``ep_success_buffer``, sized by ``stats_window_size``) is high."""

        # kept: SB3 records the outcomes (ep_success_buffer), but nothing in SB3 changes the env from them

        def __init__(self, spec: dict | None, start_range):
            super().__init__()
            self.spec = spec
            self.range = list(start_range) if start_range else None

        def state(self):
            return {"step_height_range": self.range}

        def _on_training_start(self) -> None:
            if self.spec and self.range:
                self.training_env.env_method("set_step_height_range", tuple(self.range))

        def _on_step(self) -> bool:
            if not (self.spec and self.range):
                return True
            s, outcomes = self.spec, self.model.ep_success_buffer
            if len(outcomes) == outcomes.maxlen and np.mean(outcomes) >= s["success_threshold"] \
                    and self.range[1] < s["max_height"]:
                self.range[1] = round(min(self.range[1] + s["increment"], s["max_height"]), 4)
                self.training_env.env_method("set_step_height_range", tuple(self.range))
                outcomes.clear()  # the next promotion is judged at the new height only
            self.logger.record("curriculum/step_height_max_m", self.range[1])
            return True

    class FixedSeedEval(EvalCallback):
        """SB3's EvalCallback (logs ``eval/mean_reward``, ``eval/success_rate``) on the same episodes each time."""

        def _on_step(self) -> bool:
            self.eval_env.seed(EVAL_SEED)  # used by the next reset only: the one that starts an evaluation
            return super()._on_step()

    start_range = (config.get("env_kwargs") or {}).get("step_height_range")
    curriculum = Curriculum(config.get("curriculum"), start_range)
    freq = config["eval_freq"]
    evaluate = FixedSeedEval(eval_env_fn(), n_eval_episodes=config["eval_episodes"],
                             eval_freq=max(freq // config["n_envs"], 1) if freq else 0, verbose=0)
    return Checkpoint(config["checkpoint_freq"]), curriculum, evaluate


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
    fig.suptitle(run_dir.name)
    fig.tight_layout()
    out = run_dir / "learning_curve.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def env_signature(env_id: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """What an evaluation must match: id, version, observation and action shapes."""
    import gymnasium as gym

    env = gym.make(f"wheelleg:{env_id}", **env_kwargs)
    sig = {"env_id": env_id, "wheelleg_version": __import__("wheelleg").__version__,
           "observation_shape": list(env.observation_space.shape), "action_shape": list(env.action_space.shape)}
    env.close()
    return sig


# ------------------------------------------------------------------------------ main
def train(config: dict[str, Any], run_dir: Path, seed: int, resume: bool = False, progress_bar: bool = True) -> Path:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    run_dir.mkdir(parents=True, exist_ok=True)
    env_id, env_kwargs = config["env_id"], dict(config.get("env_kwargs") or {})
    config = {**config, "seed": seed, **env_signature(env_id, env_kwargs)}
    (run_dir / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))

    venv = make_vec_env(env_id, env_kwargs, config["n_envs"], seed)
    # the curriculum judges SB3's ep_success_buffer, whose length is stats_window_size
    window = (config.get("curriculum") or {}).get("window", 100)
    state = None
    if resume:
        model_zip, norm_pkl, state_json = newest_checkpoint(run_dir / "checkpoints")
        if norm_pkl.exists():
            venv = VecNormalize.load(str(norm_pkl), venv)
        model = PPO.load(model_zip, env=venv, device="cpu")  # keeps the saved stats_window_size
        state = json.loads(state_json.read_text())
        print(f"resuming from {model_zip} at {state['num_timesteps']} steps")
    else:
        if config.get("normalize", True):
            venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=config["gamma"])
        kwargs = {k: config[k] for k in PPO_KEYS if k in config}
        kwargs["policy_kwargs"] = _policy_kwargs(kwargs.get("policy_kwargs"))
        model = PPO(config["policy"], venv, seed=seed, device="cpu", verbose=0, stats_window_size=window, **kwargs)
    model.set_logger(configure(str(run_dir), ["stdout", "csv", "tensorboard"]))
    # SB3 writes progress.csv afresh; keep the earlier part of a resumed run
    if state and (run_dir / "progress.csv").exists():
        (run_dir / "progress.csv").rename(run_dir / f"progress_until_{state['num_timesteps']}.csv")

    from wheelleg.training.evaluate import eval_vec_env

    def eval_env_fn():
        # EvalCallback copies the training statistics into a VecNormalize at the same place
        env = eval_vec_env(make_env_fn(env_id, env_kwargs, 0, seed + EVAL_SEED))
        return VecNormalize(env, training=False, norm_reward=False) if model.get_vec_normalize_env() else env

    checkpoint, curriculum, evaluate = _callbacks(config, run_dir, eval_env_fn)
    if state and state.get("curriculum", {}).get("step_height_range"):
        curriculum.range = state["curriculum"]["step_height_range"]
    t0 = time.time()
    remaining = config["n_timesteps"] - model.num_timesteps
    try:
        if remaining > 0:
            model.learn(remaining, callback=[checkpoint, curriculum, evaluate], progress_bar=progress_bar,
                        reset_num_timesteps=not resume, tb_log_name="tb")
    except KeyboardInterrupt:
        path = checkpoint.save()
        print(f"\ninterrupted: checkpoint saved to {path}; continue with --resume {run_dir}")
        venv.close()
        raise SystemExit(130)
    minutes = (time.time() - t0) / 60
    model.save(run_dir / "model.zip")
    if model.get_vec_normalize_env() is not None:
        model.get_vec_normalize_env().save(str(run_dir / "vecnormalize.pkl"))
    venv.close()
    config["training"] = {"env_steps": int(model.num_timesteps), "wall_minutes_this_session": round(minutes, 2),
                          "final_step_height_range": curriculum.range,
                          "success_window_episodes": model.ep_success_buffer.maxlen}
    (run_dir / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    plot_learning_curve(run_dir)

    from wheelleg.training.evaluate import evaluate_dir

    evaluate_dir(run_dir, episodes=config["eval_episodes"], seed=seed + 20_000, json_out=run_dir / "eval.json")
    return run_dir


def make_parser() -> argparse.ArgumentParser:
    """The command line of :func:`main`; ``--task`` offers the tasks of the registry."""
    parser = argparse.ArgumentParser(description="Train PPO on a wheelleg task (CPU).")
    parser.add_argument("--task", choices=sorted(TASKS), default="step_climb")
    parser.add_argument("--config", help="a YAML file instead of the task's shipped config")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="override config entries")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--run-dir", help="output folder (default runs/<task>_s<seed>)")
    parser.add_argument("--resume", metavar="RUN_DIR", help="continue a run from its newest checkpoint")
    parser.add_argument("--no-progress-bar", action="store_true")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = make_parser().parse_args(argv)
    if args.resume:
        run_dir = Path(args.resume)
        config = yaml.safe_load((run_dir / "config.yml").read_text())
        config = apply_overrides(config, args.set)
        seed = config.get("seed", args.seed)
    else:
        config = apply_overrides(load_config(args.task, args.config), args.set)
        seed = args.seed
        run_dir = Path(args.run_dir or f"runs/{args.task}_s{seed}")
    out = train(config, run_dir, seed, resume=bool(args.resume), progress_bar=not args.no_progress_bar)
    print(f"run folder: {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
