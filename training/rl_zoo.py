"""Hyperparameters of the wheelleg tasks in RL Zoo's format, built from ``training/configs/*.yml``.

    python -m rl_zoo3.train --algo ppo --env WheelLeg/StepClimb-v0 --gym-packages wheelleg

RL Zoo looks hyperparameters up by environment id in its own ``hyperparams/ppo.yml``, which knows
nothing of wheelleg (it would fall back to its generic ``default`` entry). When ``wheelleg`` is
imported by RL Zoo (``--gym-packages wheelleg``), :func:`install` points RL Zoo at this module for
the wheelleg ids, as if ``--conf-file wheelleg.training.rl_zoo`` had been given; an explicit
``--conf-file`` still wins. The numbers stay in one place: this module exposes ``hyperparams`` for
both tasks from the YAML configs. Keys only wheelleg's trainer knows (curriculum, evaluation and
checkpoint periods) are left out.
"""

from __future__ import annotations

from pathlib import Path

from wheelleg.envs.tasks.registry import TASKS
from wheelleg.training.train import PPO_KEYS, load_config

_ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", *PPO_KEYS)


def _zoo(task: str) -> tuple[str, dict]:
    config = load_config(task)
    out = {k: config[k] for k in _ZOO_KEYS if k in config and config[k] not in (None, {})}
    out["n_timesteps"] = float(out["n_timesteps"])
    return config["env_id"], out


hyperparams = dict(_zoo(task) for task in TASKS)
"""Env id -> RL Zoo hyperparameters, one entry per task of :data:`wheelleg.envs.tasks.registry.TASKS`."""


def install() -> None:
    """Make RL Zoo's PPO read these hyperparameters for the wheelleg ids unless ``--conf-file`` is given.

    Called by ``import wheelleg`` when RL Zoo is already loaded; idempotent.
    """
    import rl_zoo3
    from rl_zoo3.exp_manager import ExperimentManager

    original = ExperimentManager.read_hyperparameters
    if getattr(original, "_wheelleg", False):
        return
    zoo_root = Path(rl_zoo3.__file__).resolve().parent.parent

    def read_hyperparameters(self):
        config = Path(self.config).resolve()
        zoo_default = config.name == f"{self.algo}.yml" and config.is_relative_to(zoo_root)
        if self.algo == "ppo" and zoo_default and self.env_name.gym_id in hyperparams:
            self.config = __name__
        return original(self)

    read_hyperparameters._wheelleg = True
    ExperimentManager.read_hyperparameters = read_hyperparameters
