"""Scripted baselines that the learned policies must beat.

``legs_locked_step_climb``: every leg held at the nominal stance by the leg command pipeline, both
differentials driving forward; the robot meets a step and either rolls up it or not. The highest
step it climbs is the baseline of the StepClimb task.

Run ``python -m wheelleg.policies.scripted`` to print the table of step heights and outcomes.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import mujoco
import numpy as np

from wheelleg.envs.leg_command import LegCommander
from wheelleg.envs.robot_model import RobotModel
from wheelleg.envs.robot_params import RobotParams
from wheelleg.envs.terrain import Terrain

FRAME_SKIP = 10
"""Physics steps per control step of the scripted runs (50 Hz at the default 2 ms timestep)."""


@dataclass(frozen=True)
class ClimbResult:
    step_height_m: float
    climbed: bool
    time_s: float
    """Time to get all four wheels and the trunk past the edge (or the time limit)."""
    max_pitch_rad: float


def on_top_of_step(robot: RobotModel, data: mujoco.MjData, edge_x: float, height: float) -> bool:
    """Trunk and all four wheels past the step's edge and up on it."""
    p = robot.params
    wheels = data.site_xpos[robot.site_p]
    trunk = data.xpos[robot.trunk_body]
    return bool(np.all(wheels[:, 0] > edge_x + p.wheel.radius) and np.all(wheels[:, 2] > height)
                and trunk[0] - p.trunk.length / 2 > edge_x and trunk[2] > height)


def legs_locked_step_climb(height: float, wheel_speed: float = 8.0, distance: float = 0.5,
                           time_limit: float = 8.0, params: RobotParams | None = None) -> ClimbResult:
    """Drive at ``wheel_speed`` (rad/s, both differentials) into a step of ``height`` m, legs locked."""
    robot = RobotModel.build(params, Terrain.step_up(distance=distance, height=height))
    data = mujoco.MjData(robot.model)
    robot.set_stance(data, robot.params.stance_alpha)
    cmd = LegCommander(robot, FRAME_SKIP * robot.model.opt.timestep)
    cmd.reset(data)
    data.ctrl[robot.act_diff] = wheel_speed
    pitch = 0.0
    while data.time < time_limit:
        cmd.step(data, robot.params.stance_alpha, 0.0, FRAME_SKIP)
        q = data.qpos[3:7]
        pitch = max(pitch, abs(np.arcsin(np.clip(2 * (q[0] * q[2] - q[3] * q[1]), -1, 1))))
        if on_top_of_step(robot, data, distance, height):
            return ClimbResult(height, True, data.time, pitch)
    return ClimbResult(height, False, data.time, pitch)


def highest_step_legs_locked(heights, **kwargs) -> tuple[float, list[ClimbResult]]:
    """Highest height in ``heights`` (ascending) such that it and every lower one is climbed."""
    results = [legs_locked_step_climb(h, **kwargs) for h in heights]
    best = 0.0
    for r in results:
        if not r.climbed:
            break
        best = r.step_height_m
    return best, results


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--heights", type=float, nargs="+",
                        default=[round(0.01 * i, 2) for i in range(2, 21)], help="step heights, m")
    parser.add_argument("--wheel-speed", type=float, default=8.0, help="differential speed, rad/s")
    args = parser.parse_args(argv)
    radius = RobotParams().wheel.radius
    best, results = highest_step_legs_locked(sorted(args.heights), wheel_speed=args.wheel_speed)
    print(f"legs locked at the stance, driving at {args.wheel_speed} rad/s (wheel radius {radius} m)")
    print(f"{'step m':>7} {'radii':>6} {'climbed':>8} {'time s':>7} {'max pitch deg':>14}")
    for r in results:
        print(f"{r.step_height_m:7.3f} {r.step_height_m / radius:6.2f} {str(r.climbed):>8} {r.time_s:7.2f} "
              f"{np.degrees(r.max_pitch_rad):14.1f}")
    print(f"highest step climbed: {best:.3f} m = {best / radius:.2f} wheel radii")


if __name__ == "__main__":
    main()
