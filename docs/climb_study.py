"""How much grip does a slow climb of a 0.20 m step need, and where does the scripted one fail?

``python docs/climb_study.py`` prints, per tyre/ground friction, every other randomisation off:

- ``roll up``: the share of episodes in which the front wheels, driven into the step's face at
  0.3 of full speed with the rear wheels swung forward (most of the weight on them, the front
  wheels half forward), roll up the face and past the edge (the first phase of session 14's
  first GentleClimb);
- ``gentle climb``: the share in which ``scripted:gentle_climb`` (which lifts the front wheels
  over instead) ends on top, and the phase the others were in at the time limit.

    python docs/climb_study.py [--frictions 0.4 0.5 ...] [--episodes 5] [--seed 1000]

The randomised friction is U(0.4, 1.25): the share of its draws below a friction f is
(f - 0.4) / 0.85.

``python docs/climb_study.py --failures 100`` runs ``scripted:gentle_climb`` on that many fully
randomised episodes (seeds from ``--seed``) and prints each failed one: its draw (friction,
payload, latency), whether it fell, its last phase, the trunk's pitch and roll and each wheel
centre's x past the edge and height at the end. ``--policy-kwargs '{"leg_rate": 0.045}'`` (JSON)
runs a variant of the script in either mode.
"""

from __future__ import annotations

import argparse
from collections import Counter

import gymnasium as gym
import numpy as np

import wheelleg  # noqa: F401  (registers the ids)
from wheelleg.envs.robot.sensing import BASE_OBS_SIZE
from wheelleg.policies.scripted import GentleClimb
from wheelleg.training.validation import json_object_flag

FRICTION_ONLY = {"payload_kg": (0.0, 0.0), "payload_offset_m": 0.0, "link_mass_scale": (1.0, 1.0),
                 "motor_strength": (1.0, 1.0), "latency_s": (0.0, 0.0), "push_speed_m_s": 0.0, "noise_scale": 0.0}
ROLL_UP = np.array([0.0, 0.5, 0.0, 0.5, -0.5, 0.9, -0.5, 0.9, 0.3, 0.3], dtype=np.float32)
"""(lift, swing) per leg fl, fr, rl, rr, then the two differentials."""


def episode(env, seed: int, policy=None) -> tuple[bool, dict, str]:
    """(front wheels past the edge at some step, the last step's info, the policy's last phase) of
    one episode of ``policy`` (None: the fixed ``ROLL_UP``); the env is left at its last state."""
    obs, _ = env.reset(seed=seed)
    done, past = False, False
    while not done:
        action = ROLL_UP if policy is None else policy.action_for(obs, 0, False)
        obs, _, terminated, truncated, info = env.step(action)
        past = past or obs[BASE_OBS_SIZE + 1] < -0.02
        done = terminated or truncated
    return past, info, policy.phase(obs) if policy is not None else ""


def failures(n: int, seed: int, height: float, kwargs: dict) -> None:
    env = gym.make("WheelLeg/StepClimb-v0", step_height_range=(height, height), action_filter_hz=4.0, randomize=True)
    e = env.unwrapped
    print(f"{'seed':>5} {'friction':>8} {'payload':>7} {'latency':>7} {'fell':>5} {'phase':>9} {'pitch':>6} {'roll':>5}"
          "  wheel x past the edge (fl fr rl rr) / height, m")
    lost = 0
    for k in range(n):
        _, info, phase = episode(env, seed + k, GentleClimb(**kwargs))
        if info["is_success"]:
            continue
        lost += 1
        draw, q = e._randomizer.draw, e.data.qpos[3:7]
        pitch = np.degrees(np.arcsin(np.clip(2 * (q[0] * q[2] - q[3] * q[1]), -1, 1)))  # + nose down
        roll = np.degrees(np.arctan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] ** 2 + q[2] ** 2)))
        wheels = e.data.site_xpos[e.robot.site_p]
        print(f"{seed + k:5d} {draw.friction:8.2f} {draw.payload_kg:+7.1f} {draw.latency_substeps:7d} "
              f"{str(info['fell']):>5} {phase:>9} {pitch:+6.0f} {roll:+5.0f}  "
              + " ".join(f"{x:+.2f}" for x in wheels[:, 0] - e.step_edge_x) + " / "
              + " ".join(f"{z:.2f}" for z in wheels[:, 2]), flush=True)
    env.close()
    print(f"{n - lost} of {n} climbed")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frictions", type=float, nargs="+", default=[0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.25])
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--height", type=float, default=0.2, help="step height, m")
    parser.add_argument("--failures", type=int, metavar="N", help="list the failures of N randomised episodes")
    parser.add_argument("--policy-kwargs", type=json_object_flag, default={}, help="JSON object of GentleClimb kwargs")
    args = parser.parse_args(argv)
    if args.failures:
        failures(args.failures, args.seed, args.height, args.policy_kwargs)
        return
    print(f"{'friction':>8} {'roll up':>8} {'gentle climb':>13}  phase at the end of the failed climbs")
    for mu in args.frictions:
        env = gym.make("WheelLeg/StepClimb-v0", step_height_range=(args.height, args.height), action_filter_hz=4.0,
                       randomize={**FRICTION_ONLY, "friction": (mu, mu)})
        rolled = sum(episode(env, args.seed + k)[0] for k in range(args.episodes))
        wins, stuck = 0, Counter()
        for k in range(args.episodes):
            _, info, phase = episode(env, args.seed + k, GentleClimb(**args.policy_kwargs))
            wins += bool(info["is_success"])
            if not info["is_success"]:
                stuck["fell" if info["fell"] else phase] += 1
        env.close()
        n = args.episodes
        print(f"{mu:8.2f} {rolled / n:8.0%} {wins / n:13.0%}  {dict(stuck) or ''}", flush=True)


if __name__ == "__main__":
    main()
