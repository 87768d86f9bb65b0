"""Traverse's terrain curriculum over training: the workers' mean level against environment steps, one line per run.

    python docs/traverse_levels.py runs/traverse_s0_scratch runs/traverse_ws1 runs/traverse_s0 \
        [--labels ...] [--out docs/figures/traverse_levels.png]

Reads each run's ``progress.csv`` (``curriculum/terrain_level_mean``, logged at each rollout's
end) and draws its mean over a window of rollouts (``--window``, the raw value jumps by 0.25 each
time one of four workers moves a level).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

KEY = "curriculum/terrain_level_mean"


def levels(run: Path) -> tuple[np.ndarray, np.ndarray]:
    """(environment steps, mean level) of a run folder's ``progress.csv``."""
    with (run / "progress.csv").open() as fh:
        rows = [(float(r["time/total_timesteps"]), float(r[KEY])) for r in csv.DictReader(fh) if r.get(KEY)]
    if not rows:
        raise SystemExit(f"{run}: no {KEY} in progress.csv (not a Traverse run?)")
    return np.array(rows).T


def main(argv=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--labels", nargs="+", help="one per run (default: the folder names)")
    parser.add_argument("--window", type=int, default=10, help="rollouts averaged per point")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/traverse_levels.png"))
    args = parser.parse_args(argv)
    labels = args.labels or [r.name for r in args.runs]
    if len(labels) != len(args.runs):
        parser.error(f"--labels: {len(labels)} labels for {len(args.runs)} runs")
    if args.window < 1:
        parser.error(f"--window must be >= 1, got {args.window}")
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for run, label in zip(args.runs, labels):
        steps, level = levels(run)
        k = min(args.window, len(level))
        smooth = np.convolve(level, np.ones(k) / k, mode="valid")
        ax.plot(steps[k - 1:] / 1e6, smooth, label=label)
    ax.set_xlabel("environment steps (millions)")
    ax.set_ylabel("mean terrain level of the workers")
    ax.set_ylim(-0.2, 9.2)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
