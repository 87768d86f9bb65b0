"""``env.step`` throughput of ``WheelLeg/StepClimb-v0``, ``Turn-v0`` and ``Traverse-v0`` next to Gymnasium's ``Ant-v5``.

Run from the repository root::

    .venv/bin/python tests/benchmarks/bench_env.py [--steps 4000] [--repeats 3]

A script, not a test. In one process on one core (thread pools at 1, pinned to one CPU where the
OS allows) it steps each environment with random actions (seeded), resetting on episode end, and
prints steps per second (best of the repeats), simulated seconds per wall second, and the split of
one step into physics (``mj_step``: the ``frame_skip`` substeps; Ant-v5's ``do_simulation``) and
the rest (for wheelleg: leg command pipeline, sensing, reward), and the physics per step over
Ant-v5's physics and over Ant-v5's whole step. Two more Traverse rows drive the scripted baseline
across tiles of every level and type (:func:`run_driving`): with the plane standing in for the
flat field (:class:`~wheelleg.envs.robot.terrain_map.GroundSwitch`, the env's default) and with
the heightfield everywhere.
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


def _time_physics(env: gym.Env) -> None:
    """Give a Gymnasium MuJoCo env (Ant-v5) the same physics/total timers as wheelleg's ``timing()``."""
    u = env.unwrapped
    totals = {"physics_s": 0.0, "total_s": 0.0, "steps": 0}
    do_simulation, step = u.do_simulation, u.step

    def timed_simulation(*args, **kwargs):
        t0 = time.perf_counter()
        do_simulation(*args, **kwargs)
        totals["physics_s"] += time.perf_counter() - t0

    def timed_step(*args, **kwargs):
        t0 = time.perf_counter()
        out = step(*args, **kwargs)
        totals["total_s"] += time.perf_counter() - t0
        totals["steps"] += 1
        return out

    u.do_simulation, u.step = timed_simulation, timed_step
    u.timing = lambda: {"physics_s_per_step": totals["physics_s"] / max(totals["steps"], 1),
                        "total_s_per_step": totals["total_s"] / max(totals["steps"], 1)}


def run(env_id: str, steps: int, seed: int = 0) -> tuple[float, gym.Env]:
    env = gym.make(env_id)
    if not hasattr(env.unwrapped, "timing"):
        _time_physics(env)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0), env


def run_driving(field_only: bool, steps: int, seed: int = 0) -> tuple[float, gym.Env]:
    """Traverse-v0 driven by its scripted baseline (CommandDrive) on tiles of every level and type
    (``start_level=None``, no curriculum), so the robot crosses the features instead of jittering
    on its start platform; ``field_only``: the heightfield everywhere (its GroundSwitch off). The
    policy's own time is left out: steps/s over the time inside ``step`` and ``reset``."""
    from wheelleg.policies.scripted import CommandDrive

    env = gym.make("WheelLeg/Traverse-v0", start_level=None, curriculum=False)
    env.unwrapped.ground_switch.enabled = not field_only
    policy = CommandDrive()
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=seed)
    spent, start = time.perf_counter() - t0, True
    for _ in range(steps):
        a = policy.action_for(obs, 0, start)
        t0 = time.perf_counter()
        obs, _, terminated, truncated, _ = env.step(a)
        start = terminated or truncated
        if start:
            obs, _ = env.reset()
        spent += time.perf_counter() - t0
    return steps / spent, env


DRIVING = {"Traverse-v0 driving": False, "  same, field only": True}
"""Extra rows: label -> field_only of :func:`run_driving`."""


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
    ids = ["Ant-v5", "WheelLeg/StepClimb-v0", "WheelLeg/Turn-v0", "WheelLeg/Traverse-v0", *DRIVING]
    best = {i: 0.0 for i in ids}
    envs = {}
    for _ in range(args.repeats):  # interleaved, so load changes hit every row alike
        for i in ids:
            sps, env = run_driving(DRIVING[i], args.steps) if i in DRIVING else run(i, args.steps)
            if sps > best[i]:
                best[i], envs[i] = sps, env
    print(f"{'environment':<24} {'control dt s':>12} {'steps/s':>9} {'sim-s/wall-s':>13} {'vs Ant':>7} "
          f"{'physics us':>11} {'rest us':>8} {'physics/Ant':>12} {'physics/Ant step':>18}")
    for i in ids:
        u = envs[i].unwrapped
        dt = u.dt
        t = u.timing()
        phys = t["physics_s_per_step"]
        rest = t["total_s_per_step"] - phys
        if i == "Ant-v5":
            ant_phys = phys
        print(f"{i:<24} {dt:12.3f} {best[i]:9.0f} {best[i] * dt:13.1f} {best[i] / best['Ant-v5']:7.2f} "
              f"{phys * 1e6:11.0f} {rest * 1e6:8.0f} {phys / ant_phys:12.2f} {phys * best['Ant-v5']:18.2f}")
    print("\nphysics: the frame_skip mj_step calls of one env.step (Ant-v5: its do_simulation); rest: everything "
          "else inside env.step (the environments' own timers, mean over the best repeat; Gymnasium's "
          "wrappers are outside both). physics/Ant: physics per step over Ant-v5's; physics/Ant step: "
          "physics per step over the whole of Ant-v5's step (wall time per step = 1 / steps/s): at or "
          "above 1, a zero-cost pipeline still could not match Ant-v5's steps/s.")


if __name__ == "__main__":
    main()
