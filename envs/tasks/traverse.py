"""``WheelLeg/Traverse-v0``: follow a speed and yaw-rate command over a map of mixed terrain.

The ground is one heightfield map of square tiles (:mod:`wheelleg.envs.robot.terrain_map`): rows of
rising difficulty (``levels``, 10 by default) by columns of terrain types (flat, rough ground,
slopes, stairs and single steps up and down, ditches, scattered boxes). Each episode starts on the
flat platform at the centre of a tile of the env's current level (its type drawn uniformly from
``terrain_types``), heading in a random direction; every feature is a square ring round the
platform, so the robot meets it whatever way it goes.

Command (2 values of the observation, after the base one): forward speed (m/s, along the trunk's
heading, horizontal) and yaw rate (rad/s, about world z), drawn uniformly from ``speed_range`` and
``yaw_rate_range`` and resampled every U(``command_interval_s``) s; with probability
``zero_command_prob`` a draw is (0, 0), stand still. ``reset(options={"command": (v, w)})`` holds
one command for the whole episode.

Height scan (after the command): the ground height minus the trunk's height (m) at the
:data:`~wheelleg.envs.robot.terrain_map.SCAN_POINTS` (a 15 × 11 grid, 0.4 m behind to 1.0 m
ahead and ±0.5 m sideways at 0.1 m, in the trunk's heading frame), from the terrain's own
description (:func:`~wheelleg.envs.robot.terrain.ground_scan`); ``tests/test_traverse.py`` checks it
against ``mj_ray``. The base observation's terrain entries look ahead of the wheels along the heading.

Curriculum (legged_gym's rule, per env, at each reset after an episode): up a level when the robot
ended more than half a tile from its start, down when it ended less than half as far from its start
as its commands asked (the end point of the commands followed exactly from the start pose: with a
yaw-rate command that is a circle, not the path length legged_gym's straight commands give);
past the top level, a random level. ``terrain_level`` (the attribute, and
``info["terrain_level"]``) is the level; ``set_terrain_level`` sets it (a resumed training puts
its workers back where they were); ``curriculum=False`` keeps it; ``reset(options={"level": L,
"terrain_type": name})`` pins the episode's tile, ``{"heading": yaw}`` (rad) its start heading.

Success (for the evaluation; the training pays nothing for it): the trunk has crossed the tile's
features, i.e. reached the flat border ring (Chebyshev distance from the tile centre at least
``tile_size / 2 - border``), within ``crossing_time_s`` and without falling; ``is_success`` stays
true once reached. The episode ends on a fall (tilt past ``fall_tilt_rad``, or the trunk touching
the ground: the field or any box, a stair's edge included), on leaving the map, or on a diverging
simulation; the time limit truncates it.

Reward terms (weights by name in ``reward_weights``, defaults in
:attr:`TraverseEnv.default_reward_weights`, each weighted term in ``info["reward_<name>"]``):

* ``speed_tracking`` (default 1): exp(-(v - v_cmd)² / ``tracking_sigma[0]``), per second;
* ``yaw_rate_tracking`` (default 0.5): exp(-(w - w_cmd)² / ``tracking_sigma[1]``), per second;
* ``success`` (default 0): the crossing is what the evaluation measures, not what the training pays;
* the other terms of every task (:mod:`wheelleg.envs.tasks.base`): ``fall``, the regularisation
  terms and ``early_end``. No term pays for a particular gait.

``info`` adds ``terrain_level``, ``terrain_type``, ``command_speed``, ``command_yaw_rate``,
``forward_speed``, ``yaw_rate``, ``speed_error`` (v - v_cmd, m/s), ``yaw_rate_error`` (rad/s),
``distance_from_start_m`` and ``crossed``.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

import numpy as np

from wheelleg.envs import compiled
from wheelleg.envs.compiled import entry_point, kernel
from wheelleg.envs.robot import sensing, terrain_map as _terrain_map
from wheelleg.envs.robot.model import RobotModel
from wheelleg.envs.robot.params import check_bool, check_int, check_range, check_real, check_type, check_vector
from wheelleg.envs.robot.terrain import Terrain
from wheelleg.envs.robot.terrain_map import (BOX_COLUMNS, SCAN_POINTS, SCAN_REACH, SCAN_SHAPE, BoxPool, GroundSwitch,
                                             TerrainMap, TerrainMapParams, generate, ground_scan, upload_to_renderer)
from wheelleg.envs.tasks.base import WheelLegEnv
from wheelleg.envs.tasks.rewards import per_second

SCAN_SIZE = SCAN_POINTS.shape[0]
"""Values of the height scan (165)."""
TASK_OBSERVATION = MappingProxyType({"command": 2, "height_scan": SCAN_SIZE})
"""The task's observation parts after the base one, name -> size (:attr:`TraverseEnv.task_observation`)."""
_COMMAND_AT = sensing.BASE_OBS_SIZE
_SCAN_AT = _COMMAND_AT + TASK_OBSERVATION["command"]

compiled.drop_stale_cache(__file__, sensing.__file__, _terrain_map.__file__)


@kernel
def _observe(out, trunk_xmat, qpos, qvel, actuator_force, site_xpos, ix, side, effort_scale, previous_action,
             boxes, heights, geometry, lookahead, yaw, command, points):
    """The whole observation into ``out``, in one call: the base observation
    (:func:`~wheelleg.envs.robot.sensing.fill_base_observation`, its arguments up to ``lookahead``),
    its terrain sampled ahead along the heading ``yaw`` (rad, unwrapped), then the command (2,) and
    the height scan at ``points`` (:func:`~wheelleg.envs.robot.terrain_map.ground_scan` about the
    trunk's x, y and ``yaw``) minus the trunk's height, m."""
    sensing.fill_base_observation(out, trunk_xmat, qpos, qvel, actuator_force, site_xpos, ix, side, effort_scale,
                                  previous_action, boxes, heights, geometry, lookahead, math.cos(yaw), math.sin(yaw))
    for i in range(command.shape[0]):
        out[_COMMAND_AT + i] = command[i]
    scan = out[_SCAN_AT:_SCAN_AT + points.shape[0]]
    ground_scan(boxes, heights, geometry, qpos[0], qpos[1], yaw, points, scan)
    z = qpos[2]
    for i in range(scan.shape[0]):
        scan[i] -= z


class TraverseEnv(WheelLegEnv):
    """Follow a velocity command across a terrain map. See the module docstring.

    Args (else ``ValueError``; a wrong type ``TypeError``):
        terrain_map: the map's parameters (a :class:`TerrainMapParams`, itself checked); default
            ``TerrainMapParams()``: 10 levels × the 10 types, 4 m tiles.
        map_seed: seed of the map's random tiles (rough ground and boxes), >= 0; the map is drawn
            once per env (``reset(options={"map_seed": s})`` redraws it, 0.5 s).
        terrain_types: the types episodes start on, a non-empty tuple of the map's types (default all),
            each start's drawn uniformly from it (a type named twice, twice as often).
        start_level: the level before the curriculum moves it, 0 .. levels - 1; None draws it
            uniformly per env from the env's first seed.
        curriculum: move the level between episodes by legged_gym's rule. [a bool]
        speed_range: (low, high) forward speed command, m/s, low <= high.
        yaw_rate_range: (low, high) yaw-rate command, rad/s, low <= high.
        command_interval_s: (low, high) time between command draws, s, 0 < low <= high.
        zero_command_prob: probability that a draw is the zero command, in [0, 1].
        tracking_sigma: (speed, yaw rate) widths of the tracking terms, (m/s)² and (rad/s)², > 0.
        crossing_time_s: time within which a crossing counts as success, s, > 0.
        **kwargs: :class:`~wheelleg.envs.tasks.base.WheelLegEnv` arguments.
    """

    task_observation = TASK_OBSERVATION
    command_size = sum(task_observation.values())
    terrain_ahead_along_heading = True

    reset_options = ("command", "level", "terrain_type", "heading", "map_seed")

    default_reward_weights = MappingProxyType({"speed_tracking": 1.0, "yaw_rate_tracking": 0.5,
                                               **WheelLegEnv.default_reward_weights, "success": 0.0})

    def __init__(
        self,
        terrain_map: TerrainMapParams | None = None,
        map_seed: int = 0,
        terrain_types: tuple[str, ...] | None = None,
        start_level: int | None = 0,
        curriculum: bool = True,
        speed_range: tuple[float, float] = (-0.5, 1.5),
        yaw_rate_range: tuple[float, float] = (-1.5, 1.5),
        command_interval_s: tuple[float, float] = (4.0, 8.0),
        zero_command_prob: float = 0.1,
        tracking_sigma: tuple[float, float] = (0.25, 0.25),
        crossing_time_s: float = 10.0,
        **kwargs,
    ):
        self.map_params = TerrainMapParams() if terrain_map is None else \
            check_type("terrain_map", terrain_map, TerrainMapParams)
        self.map_seed = check_int("map_seed", map_seed, 0)
        self.terrain_types = self._check_terrain_types(self.map_params.types if terrain_types is None else terrain_types)
        top = self.map_params.levels - 1
        self.start_level = None if start_level is None else check_int("start_level", start_level, 0, top)
        self.curriculum = check_bool("curriculum", curriculum)
        self.speed_range = check_range("speed_range", speed_range, -math.inf, math.inf, unit="m/s")
        self.yaw_rate_range = check_range("yaw_rate_range", yaw_rate_range, -math.inf, math.inf, unit="rad/s")
        self.command_interval_s = check_range("command_interval_s", command_interval_s, 0.0, math.inf,
                                              low_open=True, unit="s")
        self.zero_command_prob = check_real("zero_command_prob", zero_command_prob, 0.0, 1.0)
        self.tracking_sigma = tuple(
            check_real(f"tracking_sigma[{i}]", v, 0.0, low_open=True, unit=u)
            for i, (v, u) in enumerate(zip(check_vector("tracking_sigma", tracking_sigma, 2), ("(m/s)²", "(rad/s)²"))))
        self.crossing_time_s = check_real("crossing_time_s", crossing_time_s, 0.0, low_open=True, unit="s")
        self.terrain_level = self.start_level
        """The curriculum's level (None until the first reset draws it, with ``start_level=None``)."""
        if self.map_params.pool_radius < SCAN_REACH + 0.2:
            raise ValueError(f"terrain_map.pool_radius must reach past the height scan ({SCAN_REACH} m) by 0.2 m, "
                             f"got {self.map_params.pool_radius!r}")
        self._applied_terrain = None  # the terrain the model holds (_apply_terrain)
        super().__init__(**kwargs)  # draws the map when it builds the robot (_build_robot)
        w, dep = self.map_params.extent
        self._half_extent = (w / 2, dep / 2)  # the parameters' properties compute anew at every read
        self._edge = self.map_params.edge
        self._pool = BoxPool(self.model, self._map)
        self._switch = GroundSwitch(self.model, self._map)
        # the trunk on a step's edge, a box or a stair is a fall here: "terrain contact" (the map's
        # boxes are obstacles to drive over, not a top to rest on as StepClimb's step is)
        self._fall_geoms = np.array([self._floor_geom, self._switch.plane, *self._pool.geoms], dtype=np.int64)
        self._tile = self._map.tile(self.terrain_level or 0, self.terrain_types[0])
        self._episode = None  # (distance, commanded distance) of the episode that ran, for the curriculum
        self._command_now = np.zeros(2)
        self._ideal = None
        self._crossed = False
        self._fixed_command = None
        self._upload = False  # a redrawn map's field is still to reach the renderer

    # ------------------------------------------------------------------ terrain
    @property
    def terrain_map(self) -> TerrainMap:
        """The drawn map the physics uses."""
        return self._map

    @property
    def ground_switch(self) -> GroundSwitch:
        """The plane-or-field collision switch (:class:`~wheelleg.envs.robot.terrain_map.GroundSwitch`)."""
        return self._switch

    def _draw_map(self) -> None:
        """The map of ``map_seed`` and the terrain holding it (one per map: every reset applies it)."""
        self._map = generate(self.map_params, np.random.default_rng(self.map_seed))
        self._map_terrain = Terrain(friction=self.params.wheel.friction, surface=self._map)

    def _build_robot(self) -> RobotModel:
        self._draw_map()  # its terrain's friction is the robot's (self.params, set by now)
        return RobotModel.build(self.params, self._map_terrain, terrain_map=self.map_params)

    def _initial_terrain(self) -> Terrain:
        return self._map_terrain

    def _apply_terrain(self, terrain: Terrain) -> None:
        # the map stays in the model until it is redrawn: writing its 160 k field nodes again
        # took half a millisecond a reset (the randomiser draws the friction anew either way)
        if terrain is not self._applied_terrain:
            super()._apply_terrain(terrain)
            self._applied_terrain = terrain

    def _check_terrain_types(self, types) -> tuple[str, ...]:
        if not isinstance(types, (tuple, list)):
            raise TypeError(f"terrain_types must be a tuple or list of type names, got {types!r} ({type(types).__name__})")
        if not types:
            raise ValueError("terrain_types must name at least one terrain type, got ()")
        for i, name in enumerate(types):
            if name not in self.map_params.types:
                raise ValueError(f"terrain_types[{i}] must be one of the map's types {list(self.map_params.types)}, "
                                 f"got {name!r}")
        return tuple(types)

    def set_terrain_types(self, types) -> None:
        """Start the episodes from the next reset on on ``types`` (checked as the ``terrain_types``
        kwarg), each start's type drawn uniformly from the tuple, so a type named twice is drawn
        twice as often (also through ``VecEnv.env_method``: the warm start's DAgger rounds)."""
        self.terrain_types = self._check_terrain_types(types)

    def set_terrain_level(self, level: int) -> None:
        """Put the curriculum at ``level`` (0 .. levels - 1) from the next reset on (also through
        ``VecEnv.env_method``: a resumed training restores its workers' levels)."""
        self.terrain_level = check_int("level", level, 0, self.map_params.levels - 1)

    def _check_options(self, options):
        options = super()._check_options(options)
        if "command" in options:
            v, w = check_vector("reset option 'command'", options["command"], 2)
            options["command"] = (check_real("reset option 'command'[0]", v, unit="m/s"),
                                  check_real("reset option 'command'[1]", w, unit="rad/s"))
        if "level" in options:
            options["level"] = check_int("reset option 'level'", options["level"], 0, self.map_params.levels - 1)
        if "terrain_type" in options and options["terrain_type"] not in self.map_params.types:
            raise ValueError(f"reset option 'terrain_type' must be one of the map's types {list(self.map_params.types)},"
                             f" got {options['terrain_type']!r}")
        if "map_seed" in options:
            options["map_seed"] = check_int("reset option 'map_seed'", options["map_seed"], 0)
        if "heading" in options:
            options["heading"] = check_real("reset option 'heading'", options["heading"], unit="rad")
        return options

    def _next_level(self) -> int:
        """The level after the episode that ran (legged_gym's rule; the level itself without one)."""
        level, top = self.terrain_level, self.map_params.levels - 1
        if not self.curriculum or self._episode is None:
            return level
        distance, commanded = self._episode
        if distance > self.map_params.tile_size / 2:
            return level + 1 if level < top else int(self.np_random.integers(0, top + 1))
        if distance < 0.5 * commanded:
            return max(level - 1, 0)
        return level

    def _sample_task(self, options: dict[str, Any]) -> Terrain:
        rng = self.np_random
        if "map_seed" in options and options["map_seed"] != self.map_seed:
            self.map_seed = options["map_seed"]
            self._draw_map()
            self._pool.set_map(self._map)
            self._switch.set_map(self._map)
            self._upload = True  # after the reset writes the field: the renderer draws what it uploaded last
        if self.terrain_level is None:
            self.terrain_level = int(rng.integers(0, self.map_params.levels))
        self.terrain_level = self._next_level()
        self._episode = None
        level = options.get("level", self.terrain_level)
        type_name = options["terrain_type"] if "terrain_type" in options else \
            self.terrain_types[int(rng.integers(0, len(self.terrain_types)))]
        self._tile = self._map.tile(level, type_name)
        self._pool.reset()
        self._follow(*self._tile.center)  # before the reset's stance: its contacts see the boxes
        heading = float(rng.uniform(-math.pi, math.pi))  # drawn either way: the same draws follow
        self._start_heading = float(options.get("heading", heading))
        self._fixed_command = options.get("command")
        self._command_now = np.zeros(2)
        self._next_draw = 0
        self._ideal = None  # (x, y, yaw) of the commands followed exactly; from the start pose
        self._crossed = False
        self._forward_speed = self._yaw_rate_now = 0.0
        self._draw_command(0)
        return self._map_terrain

    def _after_set_const(self) -> None:
        self._pool.restore_frames()
        self._switch.restore_frame()

    def _start_pose(self) -> tuple[float, float, float]:
        x, y = self._tile.center
        return x, y, self._start_heading

    def _draw_command(self, step: int) -> None:
        """The command from control step ``step`` on, and the step of the next draw (counted in
        steps: a time sum drifts by an ulp and moves a draw by a step)."""
        if self._fixed_command is not None:
            self._command_now = np.array(self._fixed_command, dtype=float)
            self._next_draw = -1
            return
        rng = self.np_random
        if rng.uniform() < self.zero_command_prob:
            self._command_now = np.zeros(2)
        else:
            self._command_now = np.array([rng.uniform(*self.speed_range), rng.uniform(*self.yaw_rate_range)])
        self._next_draw = step + max(1, round(float(rng.uniform(*self.command_interval_s)) / self.dt))

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        if self._upload and self._renderer is not None:
            upload_to_renderer(self.model, self._renderer, name="floor")
        self._upload = False
        return obs, info

    # ------------------------------------------------------------------ observation and state
    def _bind_views(self) -> None:
        super()._bind_views()
        # every argument keeps its type from step to step (the pool's boxes are a C-contiguous
        # (k, 8) array at every placement, the command a (2,) one): the call skips numba's typing
        # of its 17 arguments, the leg indices' records among them
        self._observe_entry = entry_point(_observe, np.empty(self._obs_size), *self._sensed, np.zeros(10),
                                          np.zeros((0, len(BOX_COLUMNS))), *self.terrain.surface_arrays,
                                          sensing.LOOKAHEAD, 0.0, np.zeros(2), SCAN_POINTS)

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        del state["_observe_entry"]  # compiled code: __setstate__ binds it anew
        return state

    def _fill_observation(self, obs: np.ndarray, action: np.ndarray) -> None:
        # the field and the boxes near the robot: the box pool moves to the robot first (the
        # physics' boxes and the observation's are the same set), which only changes when the
        # robot comes within pool_radius of another tile
        self._follow(*self._qpos[:2].tolist())
        self._observe_entry(obs, *self._sensed, action, self._pool.active, *self.terrain.surface_arrays,
                            sensing.LOOKAHEAD, self._yaw_unwrapped, self._command_now, SCAN_POINTS)

    def _follow(self, x: float, y: float) -> None:
        """Fit the physics' ground to the robot at world (x, y), m, for the steps to come: the
        boxes of the tiles near it, and the plane or the field under it."""
        self._switch.update(x, y, self._pool, self._pool.update(x, y))

    def _task_mirror(self) -> tuple[np.ndarray, np.ndarray]:
        # the speed command stays, the yaw-rate command changes sign; the scan's grid (x outer, y
        # inner, symmetric in y) runs its y the other way
        scan = np.arange(SCAN_SIZE).reshape(SCAN_SHAPE)[:, ::-1].reshape(-1)
        return np.concatenate([[0, 1], 2 + scan]), np.concatenate([[1.0, -1.0], np.ones(SCAN_SIZE)])

    def _update_task_state(self) -> None:
        # Python floats throughout: numpy's scalar arithmetic costs several times as much, per step
        now = self._steps_taken * self.dt
        x0, y0 = self._start_xy.tolist()
        ix, iy, iyaw = (x0, y0, self._start_yaw) if self._ideal is None else self._ideal
        v, w = self._command_now.tolist()
        iyaw += w * self.dt
        self._ideal = (ix + v * math.cos(iyaw) * self.dt, iy + v * math.sin(iyaw) * self.dt, iyaw)
        commanded = math.hypot(self._ideal[0] - x0, self._ideal[1] - y0)
        x, y = self._qpos[:2].tolist()
        vx, vy = self._qvel[:2].tolist()
        yaw = self._yaw_unwrapped
        self._forward_speed = vx * math.cos(yaw) + vy * math.sin(yaw)
        self._yaw_rate_now = self._trunk_yaw_rate()
        self._speed_error = self._forward_speed - v
        self._yaw_rate_error = self._yaw_rate_now - w
        cx, cy = self._tile.center
        self._distance_m = math.hypot(x - x0, y - y0)
        if not self._crossed and not self._fell and now <= self.crossing_time_s:
            self._crossed = max(abs(x - cx), abs(y - cy)) >= self._edge
        self._episode = (self._distance_m, commanded)
        self._tracked = self._command_now  # what this step is rewarded against
        if self._steps_taken == self._next_draw:  # the command of the next step (its observation comes first)
            self._draw_command(self._steps_taken)

    def _is_success(self) -> bool:
        return self._crossed

    def _out_of_bounds(self) -> bool:
        x, y = self._qpos[:2].tolist()
        half_w, half_d = self._half_extent
        return abs(x) > half_w or abs(y) > half_d

    # ------------------------------------------------------------------ reward terms
    @per_second
    def _reward_speed_tracking(self) -> float:
        return math.exp(-self._speed_error ** 2 / self.tracking_sigma[0])

    @per_second
    def _reward_yaw_rate_tracking(self) -> float:
        return math.exp(-self._yaw_rate_error ** 2 / self.tracking_sigma[1])

    def _task_info(self) -> dict[str, Any]:
        return {"terrain_level": self._tile.level, "terrain_type": self._tile.type_name,
                "command_speed": float(self._tracked[0]), "command_yaw_rate": float(self._tracked[1]),
                "forward_speed": self._forward_speed, "yaw_rate": self._yaw_rate_now,
                "speed_error": self._speed_error, "yaw_rate_error": self._yaw_rate_error,
                "distance_from_start_m": self._distance_m, "crossed": self._crossed}

