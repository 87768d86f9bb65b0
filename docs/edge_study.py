"""How hard do the wheels land when the robot drives off a step down, and does driving slower help?

``python docs/edge_study.py`` drives the robot straight off Traverse's ``step_down`` tile, head-on
(the tile's outline unturned, ``TerrainMapParams(step_rotation=(0, 0))``, start heading 0), at a
constant wheel speed with every leg held at one lift action and no steer, and prints the peak of
``info["wheel_normal_force"]`` (each wheel's largest normal force over every physics substep) over
the episode, in robot weights, for every drop height (the tile's level) and speed:

    python docs/edge_study.py [--levels 1 2 3 4 5 7 9] [--speeds 0.1 0.2 0.4 0.7 1.0] [--lift -0.9]

:mod:`docs.drop_study` lets the standing robot fall flat on four wheels; this is the drop a
policy meets, an axle at a time, with the trunk pitching over the edge. It says how slow is slow
enough: the motion bars ask for at most 2 weights on average and 3 in the worst episode. The lift
is the env's action (-1..1; -0.9 the raised stance ``scripted:terrain_drive`` drives off drops in,
0 the stance).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import wheelleg  # noqa: F401  (registers the ids)
from wheelleg.envs.robot.terrain_map import TerrainMapParams, tile_features
from wheelleg.policies.scripted import CommandDrive
from wheelleg.training.metrics import peak_wheel_force_weights
from wheelleg.training.validation import float_flag, int_flag

MAX_STEPS = 1000
"""Control steps (20 ms) an episode may take: 0.1 m/s crosses the 1.2 m from the tile centre to its
border in 12 s."""


def edge_peak(env: gym.Env, level: int, speed: float, lift: float) -> tuple[float, bool]:
    """(largest wheel normal force over the robot's weight, whether the episode ended in a fall)
    driving off the step down of ``level`` at ``speed`` m/s with every leg at ``lift``."""
    u = env.unwrapped
    env.reset(seed=0, options={"level": level, "terrain_type": "step_down", "heading": 0.0,
                               "command": (speed, 0.0)})
    action = np.zeros(10, np.float32)
    action[[0, 2, 4, 6]] = lift
    action[8:] = speed * CommandDrive(params=u.params).speed_to_action
    peak = 0.0
    for _ in range(MAX_STEPS):
        _, _, terminated, truncated, info = env.step(action)
        peak = max(peak, peak_wheel_force_weights(info["wheel_normal_force"], u.robot_weight_n))
        if terminated or truncated or info["is_success"]:
            return peak, bool(info["fell"])
    return peak, False


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levels", type=int_flag(0, 9), nargs="+", default=[1, 2, 3, 4, 5, 7, 9], help="0..9")
    parser.add_argument("--speeds", type=float_flag(0.05, 1.5), nargs="+", default=[0.1, 0.2, 0.4, 0.7, 1.0],
                        help="m/s, 0.05..1.5")
    parser.add_argument("--lift", type=float_flag(-1.0, 0.3), default=-0.9, help="lift action, -1..0.3")
    args = parser.parse_args(argv)
    env = gym.make("WheelLeg/Traverse-v0", terrain_map=TerrainMapParams(step_rotation=(0.0, 0.0)),
                   terrain_types=("step_down",), curriculum=False, end_on_success=True,
                   zero_command_prob=0.0, action_filter_hz=4.0)
    u = env.unwrapped
    print(f"peak wheel normal force over every substep, robot weights, lift {args.lift:+.1f} "
          "(*: the episode ended in a fall)")
    print(f"{'level':>5} {'drop m':>7} " + " ".join(f"{format(v, '.2f') + ' m/s':>9}" for v in args.speeds))
    for level in args.levels:
        drop = tile_features(u.map_params, "step_down", u.map_params.difficulty(level))["height"]
        cells = [edge_peak(env, level, v, args.lift) for v in args.speeds]
        print(f"{level:5d} {drop:7.3f} " + " ".join(f"{format(p, '.2f') + ('*' if fell else ' '):>9}" for p, fell in cells))
    env.close()


if __name__ == "__main__":
    main()
