"""Mechanism, robot model and Gymnasium environments of wheelleg."""

from wheelleg.envs import mechanism
from wheelleg.envs.mechanism import LegParams, forward_kinematics, inverse_dynamics, inverse_kinematics

__all__ = ["mechanism", "LegParams", "inverse_kinematics", "forward_kinematics", "inverse_dynamics"]
