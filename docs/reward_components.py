"""What a policy is paid for: each reward term's sum per episode (``info["reward_<name>"]``), mean
over episodes, with the charges at their full weights (the cost ramp's end).

    python docs/reward_components.py scripted:command_drive --task traverse \
        --env-kwargs '{"start_level": 5, "curriculum": false}' --config runs/traverse_s0 --episodes 3
    python docs/reward_components.py runs/traverse_s0/checkpoints/rl_model_600000_steps \
        --env-kwargs '{"start_level": 5, "curriculum": false}' --episodes 3

The env kwargs are the policy's run's (``--config RUN`` for a scripted policy: that run's reward
weights), then ``--env-kwargs``; the nominal robot unless they set ``randomize``. Episode i starts
from seed ``--seed`` + i. Prints the terms from the most negative to the most positive, then the total.
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import gymnasium as gym
import yaml

import wheelleg  # noqa: F401 - registers the ids
from wheelleg.training.evaluate import policy_callable
from wheelleg.training.validation import int_flag, json_object_flag, seed_flag


def components(policy: str, task: str | None, env_kwargs: dict, episodes: int, seed: int) -> dict[str, float]:
    """{term: mean over episodes of its per-episode sum}, with ``"total"``."""
    act, env_id, kwargs = policy_callable(policy, task, env_kwargs)
    env = gym.make(f"wheelleg:{env_id}", **kwargs)
    sums: collections.Counter = collections.Counter()
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            for key, value in info.items():
                if key.startswith("reward_"):
                    sums[key[len("reward_"):]] += value / episodes
            sums["total"] += reward / episodes
            done = terminated or truncated
    env.close()
    return dict(sums)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="a policy folder or checkpoint, or scripted:<name> with --task")
    parser.add_argument("--task", help="the task of a scripted policy")
    parser.add_argument("--config", type=Path, help="a run folder whose env kwargs a scripted policy runs with")
    parser.add_argument("--env-kwargs", type=json_object_flag, default={}, help="JSON object of env kwargs on top")
    parser.add_argument("--episodes", type=int_flag(1), default=3)
    parser.add_argument("--seed", type=seed_flag, default=7000)
    args = parser.parse_args(argv)
    extra = args.env_kwargs
    base = {}
    if args.config is not None:
        config = args.config / "config.yml"
        if not config.is_file():
            parser.error(f"--config: no config.yml in {args.config}")
        base = dict(yaml.safe_load(config.read_text()).get("env_kwargs") or {})
        base.pop("randomize", None)  # the nominal robot, as for a saved policy, unless --env-kwargs asks
    sums = components(args.policy, args.task, {**base, **extra}, args.episodes, args.seed)
    total = sums.pop("total")
    for name, value in sorted(sums.items(), key=lambda kv: kv[1]):
        if value:
            print(f"  {name:24s} {value:9.2f}")
    print(f"  {'total':24s} {total:9.2f}   (mean of {args.episodes} episodes from seed {args.seed})")


if __name__ == "__main__":
    main()
