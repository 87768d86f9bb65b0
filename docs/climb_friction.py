"""How much grip does the slow scripted climb need? Success of ``scripted:gentle_climb`` at 0.20 m
per tyre/ground friction, every other randomisation off.

    python docs/climb_friction.py [--frictions 0.4 0.5 ...] [--episodes 5] [--seed 1000]

Prints, per friction coefficient, the share of episodes whose robot ended on top of the step and
the phase the others were still in at the time limit. The step's randomised friction is
U(0.4, 1.25): the share of its draws below a friction is (friction - 0.4) / 0.85.
"""

from __future__ import annotations

import argparse
from collections import Counter

import gymnasium as gym

import wheelleg  # noqa: F401  (registers the ids)
from wheelleg.policies.scripted import GentleClimb

FRICTION_ONLY = {"payload_kg": (0.0, 0.0), "payload_offset_m": 0.0, "link_mass_scale": (1.0, 1.0),
                 "motor_strength": (1.0, 1.0), "latency_s": (0.0, 0.0), "push_speed_m_s": 0.0, "noise_scale": 0.0}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frictions", type=float, nargs="+", default=[0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.25])
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--height", type=float, default=0.2, help="step height, m")
    args = parser.parse_args(argv)
    print(f"{'friction':>8} {'success':>8}  phase at the end of the failed episodes")
    for mu in args.frictions:
        env = gym.make("WheelLeg/StepClimb-v0", step_height_range=(args.height, args.height), action_filter_hz=4.0,
                       randomize={**FRICTION_ONLY, "friction": (mu, mu)})
        wins, stuck = 0, Counter()
        for ep in range(args.episodes):
            policy = GentleClimb()
            obs, _ = env.reset(seed=args.seed + ep)
            done = False
            while not done:
                obs, _, terminated, truncated, info = env.step(policy.action_for(obs, 0, False))
                done = terminated or truncated
            if info["is_success"]:
                wins += 1
            else:
                stuck["fell" if info["fell"] else policy.phase(obs)] += 1
        env.close()
        print(f"{mu:8.2f} {wins / args.episodes:8.0%}  {dict(stuck) or ''}", flush=True)


if __name__ == "__main__":
    main()
