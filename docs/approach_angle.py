"""A Traverse policy's crossings of one tile against the approach angle, the start heading pinned.

``python docs/approach_angle.py scripted:terrain_drive --type stairs_up --level 5`` drives the
policy (a policy folder or ``scripted:<name>``) across the tile of that type and level, as the
capability map does (1 m/s straight ahead, the curriculum off, ended at the crossing), but with the
start heading set (the reset option ``heading``) to each of ``--angles`` (degrees) in turn, half of
the episodes to the left (+) and half to the right (-). Each tile's obstacles are square rings about
its centre, with sides along the world axes, so a heading of ψ (|ψ| ≤ 45°) meets the side ahead at
ψ from square. Prints the crossings per angle.

Why: the capability map draws the heading at random, so a cell's rate mixes square and oblique
approaches; the teacher's losses on stairs up of level 5 are all oblique ones (README, *Shipped
policies*).
"""

from __future__ import annotations

import argparse
import math

from wheelleg.training.capability import tile_kwargs
from wheelleg.training.evaluate import load_any
from wheelleg.training.validation import int_flag


def crossings(policy_dir: str, terrain_type: str, level: int, angles, episodes: int, seed: int,
              speed: float = 1.0, env_kwargs: dict | None = None) -> dict[float, list[bool]]:
    """{angle (deg): [crossed?, one per episode]}: ``episodes`` episodes a heading, from seeds ``seed``
    on, the even ones at +angle, the odd ones at -angle."""
    kwargs = {**(env_kwargs or {}), **tile_kwargs(terrain_type, level, (speed, 0.0))}
    policy, venv, _, _ = load_any(policy_dir, "traverse", kwargs)
    out = {}
    try:
        for angle in angles:
            out[angle] = []
            for e in range(episodes):
                venv.seed(seed + e)
                venv.set_options({"heading": math.radians(angle if e % 2 == 0 else -angle)})
                obs, start, done = venv.reset(), [True], [False]
                while not done[0]:
                    action, _ = policy.predict(obs, episode_start=start, deterministic=True)
                    obs, _, done, info = venv.step(action)
                    start = done
                out[angle].append(bool(info[0].get("is_success", False)))
    finally:
        venv.close()
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="a policy folder or scripted:<name>")
    parser.add_argument("--type", default="stairs_up", help="the tile's terrain type")
    parser.add_argument("--level", type=int_flag(0), default=5)
    parser.add_argument("--angles", type=float, nargs="+", default=[0, 10, 20, 30, 40], help="degrees")
    parser.add_argument("--episodes", type=int_flag(1), default=6, help="per angle")
    parser.add_argument("--seed", type=int_flag(0), default=100)
    parser.add_argument("--speed", type=float, default=1.0, help="the command, m/s")
    parser.add_argument("--env-kwargs", default=None,
                        help="more env kwargs, a YAML/JSON mapping (default {action_filter_hz: 4.0}, the "
                             "teacher's filter; a policy folder's own kwargs apply either way)")
    args = parser.parse_args(argv)
    for a in args.angles:
        if not 0.0 <= a <= 45.0:
            parser.error(f"--angles must lie in [0, 45] degrees, got {a:g}")
    import yaml

    extra = yaml.safe_load(args.env_kwargs) if args.env_kwargs else {"action_filter_hz": 4.0}
    table = crossings(args.policy, args.type, args.level, args.angles, args.episodes, args.seed, args.speed, extra)
    print(f"{args.policy}: {args.type} level {args.level}, {args.episodes} episodes an angle from seed {args.seed}, "
          f"{args.speed:g} m/s")
    for angle, ok in table.items():
        print(f"  approach {angle:4.0f} deg  crossed {sum(ok)}/{len(ok)}")


if __name__ == "__main__":
    main()
