"""Record (or compare) a seeded trace of every registered task: observations, rewards and every
numeric entry of ``info`` (the ``reward_<name>`` terms, the motor and wheel readings the motion
metrics use) over N steps of seeded random actions, nominal and randomised.

    python tests/benchmarks/trace_env.py --steps 600 --out trace.npz         # record
    python tests/benchmarks/trace_env.py --steps 600 --compare trace.npz     # compare, print max |diff|

Refactors that must not change behaviour are checked with it: record on the old code, compare on
the new one (bit for bit, or the largest difference printed).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

IDS = ("WheelLeg/StepClimb-v0", "WheelLeg/Turn-v0", "WheelLeg/Traverse-v0")


def trace(env_id: str, steps: int, seed: int = 123, **kwargs) -> dict[str, np.ndarray]:
    env = gym.make(f"wheelleg:{env_id}", **kwargs)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out: dict[str, list] = {"obs": [obs], "reward": [], "terminated": []}
    episode = 0
    for _ in range(steps):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out["obs"].append(obs)
        out["reward"].append(r)
        out["terminated"].append(term or trunc)
        for k, v in info.items():
            if isinstance(v, (bool, int, float, np.ndarray, np.number)):  # not the terrain's name
                out.setdefault(f"info_{k}", []).append(np.asarray(v, dtype=float))
        if term or trunc:
            episode += 1
            obs, _ = env.reset(seed=seed + episode)
            out["obs"].append(obs)
    env.close()
    # an entry missing from some steps (the episode-end ones) is kept as the steps that had it
    return {k: np.asarray(v, dtype=float) for k, v in out.items() if len({np.shape(x) for x in v}) <= 1}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=600)
    p.add_argument("--out")
    p.add_argument("--compare")
    args = p.parse_args()
    result = {}
    for env_id in IDS:
        for label, kwargs in (("", {}), (" randomized", {"randomize": True})):
            for k, v in trace(env_id, args.steps, **kwargs).items():
                result[f"{env_id}{label}:{k}"] = v
    if args.out:
        np.savez(args.out, **result)
        print(f"wrote {args.out}")
    if args.compare:
        ref = np.load(args.compare)
        worst = 0.0
        for k in sorted(set(ref.files) | set(result)):
            if k not in ref.files or k not in result:
                print(f"{k:<50} only in {'new' if k in result else 'reference'}")
                continue
            a, b = ref[k], result[k]
            if a.shape != b.shape:
                print(f"{k:<50} shape {a.shape} vs {b.shape}")
                worst = np.inf
                continue
            d = float(np.max(np.abs(a - b))) if a.size else 0.0
            worst = max(worst, d)
            print(f"{k:<50} max |diff| {d:.3g}{'  (bit for bit)' if np.array_equal(a, b) else ''}")
        print(f"largest difference: {worst:.3g}")


if __name__ == "__main__":
    main()
