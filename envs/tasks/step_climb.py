"""``WheelLeg/StepClimb-v0``: climb onto a step ahead.

A step of height drawn from ``step_height_range`` (m; the default 0.05–0.20 m is 0.5–2 wheel
radii) stands at a distance drawn from ``step_distance_range`` ahead of the robot. Success: the
trunk and all four wheels on top of the step, past its edge. The episode ends on a
fall (the trunk box touching the floor or the step's top, or its up axis tilting past
``fall_tilt_rad``; the trunk resting on the step's edge, within :data:`EDGE_CONTACT_X` of it, is
not a fall) and on a diverging simulation; the time limit
(``max_episode_steps`` of the registration) truncates it. Since 0.5 success does not end it
(``end_on_success`` of the base): the robot drives on along the top, and ``is_success`` says
whether it is up there at that step.

The difficulty can change between episodes: ``env.unwrapped.set_step_height_range((lo, hi))``
(e.g. from a curriculum callback, also through ``VecEnv.env_method``) or
``reset(options={"step_height_range": (lo, hi)})`` for one episode;
``reset(options={"step_height": h, "step_distance": d})`` fixes both exactly (either alone fixes
that one; ``step_height`` with ``step_height_range`` is refused, one would be ignored).

Ranges (else ``ValueError``; a wrong type ``TypeError``): step heights in (0, :func:`max_step_height`]
(0.378 m, 3.8 wheel radii, for the default robot: the highest a wheel's lowest point can be
lifted above the floor, so a higher step cannot even be touched from above); step distances in
[0.05, :func:`max_step_distance`] m (20 m for the default robot: as far as it drives in the
episode at its top speed); ``max_speed`` > 0.

Command (2 values appended to the base observation): the step height (m) and the distance of its
edge ahead of the front wheels' centres (m).

Reward, summed from named terms (each weighted term in ``info`` as ``reward_<name>``; weights by
name in the ``reward_weights`` kwarg, defaults in :attr:`StepClimbEnv.default_reward_weights`):

* ``progress`` (default 1): forward trunk speed (m/s, world x), clipped to ± ``max_speed``, per
  second;
* ``climb`` (default 20): the rise of the lowest wheel centre above its highest value so far (m),
  so it pays once for each height gained, at most ``max_climb_rate`` × dt a step;
* ``hold`` (default 0): while the robot stands on the top after its success, its stillness per
  second, exp(-(|v_xy| / HOLD_SPEED)² - (ω_z / HOLD_YAW_RATE)²) of the trunk's horizontal speed
  (world frame) and yaw rate: a task for the rest of the episode, so that it runs on without the
  policy wandering off the top, and ending sooner saves no charges (measured at 2.0, runs/sc22:
  the training success fell from 0.89 to 0.19-0.33 as the cost curriculum rose; README);
* ``success`` (20), ``fall`` (-10), ``effort`` (-0.1), ``action_rate`` (-0.05): the terms of every
  task, :mod:`wheelleg.envs.tasks.base`.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

import mujoco
import numpy as np

from wheelleg.envs.compiled import kernel
from wheelleg.envs.robot.model import RobotModel
from wheelleg.envs.robot.params import RobotParams, check_range, check_real
from wheelleg.envs.robot.terrain import MAX_BLOCKS, Terrain
from wheelleg.envs.tasks.base import WheelLegEnv
from wheelleg.envs.tasks.registry import TASKS
from wheelleg.envs.tasks.rewards import per_second

MIN_STEP_DISTANCE = 0.05
"""Least distance of the step's edge ahead of the front wheels, m (the robot must start off it)."""
EDGE_CONTACT_X = 0.01
"""A trunk contact with the step more than this past its edge (m, along x) is a fall. The trunk's
underside sliding over the step's corner touches at the edge line (x = edge, within 1 mm); a
trunk lying on the top touches beyond it. Until 0.6 only the floor counted, and a policy learned
to lift two diagonal wheels after its success and park its belly on the step, 7 s of every
episode (runs/sc12, 2.4 M steps), which cost less effort than standing."""


HOLD_SPEED = 0.1
"""Trunk speed over the ground at which ``hold`` pays 1/e, m/s: a slow roll is not a stop."""
HOLD_YAW_RATE = 0.3
"""Yaw rate at which ``hold`` pays 1/e, rad/s: 0.6's policy spun on the top at 2.4 rad/s after
its climb, on two diagonal wheels."""


def max_step_height(params: RobotParams) -> float:
    """The highest step this robot's geometry can meet, m: the highest a wheel's lowest point gets above
    the floor, with the hips at their highest (the other legs pressed fully down, alpha at the low
    end of ``alpha_limits``) and that wheel lifted fully (alpha at the high end). Hip height above
    the wheel's lowest point at attitude a: ``-h sin a + radius cos a + width/2 |sin a|`` (the rim
    of a wheel whose axle is tilted by a), as :attr:`RobotParams.nominal_ride_height`."""
    h, w = params.geometry.h, params.wheel
    def hip_over_rim(a):  # noqa: E306
        return -h * math.sin(a) + w.radius * math.cos(a) + 0.5 * w.width * abs(math.sin(a))
    low, high = params.geometry.alpha_limits
    return hip_over_rim(low) - hip_over_rim(high)


def max_step_distance(params: RobotParams) -> float:
    """The farthest step edge, m: as far as the robot drives in the task's episode at its top wheel speed."""
    return TASKS["step_climb"].episode_seconds * params.actuators.wheel_speed_max * params.wheel.radius


def on_top_of_step(robot: RobotModel, data: mujoco.MjData, edge_x: float, height: float) -> bool:
    """The success test: trunk and all four wheels past the step's edge (at ``edge_x``, m) and up on it."""
    p = robot.params
    return _wheels_on_step(data.site_xpos, robot.site_p, data.xpos[robot.trunk_body], edge_x, height,
                           p.wheel.radius, p.trunk.length / 2)[0]


@kernel
def _wheels_on_step(site_xpos, site_p, trunk_pos, edge_x, height, wheel_radius, half_length):
    """(on top of the step, lowest wheel-centre height in m): wheel centres ``site_xpos[site_p]``
    past ``edge_x + wheel_radius`` and above ``height``, the trunk's rear end past the edge and
    its centre above ``height``."""
    on_top = trunk_pos[0] - half_length > edge_x and trunk_pos[2] > height
    lowest = math.inf
    for i in range(site_p.shape[0]):
        w = site_xpos[site_p[i]]
        on_top = on_top and w[0] > edge_x + wheel_radius and w[2] > height
        lowest = min(lowest, w[2])
    return on_top, lowest


class StepClimbEnv(WheelLegEnv):
    """Climb a step. See the module docstring for the task, the reward and the options.

    Args (ranges in the module docstring):
        step_height_range: (low, high) step height, m; 0 < low <= high <= :func:`max_step_height`.
        step_distance_range: (low, high) distance of the step edge ahead of the front wheels, m;
            0.05 <= low <= high <= :func:`max_step_distance`.
        max_speed: forward speed above which progress is not paid, m/s; > 0 (0.8 until 0.5).
        max_climb_rate: rise rate of the lowest wheel above which ``climb`` is not paid, m/s; > 0:
            a height gained faster is paid at this rate, the rest of it lost, so slamming up the
            step earns nothing over climbing it at a real robot's pace.
        **kwargs: :class:`~wheelleg.envs.tasks.base.WheelLegEnv` arguments, ``reward_weights``
            among them. ``progress_weight``, ``climb_weight``, ``success_reward``,
            ``fall_penalty``, ``effort_weight``, ``action_rate_weight``: removed in 0.3, use
            ``reward_weights``.
    """

    command_size = 2
    command_mirror = (1.0, 1.0)  # the step's height and distance

    reset_options = ("step_height_range", "step_height", "step_distance")

    default_reward_weights = MappingProxyType({"progress": 1.0, "climb": 20.0, "hold": 0.0,
                                              **WheelLegEnv.default_reward_weights})

    def __init__(
        self,
        step_height_range: tuple[float, float] = (0.05, 0.20),
        step_distance_range: tuple[float, float] = (0.15, 0.5),
        max_speed: float = 0.5,
        max_climb_rate: float = 0.25,
        **kwargs,
    ):
        self.max_speed = check_real("max_speed", max_speed, 0.0, low_open=True, unit="m/s")
        self.max_climb_rate = check_real("max_climb_rate", max_climb_rate, 0.0, low_open=True, unit="m/s")
        super().__init__(**kwargs)  # the ranges below depend on the robot
        self.max_step_height = max_step_height(self.params)
        """Highest step height this robot takes, m (:func:`max_step_height`)."""
        self.max_step_distance = max_step_distance(self.params)
        """Farthest step distance, m (:func:`max_step_distance`)."""
        self.set_step_height_range(step_height_range)
        self.step_distance_range = self._distance("step_distance_range", step_distance_range, check_range)
        self.step_height = 0.0
        self.step_edge_x = 0.0
        self._step_geoms = np.array([self.model.geom(f"block{i}").id for i in range(MAX_BLOCKS)], dtype=np.int64)

    def _height(self, name: str, value, check=check_real):
        return check(name, value, 0.0, self.max_step_height, low_open=True, unit="m (max_step_height)")

    def _distance(self, name: str, value, check=check_real):
        return check(name, value, MIN_STEP_DISTANCE, self.max_step_distance, unit="m (max_step_distance)")

    def set_step_height_range(self, step_height_range: tuple[float, float]) -> None:
        """Change the range step heights are drawn from (m), from the next reset on."""
        self.step_height_range = self._height("step_height_range", step_height_range, check_range)

    def _check_options(self, options):
        options = super()._check_options(options)
        if "step_height" in options and "step_height_range" in options:
            raise ValueError("reset options 'step_height' and 'step_height_range' both given: step_height fixes "
                             "the height, the range would be ignored; give one")
        if "step_height_range" in options:
            options["step_height_range"] = self._height("reset option 'step_height_range'",
                                                        options["step_height_range"], check_range)
        if "step_height" in options:
            options["step_height"] = self._height("reset option 'step_height'", options["step_height"])
        if "step_distance" in options:
            options["step_distance"] = self._distance("reset option 'step_distance'", options["step_distance"])
        return options

    def _sample_task(self, options: dict[str, Any]) -> Terrain:
        rng = self.np_random
        lo, hi = options.get("step_height_range", self.step_height_range)
        self.step_height = float(options.get("step_height", rng.uniform(lo, hi)))
        dist = float(options.get("step_distance", rng.uniform(*self.step_distance_range)))
        # the front wheel centres sit at x = hip_x at the stance (beta = 0)
        self.step_edge_x = self.params.trunk.hip_x + self.wheel_radius + dist
        self._best_lowest = None
        self._on_top, self._climbed = False, 0.0
        # the top runs on, ahead and to both sides, past where the robot can drive by the time limit
        # at its top speed (max_step_distance; max_speed only caps what progress pays): the episode
        # goes on after success (on a 4 m wide top a policy veering by 0.6 rad drove off its side,
        # and on a 6 m long one a policy at 0.75 m/s off its end, and lost the success they had)
        reach = max(3.0, self.max_step_distance + 1.0)
        return Terrain.step_up(self.step_edge_x, self.step_height, length=reach, width=2 * reach,
                               friction=self.params.wheel.friction)

    def _command(self) -> np.ndarray:
        xpos, (fl, fr) = self.data.site_xpos, self.robot.site_p[:2]
        return np.array([self.step_height, self.step_edge_x - max(xpos[fl, 0], xpos[fr, 0])])

    def _update_task_state(self) -> None:
        d, p = self.data, self.params
        self._on_top, lowest = _wheels_on_step(d.site_xpos, self.robot.site_p, d.xpos[self.robot.trunk_body],
                                               self.step_edge_x, self.step_height, p.wheel.radius, p.trunk.length / 2)
        if self._best_lowest is None:  # the first step: nothing climbed yet
            self._best_lowest = lowest
        self._climbed = min(max(0.0, lowest - self._best_lowest), self.max_climb_rate * self.dt)
        self._best_lowest = max(self._best_lowest, lowest)

    def _is_success(self) -> bool:
        return self._on_top

    def _fallen(self) -> bool:
        return super()._fallen() or self._trunk_touches(self._step_geoms, self.step_edge_x + EDGE_CONTACT_X)

    @per_second
    def _reward_progress(self) -> float:
        return min(max(float(self.data.qvel[0]), -self.max_speed), self.max_speed)

    def _reward_climb(self) -> float:
        return self._climbed

    @per_second
    def _reward_hold(self) -> float:
        if not self._success:  # on the top now; a fall is never a success
            return 0.0
        v = self.data.qvel
        return math.exp(-(v[0] * v[0] + v[1] * v[1]) / HOLD_SPEED**2 - (v[5] / HOLD_YAW_RATE) ** 2)

    def _task_info(self) -> dict[str, Any]:
        return {"step_height_m": self.step_height, "step_height_wheel_radii": self.step_height / self.wheel_radius}
