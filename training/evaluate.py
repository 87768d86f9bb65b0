"""Evaluate a saved policy (a run folder or a ``policies/`` folder).

    python -m wheelleg.training.evaluate POLICY_DIR --episodes N --seed S \\
        [--env-kwargs JSON] [--json OUT] [--video OUT.mp4] [--stochastic]

e.g. ``python -m wheelleg.training.evaluate policies/step_climb --episodes 100 --seed 1000
--env-kwargs '{"step_height_range": [0.12, 0.12]}' --json eval.json``.

The folder holds ``model.zip``, ``vecnormalize.pkl`` and ``config.yml`` (written by
``wheelleg.training.train``). A policy saved for another environment id or wheelleg version, or
for other observation or action sizes, is refused with a message saying which. The summary has
``success_rate``, ``episodes``, ``mean_return``, and per task ``step_height_m`` and
``step_height_wheel_radii`` (StepClimb) or ``turn_radius_m`` and ``yaw_rate_rad_s`` (Turn).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml


class PolicyMismatch(SystemExit):
    """A saved policy does not fit the environment it is asked to run in."""


def load_policy(policy_dir: str | os.PathLike, env_kwargs: dict[str, Any] | None = None):
    """(model, VecNormalize statistics source, config, env_kwargs) of a saved policy, checked."""
    from stable_baselines3 import PPO

    from wheelleg.training.train import env_signature

    d = Path(policy_dir)
    for name in ("model.zip", "config.yml"):
        if not (d / name).exists():
            raise SystemExit(f"{d} is not a policy folder: {name} is missing")
    config = yaml.safe_load((d / "config.yml").read_text())
    kwargs = {**(config.get("env_kwargs") or {}), **(env_kwargs or {})}
    now = env_signature(config["env_id"], kwargs)
    for key in ("wheelleg_version", "observation_shape", "action_shape"):
        if key in config and config[key] != now[key]:
            raise PolicyMismatch(f"policy in {d} was saved for {key} = {config[key]}, but the environment "
                                 f"has {now[key]}; retrain it, or evaluate with the matching wheelleg version")
    model = PPO.load(d / "model.zip", device="cpu")
    if list(model.observation_space.shape) != now["observation_shape"] or \
            list(model.action_space.shape) != now["action_shape"]:
        raise PolicyMismatch(f"policy in {d} has observation {model.observation_space.shape} / action "
                             f"{model.action_space.shape}, the environment {now['observation_shape']} / "
                             f"{now['action_shape']}")
    norm = None
    if (d / "vecnormalize.pkl").exists():
        import pickle

        with open(d / "vecnormalize.pkl", "rb") as fh:
            norm = pickle.load(fh)
    return model, norm, config, kwargs


def run_episodes(model, norm, env_fn: Callable, episodes: int, seed: int, deterministic: bool = True,
                 video: str | None = None) -> dict[str, Any]:
    """Run ``episodes`` episodes from ``seed`` (episode i uses seed + i) and summarise them."""
    env = env_fn()
    frames = []
    returns, successes, per_episode = [], [], []
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        total, done, steps = 0.0, False, 0
        yaw_rates, radius = [], 0.0
        while not done:
            o = norm.normalize_obs(obs) if norm is not None else obs
            action, _ = model.predict(o, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            steps += 1
            done = terminated or truncated
            if "yaw_rate_rad_s" in info:
                yaw_rates.append(abs(info["yaw_rate_rad_s"]))
                radius = info["turn_radius_m"]
            if video is not None and i == 0:
                frames.append(env.render())
        returns.append(total)
        successes.append(bool(info.get("is_success", False)))
        ep = {"return": total, "success": successes[-1], "steps": steps}
        if hasattr(env.unwrapped, "step_height"):
            ep["step_height_m"] = float(env.unwrapped.step_height)
        if yaw_rates:
            ep["turn_radius_m"] = radius
            ep["yaw_rate_rad_s"] = float(np.mean(yaw_rates))
        per_episode.append(ep)
    env.close()
    if video is not None and frames:
        import imageio

        imageio.mimsave(video, frames, fps=env.metadata.get("render_fps", 50))
    summary: dict[str, Any] = {"episodes": episodes, "seed": seed, "success_rate": float(np.mean(successes)),
                               "mean_return": float(np.mean(returns))}
    if any("step_height_m" in e for e in per_episode):
        heights = [e["step_height_m"] for e in per_episode]
        radius = env.unwrapped.wheel_radius
        ok = [e["step_height_m"] for e in per_episode if e["success"]]
        summary.update(step_height_m=float(np.mean(heights)), step_height_wheel_radii=float(np.mean(heights) / radius),
                       highest_climbed_m=float(max(ok)) if ok else 0.0)
    if any("turn_radius_m" in e for e in per_episode):
        summary.update(turn_radius_m=float(np.mean([e["turn_radius_m"] for e in per_episode])),
                       yaw_rate_rad_s=float(np.mean([e["yaw_rate_rad_s"] for e in per_episode])))
    summary["per_episode"] = per_episode
    return summary


def evaluate_dir(policy_dir, episodes: int = 20, seed: int = 0, env_kwargs: dict | None = None,
                 json_out: str | os.PathLike | None = None, video: str | None = None,
                 deterministic: bool = True) -> dict[str, Any]:
    import gymnasium as gym

    model, norm, config, kwargs = load_policy(policy_dir, env_kwargs)
    render = {"render_mode": "rgb_array"} if video else {}
    summary = run_episodes(model, norm, lambda: gym.make(f"wheelleg:{config['env_id']}", **kwargs, **render),
                           episodes, seed, deterministic, video)
    summary = {"policy_dir": str(policy_dir), "env_id": config["env_id"], "env_kwargs": kwargs, **summary}
    if json_out:
        Path(json_out).write_text(json.dumps(summary, indent=2))
    return summary


def print_table(summary: dict[str, Any]) -> None:
    keys = [k for k in ("success_rate", "episodes", "mean_return", "step_height_m", "step_height_wheel_radii",
                        "highest_climbed_m", "turn_radius_m", "yaw_rate_rad_s") if k in summary]
    print(f"{summary['env_id']}  {summary['policy_dir']}  env_kwargs={json.dumps(summary['env_kwargs'])}")
    for k in keys:
        v = summary[k]
        print(f"  {k:<26} {v:.4g}" if isinstance(v, float) else f"  {k:<26} {v}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Evaluate a saved wheelleg policy.")
    parser.add_argument("policy_dir")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--env-kwargs", default="{}", help="JSON dict of environment kwargs")
    parser.add_argument("--json", help="write the summary here")
    parser.add_argument("--video", help="write an MP4 of the first episode here")
    parser.add_argument("--stochastic", action="store_true", help="sample actions instead of the mean")
    args = parser.parse_args(argv)
    try:
        env_kwargs = json.loads(args.env_kwargs)
    except json.JSONDecodeError as exc:
        raise SystemExit(f"--env-kwargs is not JSON: {exc}")
    if args.video:
        os.environ.setdefault("MUJOCO_GL", "egl")
    summary = evaluate_dir(args.policy_dir, args.episodes, args.seed, env_kwargs, args.json, args.video,
                           deterministic=not args.stochastic)
    print_table(summary)


if __name__ == "__main__":
    main(sys.argv[1:])
