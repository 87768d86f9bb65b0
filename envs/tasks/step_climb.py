"""``WheelLeg/StepClimb-v0``: climb onto a step ahead.

A step of height drawn from ``step_height_range`` (m; the default 0.05–0.20 m is 0.5–2 wheel
radii) stands at a distance drawn from ``step_distance_range`` ahead of the robot. Success: the
trunk and all four wheels on top of the step, past its edge. The episode ends on success, on a
fall (trunk touches anything, or tilts past ``fall_tilt_rad``) and on a diverging simulation; the
time limit (``max_episode_steps`` of the registration) truncates it.

The difficulty can change between episodes: ``env.unwrapped.set_step_height_range((lo, hi))``
(e.g. from a curriculum callback, also through ``VecEnv.env_method``) or
``reset(options={"step_height_range": (lo, hi)})`` for one episode;
``reset(options={"step_height": h, "step_distance": d})`` fixes both exactly.

Command (2 values appended to the base observation): the step height (m) and the distance of its
edge ahead of the front wheels' centres (m).

Reward, summed from named terms (each in ``info`` as ``reward_<name>``):

* ``progress``: ``progress_weight`` × forward trunk speed (m/s), capped at ``max_speed``;
* ``climb``: ``climb_weight`` × the rise of the lowest wheel centre above its start (m), per step
  gained, so it pays for getting wheels up;
* ``success``: ``success_reward`` once, on success;
* ``fall``: ``-fall_penalty`` once, on a fall;
* ``effort``: ``-effort_weight`` × mean squared screw and RUPU efforts over their limits;
* ``action_rate``: ``-action_rate_weight`` × mean squared change of the action.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numba
import numpy as np

from wheelleg.envs.control.commander import LegReport
from wheelleg.envs.robot.model import RobotModel
from wheelleg.envs.robot.terrain import Terrain
from wheelleg.envs.tasks.base import WheelLegEnv


def on_top_of_step(robot: RobotModel, data: mujoco.MjData, edge_x: float, height: float) -> bool:
    """The success test: trunk and all four wheels past the step's edge (at ``edge_x``, m) and up on it."""
    p = robot.params
    return _wheels_on_step(data.site_xpos, robot.site_p, data.xpos[robot.trunk_body], edge_x, height,
                           p.wheel.radius, p.trunk.length / 2)[0]


@numba.njit(cache=True)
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

    Args:
        step_height_range: (low, high) step height, m.
        step_distance_range: (low, high) distance of the step edge ahead of the front wheels, m.
        progress_weight: weight of the forward-speed term, per m/s.
        max_speed: forward speed above which progress is not paid, m/s.
        climb_weight: weight of the wheel-rise term, per m gained.
        success_reward: paid once on success.
        fall_penalty: charged once on a fall.
        effort_weight: weight of the mean squared normalised actuator effort.
        action_rate_weight: weight of the mean squared action change.
        **kwargs: :class:`~wheelleg.envs.tasks.base.WheelLegEnv` arguments.
    """

    command_size = 2

    def __init__(
        self,
        step_height_range: tuple[float, float] = (0.05, 0.20),
        step_distance_range: tuple[float, float] = (0.15, 0.5),
        progress_weight: float = 1.0,
        max_speed: float = 0.8,
        climb_weight: float = 20.0,
        success_reward: float = 20.0,
        fall_penalty: float = 10.0,
        effort_weight: float = 0.1,
        action_rate_weight: float = 0.05,
        **kwargs,
    ):
        self.set_step_height_range(step_height_range)
        lo, hi = step_distance_range
        if not 0.05 <= lo <= hi:
            raise ValueError(f"step_distance_range must be (low, high) with 0.05 <= low <= high, got {step_distance_range}")
        self.step_distance_range = (float(lo), float(hi))
        self.weights = dict(progress=progress_weight, climb=climb_weight, success=success_reward,
                            fall=fall_penalty, effort=effort_weight, action_rate=action_rate_weight)
        self.max_speed = float(max_speed)
        self.step_height = 0.0
        self.step_edge_x = 0.0
        super().__init__(**kwargs)

    def set_step_height_range(self, step_height_range: tuple[float, float]) -> None:
        """Change the range step heights are drawn from (m), from the next reset on."""
        lo, hi = (float(x) for x in step_height_range)
        if not 0.0 < lo <= hi:
            raise ValueError(f"step_height_range must be (low, high) with 0 < low <= high (m), got {step_height_range}")
        self.step_height_range = (lo, hi)

    def _sample_task(self, options: dict[str, Any]) -> Terrain:
        rng = self.np_random
        lo, hi = options.get("step_height_range", self.step_height_range)
        self.step_height = float(options.get("step_height", rng.uniform(lo, hi)))
        dist = float(options.get("step_distance", rng.uniform(*self.step_distance_range)))
        # the front wheel centres sit at x = hip_x at the stance (beta = 0)
        self.step_edge_x = self.params.trunk.hip_x + self.wheel_radius + dist
        self._min_wheel_z0 = None
        return Terrain.step_up(self.step_edge_x, self.step_height, friction=self.params.wheel.friction)

    def _command(self) -> np.ndarray:
        xpos, (fl, fr) = self.data.site_xpos, self.robot.site_p[:2]
        return np.array([self.step_height, self.step_edge_x - max(xpos[fl, 0], xpos[fr, 0])])

    def _rewards(self, report: LegReport, action: np.ndarray, fell: bool):
        w, d, p = self.weights, self.data, self.params
        success, lowest = _wheels_on_step(d.site_xpos, self.robot.site_p, d.xpos[self.robot.trunk_body],
                                          self.step_edge_x, self.step_height, p.wheel.radius, p.trunk.length / 2)
        if self._min_wheel_z0 is None:
            self._min_wheel_z0 = self._best_lowest = lowest
        gained = max(0.0, lowest - self._best_lowest)
        self._best_lowest = max(self._best_lowest, lowest)
        forward = min(max(float(d.qvel[0]), -self.max_speed), self.max_speed)
        rewards = {
            "progress": w["progress"] * forward * self.dt,
            "climb": w["climb"] * gained,
            **self._shared_rewards(report, action, success, fell),
        }
        extra = {"is_success": success, "step_height_m": self.step_height,
                 "step_height_wheel_radii": self.step_height / self.wheel_radius}
        return rewards, success, extra
