"""Record (or compare) a seeded trace of every registered task: observations, rewards and every
``reward_<name>`` of ``info`` over N steps of seeded random actions.

    python tests/benchmarks/trace_env.py --steps 600 --out trace.npz         # record
    python tests/benchmarks/trace_env.py --steps 600 --compare trace.npz     # compare, print max |diff|

Refactors that must not change behaviour are checked with it: record on the old code, compare on
the new one (bit for bit, or the largest difference printed).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

IDS = ("WheelLeg/StepClimb-v0", "WheelLeg/Turn-v0")


def trace(env_id: str, steps: int, seed: int = 123) -> dict[str, np.ndarray]:
    env = gym.make(f"wheelleg:{env_id}")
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
            if k.startswith("reward_"):
                out.setdefault(k, []).append(v)
        if term or trunc:
            episode += 1
            obs, _ = env.reset(seed=seed + episode)
            out["obs"].append(obs)
    env.close()
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=600)
    p.add_argument("--out")
    p.add_argument("--compare")
    args = p.parse_args()
    result = {}
    for env_id in IDS:
        for k, v in trace(env_id, args.steps).items():
            result[f"{env_id}:{k}"] = v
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
