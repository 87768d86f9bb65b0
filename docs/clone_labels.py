"""Where does a Traverse clone part from its teacher? The clone drives a pinned tile, the teacher labels each state.

``python docs/clone_labels.py POLICY_DIR --type stairs_up --level 4 --seed 9003`` runs the saved
policy on one tile of the capability command's (1 m/s straight ahead, nominal robot, the episode
ended at the crossing), and every ``--every`` steps prints the distance from the start (m), the
forward speed (m/s), the clone's action, its teacher's label of the same raw observation (the
baseline of the folder's ``warm_start`` section, with its ``baseline_kwargs``) and the teacher's
rear-climb rule (``TerrainDrive.climb``: ``stairs``, ``curb`` or none), then the mean |clone − label| per action entry:

    python docs/clone_labels.py policies/traverse --type stairs_up --level 4 --seed 9003 --every 20

DAgger labels exactly these states; a clone that sends the previous action where the label is the
previous action plus a small step (a ramping teacher's climbs move ``climb_rate`` a step) stays
where it is (README, *Shipped policies*).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from wheelleg.envs.robot.terrain_map import TERRAIN_TYPES
from wheelleg.training import evaluate
from wheelleg.training.capability import tile_kwargs
from wheelleg.training.validation import int_flag
from wheelleg.training.warm_start import baseline


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy_dir")
    parser.add_argument("--type", choices=TERRAIN_TYPES, default="stairs_up")
    parser.add_argument("--level", type=int_flag(0, 9), default=4, help="0..9")
    parser.add_argument("--seed", type=int_flag(0), default=9003)
    parser.add_argument("--every", type=int_flag(1), default=20, help="steps between printed lines")
    parser.add_argument("--heading", type=float, default=None,
                        help="the start heading, degrees (the reset option; default the seed's)")
    args = parser.parse_args(argv)
    policy, venv, config, _ = evaluate.load_policy(args.policy_dir, tile_kwargs(args.type, args.level))
    teacher = baseline(config.get("warm_start") or {"policy": "terrain_drive"})
    venv.seed(args.seed)
    if args.heading is not None:
        venv.set_options({"heading": math.radians(args.heading)})
    obs, start, gaps = venv.reset(), np.array([True]), []
    np.set_printoptions(precision=2, suppress=True, floatmode="fixed", sign=" ")
    for t in range(10_000):
        raw = venv.get_original_obs()
        action, _ = policy.predict(obs, deterministic=True)
        label, _ = teacher.predict(raw, episode_start=start)
        start = np.array([False])
        gaps.append(np.abs(action[0] - label[0]))
        obs, _, done, infos = venv.step(action)
        info = infos[0]
        if t % args.every == 0 or done[0]:
            climb = teacher.climb(raw[0])[0] or "-"
            print(f"{t:4d} d {info['distance_from_start_m']:4.2f} m  v {info['forward_speed']:+5.2f} m/s  "
                  f"clone {action[0]}  teacher {label[0]}  climb {climb}")
        if done[0]:
            print(f"ended after {t + 1} steps, crossed: {bool(info.get('is_success'))}")
            break
    print("mean |clone - teacher| per entry", np.mean(gaps, axis=0))
    venv.close()


if __name__ == "__main__":
    main()
