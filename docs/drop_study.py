"""How hard do the wheels land when the standing robot drops, and does the legs' lift soften it?

``python docs/drop_study.py`` stands the robot on Traverse's flat tile with every leg at one lift
action (1 s to settle), lifts it by a height with its velocities zeroed, lets it fall on all four
wheels with the legs held, and prints the peak of ``info["wheel_normal_force"]`` (each wheel's
largest normal force over every physics substep) over the next 0.8 s, in robot weights, for every
height and lift:

    python docs/drop_study.py [--heights 0.04 0.08 0.15 0.20] [--lifts -0.9 -0.5 0.0 0.2]

A wheel that leaves an edge falls most of the edge's height whatever the robot's speed, so this is
about what a step down driven off costs. The lifts are the env's action (-1..1; -0.9 the raised
stance of ``scripted:terrain_drive``, 0 the stance); above about 0.3 the trunk's underside meets the
ground once the robot has landed (a fall), so the lifts stop short of it.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import mujoco
import numpy as np

import wheelleg  # noqa: F401  (registers the ids)
from wheelleg.training.metrics import peak_wheel_force_weights
from wheelleg.training.validation import float_flag

SETTLE_STEPS, FALL_STEPS = 50, 40
"""Control steps (20 ms) standing at the lift, then falling and landing."""


def drop_peak(env: gym.Env, height: float, lift: float, seed: int = 0) -> float | None:
    """The largest wheel normal force over the robot's weight after a drop of ``height`` m with
    every leg at ``lift``; None if the episode ended (a fall) before the landing was over."""
    u = env.unwrapped
    env.reset(seed=seed)
    action = np.zeros(10, np.float32)
    action[[0, 2, 4, 6]] = lift
    for _ in range(SETTLE_STEPS):
        env.step(action)
    u.data.qpos[2] += height
    u.data.qvel[:] = 0.0
    mujoco.mj_forward(u.model, u.data)
    peak = 0.0
    for _ in range(FALL_STEPS):
        _, _, terminated, _, info = env.step(action)
        peak = max(peak, peak_wheel_force_weights(info["wheel_normal_force"], u.robot_weight_n))
        if terminated:
            return None
    return peak


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--heights", type=float_flag(0.0, 0.5), nargs="+", default=[0.04, 0.08, 0.15, 0.20],
                        help="m, 0..0.5")
    parser.add_argument("--lifts", type=float_flag(-1.0, 1.0), nargs="+", default=[-0.9, -0.5, 0.0, 0.2],
                        help="lift action, -1..1")
    args = parser.parse_args(argv)
    env = gym.make("WheelLeg/Traverse-v0", terrain_types=("flat",), start_level=0, curriculum=False,
                   zero_command_prob=1.0, action_filter_hz=4.0)
    print("peak wheel normal force over every substep, robot weights (fall: the trunk met the ground)")
    print(f"{'drop m':>7} " + " ".join(f"{'lift ' + format(v, '+.1f'):>10}" for v in args.lifts))
    for h in args.heights:
        cells = [drop_peak(env, h, lift) for lift in args.lifts]
        print(f"{h:7.2f} " + " ".join(f"{'fall' if c is None else format(c, '.2f'):>10}" for c in cells))
    env.close()


if __name__ == "__main__":
    main()
