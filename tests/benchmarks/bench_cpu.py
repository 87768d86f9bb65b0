"""Steps per second of each task next to Ant-v5 in CPU time (``time.process_time``).

    .venv/bin/python tests/benchmarks/bench_cpu.py [--steps 2000] [--repeats 4]
    PYTHONPATH=/path/to/other/tree .venv/bin/python tests/benchmarks/bench_cpu.py   # another revision

A script, not a test. ``bench_env.py`` times the wall clock, which also counts the time the
process waits for a core; this one counts only the CPU time of each env's own steps (random
actions, seeded, resetting on episode end), alternating the environments in every repeat and
keeping the best. Other busy processes still slow it through the shared caches: beside a training
the same tree read 0.70-0.86x Ant-v5 for Traverse in four runs, so pause them (``kill -STOP``)
for figures worth comparing. A tree other than the installed one runs when its parent folder is put
first on ``PYTHONPATH`` (a ``git worktree add /tmp/old/wheelleg REV`` checkout, then
``PYTHONPATH=/tmp/old``).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import gymnasium as gym  # noqa: E402

import wheelleg  # noqa: E402

IDS = ("Ant-v5", "WheelLeg/StepClimb-v0", "WheelLeg/Turn-v0", "WheelLeg/Traverse-v0")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=4)
    args = parser.parse_args()
    envs = {i: gym.make(i) for i in IDS}
    best = dict.fromkeys(IDS, 0.0)
    for rep in range(args.repeats):
        for env_id, env in envs.items():
            env.reset(seed=rep)
            env.action_space.seed(rep)
            actions = [env.action_space.sample() for _ in range(args.steps)]
            t = time.process_time()
            for a in actions:
                _, _, terminated, truncated, _ = env.step(a)
                if terminated or truncated:
                    env.reset()
            best[env_id] = max(best[env_id], args.steps / (time.process_time() - t))
    print(f"wheelleg from {os.path.dirname(wheelleg.__file__)}; {args.steps} steps, best of {args.repeats} (CPU time)")
    for env_id in IDS:
        print(f"{env_id:24s} {best[env_id]:7.0f} steps/s  {best[env_id] / best['Ant-v5']:.3f}x Ant-v5")


if __name__ == "__main__":
    main()
