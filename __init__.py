"""wheelleg: a four-leg wheel-legged robot with RUPU-RUPR spherical parallel legs, in MuJoCo.

Sub-packages:
    wheelleg.envs      mechanism math, robot model, terrain, leg command pipeline, tasks
    wheelleg.training  PPO training and evaluation commands, hyperparameter files
    wheelleg.policies  shipped trained policies
"""

__version__ = "0.2.0"
"""0.2: physics at 4 ms with the wheel drive's inertia (policies saved by 0.1, at 2 ms, are refused)."""

from gymnasium import registry as _registry
from gymnasium.envs.registration import register as _register

from wheelleg.envs.robot_params import SimParams as _SimParams

_EPISODE_SECONDS = {"StepClimb": 10.0, "Turn": 15.0}  # a full turn at the 0.5 rad/s of the
# capability bar takes 12.6 s
_MAX_EPISODE_STEPS = {k: round(v / _SimParams().control_period) for k, v in _EPISODE_SECONDS.items()}

for _task, _module in (("StepClimb", "step_climb:StepClimbEnv"), ("Turn", "turn:TurnEnv")):
    if f"WheelLeg/{_task}-v0" not in _registry:  # importing twice (e.g. under another name) is harmless
        _register(id=f"WheelLeg/{_task}-v0", entry_point=f"wheelleg.envs.{_module}",
                  max_episode_steps=_MAX_EPISODE_STEPS[_task])

import sys as _sys

if "rl_zoo3.exp_manager" in _sys.modules:  # imported by RL Zoo (--gym-packages wheelleg)
    from wheelleg.training import rl_zoo as _rl_zoo

    _rl_zoo.install()
