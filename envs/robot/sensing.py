"""The base observation of the wheelleg tasks, read from MjData by one compiled (numba) call.

Layout (:data:`OBSERVATION_LAYOUT`; legs in the order fl, fr, rl, rr), all float64:

=====================  =======  ===========================================================
name                   size     units
=====================  =======  ===========================================================
gravity                3        unit vector of gravity in the trunk frame
angular_velocity       3        trunk, rad/s, trunk frame
linear_velocity        3        trunk, m/s, trunk frame
attitude               8        (lift alpha, swing side*beta) per leg, rad
attitude_rate          8        their rates, rad/s
wheel_speed            4        forward wheel spin per leg, rad/s
effort                 8        (F / F_max, M / M_max) per leg, simulated
previous_action        10       the last action after clipping
terrain                4 x 3    ground height minus the wheel-centre height at 0.1, 0.2, 0.3 m
                                ahead of each wheel, m ("ahead": world x, the step's normal,
                                or the trunk's heading where a task asks, as Traverse does)
=====================  =======  ===========================================================

The tasks append their command. ``tests/test_envs.py`` checks every slice against MjData
read the plain numpy way, and the terrain against MuJoCo ray casts.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from wheelleg.envs import compiled
from wheelleg.envs.compiled import kernel
from wheelleg.envs.robot import terrain_map as _terrain_map
from wheelleg.envs.robot.terrain_map import ground_height

compiled.drop_stale_cache(__file__, _terrain_map.__file__)

TERRAIN_LOOKAHEAD_M = (0.1, 0.2, 0.3)
"""Where the terrain is sampled ahead of each wheel, m."""
LOOKAHEAD = np.array(TERRAIN_LOOKAHEAD_M)
"""(3,) :data:`TERRAIN_LOOKAHEAD_M` as the array :func:`fill_base_observation` takes."""

OBSERVATION_LAYOUT: dict[str, slice] = {}
"""Name -> slice of the base observation."""
_start = 0
for _name, _size in (("gravity", 3), ("angular_velocity", 3), ("linear_velocity", 3), ("attitude", 8),
                     ("attitude_rate", 8), ("wheel_speed", 4), ("effort", 8), ("previous_action", 10),
                     ("terrain", 4 * len(TERRAIN_LOOKAHEAD_M))):
    OBSERVATION_LAYOUT[_name] = slice(_start, _start + _size)
    _start += _size
BASE_OBS_SIZE = _start
"""Length of the base observation (59)."""

_AT = namedtuple("ObservationStart", list(OBSERVATION_LAYOUT))(*(sl.start for sl in OBSERVATION_LAYOUT.values()))
"""Where each block of :data:`OBSERVATION_LAYOUT` starts, by name (a compile-time constant of the kernel)."""


@kernel
def fill_base_observation(out, trunk_xmat, qpos, qvel, actuator_force, site_xpos, ix, side, effort_scale,
                      previous_action, blocks, heights, geometry, lookahead, ahead_x, ahead_y):
    """Fill ``out[:BASE_OBS_SIZE]`` (see the module docstring). ``trunk_xmat``: (9,) row-major
    trunk -> world; ``ix``: ``RobotModel.leg_indices``; ``side``: (4,) +1 left, -1 right; ``effort_scale``:
    (F_max, M_max); ``blocks``, ``heights``, ``geometry``: the ground (boxes, heightfield, see
    :func:`~wheelleg.envs.robot.terrain_map.ground_height`); ``lookahead``: m ahead of each wheel along the unit vector
    (``ahead_x``, ``ahead_y``). A task's compiled observation calls it for the base part
    (:func:`sensed_arrays` gives its arrays from ``trunk_xmat`` to ``effort_scale``)."""
    R = trunk_xmat
    for i in range(3):  # gravity (0, 0, -1) and the trunk velocity, in the trunk frame
        out[_AT.gravity + i] = -R[6 + i]
        out[_AT.angular_velocity + i] = qvel[3 + i]  # the free joint's angular velocity is already in the body frame
        out[_AT.linear_velocity + i] = R[i] * qvel[0] + R[3 + i] * qvel[1] + R[6 + i] * qvel[2]
    nl = lookahead.shape[0]
    for leg in range(4):
        s = side[leg]
        x = ix[leg]
        out[_AT.attitude + 2 * leg] = qpos[x.qpos_alpha]
        out[_AT.attitude + 1 + 2 * leg] = s * qpos[x.qpos_beta]
        out[_AT.attitude_rate + 2 * leg] = qvel[x.dof_alpha]
        out[_AT.attitude_rate + 1 + 2 * leg] = s * qvel[x.dof_beta]
        out[_AT.wheel_speed + leg] = s * qvel[x.dof_wheel]
        out[_AT.effort + 2 * leg] = actuator_force[x.act_screw] / effort_scale[0]
        out[_AT.effort + 1 + 2 * leg] = actuator_force[x.act_drive] / effort_scale[1]
        p = site_xpos[x.site_p]
        for j in range(nl):
            out[_AT.terrain + nl * leg + j] = ground_height(blocks, heights, geometry, p[0] + lookahead[j] * ahead_x,
                                                            p[1] + lookahead[j] * ahead_y) - p[2]
    for k in range(previous_action.shape[0]):
        out[_AT.previous_action + k] = previous_action[k]


def sensed_arrays(data, trunk_body, ix, side, effort_scale) -> tuple:
    """The arguments of :func:`fill_base_observation` from ``trunk_xmat`` to ``effort_scale``: views
    into MjData (which keeps its arrays where they are: bound once, they stay live) and the robot's
    indices and constants. For ``ix``, ``side``, ``effort_scale`` see :func:`fill_base_observation`."""
    return (data.xmat[trunk_body], data.qpos, data.qvel, data.actuator_force, data.site_xpos, ix, side,
            effort_scale)
