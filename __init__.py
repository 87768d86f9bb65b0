"""wheelleg: a four-leg wheel-legged robot with RUPU-RUPR spherical parallel legs, in MuJoCo.

Sub-packages:
    wheelleg.envs      mechanism math, robot model, terrain, leg command pipeline, tasks
    wheelleg.training  PPO training and evaluation commands, hyperparameter files
    wheelleg.policies  shipped trained policies
"""

__version__ = "0.1.0"
