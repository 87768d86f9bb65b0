"""``WheelLeg/Turn-v0``: turn on the spot, on as small a radius as possible.

Each episode commands a yaw change of magnitude drawn from ``turn_angle_range`` (rad, up to a full
turn, 2π) in a random direction (or ``reset(options={"turn_angle": a})``, signed, + = left /
counter-clockwise). Success: the heading within ``heading_tolerance`` of the commanded yaw change
with the trunk centre inside a circle of ``success_radius`` m around its start. (Until 0.4 any
heading past the target counted, so driving a wide circle that overshoots every turn and comes
back round to the start succeeded: a policy trained with the regularisation learned exactly that.) The robot steers by swinging its wheels (beta
turns a wheel's axle) and driving the two differentials.

Command (3 values appended to the base observation): the yaw change still to go (rad, signed), and
the start point seen from the trunk: its offset in the trunk's heading frame (m; x forward, y left),
so the policy knows the way back into the circle.

The episode runs to its time limit (``end_on_success`` of the base): the robot must turn at pace,
then hold the heading inside the circle; ``is_success`` is whether it stands there at that step.

``info`` adds ``yaw_change`` (rad, unwrapped), ``yaw_rate_rad_s`` (trunk yaw rate),
``turning_yaw_rate_rad_s`` (the mean |yaw rate| from the reset until the heading first came within
``heading_tolerance`` of the target: the pace of the turn), ``peak_yaw_rate_rad_s`` (the largest
|yaw rate| so far), and
``turn_radius_m``: the radius of the least-squares circle through the trunk's path since the reset
(0 until the path spans 1 mm; :class:`PathCircle`).

Reward terms (each weighted term in ``info`` as ``reward_<name>``; weights by name in the
``reward_weights`` kwarg, defaults in :attr:`TurnEnv.default_reward_weights`):

* ``turn`` (default 2): this step's change of the yaw progress towards the target (rad, signed;
  the progress is the commanded angle less the remaining error, so overshooting costs like turning
  back, and progress faster than ``max_yaw_rate`` is not paid): turning the wrong way costs what
  turning the right way pays, so the sign of the command matters from the first episodes (paying only for gains let
  PPO settle on turning one way whatever the command: half the turns);
* ``drift`` (default -20): squared distance of the trunk from its start (m²), per second;
* ``yaw_rate_excess`` (default 0): squared yaw rate above
  ``max_yaw_rate`` (rad²/s²), per second;
* ``success`` (20), ``fall`` (-10), ``effort`` (-0.1), ``action_rate`` (-0.05): the terms of every
  task, :mod:`wheelleg.envs.tasks.base`.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

import numpy as np

from wheelleg.envs.robot.params import check_range, check_real
from wheelleg.envs.robot.terrain import Terrain
from wheelleg.envs.tasks.base import WheelLegEnv
from wheelleg.envs.tasks.rewards import per_second


class PathCircle:
    """Least-squares (Kåsa) circle through a growing 2-D path, from running sums (O(1) per point).

    Points are taken relative to the first one. The fit solves ``[x y 1] p = x² + y²`` in the
    least-squares sense (normal equations, Cramer's rule on Python floats: this runs every control
    step); the centre is ``p[:2] / 2`` and the radius ``sqrt(p[2] + |centre|²)``.
    """

    def __init__(self, origin, min_span: float = 1e-3):
        self.origin = tuple(float(v) for v in origin)
        self.min_span = min_span
        # sums of x², xy, y², x, y, 1, xz, yz, z with z = x² + y²
        self._s = [0.0] * 9
        self._lo = [0.0, 0.0]
        self._hi = [0.0, 0.0]
        self.add(self.origin)

    def add(self, point) -> None:
        x, y = float(point[0]) - self.origin[0], float(point[1]) - self.origin[1]
        z = x * x + y * y
        s = self._s
        s[0] += x * x
        s[1] += x * y
        s[2] += y * y
        s[3] += x
        s[4] += y
        s[5] += 1.0
        s[6] += x * z
        s[7] += y * z
        s[8] += z
        self._lo = [min(self._lo[0], x), min(self._lo[1], y)]
        self._hi = [max(self._hi[0], x), max(self._hi[1], y)]

    def radius(self) -> float:
        """Radius of the fitted circle, m (0 while the path spans less than ``min_span``; inf if straight)."""
        sxx, sxy, syy, sx, sy, n, bx, by, bz = self._s
        if max(self._hi[0] - self._lo[0], self._hi[1] - self._lo[1]) < self.min_span or n < 3:
            return 0.0
        # A = [[sxx, sxy, sx], [sxy, syy, sy], [sx, sy, n]] (symmetric), b = [bx, by, bz]
        c00, c01, c02 = syy * n - sy * sy, sx * sy - sxy * n, sxy * sy - syy * sx
        det = sxx * c00 + sxy * c01 + sx * c02
        if det == 0.0:
            return float("inf")
        a = (bx * c00 + by * c01 + bz * c02) / det
        b = (bx * c01 + by * (sxx * n - sx * sx) + bz * (sxy * sx - sxx * sy)) / det
        c = (bx * c02 + by * (sxy * sx - sxx * sy) + bz * (sxx * syy - sxy * sxy)) / det
        cx, cy = 0.5 * a, 0.5 * b
        return math.sqrt(max(c + cx * cx + cy * cy, 0.0))


def path_radius(points, min_span: float = 1e-3) -> float:
    """Radius of the least-squares circle through 2-D points, m (see :class:`PathCircle`)."""
    pts = np.asarray(points, dtype=float)
    circle = PathCircle(pts[0], min_span)
    for q in pts[1:]:
        circle.add(q)
    return circle.radius()


FULL_TURN = 2 * np.pi + 1e-9
"""Largest turn angle, rad: 2π, with room for 2π written out in decimals."""


class TurnEnv(WheelLegEnv):
    """Turn by a commanded yaw on a small radius. See the module docstring.

    Args (else ``ValueError``; a wrong type ``TypeError``):
        turn_angle_range: (low, high) magnitude of the commanded yaw change, rad; 0 < low <= high <= 2π.
        success_radius: the trunk centre must stay within this distance of its start, m; > 0.
        heading_tolerance: how close to the commanded yaw change the heading must be for success,
            rad. [> 0]
        max_yaw_rate: the commanded peak yaw rate, rad/s (the pace of a real wheel-legged robot:
            Ascento turns at 1.1 rad/s): the ``turn`` term pays yaw progress up to this rate and
            no faster (turning away still costs in full). None: no cap. [None or > 0]

    The reset option ``turn_angle`` (rad, signed) must be nonzero, at most 2π in magnitude.
        **kwargs: :class:`~wheelleg.envs.tasks.base.WheelLegEnv` arguments, ``reward_weights``
            among them. ``turn_weight``, ``drift_weight``, ``success_reward``, ``fall_penalty``,
            ``effort_weight``, ``action_rate_weight``: removed in 0.3, use ``reward_weights``.
    """

    command_size = 3
    command_mirror = (-1.0, 1.0, -1.0)  # yaw to go, the start's forward and lateral offset

    reset_options = ("turn_angle",)

    regularisation_terms = WheelLegEnv.regularisation_terms | {"yaw_rate_excess"}

    default_reward_weights = MappingProxyType({"turn": 2.0, "drift": -20.0, "yaw_rate_excess": 0.0,
                                               **WheelLegEnv.default_reward_weights})

    def __init__(
        self,
        turn_angle_range: tuple[float, float] = (np.pi / 2, 2 * np.pi),
        success_radius: float = 0.15,
        max_yaw_rate: float | None = 1.5,
        heading_tolerance: float = 0.1,
        **kwargs,
    ):
        self.turn_angle_range = check_range("turn_angle_range", turn_angle_range, 0.0, FULL_TURN, low_open=True,
                                            unit="rad (a full turn)")
        self.success_radius = check_real("success_radius", success_radius, 0.0, low_open=True, unit="m")
        self.heading_tolerance = check_real("heading_tolerance", heading_tolerance, 0.0, math.pi, low_open=True,
                                            unit="rad")
        self.set_max_yaw_rate(max_yaw_rate)
        self.turn_angle = 0.0
        super().__init__(**kwargs)

    def set_max_yaw_rate(self, max_yaw_rate: float | None) -> None:
        """Change the commanded peak yaw rate (rad/s, > 0; None: no cap) from the next step on: a
        training's ``env_schedule`` (the pace slowed once the turn is learned)."""
        self.max_yaw_rate = None if max_yaw_rate is None else check_real("max_yaw_rate", max_yaw_rate, 0.0,
                                                                         low_open=True, unit="rad/s")

    def _check_options(self, options):
        options = super()._check_options(options)
        if "turn_angle" in options:
            angle = check_real("reset option 'turn_angle'", options["turn_angle"], -FULL_TURN, FULL_TURN,
                               unit="rad (a full turn either way)")
            if angle == 0.0:
                raise ValueError("reset option 'turn_angle' must be nonzero (its sign is the direction), got 0")
            options["turn_angle"] = angle
        return options

    def _sample_task(self, options: dict[str, Any]) -> Terrain:
        rng = self.np_random
        if "turn_angle" in options:
            self.turn_angle = float(options["turn_angle"])
        else:
            self.turn_angle = float(rng.choice([-1.0, 1.0]) * rng.uniform(*self.turn_angle_range))
        self._progress = self._turned = self._distance_m = self._yaw_rate = 0.0
        self._turn_rate_sum, self._turn_steps, self._peak_yaw_rate, self._arrived = 0.0, 0, 0.0, False
        self._circle = None
        return Terrain.flat(self.params.wheel.friction)

    def _command(self) -> np.ndarray:
        ox, oy = (self._start_xy - self.data.qpos[:2]).tolist()
        c, s = math.cos(self._yaw_unwrapped), math.sin(self._yaw_unwrapped)
        return np.array([self.turn_angle - self.yaw_change, c * ox + s * oy, c * oy - s * ox])

    def _distance(self) -> float:
        q = self.data.qpos
        return math.hypot(q[0] - self._start_xy[0], q[1] - self._start_xy[1])

    def _update_task_state(self) -> None:
        if self._circle is None:  # the start point is known only after the reset's stance
            self._circle = PathCircle(self._start_xy)
        self._circle.add(self.data.qpos[:2])
        sign = -1.0 if self.turn_angle < 0 else 1.0
        target = abs(self.turn_angle)
        progress = target - abs(target - sign * self.yaw_change)  # overshooting undoes progress
        self._turned = progress - self._progress
        self._progress = progress
        self._distance_m = self._distance()
        self._yaw_rate = self._trunk_yaw_rate()
        self._peak_yaw_rate = max(self._peak_yaw_rate, abs(self._yaw_rate))
        if not self._arrived:  # the turn's pace: the steps until the heading first comes within tolerance
            self._turn_rate_sum += abs(self._yaw_rate)
            self._turn_steps += 1
            self._arrived = target - progress <= self.heading_tolerance

    def _is_success(self) -> bool:
        return (abs(self.turn_angle) - self._progress <= self.heading_tolerance
                and self._distance_m <= self.success_radius)

    def _reward_turn(self) -> float:
        if self.max_yaw_rate is None:
            return self._turned
        return min(self._turned, self.max_yaw_rate * self.dt)

    @per_second
    def _reward_drift(self) -> float:
        return self._distance_m * self._distance_m

    @per_second
    def _reward_yaw_rate_excess(self) -> float:
        """Squared yaw rate above ``max_yaw_rate``, rad²/s² (0 without a cap): the ``turn`` term
        only stops paying for haste, this charges for it."""
        if self.max_yaw_rate is None:
            return 0.0
        excess = max(abs(self._yaw_rate) - self.max_yaw_rate, 0.0)
        return excess * excess

    def _task_info(self) -> dict[str, Any]:
        return {"yaw_change": self.yaw_change, "turn_angle": self.turn_angle, "yaw_rate_rad_s": self._yaw_rate,
                "turning_yaw_rate_rad_s": self._turn_rate_sum / max(self._turn_steps, 1),
                "peak_yaw_rate_rad_s": self._peak_yaw_rate,
                "turn_radius_m": self._circle.radius(), "distance_from_start_m": self._distance_m}
