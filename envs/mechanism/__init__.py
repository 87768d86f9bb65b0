"""The RUPU–RUPR leg: kinematics, Newton–Euler dynamics, feasible set and workspace (no MuJoCo).

``params`` holds :class:`LegParams`; ``kernels`` the compiled one-leg equations, written once;
``leg`` the validated, broadcasting numpy API re-exported here.
"""

from wheelleg.envs.mechanism.leg import *  # noqa: F401,F403
from wheelleg.envs.mechanism.leg import __all__  # noqa: F401
