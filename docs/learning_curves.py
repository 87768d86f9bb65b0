"""Learning curves of several runs side by side: one panel per logged key, one line per run.

    python docs/learning_curves.py runs/traverse_s0_scratch runs/traverse_ws1 runs/traverse_s0 \
        --keys curriculum/terrain_level_mean --out docs/figures/traverse_levels.png
    python docs/learning_curves.py runs/step_climb_rllib_s0 runs/sc6 --labels RLlib SB3 \
        --keys rollout/success_rate curriculum/step_height_max_m --x minutes --out docs/figures/rllib_vs_sb3.png

Reads each run folder's ``progress.csv`` (SB3's and the RLlib trainer's share the key names) and
draws each key's mean over a window of rows (``--window``: Traverse's level jumps by 0.25 each time
one of four workers moves), against environment steps or, with ``--x minutes``, against the wall
clock of the run's sessions (``time/time_elapsed``, restarted by each resumed session: the
sessions are laid end to end).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

LABELS = {"curriculum/terrain_level_mean": "mean terrain level of the workers",
          "curriculum/step_height_max_m": "curriculum's top step height (m)",
          "rollout/success_rate": "success rate (last 100 episodes)",
          "rollout/ep_rew_mean": "mean episode return"}


def series(run: Path, key: str, x: str = "steps") -> tuple[np.ndarray, np.ndarray]:
    """(x, value) of ``key`` in a run folder's ``progress.csv``; x in millions of environment steps
    or in minutes."""
    clock = "time/total_timesteps" if x == "steps" else "time/time_elapsed"
    with (run / "progress.csv").open() as fh:
        rows = [r for r in csv.DictReader(fh) if r.get(key) and r.get(clock)]
    if not rows:
        raise SystemExit(f"{run}: no rows with both {key} and {clock} in progress.csv")
    values = np.array([float(r[key]) for r in rows])
    if x == "steps":
        return np.array([float(r["time/total_timesteps"]) for r in rows]) / 1e6, values
    elapsed = np.array([float(r["time/time_elapsed"]) for r in rows])
    # a resumed session starts its clock at 0 again: lay the sessions end to end
    offset = np.concatenate([[0.0], np.cumsum(np.where(np.diff(elapsed) < 0, elapsed[:-1], 0.0))])
    return (elapsed + offset) / 60, values


def main(argv=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--labels", nargs="+", help="one per run (default: the folder names)")
    parser.add_argument("--keys", nargs="+", default=["rollout/success_rate"], help="progress.csv columns, one panel each")
    parser.add_argument("--x", choices=("steps", "minutes"), default="steps")
    parser.add_argument("--window", type=int, default=10, help="rows averaged per point")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/learning_curves.png"))
    args = parser.parse_args(argv)
    labels = args.labels or [r.name for r in args.runs]
    if len(labels) != len(args.runs):
        parser.error(f"--labels: {len(labels)} labels for {len(args.runs)} runs")
    if args.window < 1:
        parser.error(f"--window must be >= 1, got {args.window}")
    missing = [r for r in args.runs if not (r / "progress.csv").is_file()]
    if missing:
        parser.error(f"runs: no progress.csv in {', '.join(map(str, missing))}")
    fig, axes = plt.subplots(len(args.keys), 1, figsize=(7, 3.2 * len(args.keys)), sharex=True, squeeze=False)
    for ax, key in zip(axes[:, 0], args.keys):
        for run, label in zip(args.runs, labels):
            x, value = series(run, key, args.x)
            k = min(args.window, len(value))
            ax.plot(x[k - 1:], np.convolve(value, np.ones(k) / k, mode="valid"), label=label)
        ax.set_ylabel(LABELS.get(key, key), fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel("environment steps (millions)" if args.x == "steps" else "wall-clock minutes")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
