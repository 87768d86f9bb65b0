"""Hyperparameters of the wheelleg tasks in RL Zoo's format, built from ``training/configs/*.yml``.

    python -m rl_zoo3.train --algo ppo --env WheelLeg/StepClimb-v0 --gym-packages wheelleg \\
        --conf-file wheelleg.training.rl_zoo

RL Zoo looks hyperparameters up by environment id in the file or module given by ``--conf-file``
(its own files know nothing of wheelleg); this module exposes ``hyperparams`` for both tasks, so
the numbers stay in one place. Keys only wheelleg's trainer knows (curriculum, evaluation and
checkpoint periods) are left out.
"""

from __future__ import annotations

from wheelleg.training.train import PPO_KEYS, TASKS, load_config

_ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", *PPO_KEYS)


def _zoo(task: str) -> dict:
    config = load_config(task)
    out = {k: config[k] for k in _ZOO_KEYS if k in config and config[k] not in (None, {})}
    out["n_timesteps"] = float(out["n_timesteps"])
    return config["env_id"], out


hyperparams = dict(_zoo(task) for task in TASKS)
