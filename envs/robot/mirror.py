"""The robot's left-right mirror: how an observation and an action map onto those of the mirrored
robot (reflected in the trunk's x-z plane), for a symmetry loss (``training/caps.py``).

The robot is built mirror-symmetric (each right leg the reflection of the left one), and the
base observation and the action are written in side-signed terms (``side * beta``, the forward
wheel spin, the differentials' mean speed), so the mirror is a permutation of the legs (fl <-> fr,
rl <-> rr) with a few sign flips: the trunk frame's y components of vectors (gravity, linear
velocity) and the x and z components of the angular velocity (a pseudovector), and the RUPU
drive's torque, which acts on the raw beta. A task adds its command's part (Turn: the yaw to go
and the start's lateral offset change sign). ``tests/test_mirror.py`` checks the whole map against
the physics: the robot driven from a symmetric start by an action sequence and, beside it, by the
mirrored sequence, observes the mirror of what the first observes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from wheelleg.envs.robot.sensing import BASE_OBS_SIZE, OBSERVATION_LAYOUT, TERRAIN_LOOKAHEAD_M

LEG_MIRROR = (1, 0, 3, 2)
"""The leg (in the order fl, fr, rl, rr) that each leg becomes in the mirror."""


class Mirror(NamedTuple):
    """``mirrored = sign * x[index]``, for the observation and for the action (numpy arrays)."""

    obs_index: np.ndarray
    obs_sign: np.ndarray
    action_index: np.ndarray
    action_sign: np.ndarray

    def observation(self, obs: np.ndarray) -> np.ndarray:
        """The mirror of an observation, (..., obs)."""
        return self.obs_sign * np.asarray(obs)[..., self.obs_index]

    def action(self, action: np.ndarray) -> np.ndarray:
        """The mirror of an action, (..., 10)."""
        return self.action_sign * np.asarray(action)[..., self.action_index]


def _swap_legs(index: np.ndarray, start: int, per_leg: int) -> None:
    for leg, other in enumerate(LEG_MIRROR):
        index[start + per_leg * leg:start + per_leg * (leg + 1)] = np.arange(start + per_leg * other,
                                                                             start + per_leg * (other + 1))


def action_mirror() -> tuple[np.ndarray, np.ndarray]:
    """(index, sign) of the action (lift and swing per leg, then the front and rear differential):
    the legs swap; the swing is side-signed and the differentials drive both sides alike."""
    index, sign = np.arange(10), np.ones(10)
    _swap_legs(index, 0, 2)
    return index, sign


def base_mirror() -> tuple[np.ndarray, np.ndarray]:
    """(index, sign) of the base observation (:data:`~wheelleg.envs.robot.sensing.OBSERVATION_LAYOUT`)."""
    index, sign = np.arange(BASE_OBS_SIZE), np.ones(BASE_OBS_SIZE)
    L = OBSERVATION_LAYOUT
    sign[L["gravity"]] = (1, -1, 1)
    sign[L["angular_velocity"]] = (-1, 1, -1)
    sign[L["linear_velocity"]] = (1, -1, 1)
    for name, per_leg in (("attitude", 2), ("attitude_rate", 2), ("wheel_speed", 1), ("effort", 2),
                          ("terrain", len(TERRAIN_LOOKAHEAD_M))):
        _swap_legs(index, L[name].start, per_leg)
    effort = L["effort"]
    sign[effort.start + 1:effort.stop:2] = -1.0  # the drive torque, on the raw beta
    a_index, a_sign = action_mirror()
    index[L["previous_action"]] = L["previous_action"].start + a_index
    sign[L["previous_action"]] = a_sign
    return index, sign


def whole_mirror(task_index: np.ndarray, task_sign: np.ndarray) -> Mirror:
    """The :class:`Mirror` of a task whose own observation part (after the base one) mirrors as
    ``task_sign * part[task_index]``."""
    b_index, b_sign = base_mirror()
    a_index, a_sign = action_mirror()
    return Mirror(np.concatenate([b_index, BASE_OBS_SIZE + np.asarray(task_index, int)]),
                  np.concatenate([b_sign, np.asarray(task_sign, float)]), a_index, a_sign)
