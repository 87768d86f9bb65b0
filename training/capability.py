"""The capability of a policy: the highest step a step-climbing one climbs with >= 90 % success,
and the success rate of a Traverse one per terrain type and level.

    python -m wheelleg.training.capability POLICY_DIR [--episodes 100] [--seed 5000]
        [--heights 0.10 0.12 ...] [--json OUT]
    python -m wheelleg.training.capability POLICY_DIR --task traverse [--episodes 5] [--seed 5000]
        [--levels 0 1 2] [--types flat stairs_up] [--command 1.0 0.0] [--heatmap OUT.png] [--json OUT]
    python -m wheelleg.training.capability scripted:terrain_drive --task traverse --env-kwargs '{"action_filter_hz": 4.0}'

``--env-kwargs`` (a JSON object) adds env kwargs to every height or cell, none of those it pins
(a scripted policy written for the action filter needs the filter; a policy folder's kwargs come
from its config, these on top).

Step climbing (:func:`step_capability`; a StepClimb policy, or a scripted one without ``--task``
or with ``--task step_climb``). For each step height (m, ascending) it runs ``--episodes``
episodes of StepClimb at exactly that height with :func:`wheelleg.training.evaluate.evaluate_dir`
(seeds ``seed`` .. ``seed + episodes - 1``: use seeds the policy was not trained on) and prints the
success rate. The capability is the
highest height at which the rate is at least ``--bar`` (0.9) and at every lower height tried.
Each height's row also has the means of the motion metrics (:data:`wheelleg.training.metrics.METRIC_KEYS`),
and its printed line the success, ``effort_at_limit_frac``, ``action_saturation_frac``,
``peak_wheel_force_weights`` and ``elec_energy_j``. ``POLICY_DIR`` may be ``scripted:stance_drive``
(the legs-locked baseline); a folder in SB3's pickle format needs ``--trust-pickle`` (see
:mod:`wheelleg.training.policy_io`). ``--bar`` is in (0, 1], heights in (0, 1] m, ``--episodes`` >= 1.

Terrain (:func:`terrain_capability`; a policy folder whose ``config.yml`` has ``env_id``
WheelLeg/Traverse-v0, or ``scripted:command_drive --task traverse``). For each terrain type
(``--types``, default all of the map's) and level (``--levels``, default all) it runs
``--episodes`` (default 5) episodes of Traverse pinned to that tile (``terrain_types=[type]``,
``start_level=level``, ``curriculum=False``) under one fixed command (``--command``: forward speed
m/s and yaw rate rad/s, default 1.0 0.0; no zero-command draws) and ``end_on_success``, and
prints a line per cell as it goes (success, speed and yaw-rate tracking RMS, the motion metrics
above), then the table of success rates, rows = types, columns = levels. ``--heatmap`` writes
that table as a PNG (cells annotated with the rate), ``--json`` the table and the per-cell rows
(success rate, mean return, ``speed_tracking_rms``, ``yaw_rate_tracking_rms`` and the motion
metrics' means). An unknown type, a level outside the map's 0 .. levels - 1, ``--episodes 0`` or
a non-finite command raise :class:`~wheelleg.training.validation.ConfigError` naming the argument
(exit status 2 on the command line). ``--heights``/``--bar`` belong to the step capability only,
``--levels``/``--types``/``--command``/``--heatmap`` to the terrain one only.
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
    json_object_flag, output_file, seed_flag

ENV_ID = TASKS["step_climb"].env_id
"""The one task with step heights."""
TERRAIN_ENV_ID = TASKS["traverse"].env_id
"""The one task with terrain types and levels."""
CAPABILITY_TASKS = ("step_climb", "traverse")
"""The tasks with a capability: ``--task`` of the command line."""
LINE_METRICS = {"effort_at_limit_frac": "at limit", "action_saturation_frac": "saturated",
                "peak_wheel_force_weights": "peak wheel/weight", "elec_energy_j": "elec J"}
"""The motion metrics of each height's printed line: key -> label."""
MAX_HEIGHT = 1.0
"""m: ten wheel radii, past anything the robot could climb; a larger value is a unit mistake."""
HEIGHTS = [0.10, 0.12, 0.14, 0.15, 0.16, 0.18, 0.20]
"""The step heights the command line tries by default, m."""


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.3g}"


def _extra_env_kwargs(env_kwargs, pinned: dict) -> dict:
    """``env_kwargs`` (the command line's ``--env-kwargs``) under the ``pinned`` ones a cell sets;
    a pinned key among them is a :class:`ConfigError` naming it (the cell would silently win)."""
    env_kwargs = dict(env_kwargs or {})
    clash = sorted(set(env_kwargs) & set(pinned))
    if clash:
        raise ConfigError(f"env_kwargs: {clash} are set by the capability itself for each cell")
    return {**env_kwargs, **pinned}


def step_capability(policy_dir, heights, episodes: int = 100, seed: int = 5000, bar: float = 0.9,
                    trust_pickle: bool = False, randomize: bool = False, env_kwargs=None):
    """(highest height passing the bar with every lower one, per-height rows); heights in m (each in
    (0, 1]), ``bar`` in (0, 1], ``episodes`` >= 1; ``ValueError`` otherwise. ``randomize``: on
    randomised robots (the env's ``randomize=True``); ``env_kwargs``: more env kwargs (a scripted
    policy's ``action_filter_hz``, say), none of those each height sets."""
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
        kwargs = _extra_env_kwargs(env_kwargs, {"step_height_range": [h, h], "randomize": bool(randomize)})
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


def _env_id_of(policy_dir, scripted_task: str | None) -> str | None:
    """The env id of a policy: its task's for a scripted one, else its folder's ``config.yml``'s."""
    if str(policy_dir).startswith(SCRIPTED):
        return TASKS[scripted_task].env_id if scripted_task in TASKS else None
    return (yaml.safe_load(policy_files(policy_dir).config.read_text()) or {}).get("env_id")


def tile_kwargs(terrain_type: str, level: int, command=(1.0, 0.0), randomize: bool = False) -> dict:
    """Traverse env kwargs of one capability cell: every episode on a ``terrain_type`` tile of
    ``level``, the curriculum off, one command (m/s, rad/s) held, ended at the crossing."""
    v, w = command
    return {"terrain_types": [terrain_type], "start_level": level, "curriculum": False, "speed_range": [v, v],
            "yaw_rate_range": [w, w], "zero_command_prob": 0.0, "end_on_success": True,
            "randomize": bool(randomize)}


def _map_params():
    from wheelleg.envs.robot.terrain_map import TerrainMapParams

    return TerrainMapParams()


def terrain_capability(policy_dir, episodes: int = 5, seed: int = 5000, levels=None, types=None,
                       command=(1.0, 0.0), trust_pickle: bool = False, randomize: bool = False,
                       heatmap=None, env_kwargs=None):
    """(table, per-cell rows) of a Traverse policy: ``table`` = ``{type: [success rate per level
    of levels]}`` (in the order given), each rate over ``episodes`` episodes (seeds ``seed`` ..)
    on that type's tile of that level under the fixed ``command`` (forward speed m/s, yaw rate
    rad/s); ``rows``: one dict per cell (``terrain_type``, ``level``, ``success_rate``,
    ``mean_return``, ``speed_tracking_rms``, ``yaw_rate_tracking_rms`` and the means of the motion
    metrics). ``levels``/``types`` default to all of the default map's; ``randomize``: on
    randomised robots; ``heatmap``: a PNG path for :func:`plot_heatmap`; ``env_kwargs``: more env
    kwargs, none of those each cell sets. A bad argument raises
    :class:`ConfigError` naming it, before anything runs."""
    check_int("episodes", episodes, 1)
    check_int("seed", seed, 0, SEED_MAX)
    params = _map_params()
    top = params.levels - 1
    levels = list(range(params.levels)) if levels is None else list(levels)
    types = list(params.types) if types is None else ([types] if isinstance(types, str) else list(types))
    if not levels:
        raise ConfigError("levels: give at least one terrain level")
    if not types:
        raise ConfigError("types: give at least one terrain type")
    levels = [check_int(f"levels[{i}]", v, 0, top) for i, v in enumerate(levels)]
    for i, name in enumerate(types):
        if name not in params.types:
            raise ConfigError(f"types[{i}] must be one of the map's terrain types {list(params.types)}, got {name!r}")
    for what, values in (("levels", levels), ("types", types)):
        if len(set(values)) != len(values):
            raise ConfigError(f"{what}: each may appear once, got {values!r}")
    if isinstance(command, (str, bytes)) or not hasattr(command, "__len__") or len(command) != 2:
        raise ConfigError(f"command must be (forward speed m/s, yaw rate rad/s), got {command!r}")
    v, w = (check_float(f"command[{i}]", c) for i, c in enumerate(command))
    if heatmap is not None and not Path(heatmap).parent.is_dir():
        raise ConfigError(f"heatmap: folder {Path(heatmap).parent} does not exist")
    scripted = str(policy_dir).startswith(SCRIPTED)
    env_id = _env_id_of(policy_dir, "traverse")
    if env_id != TERRAIN_ENV_ID:
        raise ConfigError(f"{policy_dir} is a policy for {env_id}; the terrain capability needs one for "
                          f"{TERRAIN_ENV_ID}")
    table: dict[str, list[float]] = {name: [] for name in types}
    rows = []
    cells, done = len(types) * len(levels), 0
    width = max(len(name) for name in types)
    for name in types:
        for level in levels:
            kwargs = _extra_env_kwargs(env_kwargs, tile_kwargs(name, level, (v, w), randomize))
            s = evaluate_dir(policy_dir, episodes, seed, env_kwargs=kwargs,
                             task="traverse" if scripted else None, trust_pickle=trust_pickle)
            table[name].append(s["success_rate"])
            rows.append({"terrain_type": name, "level": level, "success_rate": s["success_rate"],
                         "mean_return": s["mean_return"], "speed_tracking_rms": s["speed_tracking_rms"],
                         "yaw_rate_tracking_rms": s["yaw_rate_tracking_rms"], **{k: s[k] for k in METRIC_KEYS}})
            done += 1
            motion = "  ".join(f"{label} {_fmt(s[k])}" for k, label in LINE_METRICS.items())
            print(f"  [{done:>{len(str(cells))}}/{cells}] {name:<{width}}  level {level:>2}  success "
                  f"{s['success_rate']:.2f}  speed rms {_fmt(s['speed_tracking_rms'])} m/s  yaw rms "
                  f"{_fmt(s['yaw_rate_tracking_rms'])} rad/s  {motion}", flush=True)
    print_terrain_table(table, levels)
    if heatmap is not None:
        plot_heatmap(table, levels, heatmap, title=f"{policy_dir}\nsuccess at v = {v:g} m/s, w = {w:g} rad/s, "
                                                   f"{episodes} episodes per cell")
    return table, rows


def print_terrain_table(table: dict[str, list[float]], levels) -> None:
    """The success rates, rows = terrain types, columns = levels."""
    corner = "type \\ level"
    width = max([len(corner), *(len(name) for name in table)])
    print(f"{corner:<{width}}  " + " ".join(f"{lv:>4}" for lv in levels))
    for name, rates in table.items():
        print(f"{name:<{width}}  " + " ".join("n/a " if r is None else f"{r:4.2f}" for r in rates))


def plot_heatmap(table: dict[str, list[float]], levels, path, title: str = "") -> Path:
    """A PNG of the success rates (rows = terrain types, columns = levels, each cell annotated),
    drawn on its own :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot state)."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = list(table)
    rates = np.array([[np.nan if r is None else r for r in table[n]] for n in names], dtype=float)
    fig = Figure(figsize=(max(5.0, 2.8 + 0.55 * len(levels)), 1.8 + 0.4 * len(names)))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    image = ax.imshow(rates, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto")
    for i in range(len(names)):
        for j in range(len(levels)):
            r = rates[i, j]
            ax.text(j, i, "n/a" if np.isnan(r) else f"{r:.2f}", ha="center", va="center", fontsize=8,
                    color="black" if np.isnan(r) or 0.25 < r < 0.8 else "white")
    ax.set_xticks(range(len(levels)), [str(lv) for lv in levels])
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("terrain level")
    ax.set_ylabel("terrain type")
    if title:
        ax.set_title(title, fontsize=8)
    fig.colorbar(image, ax=ax, label="success rate")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy_dir")
    parser.add_argument("--task", choices=CAPABILITY_TASKS,
                        help="the task of a scripted:<name> policy (default step_climb); a policy folder's "
                             "comes from its config.yml")
    parser.add_argument("--episodes", type=int_flag(1), help="episodes per height (default 100) or per terrain "
                                                             "cell (default 5), >= 1")
    parser.add_argument("--seed", type=seed_flag, default=5000)
    parser.add_argument("--bar", type=float_flag(0, 1, lo_open=True), help="step: success rate in (0, 1] (0.9)")
    parser.add_argument("--heights", type=float_flag(0, MAX_HEIGHT, lo_open=True), nargs="+",
                        help=f"step: m, each in (0, {MAX_HEIGHT}] (default {' '.join(map(str, HEIGHTS))})")
    top = _map_params().levels - 1
    parser.add_argument("--levels", type=int_flag(0, top), nargs="+", help=f"terrain: levels, 0..{top} (default all)")
    parser.add_argument("--types", nargs="+", choices=_map_params().types, metavar="TYPE",
                        help=f"terrain: types, of {' '.join(_map_params().types)} (default all)")
    parser.add_argument("--command", type=float_flag(), nargs=2, metavar=("SPEED", "YAW_RATE"),
                        help="terrain: the fixed command, m/s and rad/s (default 1.0 0.0)")
    parser.add_argument("--heatmap", type=output_file, help="terrain: write the success table as a PNG here")
    parser.add_argument("--json", type=output_file)
    parser.add_argument("--trust-pickle", action="store_true",
                        help="allow SB3 model.zip/vecnormalize.pkl (unpickling runs code they carry)")
    parser.add_argument("--randomize", action="store_true", help="on randomised robots (seeded per episode)")
    parser.add_argument("--env-kwargs", type=json_object_flag, default=None,
                        help='more env kwargs as a JSON object, e.g. \'{"action_filter_hz": 4.0}\' for a '
                             'scripted policy written for the filter (a policy folder\'s come from its config)')
    args = parser.parse_args(argv)
    try:
        env_id = _env_id_of(args.policy_dir, args.task or "step_climb")
    except USER_ERRORS as exc:
        parser.error(str(exc))
    if args.task and TASKS[args.task].env_id != env_id:
        parser.error(f"--task {args.task} is {TASKS[args.task].env_id}, but {args.policy_dir} is a policy for "
                     f"{env_id} (a policy folder's task comes from its config.yml)")
    terrain = env_id == TERRAIN_ENV_ID
    other = ("heights", "bar") if terrain else ("levels", "types", "command", "heatmap")
    for flag in other:
        if getattr(args, flag) is not None:
            parser.error(f"--{flag} is for the {'step' if terrain else 'terrain'} capability, not the "
                         f"{'terrain' if terrain else 'step'} one of {args.policy_dir}")
    if terrain:
        _terrain_main(parser, args)
    else:
        _step_main(parser, args)


def _terrain_main(parser, args) -> None:
    episodes = 5 if args.episodes is None else args.episodes
    command = (1.0, 0.0) if args.command is None else tuple(args.command)
    print(f"{args.policy_dir}: {episodes} episodes per terrain cell from seed {args.seed}, command "
          f"{command[0]:g} m/s, {command[1]:g} rad/s{' (randomised robots)' if args.randomize else ''}")
    try:
        table, rows = terrain_capability(args.policy_dir, episodes, args.seed, args.levels, args.types, command,
                                         args.trust_pickle, args.randomize, args.heatmap, args.env_kwargs)
    except USER_ERRORS as exc:
        parser.error(str(exc))
    if args.json:
        levels = sorted({r["level"] for r in rows}, key=[r["level"] for r in rows].index)
        Path(args.json).write_text(json.dumps({"policy_dir": str(args.policy_dir), "episodes": episodes,
                                               "randomize": args.randomize, "seed": args.seed,
                                               "command": list(command), "levels": levels,
                                               "success_by_type": table, "cells": rows}, indent=2))


def _step_main(parser, args) -> None:
    episodes = 100 if args.episodes is None else args.episodes
    bar = 0.9 if args.bar is None else args.bar
    heights = HEIGHTS if args.heights is None else args.heights
    print(f"{args.policy_dir}: {episodes} episodes per height from seed {args.seed}"
          f"{' (randomised robots)' if args.randomize else ''}")
    try:
        best, rows = step_capability(args.policy_dir, heights, episodes, args.seed, bar,
                                     args.trust_pickle, args.randomize, args.env_kwargs)
    except USER_ERRORS as exc:
        parser.error(str(exc))
    from wheelleg.envs.robot.params import RobotParams

    radius = RobotParams().wheel.radius
    print(f"highest step with >= {bar:.0%} success: {best:.3f} m = {best / radius:.2f} wheel radii")
    if args.json:
        Path(args.json).write_text(json.dumps({"policy_dir": str(args.policy_dir), "episodes": episodes,
                                               "randomize": args.randomize,
                                               "seed": args.seed, "bar": bar, "highest_step_m": best,
                                               "highest_step_wheel_radii": best / radius, "heights": rows},
                                              indent=2))


if __name__ == "__main__":
    main(sys.argv[1:])
