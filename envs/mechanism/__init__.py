"""The RUPU–RUPR leg: kinematics, Newton–Euler dynamics, feasible set and workspace (no MuJoCo)."""

from wheelleg.envs.mechanism.leg import *  # noqa: F401,F403
from wheelleg.envs.mechanism.leg import __all__  # noqa: F401
from wheelleg.envs.mechanism.leg import SCALAR_BATCH_MAX, _leg_float  # noqa: F401
