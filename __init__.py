"""wheelleg: a four-leg wheel-legged robot with RUPU-RUPR spherical parallel legs, in MuJoCo.

Sub-packages, in the order of the pipeline (paper -> mechanism -> robot -> leg command -> task -> training):
    wheelleg.envs.mechanism  the leg's kinematics and Newton–Euler dynamics (no MuJoCo)
    wheelleg.envs.robot      robot parameters, the MuJoCo model, terrain, sensing
    wheelleg.envs.control    the leg command pipeline (attitude targets -> servo set-points)
    wheelleg.envs.tasks      the Gymnasium environments and the task registry
    wheelleg.training        PPO training, evaluation, export, hyperparameter files
    wheelleg.policies        shipped trained policies and scripted baselines
"""

__version__ = "0.6.0"
"""0.4: real motors (torque–speed envelope and winding temperature in every physics substep; the
leg command plans with the same envelope), so policies saved by 0.3 are refused. 0.3: sub-package
layout, one task registry, reward weights in one ``reward_weights`` dict (the per-term kwargs of
0.2 removed)."""

from wheelleg.envs.tasks.registry import register_all as _register_all

_register_all()

import sys as _sys

if "rl_zoo3.exp_manager" in _sys.modules:  # imported by RL Zoo (--gym-packages wheelleg)
    from wheelleg.training import rl_zoo as _rl_zoo

    _rl_zoo.install()
