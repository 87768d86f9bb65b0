"""Look at what a policy does: a filmstrip of one episode and its actions and motor efforts against the limits.

    python docs/episode_figures.py POLICY_DIR [--env-kwargs JSON] [--seed 7] [--frames 10]
        [--seconds S] [--reset-options JSON] [--out docs/figures] [--name step_climb] [--trust-pickle]
    python docs/episode_figures.py scripted:stance_drive --task step_climb ...

Writes ``<name>_filmstrip.png`` (``--frames`` frames spread over the episode, rendered headless)
and ``<name>_efforts.png``: the policy's ten actions, then each leg motor's force over the force
its motor could give at that moment (1 = at the envelope), the wheel normal forces in robot
weights, and the motor winding temperatures against their limit. ``--seconds``: only the first S
seconds of the episode (since 0.5 an episode runs to its time limit after success, and the climb
or the turn is its first few seconds).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")


def record(env, policy, seed: int, frames: int, seconds: float | None = None, options: dict | None = None):
    """Run one episode (or its first ``seconds``) from ``reset(seed, options)``; return (frames
    (list of HxWx3), per-step dict of arrays, success at the last step recorded)."""
    obs, info = env.reset(seed=seed, options=options)
    steps: dict[str, list] = {"action": [], "motor_load": [], "wheel_normal_force": [], "motor_temperature": []}
    images = []
    done = False
    while not done:
        action = policy(obs)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        steps["action"].append(np.clip(np.asarray(action, float), -1, 1))
        for key in ("motor_load", "wheel_normal_force", "motor_temperature"):
            steps[key].append(np.asarray(info[key], float))
        images.append(env.render())
        if seconds is not None and len(images) * env.unwrapped.dt >= seconds:
            break
    pick = np.linspace(0, len(images) - 1, min(frames, len(images))).round().astype(int)
    return [images[i] for i in pick], {k: np.array(v) for k, v in steps.items()}, bool(info.get("is_success"))


def save_filmstrip(images, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(images)
    cols = min(n, 5)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.5 * rows))
    for ax in np.ravel(axes):
        ax.axis("off")
    for ax, img in zip(np.ravel(axes), images):
        ax.imshow(img)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def save_efforts(steps, dt: float, weight_n: float, t_max: float, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(len(steps["action"])) * dt
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    axes[0].plot(t, steps["action"], lw=0.8)
    axes[0].set_ylabel("action")
    axes[0].set_ylim(-1.05, 1.05)
    load = steps["motor_load"]
    for k, label in ((slice(0, 4), "screw"), (slice(4, 8), "RUPU drive")):
        axes[1].plot(t, load[:, k], lw=0.8, label=[f"{label} {n}" for n in ("fl", "fr", "rl", "rr")])
    axes[1].axhline(0.98, color="k", ls="--", lw=0.8)
    axes[1].set_ylabel("force / available")
    axes[1].legend(fontsize=6, ncol=4)
    axes[2].plot(t, steps["wheel_normal_force"] / weight_n, lw=0.8)
    axes[2].set_ylabel("wheel force / weight")
    axes[3].plot(t, steps["motor_temperature"], lw=0.8)
    axes[3].axhline(t_max, color="r", ls="--", lw=0.8)
    axes[3].set_ylabel("winding °C")
    axes[3].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> None:
    import gymnasium as gym

    from wheelleg.envs.tasks.registry import TASKS
    from wheelleg.training import evaluate

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy")
    parser.add_argument("--task", choices=sorted(TASKS), help="with a scripted: policy")
    parser.add_argument("--env-kwargs", default="{}")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--seconds", type=float, help="only the episode's first seconds")
    parser.add_argument("--reset-options", default="{}",
                        help='JSON reset options, e.g. \'{"terrain_type": "ditch", "level": 5, "command": [1, 0]}\'')
    parser.add_argument("--out", default="docs/figures")
    parser.add_argument("--name")
    parser.add_argument("--trust-pickle", action="store_true")
    args = parser.parse_args(argv)
    env_kwargs = json.loads(args.env_kwargs)
    policy, env_id, kwargs = evaluate.policy_callable(args.policy, task=args.task, env_kwargs=env_kwargs,
                                                      trust_pickle=args.trust_pickle)
    env = gym.make(env_id, render_mode="rgb_array", width=480, height=360, **kwargs)
    options = json.loads(args.reset_options)
    images, steps, success = record(env, policy, args.seed, args.frames, args.seconds, options or None)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = args.name or Path(args.policy).name.replace(":", "_")
    span = f", first {args.seconds:g} s" if args.seconds else ""
    title = (f"{env_id} {json.dumps(env_kwargs)} {json.dumps(options) if options else ''} seed {args.seed}{span}: "
             f"{'success' if success else 'no success'}")
    save_filmstrip(images, out / f"{name}_filmstrip.png", title)
    u = env.unwrapped
    save_efforts(steps, u.dt, u.robot_weight_n, u.params.actuators.screw_motor.max_temperature,
                 out / f"{name}_efforts.png", title)
    print(f"wrote {out / f'{name}_filmstrip.png'} and {out / f'{name}_efforts.png'}")


if __name__ == "__main__":
    main(sys.argv[1:])
