"""The Gymnasium environments (``base`` and one module per task) and the task registry (``registry``)."""

from wheelleg.envs.tasks.registry import TASKS, TaskSpec, by_env_id

__all__ = ["TASKS", "TaskSpec", "by_env_id"]
