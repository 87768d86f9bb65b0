"""Does a policy reach its task's bars, and which checkpoint of a run first did?

    python -m wheelleg.training.bars POLICY_DIR [--episodes 100] [--seed 1000] [--randomize] [--json OUT]
    python -m wheelleg.training.bars RUN_DIR --checkpoints [--every K] [--episodes 20] ...
    python -m wheelleg.training.bars scripted:k_turn --task turn --env-kwargs '{"action_filter_hz": 4.0}'

The bars are data in the task registry (:attr:`~wheelleg.envs.tasks.registry.TaskSpec.bars`, and
``randomized_bars`` with ``--randomize``), measured with the task's ``bar_env_kwargs`` (StepClimb
at 0.20 m) by :func:`wheelleg.training.evaluate.evaluate_dir` over ``--episodes`` episodes from
``--seed`` (use seeds the policy was not trained on). A policy prints one row per bar: the value,
the comparison and PASS or FAIL. With ``--checkpoints`` every ``--every``-th checkpoint of the run
(``RUN_DIR/checkpoints/rl_model_<N>_steps``, ascending) gets one line, with the wall-clock minutes
of training it took (``progress.csv``), and the first checkpoint to pass every bar is named.
"""

from __future__ import annotations

import argparse
import csv
import json
import operator
import sys
from pathlib import Path
from typing import Any

import yaml

from wheelleg.envs.tasks.registry import TASKS, by_env_id
from wheelleg.training import run_folder
from wheelleg.training.evaluate import SCRIPTED, evaluate_dir, policy_files
from wheelleg.training.validation import ConfigError, int_flag, json_object_flag, output_file, seed_flag

OPS = {">=": operator.ge, "<=": operator.le, "<": operator.lt}


def check_bars(summary: dict[str, Any], bars) -> dict[str, dict[str, Any]]:
    """Bar key -> {value, op, limit, passed} for an :func:`evaluate_dir` summary; a missing or
    ``None`` value fails."""
    out = {}
    for key, (op, limit) in bars.items():
        value = summary.get(key)
        out[key] = {"value": value, "op": op, "limit": limit,
                    "passed": value is not None and bool(OPS[op](value, limit))}
    return out


def task_of(policy_dir, task: str | None = None) -> Any:
    """The :class:`TaskSpec` of a policy folder or checkpoint (its config's env id), or of ``task``
    (a :data:`~wheelleg.envs.tasks.registry.TASKS` name) for a scripted baseline (``scripted:<name>``)."""
    if str(policy_dir).startswith(SCRIPTED):
        if task not in TASKS:
            raise ConfigError(f"a scripted policy needs --task, one of {sorted(TASKS)} (got {task!r})")
        return TASKS[task]
    config = yaml.safe_load(policy_files(policy_dir).config.read_text()) or {}
    if "env_id" not in config:
        raise ConfigError(f"{policy_dir}: its config.yml has no env_id")
    return by_env_id(config["env_id"])


def measure(policy_dir, episodes: int, seed: int, randomize: bool = False, trust_pickle: bool = False,
            task: str | None = None, env_kwargs: dict[str, Any] | None = None):
    """(summary, bar results) of a policy on its task's bar conditions (``env_kwargs`` on top: a
    scripted baseline's env, which has no config to take them from)."""
    spec = task_of(policy_dir, task)
    summary = evaluate_dir(policy_dir, episodes, seed, env_kwargs={**spec.bar_env_kwargs, **(env_kwargs or {})},
                           randomize=randomize, trust_pickle=trust_pickle,
                           task=task if str(policy_dir).startswith(SCRIPTED) else None)
    bars = dict(spec.bars)
    if randomize:  # the randomised bars replace the nominal ones they name (the success rate)
        bars.update(spec.randomized_bars)
    return summary, check_bars(summary, bars)


def training_minutes(run_dir: Path) -> dict[int, float]:
    """Env steps -> wall-clock minutes of training up to that row of ``progress.csv``, summed over
    the sessions of a resumed run (SB3's ``time/time_elapsed`` restarts with each)."""
    path = run_dir / "progress.csv"
    if not path.exists():
        return {}
    minutes, offset, last = {}, 0.0, 0.0
    for row in csv.DictReader(path.open()):
        if not row.get("time/total_timesteps") or not row.get("time/time_elapsed"):
            continue
        elapsed = float(row["time/time_elapsed"])
        if elapsed < last:  # a new session
            offset += last
        last = elapsed
        minutes[int(float(row["time/total_timesteps"]))] = (offset + elapsed) / 60
    return minutes


def minutes_at(minutes: dict[int, float], steps: int) -> float | None:
    """The training minutes of the first logged row at or past ``steps``."""
    later = [s for s in minutes if s >= steps]
    return minutes[min(later)] if later else None


def checkpoint_steps(folder: Path) -> int:
    return int(folder.name.split("_")[-2])


def sweep(run_dir, episodes: int, seed: int, every: int = 1, randomize: bool = False) -> list[dict[str, Any]]:
    """One row per checkpoint (every ``every``-th, ascending): steps, minutes, bar results."""
    run_dir = Path(run_dir)
    folders = sorted(run_folder.checkpoints_newest_first(run_dir / "checkpoints"), key=checkpoint_steps)
    folders = [f for f in folders if run_folder.incomplete_reason(f) is None][every - 1::every]
    if not folders:
        raise ConfigError(f"{run_dir}: no complete checkpoint under {run_dir / 'checkpoints'}")
    minutes = training_minutes(run_dir)
    rows = []
    for folder in folders:
        _, results = measure(folder, episodes, seed, randomize)
        steps = checkpoint_steps(folder)
        row = {"checkpoint": str(folder), "steps": steps, "minutes": minutes_at(minutes, steps),
               "passed": all(r["passed"] for r in results.values()), "bars": results}
        rows.append(row)
        print(_line(row), flush=True)
    return rows


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.3g}"


def _line(row) -> str:
    cells = "  ".join(f"{k} {_fmt(r['value'])}{'' if r['passed'] else '*'}" for k, r in row["bars"].items())
    when = "" if row["minutes"] is None else f" {row['minutes']:5.1f} min"
    return f"{row['steps']:>9}{when}  {'PASS' if row['passed'] else 'fail'}  {cells}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy_dir", help="a policy folder or checkpoint; a run folder with --checkpoints")
    parser.add_argument("--checkpoints", action="store_true", help="every checkpoint of the run folder")
    parser.add_argument("--every", type=int_flag(1), default=1, help="with --checkpoints: every K-th one")
    parser.add_argument("--episodes", type=int_flag(1), default=100, help="episodes, >= 1")
    parser.add_argument("--seed", type=seed_flag, default=1000, help="seed of episode 0")
    parser.add_argument("--randomize", action="store_true", help="on randomised robots: the randomised bars")
    parser.add_argument("--trust-pickle", action="store_true", help="allow SB3 pickle folders")
    parser.add_argument("--json", type=output_file, help="write the results here")
    parser.add_argument("--task", choices=sorted(TASKS), help="the task of a scripted:<name> baseline")
    parser.add_argument("--env-kwargs", type=json_object_flag, default=None,
                        help="JSON object of env kwargs over the bar conditions (a scripted baseline's env)")
    args = parser.parse_args(argv)
    try:
        if args.checkpoints:
            rows = sweep(args.policy_dir, args.episodes, args.seed, args.every, args.randomize)
            first = next((r for r in rows if r["passed"]), None)
            print("first checkpoint to pass every bar: " + ("none" if first is None else
                  f"{first['steps']} steps ({_fmt(first['minutes'])} min): {first['checkpoint']}"))
            result: Any = rows
        else:
            summary, results = measure(args.policy_dir, args.episodes, args.seed, args.randomize, args.trust_pickle,
                                       args.task, args.env_kwargs)
            print(f"{summary['env_id']}  {args.policy_dir}  {args.episodes} episodes from seed {args.seed}"
                  f"{'  randomised' if args.randomize else ''}  env_kwargs={json.dumps(summary['env_kwargs'])}")
            for key, r in results.items():
                print(f"  {key:<32} {_fmt(r['value']):>8} {r['op']:>2} {r['limit']:<8g} "
                      f"{'PASS' if r['passed'] else 'FAIL'}")
            print("all bars: " + ("PASS" if all(r["passed"] for r in results.values()) else "FAIL"))
            result = {"summary": summary, "bars": results}
    except run_folder.USER_ERRORS as exc:
        parser.error(str(exc))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
