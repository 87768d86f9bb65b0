"""``env.step`` throughput of ``WheelLeg/StepClimb-v0`` and ``WheelLeg/Turn-v0`` next to Gymnasium's ``Ant-v5``.

Run from the repository root::

    .venv/bin/python tests/benchmarks/bench_env.py [--steps 4000] [--repeats 3]

A script, not a test. In one process on one core (thread pools at 1, pinned to one CPU where the
OS allows) it steps each environment with random actions (seeded), resetting on episode end, and
prints steps per second (best of the repeats), simulated seconds per wall second, and for the
wheelleg tasks the split of one step into physics (``mj_step``: the ``frame_skip`` substeps) and
the rest (leg command pipeline, sensing, reward), from the environment's own timers.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import wheelleg  # noqa: E402,F401


def run(env_id: str, steps: int, seed: int = 0) -> tuple[float, gym.Env]:
    env = gym.make(env_id)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0), env


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[-1]})
    print(f"python {platform.python_version()}  mujoco {mujoco.__version__}  gymnasium {gym.__version__}  "
          f"numpy {np.__version__}")
    print(f"{args.steps} random-action steps per repeat, best of {args.repeats}\n")
    ids = ["Ant-v5", "WheelLeg/StepClimb-v0", "WheelLeg/Turn-v0"]
    best = {i: 0.0 for i in ids}
    envs = {}
    for _ in range(args.repeats):  # interleaved, so load changes hit every row alike
        for i in ids:
            sps, env = run(i, args.steps)
            if sps > best[i]:
                best[i], envs[i] = sps, env
    print(f"{'environment':<24} {'control dt s':>12} {'steps/s':>9} {'sim-s/wall-s':>13} {'vs Ant':>7} "
          f"{'physics us':>11} {'rest us':>8}")
    for i in ids:
        u = envs[i].unwrapped
        dt = u.dt
        split = ""
        if hasattr(u, "timing"):
            t = u.timing()
            split = f"{t['physics_s_per_step'] * 1e6:11.0f} {(t['total_s_per_step'] - t['physics_s_per_step']) * 1e6:8.0f}"
        print(f"{i:<24} {dt:12.3f} {best[i]:9.0f} {best[i] * dt:13.1f} {best[i] / best['Ant-v5']:7.2f} {split}")
    print("\nphysics: the frame_skip mj_step calls of one env.step; rest: everything else in env.step "
          "(wheelleg's own timers, mean over the best repeat)")


if __name__ == "__main__":
    main()
