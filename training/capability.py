"""The capability of a step-climbing policy: the highest step it climbs with >= 90 % success.

    python -m wheelleg.training.capability POLICY_DIR [--episodes 100] [--seed 5000]
        [--heights 0.10 0.12 ...] [--json OUT]

For each step height (m, ascending) it runs ``--episodes`` episodes of StepClimb at exactly that
height with :func:`wheelleg.training.evaluate.evaluate_dir` (seeds ``seed`` .. ``seed + episodes
- 1``: use seeds the policy was not trained on) and prints the success rate. The capability is the
highest height at which the rate is at least ``--bar`` (0.9) and at every lower height tried.
Each height's row also has the means of the motion metrics (:data:`wheelleg.training.metrics.METRIC_KEYS`),
and its printed line the success, ``effort_at_limit_frac``, ``action_saturation_frac``,
``peak_wheel_force_weights`` and ``elec_energy_j``. ``POLICY_DIR`` may be ``scripted:stance_drive``
(the legs-locked baseline); a folder in SB3's pickle format needs ``--trust-pickle`` (see
:mod:`wheelleg.training.policy_io`). ``--bar`` is in (0, 1], heights in (0, 1] m, ``--episodes`` >= 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

from wheelleg.envs.tasks.registry import TASKS
from wheelleg.training.evaluate import SCRIPTED, evaluate_dir, policy_files
from wheelleg.training.metrics import METRIC_KEYS
from wheelleg.training.run_folder import USER_ERRORS
from wheelleg.training.validation import SEED_MAX, ConfigError, check_float, check_int, float_flag, int_flag, \
    output_file, seed_flag

ENV_ID = TASKS["step_climb"].env_id
"""The one task with step heights."""
LINE_METRICS = {"effort_at_limit_frac": "at limit", "action_saturation_frac": "saturated",
                "peak_wheel_force_weights": "peak wheel/weight", "elec_energy_j": "elec J"}
"""The motion metrics of each height's printed line: key -> label."""
MAX_HEIGHT = 1.0
"""m: ten wheel radii, past anything the robot could climb; a larger value is a unit mistake."""


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.3g}"


def step_capability(policy_dir, heights, episodes: int = 100, seed: int = 5000, bar: float = 0.9,
                    trust_pickle: bool = False, randomize: bool = False):
    """(highest height passing the bar with every lower one, per-height rows); heights in m (each in
    (0, 1]), ``bar`` in (0, 1], ``episodes`` >= 1; ``ValueError`` otherwise. ``randomize``: on
    randomised robots (the env's ``randomize=True``)."""
    check_float("bar", bar, 0, 1, lo_open=True)
    check_int("episodes", episodes, 1)
    check_int("seed", seed, 0, SEED_MAX)
    if not heights:
        raise ConfigError("heights: give at least one step height")
    for h in heights:
        check_float("heights", h, 0, MAX_HEIGHT, lo_open=True)
    scripted = str(policy_dir).startswith(SCRIPTED)
    env_id = ENV_ID if scripted else (yaml.safe_load(policy_files(policy_dir).config.read_text()) or {}).get("env_id")
    if env_id != ENV_ID:
        raise ConfigError(f"{policy_dir} is a policy for {env_id}; the step capability needs one for {ENV_ID}")
    rows, best, unbroken = [], 0.0, True
    for h in sorted(heights):
        kwargs = {"step_height_range": [h, h], "randomize": bool(randomize)}
        s = evaluate_dir(policy_dir, episodes, seed, env_kwargs=kwargs,
                         task="step_climb" if scripted else None, trust_pickle=trust_pickle)
        rows.append({"step_height_m": h, "step_height_wheel_radii": s["step_height_wheel_radii"],
                     "success_rate": s["success_rate"], "mean_return": s["mean_return"],
                     **{k: s[k] for k in METRIC_KEYS}})
        motion = "  ".join(f"{label} {_fmt(s[k])}" for k, label in LINE_METRICS.items())
        print(f"  {h:6.3f} m  {s['step_height_wheel_radii']:5.2f} radii  success {s['success_rate']:.2f}  {motion}",
              flush=True)
        unbroken = unbroken and s["success_rate"] >= bar
        if unbroken:
            best = h
    return best, rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy_dir")
    parser.add_argument("--episodes", type=int_flag(1), default=100, help="episodes per height, >= 1")
    parser.add_argument("--seed", type=seed_flag, default=5000)
    parser.add_argument("--bar", type=float_flag(0, 1, lo_open=True), default=0.9, help="success rate in (0, 1]")
    parser.add_argument("--heights", type=float_flag(0, MAX_HEIGHT, lo_open=True), nargs="+",
                        default=[0.10, 0.12, 0.14, 0.15, 0.16, 0.18, 0.20], help=f"m, each in (0, {MAX_HEIGHT}]")
    parser.add_argument("--json", type=output_file)
    parser.add_argument("--trust-pickle", action="store_true",
                        help="allow SB3 model.zip/vecnormalize.pkl (unpickling runs code they carry)")
    parser.add_argument("--randomize", action="store_true", help="on randomised robots (seeded per episode)")
    args = parser.parse_args(argv)
    print(f"{args.policy_dir}: {args.episodes} episodes per height from seed {args.seed}"
          f"{' (randomised robots)' if args.randomize else ''}")
    try:
        best, rows = step_capability(args.policy_dir, args.heights, args.episodes, args.seed, args.bar,
                                     args.trust_pickle, args.randomize)
    except USER_ERRORS as exc:
        parser.error(str(exc))
    from wheelleg.envs.robot.params import RobotParams

    radius = RobotParams().wheel.radius
    print(f"highest step with >= {args.bar:.0%} success: {best:.3f} m = {best / radius:.2f} wheel radii")
    if args.json:
        Path(args.json).write_text(json.dumps({"policy_dir": str(args.policy_dir), "episodes": args.episodes,
                                               "randomize": args.randomize,
                                               "seed": args.seed, "bar": args.bar, "highest_step_m": best,
                                               "highest_step_wheel_radii": best / radius, "heights": rows},
                                              indent=2))


if __name__ == "__main__":
    main(sys.argv[1:])
