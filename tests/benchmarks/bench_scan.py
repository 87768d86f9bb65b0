"""The height scan's cost under numba's two error models, in one run.

    .venv/bin/python tests/benchmarks/bench_scan.py [--calls 20000]

``ground_scan`` (the 165-point scan of Traverse's observation) as the package compiles it
(``envs/compiled.py``'s ``kernel``: numpy's error model), next to the same Python source compiled
with numba's default (Python's) error model, on a Traverse-v0 start with its box pool placed. Both
must return the same heights; the table gives µs per call, best of five.
"""

from __future__ import annotations

import argparse
import timeit

import gymnasium as gym
import numba
import numpy as np

import wheelleg  # noqa: F401
from wheelleg.envs.robot import terrain_map as T


def python_model():
    """ground_scan and the functions it calls, compiled with numba's default error model."""
    surface = numba.njit(T.surface_height.py_func)
    box_src = T.ground_height.py_func
    ground = numba.njit(type(box_src)(box_src.__code__, {**box_src.__globals__, "surface_height": surface}))
    scan_src = T.ground_scan.py_func
    return numba.njit(type(scan_src)(scan_src.__code__, {**scan_src.__globals__, "ground_height": ground}))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20000)
    args = parser.parse_args(argv)
    env = gym.make("WheelLeg/Traverse-v0")
    u = env.unwrapped
    rows = []
    for seed in range(3):
        env.reset(seed=seed)
        x, y = float(u.data.qpos[0]), float(u.data.qpos[1])
        boxes, (heights, geometry) = u._pool.active, u.terrain.surface_arrays
        outs = {}
        for name, f in (("numpy (the package's)", T.ground_scan), ("python (numba's default)", python_model())):
            out = np.empty(len(T.SCAN_POINTS))
            call = lambda: f(boxes, heights, geometry, x, y, 0.3, T.SCAN_POINTS, out)  # noqa: E731
            call()  # compile
            best = min(timeit.repeat(call, number=args.calls, repeat=5)) / args.calls
            outs[name] = out.copy()
            rows.append((seed, u._tile.type_name, len(boxes), name, best * 1e6))
        a, b = outs.values()
        assert np.array_equal(a, b), "the two error models must scan the same heights"
    print(f"ground_scan, {len(T.SCAN_POINTS)} points, best of 5 x {args.calls} calls")
    print(f"{'start':<18} {'boxes':>5}  {'error model':<26} {'us/call':>8}")
    for seed, tile, n, name, us in rows:
        print(f"{seed}: {tile:<15} {n:>5}  {name:<26} {us:8.2f}")


if __name__ == "__main__":
    main()
