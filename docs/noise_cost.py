"""What PPO's exploration noise costs a policy: its return, its time at the motors' envelope and its
episode length with the Gaussian's mean, and with actions sampled at given standard deviations.

    python docs/noise_cost.py runs/traverse_s1/checkpoints/rl_model_200000_steps \
        --env-kwargs '{"start_level": 5, "curriculum": false}' --randomize --log-std -1.6 -2.3 -3.0

The training sees the sampled actions, the bars the mean. The rows: the mean, the policy's own
(state-independent) std (its mean over the entries is printed), then the policy's ``log_std``
replaced by each ``--log-std`` in turn (the same for every action entry); episode i
of each row starts from seed ``--seed`` + i, so the rows meet the same tiles and robots.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch as th

import wheelleg  # noqa: F401 - registers the ids
from wheelleg.training.evaluate import load_policy
from wheelleg.training.metrics import effort_at_limit_frac
from wheelleg.training.validation import int_flag, json_object_flag, seed_flag


def noise_row(policy_dir: str, env_kwargs: dict, log_std, episodes: int, seed: int) -> dict:
    """Means over the episodes: return, share of steps at the envelope, length (steps). ``log_std``
    None: the mean action; "own": sampled with the policy's own std."""
    policy, venv, _, _ = load_policy(policy_dir, env_kwargs)
    if log_std not in (None, "own"):
        with th.no_grad():
            policy.log_std[:] = log_std
    returns, envelope, lengths = [], [], []
    for i in range(episodes):
        venv.seed(seed + i)
        obs = venv.reset()
        total, loads = 0.0, []
        while True:
            action, _ = policy.predict(obs, deterministic=log_std is None)
            obs, reward, done, info = venv.step(action)
            total += float(reward[0])
            loads.append(info[0]["motor_load"])
            if done[0]:
                break
        returns.append(total)
        envelope.append(effort_at_limit_frac(np.array(loads)))
        lengths.append(len(loads))
    venv.close()
    return {"return": float(np.mean(returns)), "effort_at_limit_frac": float(np.mean(envelope)),
            "length": float(np.mean(lengths))}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="a policy folder or checkpoint")
    parser.add_argument("--env-kwargs", type=json_object_flag, default={}, help="JSON object of env kwargs on top of the policy's")
    parser.add_argument("--randomize", action="store_true", help="randomised robots (the training's), else nominal")
    parser.add_argument("--log-std", type=float, nargs="+", default=[-1.6, -2.3, -3.0])
    parser.add_argument("--episodes", type=int_flag(1), default=6)
    parser.add_argument("--seed", type=seed_flag, default=3000)
    args = parser.parse_args(argv)
    kwargs = {**args.env_kwargs, "randomize": args.randomize}
    print(f"{args.policy}, {args.episodes} episodes from seed {args.seed}, {'randomised' if args.randomize else 'nominal'}")
    print(f"  {'actions':>18s} {'return':>8s} {'at envelope':>12s} {'length':>7s}")
    own = load_policy(args.policy, kwargs)[0].log_std.detach().numpy()
    for log_std in (None, "own", *args.log_std):
        row = noise_row(args.policy, kwargs, log_std, args.episodes, args.seed)
        label = ("mean" if log_std is None else f"own std {np.exp(own).mean():.3f}" if log_std == "own"
                 else f"std {np.exp(log_std):.3f}")
        print(f"  {label:>18s} {row['return']:8.1f} {row['effort_at_limit_frac']:12.3f} {row['length']:7.0f}")


if __name__ == "__main__":
    main()
