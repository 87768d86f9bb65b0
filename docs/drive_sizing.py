"""Why the RUPU drive is on a 50:1 gear: the envelope hits of the drive on 30:1 and on 50:1, side by side.

    .venv/bin/python docs/drive_sizing.py [--episodes 6] [--heights 0.10 0.15 0.20] [--policy POLICY_DIR]

For each step height it runs StepClimb episodes (seeds 1000, 1001, ...) of the legs-at-the-stance
baseline (``scripted:stance_drive``: both differentials at 8 rad/s into the step), and of a saved
policy with ``--policy``, on the robot with the RUPU drive motor behind a 30:1 strain-wave gear
(wheelleg 0.5: 12.5 N·m peak) and behind 50:1 (0.6: 20.8 N·m), everything else the same. It prints
the share of control steps with a RUPU drive at its envelope (load >= ``AT_LIMIT``), the same for
any leg motor (``effort_at_limit_frac``), the largest drive load (1 = the envelope) and the
success rate. A policy trained on one gear is measured on the other too: only the drive's motor
changes.
"""

from __future__ import annotations

import argparse
import dataclasses

import gymnasium as gym
import numpy as np

import wheelleg  # noqa: F401
from wheelleg.envs.robot.motors import AT_LIMIT, LEG_MOTORS
from wheelleg.envs.robot.params import RobotParams, _leg_motor
from wheelleg.training.evaluate import policy_callable

RATIOS = (30.0, 50.0)
"""The strain-wave ratios compared (0.5's and 0.6's)."""


def robot_with_drive(ratio: float) -> RobotParams:
    """The default robot with the RUPU drive motor behind a ``ratio``:1 gear (η 0.65 either way)."""
    P = RobotParams()
    drive = _leg_motor(ratio, P.actuators.drive_motor.efficiency)
    return dataclasses.replace(P, actuators=dataclasses.replace(P.actuators, drive_motor=drive))


def measure(policy: str, ratio: float, height: float, episodes: int) -> dict[str, float]:
    act, env_id, kwargs = policy_callable(policy, "step_climb", {"step_height_range": [height, height]})
    env = gym.make(f"wheelleg:{env_id}", **kwargs, robot_params=robot_with_drive(ratio))
    drive_hits, any_hits, peak, wins = [], [], 0.0, []
    for ep in range(episodes):
        obs, _ = env.reset(seed=1000 + ep)
        loads, done, info = [], False, {}
        while not done:
            obs, _, term, trunc, info = env.step(act(obs))
            loads.append(info["motor_load"])
            done = term or trunc
        L = np.array(loads)
        drive_hits.append(np.mean(np.any(L[:, 4:LEG_MOTORS] >= AT_LIMIT, axis=1)))
        any_hits.append(np.mean(np.any(L[:, :LEG_MOTORS] >= AT_LIMIT, axis=1)))
        peak = max(peak, float(L[:, 4:LEG_MOTORS].max()))
        wins.append(bool(info.get("is_success")))
    env.close()
    return {"drive_at_limit": float(np.mean(drive_hits)), "leg_at_limit": float(np.mean(any_hits)),
            "drive_peak_load": peak, "success": float(np.mean(wins))}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--heights", type=float, nargs="+", default=[0.10, 0.15, 0.20])
    parser.add_argument("--policy", default=None, help="also a saved StepClimb policy folder")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    policies = ["scripted:stance_drive"] + ([args.policy] if args.policy else [])
    for ratio in RATIOS:
        m = robot_with_drive(ratio).actuators.drive_motor
        print(f"RUPU drive {ratio:g}:1  peak {m.peak_force:.1f} N·m, no-load {m.no_load_speed:.1f} rad/s")
    print(f"\n{'policy':<26} {'step m':>6} " + "".join(f"{f'{r:g}:1 ' + k:>22}" for r in RATIOS
                                                       for k in ("drive@limit", "leg@limit", "peak", "success")))
    for policy in policies:
        for h in args.heights:
            cells = []
            for ratio in RATIOS:
                r = measure(policy, ratio, h, args.episodes)
                cells += [r["drive_at_limit"], r["leg_at_limit"], r["drive_peak_load"], r["success"]]
            print(f"{policy:<26} {h:6.2f} " + "".join(f"{c:22.3f}" for c in cells), flush=True)


if __name__ == "__main__":
    main()
