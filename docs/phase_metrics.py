"""The motion metrics of the task's part of an episode and of what follows it, apart.

    python docs/phase_metrics.py policies/step_climb --env-kwargs '{"step_height_range": [0.2, 0.2]}' \
        --episodes 20 --seed 1000

StepClimb runs on for its whole 10 s after a success that takes about 2 s, and the bars average
over the whole episode: a calm time on the top dilutes a climb made at the motors' envelope (the
share of steps at the envelope), and a restless one can hold entries at their end after the task
is done (the saturation). This splits each episode at its first success plus ``--margin`` s (the
wheels settling on the top): the metrics of the first part (the task), of the rest, and of the
whole (what the bars read), each the mean over episodes, with the worst episode's value for the
peaks. Episodes without a success are all task. The nominal robot unless ``--env-kwargs`` sets
``randomize``; episode i starts from seed ``--seed`` + i (the bars' seeds).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import wheelleg  # noqa: F401 - registers the ids
from wheelleg.training.evaluate import policy_callable
from wheelleg.training.metrics import MotionMetrics, mean_ignoring_none
from wheelleg.training.validation import int_flag, json_object_flag, seed_flag

SHOWN = ("effort_at_limit_frac", "action_saturation_frac", "action_change_mean", "action_hf_share",
         "peak_wheel_force_weights", "peak_roll_pitch_rate")
PEAKS = ("peak_wheel_force_weights", "peak_roll_pitch_rate")
PARTS = ("task", "after", "whole")


def split_metrics(policy: str, env_kwargs: dict, episodes: int, seed: int, margin_s: float):
    """({part: [metrics dict per episode that has the part]}, success share, falls after a success)."""
    act, env_id, kwargs = policy_callable(policy, None, env_kwargs)
    env = gym.make(f"wheelleg:{env_id}", **kwargs)
    u = env.unwrapped
    out = {p: [] for p in PARTS}
    succeeded = fell_after = 0
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        steps, first = [], None
        done = False
        while not done:
            action = act(obs)
            obs, _, terminated, truncated, info = env.step(action)
            steps.append((action, info))
            if first is None and info.get("is_success"):
                first = len(steps)
            done = terminated or truncated
        cut = len(steps) if first is None else min(first + round(margin_s / u.dt), len(steps))
        for part, rows in (("task", steps[:cut]), ("after", steps[cut:]), ("whole", steps)):
            if len(rows) >= 2:
                m = MotionMetrics(u.dt, u.robot_weight_n)
                for a, inf in rows:
                    m.add(a, inf)
                out[part].append(m.result())
        succeeded += bool(steps[-1][1].get("is_success"))
        fell_after += first is not None and bool(steps[-1][1].get("fell"))
    env.close()
    return out, succeeded / episodes, fell_after


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="a policy folder or checkpoint")
    parser.add_argument("--env-kwargs", type=json_object_flag, default={}, help="JSON object of env kwargs on top of the policy's")
    parser.add_argument("--episodes", type=int_flag(1), default=20)
    parser.add_argument("--seed", type=seed_flag, default=1000)
    parser.add_argument("--margin", type=float, default=0.5, help="s after the first success still counted as the task")
    args = parser.parse_args(argv)
    if not args.margin >= 0:
        parser.error(f"--margin must be >= 0 s, got {args.margin}")
    parts, success, fell_after = split_metrics(args.policy, args.env_kwargs, args.episodes, args.seed, args.margin)
    print(f"{args.policy}: success {success:.2f} over {args.episodes} episodes from seed {args.seed}; "
          f"{fell_after} fell after their success; the task = up to {args.margin} s after the first success")
    print(f"  {'metric':26s}" + "".join(f"{p + ' (' + str(len(parts[p])) + ')':>22s}" for p in PARTS))
    for key in SHOWN:
        cells = []
        for p in PARTS:
            values = [r[key] for r in parts[p] if r[key] is not None]
            mean = mean_ignoring_none(values)
            cell = "n/a" if mean is None else f"{mean:.3f}"
            if key in PEAKS and values:
                cell += f" (worst {max(values):.2f})"
            cells.append(cell)
        print(f"  {key:26s}" + "".join(f"{c:>22s}" for c in cells))


if __name__ == "__main__":
    main()
