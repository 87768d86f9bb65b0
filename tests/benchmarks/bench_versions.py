"""Steps per second of this working tree next to another revision of wheelleg, and Ant-v5, in one run.

    .venv/bin/python tests/benchmarks/bench_versions.py [--rev HEAD~1] [--steps 3000] [--rounds 3]

A script, not a test: a change that must not cost speed is checked with it. The revision is
exported with ``git archive`` into a temporary folder that is put first on ``sys.path`` of its
benchmark processes, so both trees run on the same interpreter and packages. Each round runs
``bench_env.py`` once for each tree, alternating, each in a fresh process; the table gives the best
steps/s of each environment over the rounds, and the ratio of each to Ant-v5 measured in the same
process.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "tests" / "benchmarks" / "bench_env.py"
ROW = re.compile(r"^(Ant-v5|WheelLeg/\S+)\s+\S+\s+(\d+)\s")


def bench(pythonpath: str | None, steps: int) -> dict[str, float]:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    out = subprocess.run([sys.executable, str(BENCH), "--steps", str(steps), "--repeats", "1"], env=env,
                         capture_output=True, text=True, check=True, cwd=tempfile.gettempdir()).stdout
    return {m.group(1): float(m.group(2)) for m in map(ROW.match, out.splitlines()) if m}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rev", default="HEAD", help="git revision to compare with (default HEAD)")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "wheelleg"
        tree.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.rev], capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
        best: dict[str, dict[str, tuple[float, float]]] = {"this tree": {}, args.rev: {}}
        for _ in range(args.rounds):
            for label, path in (("this tree", None), (args.rev, tmp)):
                r = bench(path, args.steps)
                for key, sps in r.items():
                    if sps > best[label].get(key, (0.0, 0.0))[0]:
                        best[label][key] = (sps, sps / r["Ant-v5"])
    print(f"{args.steps} steps per run, best of {args.rounds} alternating runs per tree")
    print(f"{'environment':<24} {'this tree steps/s':>18} {'vs Ant':>7} {args.rev + ' steps/s':>18} {'vs Ant':>7}")
    for key in best["this tree"]:
        a, b = best["this tree"][key], best[args.rev].get(key, (float("nan"),) * 2)
        print(f"{key:<24} {a[0]:18.0f} {a[1]:7.2f} {b[0]:18.0f} {b[1]:7.2f}")


if __name__ == "__main__":
    main()
