"""Which leg motors are at their envelope, whether their legs follow their commands, and which action entries are pinned.

    python docs/envelope_motors.py runs/sc24/checkpoints/rl_model_900000_steps \
        --env-kwargs '{"step_height_range": [0.2, 0.2]}' --episodes 10 --seed 1000

``effort_at_limit_frac`` (a bar) counts the steps with any of the eight leg motors at its
envelope (``info["motor_load"]`` >= ``AT_LIMIT``). This splits that count by motor: the share of
the steps each screw and each RUPU drive is there, its mean load, and how far each leg's
measured (α, β) is from its command, mean over the steps (rad). A motor at its envelope for a
long stretch, with its leg off its command, holds a posture its motor cannot; one there in short
bursts, with the leg on its command, is an acceleration the dynamics limit let through. Then
the share of the steps each of the ten action entries is saturated (|a| >= 0.99, what
``action_saturation_frac`` averages over the entries) and its mean: an entry pinned at one end
for the whole episode is a joint or a wheel held at its limit. The
nominal robot unless ``--env-kwargs`` sets ``randomize``; episode i starts from seed ``--seed`` +
i (the bars' seeds).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import wheelleg  # noqa: F401 - registers the ids
from wheelleg.envs.robot.motors import AT_LIMIT, LEG_MOTORS
from wheelleg.training.evaluate import policy_callable
from wheelleg.training.metrics import SATURATED
from wheelleg.training.validation import int_flag, json_object_flag, seed_flag

LEGS = ("fl", "fr", "rl", "rr")
ACTION_NAMES = tuple(f"{q}_{leg}" for leg in LEGS for q in ("lift", "swing")) + ("diff_f", "diff_r")
"""The action's entries (the env's action table: lift and swing per leg, then the two differentials)."""


def envelope_by_motor(policy: str, env_kwargs: dict, episodes: int, seed: int) -> dict[str, np.ndarray]:
    """Per step of every episode: ``load`` (T, 8) leg-motor loads (4 screws, then 4 RUPU drives),
    ``error`` (T, 4, 2) |measured - commanded (α, β)|, rad, ``action`` (T, 10) the action sent, clipped."""
    act, env_id, kwargs = policy_callable(policy, None, env_kwargs)
    env = gym.make(f"wheelleg:{env_id}", **kwargs)
    load, error, actions = [], [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            action = act(obs)
            actions.append(np.clip(np.asarray(action, dtype=float), -1.0, 1.0))
            obs, _, terminated, truncated, info = env.step(action)
            load.append(np.asarray(info["motor_load"])[:LEG_MOTORS])
            error.append(np.abs(np.asarray(info["attitude"]) - np.asarray(info["attitude_cmd"])))
            done = terminated or truncated
    env.close()
    return {"load": np.array(load), "error": np.array(error), "action": np.array(actions)}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="a policy folder or checkpoint")
    parser.add_argument("--env-kwargs", type=json_object_flag, default={}, help="JSON object of env kwargs on top of the policy's")
    parser.add_argument("--episodes", type=int_flag(1), default=10)
    parser.add_argument("--seed", type=seed_flag, default=1000)
    args = parser.parse_args(argv)
    r = envelope_by_motor(args.policy, args.env_kwargs, args.episodes, args.seed)
    at = r["load"] >= AT_LIMIT
    print(f"{args.policy}: {len(at)} steps over {args.episodes} episodes from seed {args.seed}; "
          f"a leg motor at its envelope in {at.any(axis=1).mean():.3f} of them (effort_at_limit_frac)")
    print(f"  {'leg':4s} {'screw at env.':>14s} {'load':>6s} {'drive at env.':>14s} {'load':>6s} {'|α err|':>8s} {'|β err|':>8s}")
    for k, leg in enumerate(LEGS):
        screw, drive = k, 4 + k
        print(f"  {leg:4s} {at[:, screw].mean():14.3f} {r['load'][:, screw].mean():6.2f} {at[:, drive].mean():14.3f} "
              f"{r['load'][:, drive].mean():6.2f} {r['error'][:, k, 0].mean():8.3f} {r['error'][:, k, 1].mean():8.3f}")


    a = r["action"]
    print("  action entry      " + "".join(f"{n:>9s}" for n in ACTION_NAMES))
    print("  saturated share   " + "".join(f"{v:9.2f}" for v in (np.abs(a) >= SATURATED).mean(axis=0)))
    print("  mean              " + "".join(f"{v:9.2f}" for v in a.mean(axis=0)))


if __name__ == "__main__":
    main()
