"""Traverse's teacher with its ramp in the labels or in the env: the capability map of both, side by side.

``python docs/slew_teacher.py --episodes 10 --seed 9000`` runs the terrain capability (1 m/s
straight ahead, the nominal robot) of :class:`~wheelleg.policies.scripted.TerrainDrive` twice:

* ``ramp``: its labels move the legs ``climb_rate`` / ``lift_rate`` a step through the env's 4 Hz
  filter (the default, the shipped policy's teacher);
* ``targets``: ``TerrainDrive(ramp=False)``, its labels the targets, in an env whose
  ``action_slew`` (``--slew``, 0.03 a step: ``climb_rate``) moves the executed legs;

and prints each type's success rates per level, the ramp's then the targets', and the largest
difference of a cell in episodes. The two should cross the same tiles: the slew does what the
ramp did, so a clone's labels can say where the legs go (README, *Shipped policies*).
"""

from __future__ import annotations

import argparse
import functools

from wheelleg.policies import scripted
from wheelleg.training.capability import terrain_capability
from wheelleg.training.validation import int_flag

NAME = "terrain_drive_targets"
FILTER = {"action_filter_hz": 4.0}
"""The teacher's ``filter_hz``, both envs'."""


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int_flag(1), default=10, help="per cell")
    parser.add_argument("--seed", type=int_flag(0), default=9000)
    parser.add_argument("--slew", type=float, default=0.03, help="action units a control step, > 0")
    parser.add_argument("--levels", type=int, nargs="+", default=None, help="default all")
    parser.add_argument("--types", nargs="+", default=None, help="default all")
    args = parser.parse_args(argv)
    if not args.slew > 0:
        parser.error(f"--slew must be > 0, got {args.slew}")
    # a name for capability's scripted:<name> lookup, in this process only
    scripted.SCRIPTED_POLICIES.setdefault(NAME, functools.partial(scripted.TerrainDrive, ramp=False))
    common = {"episodes": args.episodes, "seed": args.seed, "levels": args.levels, "types": args.types}
    ramp, _ = terrain_capability("scripted:terrain_drive", env_kwargs=FILTER, **common)
    targets, _ = terrain_capability(f"scripted:{NAME}", env_kwargs={**FILTER, "action_slew": args.slew}, **common)
    print(f"\nsuccess per level, the ramp | the targets with action_slew {args.slew} ({args.episodes} episodes a cell)")
    worst = 0.0
    for name in ramp:
        print(f"{name:12s} {' '.join(f'{v:.1f}' for v in ramp[name])} | {' '.join(f'{v:.1f}' for v in targets[name])}")
        worst = max([worst, *(abs(a - b) for a, b in zip(ramp[name], targets[name]))])
    print(f"largest difference of a cell: {round(worst * args.episodes)} of {args.episodes} episodes")


if __name__ == "__main__":
    main()
