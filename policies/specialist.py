"""The StepClimb policy as a specialist on Traverse-v0's terrain: Traverse's issue compares it with
the Traverse policy on the single-step tiles.

:class:`StepClimbSpecialist` drives a saved StepClimb policy on Traverse observations. The base
observation is the same (Traverse samples its terrain ahead of the wheels along the heading, which
is StepClimb's world x for a step met head-on); StepClimb's command, the step's height and its
edge's distance ahead of the front wheels, is read off Traverse's height scan: along the scan's
centre line (y = 0 of the heading frame, 0.1 m spacing), the first rise of more than
:data:`RISE_M` between neighbouring points is the edge, half-way between them, and the rise is its
height. With no rise in view (the edge passed out of the scan behind, or no step at all) the last
height seen is kept and the edge reported :data:`BEHIND_M` behind the front wheels, as StepClimb's
own command reads once the robot is up and driving on. It ignores Traverse's velocity command: a
StepClimb policy drives ahead. Used as ``scripted:step_climb_specialist`` (the shipped
``policies/step_climb``) by ``training.evaluate`` and ``training.capability``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wheelleg.envs.robot.params import RobotParams
from wheelleg.envs.robot.sensing import BASE_OBS_SIZE
from wheelleg.envs.robot.terrain_map import SCAN_SHAPE, SCAN_X, SCAN_Y

RISE_M = 0.015
"""A rise between neighbouring scan points above this is a step's edge, m (rough ground's cells
vary by up to 4 cm over 0.1 m at the top level, which a step of 2 cm cannot be told apart from)."""
BEHIND_M = -1.0
"""The edge distance reported once no edge is in view, m (behind the front wheels)."""
MIN_HEIGHT_M = 0.05
"""The height reported before any step was seen, m: the lowest StepClimb trained on."""
SHIPPED = Path(__file__).resolve().parent / "step_climb"


def step_command(scan: np.ndarray, front_x: float, last_height: float) -> tuple[float, float, bool]:
    """(height m, edge distance ahead of the front wheels m, whether an edge was in view) from one
    Traverse height scan (ground height minus the trunk's, (165,) on the grid of
    :data:`~wheelleg.envs.robot.terrain_map.SCAN_POINTS`); ``front_x``: the front wheel centres' x
    in the heading frame, m."""
    centre = np.asarray(scan).reshape(SCAN_SHAPE)[:, int(np.argmin(np.abs(SCAN_Y)))]
    rise = np.diff(centre)
    edges = np.nonzero(rise > RISE_M)[0]
    if len(edges) == 0:
        return last_height, BEHIND_M, False
    i = int(edges[0])
    return float(rise[i]), float(0.5 * (SCAN_X[i] + SCAN_X[i + 1]) - front_x), True


class StepClimbSpecialist:
    """A saved StepClimb policy (default: the shipped one) run on Traverse observations (see the
    module docstring); SB3's ``predict`` on raw observations, (n, 226) -> (n, 10)."""

    def __init__(self, policy_dir: str | Path = SHIPPED, params: RobotParams | None = None):
        from wheelleg.training.evaluate import load_policy

        model, venv, _, _ = load_policy(policy_dir, {"randomize": False})
        self.model, self.normalize = model, getattr(venv, "normalize_obs", lambda o: o)
        venv.close()
        self.front_x = (params or RobotParams()).trunk.hip_x
        self._height: dict[int, float] = {}

    def step_climb_observation(self, obs: np.ndarray, index: int = 0, start: bool = False) -> np.ndarray:
        """StepClimb's observation (61,) for one Traverse observation of env ``index``."""
        if start:
            self._height.pop(index, None)
        scan = obs[BASE_OBS_SIZE + 2:]
        height, distance, _ = step_command(scan, self.front_x, self._height.get(index, MIN_HEIGHT_M))
        self._height[index] = height
        return np.concatenate([obs[:BASE_OBS_SIZE], [height, distance]])

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)
        batch = np.atleast_2d(obs)
        first = not self._height
        start = np.full(len(batch), first) if episode_start is None else np.asarray(episode_start, bool)
        mine = np.stack([self.step_climb_observation(o, i, bool(start[i])) for i, o in enumerate(batch)])
        actions, _ = self.model.predict(self.normalize(mine), deterministic=deterministic)
        return (actions[0] if obs.ndim == 1 else actions), None
