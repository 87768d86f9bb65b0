"""The one registry of wheelleg tasks: what ids, training configs, evaluation and tests read.

Adding a task means writing its module under ``envs/tasks/`` and adding one :class:`TaskSpec` to
:data:`TASKS`; ``import wheelleg`` registers its Gymnasium id, ``training.train --task <name>``
reads ``training/configs/<name>.yml``, ``training.evaluate`` summarises the ``episode_metrics``,
and the parametrised tests in ``tests/test_envs.py`` cover it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

from wheelleg.envs.robot.params import RobotParams, SimParams

REDUCTIONS = ("last", "mean", "mean_abs", "max", "max_abs", "rms")
"""How an episode's per-step ``info`` values become one number (see :attr:`TaskSpec.episode_metrics`)."""


@dataclass(frozen=True)
class TaskSpec:
    """One task: its names, its episode length and what its evaluation reports."""

    name: str
    """Short name: the ``--task`` of the CLIs and the config file ``training/configs/<name>.yml``."""
    env_id: str
    """Gymnasium id, ``WheelLeg/<Name>-v<N>``."""
    entry_point: str
    """``module:Class`` of the environment."""
    episode_seconds: float
    """Time limit of an episode, s (``max_episode_steps`` = this over the control period)."""
    episode_metrics: Mapping[str, str | tuple[str, str]] = field(default_factory=dict)
    """Metric name -> reduction over the episode's steps of the ``info`` entry of that name (one of
    :data:`REDUCTIONS`), or -> ``(info key, reduction)`` to read another entry; ``evaluate`` reports
    each per episode and as the mean over episodes (:meth:`metric_sources` resolves them)."""
    success_by: Mapping[str, tuple[str, str]] = field(default_factory=dict)
    """Summary key -> (group ``info`` key, index ``info`` key): ``evaluate`` reports the success
    rate per group and index as ``{group: [rate at index 0, 1, ...]}`` (None where no episode ran),
    from the info of each episode's last step (Traverse: ``success_by_type`` per terrain level)."""
    curriculum_state: tuple[str, ...] = ()
    """Env attributes that hold a curriculum's per-env state (with a ``set_<name>`` method): the
    training logs their mean as ``curriculum/<name>_mean``, saves them in its checkpoints and sets
    them back on resume."""
    best_success: tuple[str, str] | None = None
    """(episode metric, summary key): the summary also gives the largest value of that metric
    among the successful episodes (e.g. the highest step climbed)."""
    bar_env_kwargs: Mapping[str, object] = field(default_factory=dict)
    """The env kwargs the bars are measured with (e.g. StepClimb at 0.20 m)."""
    bars: Mapping[str, tuple[str, float]] = field(default_factory=dict)
    """Summary key -> (``">="``, ``"<="`` or ``"<"``, limit): what a shipped policy must reach on the
    nominal robot (``training.bars`` checks them)."""
    randomized_bars: Mapping[str, tuple[str, float]] = field(default_factory=dict)
    """The same with ``--randomize``."""

    def __post_init__(self):
        for key, how in self.episode_metrics.items():
            reduction = how[1] if isinstance(how, tuple) else how
            if reduction not in REDUCTIONS:
                raise ValueError(f"TaskSpec {self.name!r}: episode_metrics[{key!r}] = {how!r}, "
                                 f"expected one of {REDUCTIONS} or (info key, one of them)")
        object.__setattr__(self, "episode_metrics", MappingProxyType(dict(self.episode_metrics)))
        for name in ("bar_env_kwargs", "bars", "randomized_bars", "success_by"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))
        for key, (op, _) in (*self.bars.items(), *self.randomized_bars.items()):
            if op not in BAR_OPS:
                raise ValueError(f"TaskSpec {self.name!r}: bar {key!r} has operator {op!r}, expected one of {BAR_OPS}")

    def metric_sources(self) -> tuple[tuple[str, str, str], ...]:
        """(metric name, info key, reduction) of each :attr:`episode_metrics` entry."""
        return tuple((name, *(how if isinstance(how, tuple) else (name, how)))
                     for name, how in self.episode_metrics.items())

    @property
    def config_file(self) -> str:
        """File name of the training config under ``training/configs``."""
        return f"{self.name}.yml"

    @property
    def max_episode_steps(self) -> int:
        """Control steps per episode."""
        return round(self.episode_seconds / SimParams().control_period)


BAR_OPS = (">=", "<=", "<")
"""The comparisons a bar may use."""

_ROBOT = RobotParams()
MOTION_BARS = {
    "effort_at_limit_frac": ("<=", 0.05),
    "action_saturation_frac": ("<=", 0.05),
    "action_change_mean": ("<=", 0.05),
    "action_hf_share": ("<=", 0.05),
    "peak_wheel_force_weights": ("<=", 2.0),
    "peak_wheel_force_weights_worst": ("<=", 3.0),
    # every motor's winding below its limit (the lowest of the three kinds)
    "max_motor_temperature_c_worst": ("<", min(m.max_temperature for m in (
        _ROBOT.actuators.screw_motor, _ROBOT.actuators.drive_motor, _ROBOT.actuators.wheel_motor))),
}
"""The motion a real robot could make, for every task, nominal robot (means over the episodes
unless ``_worst``): the deployable-policy bars."""

_SPECS = (
    TaskSpec("step_climb", "WheelLeg/StepClimb-v0", "wheelleg.envs.tasks.step_climb:StepClimbEnv", 10.0,
             episode_metrics={"step_height_m": "last", "step_height_wheel_radii": "last"},
             best_success=("step_height_m", "highest_climbed_m"),
             bar_env_kwargs={"step_height_range": [0.20, 0.20]},  # 2 wheel radii
             bars={"success_rate": (">=", 0.90), "peak_roll_pitch_rate": ("<=", 2.0), **MOTION_BARS},
             randomized_bars={"success_rate": (">=", 0.80)}),
    # a full turn at the 0.5 rad/s of the capability bar takes 12.6 s
    TaskSpec("turn", "WheelLeg/Turn-v0", "wheelleg.envs.tasks.turn:TurnEnv", 15.0,
             episode_metrics={"turn_radius_m": "last", "yaw_rate_rad_s": "mean_abs",
                              "turning_yaw_rate_rad_s": "last", "peak_yaw_rate_rad_s": "last"},
             bars={"success_rate": (">=", 0.95), "turn_radius_m": ("<=", 0.10 * _ROBOT.trunk.length),
                   "turning_yaw_rate_rad_s": (">=", 0.5), **MOTION_BARS},
             randomized_bars={"success_rate": (">=", 0.85)}),
    TaskSpec("traverse", "WheelLeg/Traverse-v0", "wheelleg.envs.tasks.traverse:TraverseEnv", 20.0,
             episode_metrics={"terrain_level_mean": ("terrain_level", "last"),
                              "speed_tracking_rms": ("speed_error", "rms"),
                              "yaw_rate_tracking_rms": ("yaw_rate_error", "rms")},
             success_by={"success_by_type": ("terrain_type", "terrain_level")},
             curriculum_state=("terrain_level",),
             bars={**MOTION_BARS}),
)

TASKS: Mapping[str, TaskSpec] = MappingProxyType({s.name: s for s in _SPECS})
"""Task name -> :class:`TaskSpec`."""


def by_env_id(env_id: str) -> TaskSpec:
    """The task of a Gymnasium id (with or without the ``wheelleg:`` module prefix)."""
    env_id = env_id.split(":", 1)[-1]
    for spec in _SPECS:
        if spec.env_id == env_id:
            return spec
    raise ValueError(f"unknown wheelleg env id {env_id!r}; known: {[s.env_id for s in _SPECS]}")


def register_all() -> None:
    """Register every task's id with Gymnasium (importing twice is harmless)."""
    from gymnasium import registry
    from gymnasium.envs.registration import register

    for spec in _SPECS:
        if spec.env_id not in registry:
            register(id=spec.env_id, entry_point=spec.entry_point, max_episode_steps=spec.max_episode_steps)
