"""A terrain map of mixed tiles for velocity-command locomotion (legged_gym style): a coarse
heightfield for the smooth ground and boxes for every sharp edge.

The map is a grid of square tiles: tile row = difficulty level ``0 .. levels-1`` (difficulty
``d = level / (levels - 1)``), tile column = terrain type (:attr:`TerrainMapParams.types`, by
default all of :data:`TERRAIN_TYPES`). Every tile has a flat start platform at its centre and a
flat border ring at the common base height 0 on its outside, so the robot can drive from one tile
into the next. Each feature is symmetric about the tile centre (square rings, a pyramid), so a
robot starting on the platform meets it whatever its heading: "up" means the ground rises going
outward from the platform (the platform sits in a pit), "down" that it falls (the platform is a
raised top); a ``step_up`` tile is a raised curb band round the platform (up onto it, then down),
a ``step_down`` tile a raised platform. Feature sizes go linearly in d from the easiest to the
hardest level (the ranges are the ``(level 0, top level)`` pairs of :class:`TerrainMapParams`).

Why two kinds of geometry (``tests/benchmarks/bench_hfield.py``, and the Traverse env's
``mj_step`` timers in the README): MuJoCo's heightfield collider tests every cell under a wheel,
so a 0.02 m field, fine enough for a step edge within a fifth of the wheel radius, cost 5.3 times
the physics of a flat floor (229 vs 43 µs per ``mj_step`` with the robot standing); a 0.1 m field
costs what the plane does (42 µs) but rounds an edge into a 0.1 m ramp. So the heightfield is
coarse (``cell`` 0.1 m) and carries what is smooth or has no edge: flat ground, rough ground,
slopes (their faces are planes, which the triangulated field represents exactly), the floor of pits
and ditches; every sharp edge (stairs, steps and curbs, ditch rims, scattered boxes) is a box with
its exact size, as the StepClimb steps are. The boxes of the whole map are a list
(:attr:`TerrainMap.boxes`); the physics holds only those of the tiles near the robot, in a pool of
box geoms (:class:`BoxPool`), because MuJoCo updates every geom's pose every substep (600 static
boxes cost 12-26 µs per ``mj_step``). The heightfield under a box is at or below its top, so the
ground is the higher of the two everywhere (:func:`ground_height`).

Coordinates. World x runs along the tile columns (types), world y along the tile rows (levels);
the tiles are centred at the world origin, so they cover ``|x| <= width / 2``, ``|y| <= depth / 2``
with ``(width, depth) = TerrainMapParams.tiles_extent``, and a flat apron at 0 of ``apron`` m
surrounds them (the field covers :attr:`TerrainMapParams.extent`): a robot on a tile at the map's
edge drives off its tile onto level ground, not off the world. ``TerrainMap.heights[i, j]`` (m) is the field
at the grid node ``x = -width/2 + j·dx``, ``y = -depth/2 + i·dy`` (dx = dy = ``cell`` up to
rounding), rows along y and columns along x: the layout of MuJoCo's ``hfield_data`` (row ``r``,
column ``c`` at ``data[r*ncol + c]``).

The field between the nodes is MuJoCo's triangulation of the grid: each cell is cut into two
triangles by the diagonal from node (r, c) to node (r+1, c+1), the corner at the lowest x and y
to the corner at the highest. Read in MuJoCo's source (google-deepmind/mujoco,
``src/engine/engine_ray.c``, ``mj_rayHfield``: triangles {(c,r), (c+1,r), (c+1,r+1)} and
{(c,r), (c+1,r+1), (c,r+1)}; ``src/engine/engine_collision_convex.c``, ``mjc_ConvexHField``:
``addPrismVert`` feeds the vertices (c,r+1), (c,r), (c+1,r+1), (c+1,r), ... into a sliding window of
three, which gives the same two triangles; read at a main-branch snapshot of the source).
:func:`surface_height` evaluates exactly that surface; ``tests/test_terrain_map.py`` checks it on
the installed MuJoCo against ``mujoco.mj_ray`` and a sphere's contacts on a saddle-shaped cell,
and the whole ground (field and boxes) against ``mj_ray`` on the robot's model.

A box is a row of :data:`BOX_COLUMNS` (named by :data:`BOX`): centre x, y, half extents along
its own axes, the cosine and sine of its turn about z, and its top and bottom z, m.

MuJoCo integration: :func:`add_heightfield` adds the ``hfield`` asset and a world geom to an
``MjSpec`` and :func:`add_box_pool` the pool body; :func:`apply_map` writes a map into the
compiled model's ``hfield_data`` in place and :class:`BoxPool` moves the pool's boxes (no
recompiling, so maps can be redrawn between episodes); :func:`upload_to_renderer` re-uploads the
field to a renderer's GPU copy; :func:`render_overview` draws the whole map from above.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import mujoco
import numpy as np

from wheelleg.envs.compiled import entry_point, kernel
from wheelleg.envs.robot.params import (INF, NON_NEGATIVE, POSITIVE, check_fields, check_int, check_real,
                                        check_type, check_vector)

TERRAIN_TYPES = ("flat", "rough", "slope_up", "slope_down", "stairs_up", "stairs_down", "step_up", "step_down",
                 "ditch", "boxes")
"""The tile types, in the default column order of the map."""
RANDOM_TYPES = ("rough", "boxes")
"""The types drawn from the random generator; the others depend on the difficulty only."""
BOX_TYPES = ("stairs_up", "stairs_down", "step_up", "step_down", "ditch", "boxes")
"""The types whose edges are boxes."""

BOX_COLUMNS = ("cx", "cy", "half_x", "half_y", "cos", "sin", "top", "bottom")
BOX = namedtuple("BoxColumn", BOX_COLUMNS)(*range(len(BOX_COLUMNS)))
"""Column of each box quantity in a (n, 8) box array, by name (compile-time constants of the kernels)."""
BOX_DEPTH = 0.05
"""How far a box reaches below the ground it stands on, m (no gap under its sides)."""

SCAN_X = np.round(np.arange(15) * 0.1 - 0.4, 12)
"""Forward offsets of the default height scan, m (trunk heading frame, x forward): -0.4 .. 1.0 by 0.1."""
SCAN_Y = np.round(np.arange(11) * 0.1 - 0.5, 12)
"""Sideways offsets of the default height scan, m (y left): -0.5 .. 0.5 by 0.1."""
SCAN_SHAPE = (len(SCAN_X), len(SCAN_Y))
"""(15, 11): the default scan as a grid, x outer (``scan.reshape(SCAN_SHAPE)[i, j]`` is at
``(SCAN_X[i], SCAN_Y[j])``)."""
SCAN_POINTS = np.ascontiguousarray(np.stack(np.meshgrid(SCAN_X, SCAN_Y, indexing="ij"), axis=-1).reshape(-1, 2))
"""(165, 2) float64: the default scan points (x, y) in the trunk's heading frame, m, x-major."""
SCAN_POINTS.flags.writeable = False
SCAN_REACH = float(np.max(np.abs(SCAN_POINTS)))
"""The farthest a default scan point lies from the trunk along either axis, m (1.0)."""

BASE_DEPTH = 0.1
"""Thickness of the solid MuJoCo puts below the heightfield's lowest level (``hfield size[3]``),
m: it only has to be positive; nothing reaches the bottom of the field."""


def _check_ends(name: str, value, low: float, high: float = INF, *, low_open: bool = False,
                unit: str = "") -> tuple[float, float]:
    """A ``(level 0, top level)`` pair of floats, each in ``low..high``; either may be the larger
    (a stair tread shrinks with difficulty)."""
    return tuple(check_real(f"{name}[{i}]", v, low, high, low_open=low_open, unit=unit)
                 for i, v in enumerate(check_vector(name, value, 2)))


def _whole(name: str, value: float, unit_name: str) -> int:
    """``value`` as a whole number (to 1e-6), else ``ValueError`` naming ``name``."""
    n = round(value)
    if n < 1 or abs(value - n) > 1e-6 * max(1.0, abs(value)):
        raise ValueError(f"{name} must be a whole number of {unit_name}, got {value:.9g} of them")
    return n


def _lerp(pair: tuple[float, float], d: float) -> float:
    return pair[0] + d * (pair[1] - pair[0])


@dataclass(frozen=True)
class TerrainMapParams:
    """The terrain map: its grid, its tiles and the range of every feature.

    Each range is a pair ``(at level 0, at the top level)``; a tile at difficulty d gets
    ``first + d·(second - first)`` (a tread narrows, so its pair falls). Lengths in m, angles in rad.
    Every field is checked when the dataclass is made: a wrong type raises ``TypeError``, a value
    out of its range ``ValueError``, each naming ``TerrainMapParams.field``. Grid constraints:
    ``tile_size``, ``platform`` and ``border`` whole numbers of ``cell`` (so the platform's and the
    border's edges are grid lines), ``rough_cell`` a whole number of cells; the features must fit
    between the platform and the border (the turned curb's corners, the ditch's outer rim and the
    widest box inside ``tile_size / 2 - border``).
    """

    levels: int = 10
    """Difficulty levels (tile rows), whole number >= 2 (level 0 is the easiest, d = 0)."""
    tile_size: float = 4.0
    """Side of each square tile, m, > 0: the ring features need about 1.2 m from the platform
    edge outward (legged_gym's tiles are 8 m for a larger legged robot)."""
    cell: float = 0.1
    """Heightfield grid spacing, m, > 0: the field only carries smooth ground (the edges are
    boxes), which a 0.1 m grid holds exactly (slopes) or by definition (rough ground drawn on it),
    at the collision cost of a plane; a map of 10 × 10 tiles of 4 m is 401 × 401 nodes."""
    platform: float = 1.4
    """Side of the flat start platform at each tile's centre, m, > 0: room for the robot turned
    any way (its tyres reach 0.55 m from the trunk centre: 0.44 m wheelbase, 0.77 m track, 0.1 m
    radius) with a margin for its start pose; at 1.0 m a robot turned 45° stood against the first
    stair. On the step tiles the flat start area is the outline turned with the feature, which
    holds the disc of this half-side (``step_distance`` > ``platform / 2``)."""
    border: float = 0.1
    """Width of the flat ring at height 0 round each tile's edge, m, >= 0: neighbouring tiles
    meet on 2 × border of level ground."""
    types: tuple[str, ...] = TERRAIN_TYPES
    """Tile types by column, non-empty, each once, from :data:`TERRAIN_TYPES`."""
    rough_amplitude: tuple[float, float] = (0.0, 0.04)
    """rough: half range of the uniform height noise, m, each >= 0 (noise in ±amplitude)."""
    rough_cell: float = 0.1
    """rough: spacing of the noise grid, m (a whole number of cells >= 1); the noise is
    interpolated bilinearly between its nodes, as legged_gym's ``random_uniform_terrain`` does
    (a fresh value every few cm would be a washboard finer than the tyre)."""
    slope_angle: tuple[float, float] = (0.0, math.radians(25.0))
    """slope_up / slope_down: the pyramid's face angle, rad, each in [0, π/2) (default 0 → 25°)."""
    stairs_rise: tuple[float, float] = (0.04, 0.20)
    """stairs_up / stairs_down: rise of each step, m, each > 0."""
    stairs_tread: tuple[float, float] = (0.6, 0.3)
    """stairs_up / stairs_down: tread, m, each > 0; the first edge is the platform's edge and the
    steps go on outward until the border ring (the last tread may be shorter)."""
    step_height: tuple[float, float] = (0.02, 0.24)
    """step_up / step_down: height of the curb band or of the raised platform, m, each > 0."""
    step_distance: float = 0.8
    """step_up / step_down: half-side of the square outline of the raised platform and of the
    curb band's inner edge, m (beyond ``platform / 2``)."""
    curb_width: float = 0.5
    """step_up: width of the curb band, m, > 0: the robot climbs onto it and off its far side."""
    step_rotation: tuple[float, float] = (0.0, math.radians(45.0))
    """step_up / step_down: the square outline is turned by this angle about the tile centre, rad,
    each in [0, π/4] (default 0 → 45°): the robot driving straight out of the platform along a tile
    axis then meets the edge at an angle up to 45° instead of head-on."""
    ditch_width: tuple[float, float] = (0.05, 0.30)
    """ditch: width of the square trench, m, each > 0 (box rims: exact)."""
    ditch_depth: float = 0.20
    """ditch: depth of the trench, m, >= 0.15: 1.5 wheel radii, more than a plain wheel rolls up
    (about one radius), so a wheel that drops in has to be lifted out: the trench is a gap to
    cross, not a dip to roll through (a 0.3 m trench is wider than the wheel, whose rim reaches
    the bottom)."""
    ditch_distance: float = 1.0
    """ditch: distance of the trench's inner rim from the tile centre, m (beyond ``platform / 2``)."""
    box_height: tuple[float, float] = (0.02, 0.15)
    """boxes: largest box height, m, each > 0; each box's height is drawn uniformly from
    [box_height / 2, box_height] of its tile (legged_gym's discrete obstacles)."""
    box_side: tuple[float, float] = (0.3, 0.5)
    """boxes: range of the uniformly drawn box side, m, (low, high) with 0 < low <= high (not a
    difficulty range)."""
    box_count: int = 16
    """boxes: boxes per tile, whole number >= 0 (16 cover about a fifth of a default tile's
    feature area; overlapping boxes merge, the higher one on top)."""
    apron: float = 2.0
    """Width of the flat ground at 0 round the tiles, m, >= 0, a whole number of cells: without it a
    robot on an edge tile heading outward fell off the world before it reached the tile's border."""
    pool_radius: float = 1.5
    """Boxes of the tiles within this distance (along x and y) of the trunk are in the physics,
    m, in [1.0, tile_size / 2): beyond the wheels' reach (0.7 m) with room for a control step's
    motion, and under half a tile, so at most 2 × 2 tiles are near at once (:class:`BoxPool`)."""

    def __post_init__(self):
        check_int("TerrainMapParams.levels", self.levels, 2)
        check_int("TerrainMapParams.box_count", self.box_count, 0)
        check_fields(self, tile_size=POSITIVE, cell=POSITIVE, platform=POSITIVE, border=NON_NEGATIVE,
                     rough_cell=POSITIVE, step_distance=POSITIVE, ditch_distance=POSITIVE, curb_width=POSITIVE)
        check_real("TerrainMapParams.ditch_depth", self.ditch_depth, 0.15, unit="m")
        _whole("TerrainMapParams.tile_size", self.tile_size / (2 * self.cell), "cell pairs (2 × cell)")
        _whole("TerrainMapParams.platform", self.platform / (2 * self.cell), "cell pairs (2 × cell)")
        if self.border > 0:
            _whole("TerrainMapParams.border", self.border / self.cell, "cells")
        check_real("TerrainMapParams.apron", self.apron, 0.0, unit="m")
        if self.apron > 0:
            _whole("TerrainMapParams.apron", self.apron / self.cell, "cells")
        _whole("TerrainMapParams.rough_cell", self.rough_cell / self.cell, "cells")
        check_type("TerrainMapParams.types", self.types, tuple)
        if not self.types:
            raise ValueError("TerrainMapParams.types must name at least one terrain type, got ()")
        for i, name in enumerate(self.types):
            if not isinstance(name, str) or name not in TERRAIN_TYPES:
                raise ValueError(f"TerrainMapParams.types[{i}] must be one of {list(TERRAIN_TYPES)}, got {name!r}")
        if len(set(self.types)) != len(self.types):
            raise ValueError(f"TerrainMapParams.types must name each type once, got {self.types!r}")
        _check_ends("TerrainMapParams.rough_amplitude", self.rough_amplitude, 0.0, unit="m")
        _check_ends("TerrainMapParams.slope_angle", self.slope_angle, 0.0, math.nextafter(math.pi / 2, 0.0),
                    unit="rad (below π/2)")
        _check_ends("TerrainMapParams.stairs_rise", self.stairs_rise, 0.0, low_open=True, unit="m")
        _check_ends("TerrainMapParams.stairs_tread", self.stairs_tread, 0.0, low_open=True, unit="m")
        _check_ends("TerrainMapParams.step_height", self.step_height, 0.0, low_open=True, unit="m")
        _check_ends("TerrainMapParams.step_rotation", self.step_rotation, 0.0, math.pi / 4, unit="rad")
        _check_ends("TerrainMapParams.ditch_width", self.ditch_width, 0.0, low_open=True, unit="m")
        _check_ends("TerrainMapParams.box_height", self.box_height, 0.0, low_open=True, unit="m")
        lo, hi = _check_ends("TerrainMapParams.box_side", self.box_side, 0.0, low_open=True, unit="m")
        if hi < lo:
            raise ValueError(f"TerrainMapParams.box_side must be (low, high) with low <= high, got {self.box_side!r}")
        inner, outer, c = self.platform / 2, self.edge, self.cell
        if outer - inner < 2 * c:
            raise ValueError(f"TerrainMapParams.platform must leave two cells of feature ring inside the border: "
                             f"platform / 2 + border <= tile_size / 2 - 2 cell = {self.tile_size / 2 - 2 * c:.6g} m, "
                             f"got platform {self.platform!r} with border {self.border!r}")
        turn = max(self.step_rotation)
        # the turned curb's outer corners reach (distance + width)·(cos + sin) along the axes
        check_real("TerrainMapParams.step_distance", self.step_distance, inner,
                   outer / (math.cos(turn) + math.sin(turn)) - self.curb_width, low_open=True,
                   unit="m (beyond platform / 2, the turned curb band inside the border)")
        widest = max(self.ditch_width)
        # the field rises to the border within the last cell, under the outer rim
        check_real("TerrainMapParams.ditch_distance", self.ditch_distance, inner, outer - widest - c, low_open=True,
                   unit="m (beyond platform / 2, the widest trench and a cell inside the border)")
        if hi > outer - inner:
            raise ValueError(f"TerrainMapParams.box_side must fit between the platform and the border "
                             f"({outer - inner:.6g} m), got {self.box_side!r}")
        check_real("TerrainMapParams.pool_radius", self.pool_radius, 1.0, math.nextafter(self.tile_size / 2, 0.0),
                   unit="m (from the wheels' reach to below half a tile)")

    # ------------------------------------------------------------------ grid
    @property
    def tile_cells(self) -> int:
        """Cells along a tile's side (even)."""
        return 2 * round(self.tile_size / (2 * self.cell))

    @property
    def edge(self) -> float:
        """Distance of the border ring's inner edge from a tile's centre, m: ``tile_size / 2 - border``."""
        return self.tile_size / 2 - self.border

    @property
    def apron_cells(self) -> int:
        """Cells of the apron on each side."""
        return round(self.apron / self.cell)

    @property
    def grid_shape(self) -> tuple[int, int]:
        """(rows along y, columns along x) of :attr:`TerrainMap.heights`: ``levels``, ``len(types)``
        tiles of :attr:`tile_cells` cells each, the apron's cells on both sides, plus the last node."""
        n, a = self.tile_cells, 2 * self.apron_cells
        return (self.levels * n + a + 1, len(self.types) * n + a + 1)

    @property
    def tiles_extent(self) -> tuple[float, float]:
        """(width along x, depth along y) of the tiles, m; they are centred at the world origin."""
        return (len(self.types) * self.tile_size, self.levels * self.tile_size)

    @property
    def extent(self) -> tuple[float, float]:
        """(width along x, depth along y) of the heightfield, m: the tiles and the apron."""
        w, dep = self.tiles_extent
        return (w + 2 * self.apron, dep + 2 * self.apron)

    def difficulty(self, level: int) -> float:
        """d = level / (levels - 1), in [0, 1]."""
        level = check_int("level", level, 0, self.levels - 1)
        return level / (self.levels - 1)

    @cached_property
    def height_bounds(self) -> tuple[float, float]:
        """(-reach, reach): the range the heightfield spans, m, where reach is the largest field
        height above or below 0 any map of these parameters can have (over every level of every
        type in :attr:`types`). MuJoCo stores elevations as float32 fractions of the range
        (resolution about 2 · reach × 6e-8 m); symmetric, so that the base height 0 is stored exactly."""
        lows, highs = [0.0], [0.0]
        for name in self.types:
            for level in range(self.levels):
                f = tile_features(self, name, self.difficulty(level))
                lows.append(f["field_low"])
                highs.append(f["field_high"])
        # an all-flat map still gets the range MuJoCo needs (> 0)
        reach = max(-min(lows), max(highs), 0.005)
        return -reach, reach

    @cached_property
    def pool_capacity(self) -> int:
        """Box geoms the physics needs: the most boxes in any 2 × 2 block of neighbouring tiles (a
        :attr:`pool_radius` under half a tile reaches no farther), at least 1."""
        counts = np.array([[tile_box_count(self, name, self.difficulty(level)) for name in self.types]
                           for level in range(self.levels)])
        padded = np.pad(counts, ((0, 1), (0, 1)))
        blocks = padded[:-1, :-1] + padded[1:, :-1] + padded[:-1, 1:] + padded[1:, 1:]
        return max(int(blocks.max()), 1)


# ---------------------------------------------------------------------------- tile features
def _stairs(p: TerrainMapParams, d: float) -> tuple[float, float, int]:
    """(rise, tread, steps) of a stairs tile at difficulty d: edges at ``platform/2 + k·tread``
    for k < steps, the last one inside the border."""
    rise, tread = _lerp(p.stairs_rise, d), _lerp(p.stairs_tread, d)
    steps = max(1, math.ceil((p.edge - p.platform / 2) / tread - 1e-9))
    return rise, tread, steps


def tile_features(params: TerrainMapParams, type_name: str, d: float) -> dict[str, float]:
    """The deterministic sizes of a tile of ``type_name`` at difficulty ``d`` (m, rad, counts),
    with ``low`` and ``high``: the range its ground can take, and ``field_low``, ``field_high``:
    that of its heightfield, m. Keys by type: rough ``amplitude``; slope ``angle``, ``drop``
    (platform to border); stairs ``rise``, ``tread``, ``steps``, ``drop``; step ``height``,
    ``rotation``, ``distance`` (and ``width`` of the step_up curb); ditch ``width``, ``depth``,
    ``distance``; boxes ``height`` (the largest); flat none."""
    check_type("type_name", type_name, str)
    if type_name not in TERRAIN_TYPES:
        raise ValueError(f"type_name must be one of {list(TERRAIN_TYPES)}, got {type_name!r}")
    d = check_real("d", d, 0.0, 1.0)
    p = params
    run = p.edge - p.platform / 2  # platform edge to border ring
    field_low = field_high = None
    if type_name == "flat":
        f, low, high = {}, 0.0, 0.0
    elif type_name == "rough":
        a = _lerp(p.rough_amplitude, d)
        f, low, high = {"amplitude": a}, -a, a
    elif type_name.startswith("slope"):
        angle = _lerp(p.slope_angle, d)
        drop = math.tan(angle) * run
        f = {"angle": angle, "drop": drop}
        low, high = (-drop, 0.0) if type_name == "slope_up" else (0.0, drop)
    elif type_name.startswith("stairs"):
        rise, tread, steps = _stairs(p, d)
        f = {"rise": rise, "tread": tread, "steps": steps, "drop": steps * rise}
        low, high = (-steps * rise, 0.0) if type_name == "stairs_up" else (0.0, steps * rise)
        field_low, field_high = (low, 0.0) if type_name == "stairs_up" else (0.0, 0.0)
    elif type_name.startswith("step"):
        height = _lerp(p.step_height, d)
        f = {"height": height, "rotation": _lerp(p.step_rotation, d), "distance": p.step_distance}
        if type_name == "step_up":
            f["width"] = p.curb_width
        low, high = 0.0, height
        field_low = field_high = 0.0
    elif type_name == "ditch":
        f = {"width": _lerp(p.ditch_width, d), "depth": p.ditch_depth, "distance": p.ditch_distance}
        low, high = -p.ditch_depth, 0.0
    else:  # boxes
        h = _lerp(p.box_height, d)
        f, low, high = {"height": h}, 0.0, h
        field_low = field_high = 0.0
    f["low"], f["high"] = low, high
    f["field_low"] = low if field_low is None else field_low
    f["field_high"] = high if field_high is None else field_high
    return f


def tile_box_count(params: TerrainMapParams, type_name: str, d: float) -> int:
    """How many boxes a tile of ``type_name`` at difficulty ``d`` has (the same for every seed)."""
    if type_name == "stairs_up":
        return 4 * _stairs(params, d)[2]
    if type_name == "stairs_down":
        return _stairs(params, d)[2]
    return {"step_up": 4, "step_down": 1, "ditch": 5, "boxes": params.box_count}.get(type_name, 0)


def _box(cx, cy, hx, hy, top, bottom, yaw=0.0) -> list[float]:
    return [cx, cy, hx, hy, math.cos(yaw), math.sin(yaw), top, bottom]


def _frame(inner: float, outer: float, top: float, bottom: float, yaw: float = 0.0) -> list[list[float]]:
    """The four boxes of a square ring from Chebyshev distance ``inner`` to ``outer`` about the
    origin, turned by ``yaw``: two sides the full outer width, two between them."""
    w, mid = (outer - inner) / 2, (outer + inner) / 2
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for u, v, hx, hy in ((mid, 0.0, w, inner), (-mid, 0.0, w, inner), (0.0, mid, outer, w), (0.0, -mid, outer, w)):
        out.append(_box(c * u - s * v, s * u + c * v, hx, hy, top, bottom, yaw))
    return out


def _tile_layout(params: TerrainMapParams, type_name: str, d: float,
                 rng: np.random.Generator) -> tuple[np.ndarray, list[list[float]]]:
    """(field, boxes) of one tile: the (n+1, n+1) heightfield node heights, m, rows along y (n =
    tile_cells), and its boxes in tile coordinates (centre at 0); see the module docstring."""
    p, c, n = params, params.cell, params.tile_cells
    inner, outer = p.platform / 2, p.edge
    f = tile_features(p, type_name, d)
    a = np.arange(-(n // 2), n // 2 + 1) * c  # node offsets from the centre, m
    A, B = a[None, :], a[:, None]  # x along columns, y along rows
    R = np.maximum(np.abs(A), np.abs(B))  # Chebyshev distance, m: the square rings
    eps = 1e-9 * p.tile_size
    h = np.zeros((n + 1, n + 1))
    boxes: list[list[float]] = []
    if type_name == "rough":
        amp, k = f["amplitude"], round(p.rough_cell / c)
        m = -(-(n // 2) // k)  # coarse nodes each side of the centre, covering the tile
        coarse = rng.uniform(-amp, amp, size=(2 * m + 1, 2 * m + 1))
        ca = np.arange(-m, m + 1) * k * c
        cr = np.maximum(np.abs(ca[None, :]), np.abs(ca[:, None]))
        coarse[(cr <= inner + eps) | (cr >= outer - eps)] = 0.0  # the noise fades into platform and border
        s = (np.arange(n + 1) - n // 2 + m * k) / k  # node in coarse units
        i0 = np.minimum(np.floor(s).astype(int), 2 * m - 1)
        t = s - i0
        rows = coarse[i0] * (1 - t)[:, None] + coarse[i0 + 1] * t[:, None]  # along y
        h = rows[:, i0] * (1 - t)[None, :] + rows[:, i0 + 1] * t[None, :]  # then along x
        h[(R <= inner + eps) | (R >= outer - eps)] = 0.0
    elif type_name.startswith("slope"):
        sign = -1.0 if type_name == "slope_up" else 1.0
        h = sign * math.tan(f["angle"]) * np.clip(outer - R, 0.0, outer - inner)
    elif type_name == "stairs_up":  # a pit: frames rising outward; the field is the pit's floor under them
        rise, tread, steps, drop = f["rise"], f["tread"], f["steps"], f["drop"]
        for k in range(steps):
            boxes += _frame(inner + k * tread, outer, -(steps - k - 1) * rise, -drop - BOX_DEPTH)
        h = np.where(R < outer - eps, -drop, 0.0)  # the ramp to the border lies under the last frame
    elif type_name == "stairs_down":  # nested squares, the highest in the middle
        rise, tread, steps = f["rise"], f["tread"], f["steps"]
        for k in range(steps):
            e = inner + k * tread
            boxes.append(_box(0.0, 0.0, e, e, (steps - k) * rise, -BOX_DEPTH))
    elif type_name == "step_down":  # a raised, turned platform
        e = f["distance"]
        boxes.append(_box(0.0, 0.0, e, e, f["height"], -BOX_DEPTH, f["rotation"]))
    elif type_name == "step_up":  # a turned curb band round the platform
        boxes += _frame(f["distance"], f["distance"] + f["width"], f["height"], -BOX_DEPTH, f["rotation"])
    elif type_name == "ditch":  # box rims over a field at the trench floor (not at 0 under them:
        # coincident with their tops, a wheel got contacts from both)
        e, w, depth = f["distance"], f["width"], f["depth"]
        boxes.append(_box(0.0, 0.0, e, e, 0.0, -depth - BOX_DEPTH))
        boxes += _frame(e + w, outer, 0.0, -depth - BOX_DEPTH)
        h = np.where(R < outer - eps, -depth, 0.0)  # the ramp to the border lies under the outer rim
    elif type_name == "boxes":
        hmax = f["height"]
        for _ in range(p.box_count):
            side = rng.uniform(*p.box_side)
            for _attempt in range(10_000):
                x0, y0 = rng.uniform(-outer, outer - side, size=2)
                # outside the platform: the box's square misses the platform's
                if x0 > inner or x0 + side < -inner or y0 > inner or y0 + side < -inner:
                    break
            else:  # unreachable for valid parameters: the feature area is most of the tile
                raise RuntimeError("could not place a box outside the platform")
            boxes.append(_box(x0 + side / 2, y0 + side / 2, side / 2, side / 2, rng.uniform(hmax / 2, hmax),
                              -BOX_DEPTH))
    return h, boxes


# ---------------------------------------------------------------------------- the map
@dataclass(frozen=True)
class Tile:
    """One tile of a :class:`TerrainMap`."""

    level: int
    """Difficulty level (tile row), 0 .. levels-1."""
    type_index: int
    """Column, index into :attr:`TerrainMapParams.types`."""
    type_name: str
    difficulty: float
    """d = level / (levels - 1)."""
    center: tuple[float, float]
    """Tile centre, world (x, y), m: the middle of the start platform."""
    features: Mapping[str, float] = field(compare=False)
    """The tile's deterministic sizes (:func:`tile_features`), read-only."""


def _normalise(params: TerrainMapParams, heights: np.ndarray) -> np.ndarray:
    """Heights (m) as MuJoCo's float32 elevation fractions of :attr:`TerrainMapParams.height_bounds`."""
    lo, hi = params.height_bounds
    return np.clip((heights - lo) / (hi - lo), 0.0, 1.0).astype(np.float32)


@dataclass(frozen=True, eq=False)
class TerrainMap:
    """A drawn map: the heightfield, the boxes, its parameters and its tiles.

    ``heights`` (``params.grid_shape``, float64, m, read-only) is checked (finite, inside
    ``params.height_bounds``) and rounded, when the map is made, to what the MuJoCo model stores
    (float32 fractions of the height range, see :func:`apply_map`), so :meth:`height_at` is the
    simulated surface to rounding (1e-15 m), not just to float32's 1e-7 m. ``boxes`` is (n, 8)
    float64 (:data:`BOX`), world coordinates, tile by tile: the boxes of tile t are rows
    ``box_offsets[t]:box_offsets[t + 1]``. ``tiles`` is level-major: ``tiles[level *
    len(params.types) + type_index]``, the order of ``box_offsets`` too.
    """

    params: TerrainMapParams
    heights: np.ndarray
    tiles: tuple[Tile, ...]
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, len(BOX_COLUMNS))))
    box_offsets: np.ndarray | None = None
    """(tiles + 1,) int64 offsets into ``boxes``; None: all tiles without boxes (``boxes`` empty)."""

    def __post_init__(self):
        p = check_type("TerrainMap.params", self.params, TerrainMapParams)
        h = np.asarray(self.heights, dtype=float)
        if h.shape != p.grid_shape:
            raise ValueError(f"TerrainMap.heights must have the grid shape {p.grid_shape}, got {h.shape}")
        lo, hi = p.height_bounds
        if not np.all(np.isfinite(h)) or h.min() < lo - 1e-9 or h.max() > hi + 1e-9:
            raise ValueError(f"TerrainMap.heights must be finite and within params.height_bounds "
                             f"[{lo:.6g}, {hi:.6g}] m, got [{np.nanmin(h):.6g}, {np.nanmax(h):.6g}]")
        data = _normalise(p, h)
        data.flags.writeable = False
        stored = np.ascontiguousarray(lo + data.astype(np.float64) * (hi - lo))
        stored.flags.writeable = False
        object.__setattr__(self, "heights", stored)
        object.__setattr__(self, "_data", data)
        w, dep = p.extent
        nrow, ncol = p.grid_shape
        geometry = np.array([-w / 2, -dep / 2, (2 * (w / 2)) / (ncol - 1), (2 * (dep / 2)) / (nrow - 1)])
        geometry.flags.writeable = False
        object.__setattr__(self, "_geometry", geometry)
        ntiles = p.levels * len(p.types)
        if len(check_type("TerrainMap.tiles", self.tiles, tuple)) != ntiles:
            raise ValueError(f"TerrainMap.tiles must hold {ntiles} tiles, got {len(self.tiles)}")
        boxes = np.ascontiguousarray(self.boxes, dtype=float).reshape(-1, len(BOX_COLUMNS))
        offsets = np.zeros(ntiles + 1, np.int64) if self.box_offsets is None else \
            np.asarray(self.box_offsets, dtype=np.int64)
        if self.box_offsets is None and len(boxes):
            raise ValueError("TerrainMap.box_offsets must say which tile each box belongs to")
        if offsets.shape != (ntiles + 1,) or offsets[0] != 0 or offsets[-1] != len(boxes) or \
                np.any(np.diff(offsets) < 0):
            raise ValueError(f"TerrainMap.box_offsets must be {ntiles + 1} rising offsets from 0 to the "
                             f"{len(boxes)} boxes, got {offsets.tolist()[:5]}...")
        if not np.all(np.isfinite(boxes)) or np.any(boxes[:, [BOX.half_x, BOX.half_y]] <= 0) or \
                np.any(boxes[:, BOX.top] <= boxes[:, BOX.bottom]):
            raise ValueError("TerrainMap.boxes must be finite, with positive half extents and top above bottom")
        for a in (boxes, offsets):
            a.flags.writeable = False
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "box_offsets", offsets)

    @property
    def elevation(self) -> np.ndarray:
        """(nrow, ncol) float32 in [0, 1], read-only: the values :func:`apply_map` writes into
        ``hfield_data``; ``heights = lo + elevation · (hi - lo)`` with ``(lo, hi) = params.height_bounds``."""
        return self._data

    @property
    def geometry(self) -> np.ndarray:
        """(4,) float64 ``(x0, y0, dx, dy)``: world x, y of node (0, 0) and the node spacings, m,
        computed as MuJoCo does (``2·size / (n - 1)``); read-only. The record :func:`surface_height`
        takes."""
        return self._geometry

    # ------------------------------------------------------------------ tiles
    def _type_index(self, type_name: str) -> int:
        if not isinstance(type_name, str) or type_name not in self.params.types:
            raise ValueError(f"type_name must be one of this map's types {list(self.params.types)}, got {type_name!r}")
        return self.params.types.index(type_name)

    def tile(self, level: int, type_name: str) -> Tile:
        """The tile of ``type_name`` at ``level``."""
        level = check_int("level", level, 0, self.params.levels - 1)
        return self.tiles[level * len(self.params.types) + self._type_index(type_name)]

    def tile_center(self, level: int, type_name: str) -> tuple[float, float]:
        """World (x, y) of the tile's centre (its platform), m."""
        return self.tile(level, type_name).center

    def tile_of(self, x: float, y: float) -> tuple[int, int]:
        """(level, type_index) of the tile holding world (x, y); a point on a shared edge goes to
        the tile with the larger index. ``ValueError`` outside the tiles (on the apron, or beyond)."""
        x, y = check_real("x", x, unit="m"), check_real("y", y, unit="m")
        w, dep = self.params.tiles_extent
        if abs(x) > w / 2 or abs(y) > dep / 2:
            raise ValueError(f"(x, y) = ({x!r}, {y!r}) m is outside the tiles (|x| <= {w / 2:.6g}, "
                             f"|y| <= {dep / 2:.6g})")
        t = self.params.tile_size
        col = min(int(math.floor((x + w / 2) / t)), len(self.params.types) - 1)
        row = min(int(math.floor((y + dep / 2) / t)), self.params.levels - 1)
        return row, col

    def tile_boxes(self, level: int, type_name: str) -> np.ndarray:
        """(k, 8) read-only rows of :attr:`boxes` of one tile (world coordinates)."""
        level = check_int("level", level, 0, self.params.levels - 1)
        t = level * len(self.params.types) + self._type_index(type_name)  # the order of tiles and box_offsets
        return self.boxes[self.box_offsets[t]:self.box_offsets[t + 1]]

    def start_height(self, level: int, type_name: str) -> float:
        """Ground height at the tile's centre, m (where a robot starts)."""
        return float(self.height_at(*self.tile_center(level, type_name)))

    # ------------------------------------------------------------------ heights
    def height_at(self, x, y) -> np.ndarray:
        """Ground height at world (x, y), m: the higher of MuJoCo's triangulated heightfield
        surface (:func:`surface_height`) and the tops of the boxes over the point
        (:func:`ground_height`, over all the map's boxes). Broadcast over ``x`` and ``y``; outside
        the map the field is the height of the map's nearest edge point (the base height 0:
        MuJoCo has no ground there). Non-finite input: ``ValueError``."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("height_at: x and y must be finite")
        out = np.empty(x.shape)
        _ground_heights(self.boxes, self.heights, self.geometry, np.ascontiguousarray(x).reshape(-1),
                        np.ascontiguousarray(y).reshape(-1), out.reshape(-1))
        return out

    def height_scan(self, x: float, y: float, yaw: float, points: np.ndarray = SCAN_POINTS) -> np.ndarray:
        """Ground heights (m, absolute world z) at ``points`` given in the trunk's heading frame
        (x forward along ``yaw``, y to the left; roll and pitch ignored), the frame's origin at
        world (x, y): ``(n,)`` for ``points`` (n, 2) m, default :data:`SCAN_POINTS`
        (``.reshape(SCAN_SHAPE)`` gives the grid). The compiled call the observation makes
        (:func:`ground_scan`), here over all the map's boxes."""
        x, y, yaw = check_real("x", x, unit="m"), check_real("y", y, unit="m"), check_real("yaw", yaw, unit="rad")
        pts = np.ascontiguousarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
            raise ValueError(f"points must be a finite (n, 2) array of (x, y) in m, got shape {pts.shape}")
        out = np.empty(pts.shape[0])
        ground_scan(self.boxes, self.heights, self.geometry, x, y, yaw, pts, out)
        return out


def generate(params: TerrainMapParams, rng: np.random.Generator) -> TerrainMap:
    """Draw a map: every tile of every level (row) and type (column), see the module docstring.

    Only ``rough`` and ``boxes`` tiles draw from ``rng``, in tile order (level-major), so a
    map is reproducible for a seed and the other tiles are the same for every seed.
    """
    p = check_type("params", params, TerrainMapParams)
    check_type("rng", rng, np.random.Generator)
    n, a, w, dep = p.tile_cells, p.apron_cells, *p.tiles_extent
    heights = np.zeros(p.grid_shape)
    tiles, boxes, offsets = [], [], [0]
    for level in range(p.levels):
        d = p.difficulty(level)
        for j, name in enumerate(p.types):
            field_h, tile_boxes = _tile_layout(p, name, d, rng)
            # neighbouring tiles share their edge nodes, which are 0 (border ring) in both
            heights[a + level * n:a + (level + 1) * n + 1, a + j * n:a + (j + 1) * n + 1] = field_h
            center = (-w / 2 + (j + 0.5) * p.tile_size, -dep / 2 + (level + 0.5) * p.tile_size)
            for b in tile_boxes:
                boxes.append([b[0] + center[0], b[1] + center[1], *b[2:]])
            offsets.append(len(boxes))
            tiles.append(Tile(level, j, name, d, center, MappingProxyType(tile_features(p, name, d))))
    return TerrainMap(p, heights, tuple(tiles), np.array(boxes, dtype=float).reshape(-1, len(BOX_COLUMNS)),
                      np.array(offsets, dtype=np.int64))


# ---------------------------------------------------------------------------- compiled ground
@kernel
def surface_height(heights, geometry, x, y):
    """Height (m) of MuJoCo's triangulated heightfield surface at world (x, y).

    ``heights``: (nrow, ncol) float64 node heights (:attr:`TerrainMap.heights`, rows along y);
    ``geometry``: :attr:`TerrainMap.geometry`. Each cell's two triangles are cut by the diagonal
    from node (r, c) to (r+1, c+1), as MuJoCo's ``mj_rayHfield`` and ``mjc_ConvexHField`` do.
    Points outside the grid are moved onto its nearest edge (also NaN, which cannot index).
    """
    nrow, ncol = heights.shape
    fx = (x - geometry[0]) / geometry[2]
    fy = (y - geometry[1]) / geometry[3]
    # "not >" also catches NaN
    if not fx > 0.0:
        fx = 0.0
    if not fx < ncol - 1:
        fx = ncol - 1.0
    if not fy > 0.0:
        fy = 0.0
    if not fy < nrow - 1:
        fy = nrow - 1.0
    c = min(int(fx), ncol - 2)
    r = min(int(fy), nrow - 2)
    tx = fx - c
    ty = fy - r
    h00 = heights[r, c]
    h11 = heights[r + 1, c + 1]
    if tx >= ty:  # triangle (c, r), (c+1, r), (c+1, r+1)
        h10 = heights[r, c + 1]
        return h00 + tx * (h10 - h00) + ty * (h11 - h10)
    h01 = heights[r + 1, c]  # triangle (c, r), (c+1, r+1), (c, r+1)
    return h00 + ty * (h01 - h00) + tx * (h11 - h01)


@kernel
def _surface_heights(heights, geometry, x, y, out):
    for i in range(x.shape[0]):
        out[i] = surface_height(heights, geometry, x[i], y[i])


@kernel
def ground_height(boxes, heights, geometry, x, y):
    """The ground at world (x, y), m: the highest box top over the point (``boxes`` (n, 8),
    :data:`BOX`; a point on a box's side counts as on it), else the heightfield surface
    (:func:`surface_height`; ``heights``, ``geometry`` of a :class:`TerrainMap`) or, where
    ``heights`` is (0, 0) (no map: the flat floor), 0. The one ground function of the package:
    the observations, the height scan and the tasks' tests read it."""
    h = surface_height(heights, geometry, x, y) if heights.shape[0] > 0 else 0.0
    for k in range(boxes.shape[0]):  # 2-D indexing: a row view per box cost as much as the test
        top = boxes[k, BOX.top]
        if top <= h:
            continue
        dx = x - boxes[k, BOX.cx]
        dy = y - boxes[k, BOX.cy]
        c, s = boxes[k, BOX.cos], boxes[k, BOX.sin]
        if abs(c * dx + s * dy) <= boxes[k, BOX.half_x] and abs(c * dy - s * dx) <= boxes[k, BOX.half_y]:
            h = top
    return h


@kernel
def _ground_heights(boxes, heights, geometry, x, y, out):
    for i in range(x.shape[0]):
        out[i] = ground_height(boxes, heights, geometry, x[i], y[i])


@kernel
def ground_scan(boxes, heights, geometry, x, y, yaw, points, out):
    """``out[i]`` = :func:`ground_height` at ``points[i]`` (m, heading frame: x forward, y left)
    turned by ``yaw`` (rad, about world z) and moved to world (x, y): the height scan."""
    cy = np.cos(yaw)
    sy = np.sin(yaw)
    for i in range(points.shape[0]):
        px = points[i, 0]
        py = points[i, 1]
        out[i] = ground_height(boxes, heights, geometry, x + cy * px - sy * py, y + sy * px + cy * py)


# ---------------------------------------------------------------------------- MuJoCo
def add_heightfield(spec: mujoco.MjSpec, params: TerrainMapParams, name: str = "terrain", friction: float = 1.0,
                    rgba=(0.55, 0.5, 0.45, 1.0)) -> None:
    """Add the ``hfield`` asset ``name`` for maps of ``params`` and a world geom ``name`` using it.

    The asset has ``params.grid_shape`` nodes and ``size = (width / 2, depth / 2, hi - lo,
    BASE_DEPTH)`` with ``(lo, hi) = params.height_bounds``; MuJoCo puts elevation fraction e of a
    node at ``geom z + e · size[2]``, so the geom sits at z = lo (below 0 where ditches and "up"
    tiles go below the base height) and fractions 0..1 cover lo..hi. Friction is the floor's of
    :mod:`~wheelleg.envs.robot.terrain` (``friction``, 0.005, 0.0001).

    The compiled field is flat at z = lo until :func:`apply_map` is called: the compiler rescales
    any elevation data given here to [0, 1] by its own minimum and maximum, so a map's heights can
    only be placed exactly after compiling.
    """
    check_type("spec", spec, mujoco.MjSpec)
    check_type("params", params, TerrainMapParams)
    check_type("name", name, str)
    friction = check_real("friction", friction, 0.0, low_open=True)
    rgba = [check_real(f"rgba[{i}]", v, 0.0, 1.0) for i, v in enumerate(check_vector("rgba", rgba, 4))]
    nrow, ncol = params.grid_shape
    w, dep = params.extent
    lo, hi = params.height_bounds
    spec.add_hfield(name=name, size=[w / 2, dep / 2, hi - lo, BASE_DEPTH], nrow=nrow, ncol=ncol,
                    userdata=np.zeros(nrow * ncol, dtype=np.float32))
    spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=name, pos=[0.0, 0.0, lo],
                            friction=[friction, 0.005, 0.0001], rgba=rgba)


PLANE_GEOM_GROUP = 5
"""Geom group of the flat plane (:func:`add_flat_plane`): one that MuJoCo's renderer hides by
default (it draws groups 0-2) and that rays cast for the ground leave out, since the plane runs on
through pits where it does not collide."""


def add_flat_plane(spec: mujoco.MjSpec, name: str = "floor_plane", friction: float = 1.0) -> None:
    """Add a world plane at z = 0, ``name``, invisible (alpha 0, :data:`PLANE_GEOM_GROUP`), that
    :class:`GroundSwitch` makes the robot collide with instead of the heightfield wherever the
    field is flat at 0 round the robot. Friction as :func:`add_heightfield`'s."""
    check_type("spec", spec, mujoco.MjSpec)
    friction = check_real("friction", friction, 0.0, low_open=True)
    spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            friction=[friction, 0.005, 0.0001], rgba=[0.5, 0.5, 0.5, 0.0], group=PLANE_GEOM_GROUP)


@kernel
def covering_box(boxes, x, y, r):
    """The row of the highest box of ``boxes`` ((n, 8), :data:`BOX`) whose top covers the whole
    square [x ± r] × [y ± r] (m), or -1. The square, turned into the box's frame, reaches
    r (|cos| + |sin|) from its centre along either axis."""
    best, top = -1, -np.inf
    for k in range(boxes.shape[0]):
        c, s = boxes[k, BOX.cos], boxes[k, BOX.sin]
        dx, dy = x - boxes[k, BOX.cx], y - boxes[k, BOX.cy]
        reach = r * (abs(c) + abs(s))
        if (abs(c * dx + s * dy) + reach <= boxes[k, BOX.half_x] and abs(c * dy - s * dx) + reach <= boxes[k, BOX.half_y]
                and boxes[k, BOX.top] > top):
            best, top = k, boxes[k, BOX.top]
    return best


@kernel
def _field_range(heights, hw, hd, dx, dy, last_row, last_col, r, x, y):
    """(lowest, highest) of the field's nodes ``heights`` (rows along y, spacing ``dy``; columns
    along x, ``dx``; the field centred, half extents ``hw``, ``hd``) of the cells within ``r`` of
    (x, y) along x and y, m; (0, 0) off the field."""
    c0 = max(int(math.floor((x - r + hw) / dx)), 0)
    c1 = min(int(math.ceil((x + r + hw) / dx)), last_col)
    r0 = max(int(math.floor((y - r + hd) / dy)), 0)
    r1 = min(int(math.ceil((y + r + hd) / dy)), last_row)
    if c0 > c1 or r0 > r1:
        return 0.0, 0.0
    lo, hi = np.inf, -np.inf
    for i in range(r0, r1 + 1):
        for j in range(c0, c1 + 1):
            lo = min(lo, heights[i, j])
            hi = max(hi, heights[i, j])
    return lo, hi


_NO_BOXES = np.zeros((0, len(BOX_COLUMNS)))
"""The boxes of a :class:`GroundSwitch` update without a pool."""

@kernel
def _ground_plan(heights, hw, hd, dx, dy, last_row, last_col, r, x, y, boxes):
    """(plane, height, row) for the robot at (x, y), m (see :class:`GroundSwitch`): whether the
    plane stands in for the ground within ``r`` of it, at which height (m), and the row of
    ``boxes`` ((k, 8), :data:`BOX`) whose top it takes the place of, or -1 (then ``height`` is the
    field's there; ``plane`` False: the field, which is not flat there). The field's arguments
    are :func:`_field_range`'s."""
    lo, hi = _field_range(heights, hw, hd, dx, dy, last_row, last_col, r, x, y)
    k = covering_box(boxes, x, y, r)
    if k >= 0 and hi <= boxes[k, BOX.top]:
        return True, boxes[k, BOX.top], k
    return lo == hi, lo, -1


class GroundSwitch:
    """Collide with a plane where the ground round the robot is one flat surface, else with the field.

    MuJoCo's heightfield collider tests a wheel against the two triangular prisms of every cell
    under it: 3.7 µs a wheel and call on the 0.1 m field against 0.2 µs on a plane (four wheels:
    15 vs 0.7 µs a ``mj_collision``, five of them a control step; ``tests/benchmarks/bench_physics.py``).
    A wheel on a box's top goes through MuJoCo's general convex collider, about 2.4 µs a wheel and
    call more than on a plane (four wheels standing on a ditch tile's platform: 30 against 20 µs an
    ``mj_step``). :meth:`update` (each control step, with the trunk's x, y and the
    :class:`BoxPool`) looks at the square within ``reach`` of the trunk along x and y:

    * one box's top covers the whole square, and the field under it stays below that top: the
      plane moves up to the top and takes that box's place, and the field is off (the highest such
      box; the other boxes keep colliding, so one standing on it is still there);
    * else every field node of the square (and of the cells it touches) is at one height: the
      plane at that height instead of the field (at 0: half the tile types, every platform,
      border and the apron; below: the floor of a pit of stairs up);
    * else the field.

    Inside the square the plane is the same surface as what it stands in for. ``reach`` must
    cover every colliding robot geom (the tyres reach 0.55 m from the trunk centre) plus a control
    step's motion.
    """

    def __init__(self, model: mujoco.MjModel, terrain_map: TerrainMap, reach: float = 0.8, name: str = "floor"):
        self.model = check_type("model", model, mujoco.MjModel)
        self.reach = check_real("reach", reach, 0.0, low_open=True, unit="m")
        _, self.field = _hfield_geom(model, name)
        self.plane = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{name}_plane")
        if self.plane < 0:
            raise ValueError(f"model has no plane geom {name + '_plane'!r} (add_flat_plane adds one)")
        self._bits = (int(model.geom_contype[self.field]), int(model.geom_conaffinity[self.field]))
        self.restore_frame()
        self.enabled = True
        """False: always the field (to time or compare the two)."""
        self.plane_height = float(model.geom_pos[self.plane, 2])
        """The plane's height now, m (0, or the top of the box it stands in for)."""
        self.covered_box = -1
        """The pool geom whose place the plane takes, or -1 (kept across maps: it is the model's state)."""
        self._covered_bits = (0, 0)
        self.set_map(terrain_map)

    def restore_frame(self) -> None:
        """Pose the plane by its own ``geom_pos``. The compiler, and ``mujoco.mj_setConst`` (which
        the randomised envs call at each reset), mark a geom at its body's origin as sharing the
        body's frame, and the kinematics then copies the body's pose: the plane would stay at 0 when
        moved (randomised, the plane was off the height it stood in for in 229 of 786 steps on
        ditch tiles, with the box under it turned off)."""
        self.model.geom_sameframe[self.plane] = int(mujoco.mjtSameFrame.mjSAMEFRAME_NONE)

    def set_map(self, terrain_map: TerrainMap) -> None:
        """Read the map whose field the model holds (:func:`apply_map`); the next :meth:`update` decides anew."""
        self.map = check_type("terrain_map", terrain_map, TerrainMap)
        p = terrain_map.params
        (w, d), (nrow, ncol) = p.extent, p.grid_shape
        self._nodes = (w / 2, d / 2, w / (ncol - 1), d / (nrow - 1), nrow - 1, ncol - 1)
        self.on_plane: bool | None = None
        """Whether the robot collides with the plane (not the field); None before the first update."""
        self._plan_entry = None

    def field_range(self, x: float, y: float) -> tuple[float, float]:
        """(lowest, highest) field node within ``reach`` of (x, y) along x and y, with the nodes of
        the cells that reach touches, m; (0, 0) off the field (the plane's ground there)."""
        hw, hd, dx, dy, last_row, last_col = self._nodes
        return _field_range(self.map.heights, hw, hd, dx, dy, last_row, last_col, self.reach, x, y)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_plan_entry"] = None  # compiled code: a copy binds its own
        return state

    def _plan(self, x: float, y: float, pool):
        """(plane height or None for the field, pool geom the plane stands in for or -1)."""
        boxes = _NO_BOXES if pool is None else pool.active
        args = (self.map.heights, *self._nodes, self.reach, x, y, boxes)
        if self._plan_entry is None:
            # each step: the arguments keep their types (the pool's boxes are C-contiguous (k, 8)
            # at every placement), so the call skips numba's typing of its eleven (2 of 10 µs a step)
            self._plan_entry = entry_point(_ground_plan, *args)
        plane, height, k = self._plan_entry(*args)
        if not plane:
            return None, -1
        return height, -1 if k < 0 else int(pool.geoms[k])

    def update(self, x: float, y: float, pool: BoxPool | None = None, pool_changed: bool = False) -> bool:
        """Collide with the plane (at 0 or a box's top) or the field for the robot at world (x,
        y), m; whether the plane. ``pool``: the boxes that may stand in (none: only the flat
        field), ``pool_changed``: whether its :meth:`BoxPool.update` just placed them anew (which
        turned every placed box's collisions back on)."""
        height, box = self._plan(x, y, pool) if self.enabled else (None, -1)
        plane = height is not None
        m, off = self.model, (0, 0)
        if self.covered_box != box or pool_changed:
            if self.covered_box >= 0 and not pool_changed:  # a placed box the plane no longer covers
                m.geom_contype[self.covered_box], m.geom_conaffinity[self.covered_box] = self._covered_bits
            if box >= 0:  # its own bits, kept for its return (a later call may pass no pool)
                self._covered_bits = (int(m.geom_contype[box]), int(m.geom_conaffinity[box]))
                m.geom_contype[box], m.geom_conaffinity[box] = off
            self.covered_box = box
        if plane and height != self.plane_height:
            m.geom_pos[self.plane, 2] = self.plane_height = height
        if plane != self.on_plane:
            on = self._bits
            m.geom_contype[self.plane], m.geom_conaffinity[self.plane] = on if plane else off
            m.geom_contype[self.field], m.geom_conaffinity[self.field] = off if plane else on
            self.on_plane = plane
        return plane


POOL_BODY = "terrain_pool"
"""Name of the static body whose box geoms ``pool0 .. pool{capacity-1}`` are the map's nearby boxes."""
BOX_RGBA = (0.55, 0.45, 0.35, 1.0)
"""Colour of the map's boxes (the StepClimb blocks' colour)."""
_PARK_Z = -3.0  # below any pit; far lower, and the model's extent (hence the camera's near plane) grows


def add_box_pool(spec: mujoco.MjSpec, capacity: int, friction: float = 1.0) -> None:
    """Add the static body :data:`POOL_BODY` with ``capacity`` box geoms, parked (no collisions,
    invisible, far below) until a :class:`BoxPool` places them."""
    check_type("spec", spec, mujoco.MjSpec)
    capacity = check_int("capacity", capacity, 1)
    body = spec.worldbody.add_body(name=POOL_BODY, pos=[0.0, 0.0, 0.0])
    for i in range(capacity):
        body.add_geom(name=f"pool{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.05, 0.05],
                      pos=[0.0, 0.0, _PARK_Z], friction=[friction, 0.005, 0.0001], rgba=list(BOX_RGBA),
                      contype=0, conaffinity=0)


class BoxPool:
    """The boxes of the map near the robot, placed in the model's pool geoms (:func:`add_box_pool`).

    :meth:`update` (each control step, with the trunk's x, y) finds the tiles within
    ``params.pool_radius`` of the trunk along x and y (at most 2 × 2, since the radius is under
    half a tile) and, when they change, writes their boxes into the pool geoms (pose, size,
    bounding radius and box, collision on) and parks the rest (collision off, invisible). The new
    boxes appear at least ``pool_radius`` minus the wheels' reach away from any wheel, so nothing
    appears inside the robot. :attr:`active` is the (k, 8) array of the placed boxes, the ones
    the observation's ground function reads.

    MuJoCo's mid-phase keeps a bounding-volume tree over each body's geoms, built at compile
    time; the pool's geoms move, so every node of the pool body's tree (if the compiler built one)
    is set to cover the whole map once here (the geoms' own bounding radii and boxes, kept up to
    date, still cull each pair before the narrow phase).
    """

    def __init__(self, model: mujoco.MjModel, terrain_map: TerrainMap):
        self.model = check_type("model", model, mujoco.MjModel)
        self.map = check_type("terrain_map", terrain_map, TerrainMap)
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, POOL_BODY)
        if body < 0:
            raise ValueError(f"model has no body {POOL_BODY!r} (add_box_pool adds one)")
        self.geoms = np.array([model.geom(f"pool{i}").id for i in range(model.body_geomnum[body])])
        # MuJoCo numbers a body's geoms in a row: the placement writes slices of the model's arrays
        # (a fancy-indexed write of each of its nine fields cost several µs a reset more)
        if not np.array_equal(self.geoms, np.arange(self.geoms[0], self.geoms[0] + len(self.geoms))):
            raise ValueError(f"the box pool's geoms must have consecutive ids, got {self.geoms.tolist()}")
        self._in_use = len(self.geoms)  # the geoms that may hold a box: all, until the first placement parks the rest
        p = terrain_map.params
        if len(self.geoms) < p.pool_capacity:
            raise ValueError(f"the model's box pool has {len(self.geoms)} geoms, the map needs {p.pool_capacity}")
        w, dep = p.extent
        adr, num = model.body_bvhadr[body], model.body_bvhnum[body]
        if num:  # (the compiler builds no tree over geoms that cannot collide, as parked ones)
            model.bvh_aabb[adr:adr + num] = [0.0, 0.0, 0.0, w / 2 + 1.0, dep / 2 + 1.0, 10.0]
        self.restore_frames()
        # the ground's collision bits: the field's, or its plane's while GroundSwitch has the field off
        grounds = [g for g in (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("floor", "floor_plane"))
                   if g >= 0]
        self.contype = (1, 1) if not grounds else (int(np.bitwise_or.reduce(model.geom_contype[grounds])),
                                                    int(np.bitwise_or.reduce(model.geom_conaffinity[grounds])))
        # the compiler ORs the (parked: 0) geoms' bits into the body's, which the broad phase reads
        model.body_contype[body], model.body_conaffinity[body] = self.contype
        self.active = np.zeros((0, len(BOX_COLUMNS)))
        self._tiles: tuple[int, ...] | None = None
        self._last_span = None
        self._placements: dict[tuple[int, ...], tuple[np.ndarray, ...]] = {}
        """Tiles -> (active, and the geoms' pos, quat, size, rbound, aabb): each set of tiles is
        computed once per map (an episode starts on one of the level's tiles: most resets place
        a set met before, and the computing was most of a placement's 0.06 ms)."""
        # read once: the parameters' properties are computed on every access, and _span runs each step
        (tw, td), t = p.tiles_extent, p.tile_size
        self._grid = (tw / 2, td / 2, t, p.pool_radius, len(p.types) - 1, p.levels - 1)

    def restore_frames(self) -> None:
        """Pose the pool's geoms by their own ``geom_pos`` and ``geom_quat``. The compiler, and
        ``mujoco.mj_setConst`` (which the randomised envs call at each reset), mark a geom that is
        unturned then as sharing its body's rotation, and MuJoCo then never reads its ``geom_quat``:
        a turned box placed there later collides unturned (randomised, the turned curbs and steps
        did so in most steps of their tiles while the height scan showed them turned)."""
        self.model.geom_sameframe[self.geoms] = int(mujoco.mjtSameFrame.mjSAMEFRAME_NONE)

    def reset(self) -> None:
        """Forget the placement: the next :meth:`update` places the boxes anew (after a map change)."""
        self._tiles = None

    def set_map(self, terrain_map: TerrainMap) -> None:
        """Hold the boxes of another map of the same parameters (a redrawn ``map_seed``) from the
        next :meth:`update` on; the model's pool, as set up by the constructor, serves it as it is."""
        check_type("terrain_map", terrain_map, TerrainMap)
        if terrain_map.params != self.map.params:
            raise ValueError("terrain_map must have the parameters of the pool's map (its capacity and the "
                             "bounding tree over the map's extent were set for them); build a new BoxPool")
        self.map = terrain_map
        self._placements = {}
        self.reset()

    def _span(self, x: float, y: float) -> tuple[int, int, int, int]:
        """(first col, last col, first row, last row) of the tiles within ``pool_radius`` of (x, y)."""
        hw, hd, t, r, last_col, last_row = self._grid
        # math.floor gives an int (and raises on NaN); the conditionals cost less than max and min
        c0, c1 = math.floor((x - r + hw) / t), math.floor((x + r + hw) / t)
        r0, r1 = math.floor((y - r + hd) / t), math.floor((y + r + hd) / t)
        return (c0 if c0 > 0 else 0, c1 if c1 < last_col else last_col,
                r0 if r0 > 0 else 0, r1 if r1 < last_row else last_row)

    def near_tiles(self, x: float, y: float) -> tuple[int, ...]:
        """Indices (level-major) of the tiles within ``pool_radius`` of (x, y) along x and y."""
        c0, c1, r0, r1 = self._span(x, y)
        n = len(self.map.params.types)
        return tuple(row * n + col for row in range(r0, r1 + 1) for col in range(c0, c1 + 1))

    def _placement(self, tiles: tuple[int, ...], x: float, y: float) -> tuple[np.ndarray, ...]:
        """(boxes (k, 8), and their geoms' pos, quat, size, rbound and aabb) of ``tiles``, which are near (x, y)."""
        off = self.map.box_offsets
        parts = [self.map.boxes[off[t]:off[t + 1]] for t in tiles]
        b = np.ascontiguousarray(np.concatenate(parts)) if parts else np.zeros((0, len(BOX_COLUMNS)))
        k = len(b)
        if k > len(self.geoms):  # pool_capacity bounds any 2 x 2 block; a custom map may not
            raise RuntimeError(f"{k} boxes near ({x:.3g}, {y:.3g}) m, the pool holds {len(self.geoms)}")
        half = np.stack([b[:, BOX.half_x], b[:, BOX.half_y], (b[:, BOX.top] - b[:, BOX.bottom]) / 2], axis=1)
        pos = np.stack([b[:, BOX.cx], b[:, BOX.cy], (b[:, BOX.top] + b[:, BOX.bottom]) / 2], axis=1)
        yaw = np.arctan2(b[:, BOX.sin], b[:, BOX.cos])
        zeros = np.zeros(k)
        quat = np.stack([np.cos(yaw / 2), zeros, zeros, np.sin(yaw / 2)], axis=1)
        return b, pos, quat, half, np.linalg.norm(half, axis=1), np.concatenate([np.zeros((k, 3)), half], axis=1)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_placements"] = {}  # recomputed on demand: a copy need not carry every set met so far
        return state

    def update(self, x: float, y: float) -> bool:
        """Place the boxes of the tiles near world (x, y), m; whether the placement changed."""
        span = self._span(x, y)
        if self._tiles is not None and span == self._last_span:
            return False
        self._last_span = span
        tiles = self.near_tiles(x, y)
        if tiles == self._tiles:
            return False
        placement = self._placements.get(tiles)
        if placement is None:
            placement = self._placements[tiles] = self._placement(tiles, x, y)
        self._tiles = tiles
        self.active, pos, quat, half, rbound, aabb = placement
        m, k = self.model, len(self.active)
        first, used = int(self.geoms[0]), self._in_use
        placed = slice(first, first + k)
        m.geom_pos[placed] = pos
        m.geom_quat[placed] = quat
        m.geom_contype[placed], m.geom_conaffinity[placed] = self.contype
        m.geom_rgba[placed, 3] = BOX_RGBA[3]
        m.geom_size[placed] = half
        m.geom_rbound[placed] = rbound
        m.geom_aabb[placed] = aabb
        if used > k:  # the geoms past the earlier placement's boxes are parked already
            parked = slice(first + k, first + used)
            m.geom_pos[parked] = [0.0, 0.0, _PARK_Z]
            m.geom_quat[parked] = [1.0, 0.0, 0.0, 0.0]
            m.geom_contype[parked] = m.geom_conaffinity[parked] = 0
            m.geom_rgba[parked, 3] = 0.0
            m.geom_size[parked] = 0.05
            m.geom_rbound[parked] = math.sqrt(3 * 0.05 ** 2)
            m.geom_aabb[parked] = [0.0, 0.0, 0.0, 0.05, 0.05, 0.05]
        self._in_use = k
        return True


def _hfield_geom(model: mujoco.MjModel, name: str) -> tuple[int, int]:
    """(hfield id, geom id) of the heightfield ``name`` and the one world geom using it."""
    check_type("name", name, str)
    hid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, name)
    if hid < 0:
        raise ValueError(f"model has no hfield named {name!r} (add_heightfield adds one)")
    geoms = np.flatnonzero((model.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD) & (model.geom_dataid == hid))
    if len(geoms) != 1 or model.geom_bodyid[geoms[0]] != 0:
        raise ValueError(f"hfield {name!r} must be used by exactly one world-body geom, got geoms {list(geoms)}")
    return hid, int(geoms[0])


def apply_map(model: mujoco.MjModel, terrain_map: TerrainMap, name: str = "terrain") -> None:
    """Write ``terrain_map`` into the compiled model's heightfield ``name``, in place.

    Writes ``model.hfield_data`` (the map's :attr:`~TerrainMap.elevation`) and nothing else: the
    heightfield collider (``mjc_ConvexHField``) and ``mj_ray`` read ``hfield_data`` on every call,
    and everything compiled from the field (the geom's ``geom_aabb`` and ``geom_rbound``, the world
    body's bounding-volume tree, used by the broad and mid phase) depends on ``hfield_size`` only,
    which maps of the same parameters share; MuJoCo keeps no heightfield normals in the model
    (the renderer computes them when it uploads the field: see :func:`upload_to_renderer`). The
    model must come from :func:`add_heightfield` with a :class:`TerrainMapParams` of the same grid
    and height range (``ValueError`` otherwise). Call ``mujoco.mj_forward`` (or reset) before
    reading contacts of the current state.
    """
    check_type("model", model, mujoco.MjModel)
    check_type("terrain_map", terrain_map, TerrainMap)
    hid, gid = _hfield_geom(model, name)
    p = terrain_map.params
    nrow, ncol = p.grid_shape
    w, dep = p.extent
    lo, hi = p.height_bounds
    size = np.array([w / 2, dep / 2, hi - lo, BASE_DEPTH])
    if (model.hfield_nrow[hid], model.hfield_ncol[hid]) != (nrow, ncol) or \
            not np.allclose(model.hfield_size[hid], size, rtol=0, atol=1e-12):
        raise ValueError(f"terrain_map does not fit hfield {name!r}: its grid is {nrow} x {ncol} with size "
                         f"{size.tolist()}, the model's {model.hfield_nrow[hid]} x {model.hfield_ncol[hid]} with size "
                         f"{model.hfield_size[hid].tolist()}")
    pos, quat = model.geom_pos[gid], model.geom_quat[gid]
    if not (np.allclose(pos, [0.0, 0.0, lo], rtol=0, atol=1e-12)
            and np.allclose(quat, [1, 0, 0, 0], rtol=0, atol=1e-12)):
        raise ValueError(f"geom of hfield {name!r} must sit unrotated at (0, 0, {lo:.9g}) for this map's "
                         f"height range, it is at {pos.tolist()} turned {quat.tolist()}")
    adr = model.hfield_adr[hid]
    model.hfield_data[adr:adr + nrow * ncol] = terrain_map.elevation.reshape(-1)


def upload_to_renderer(model: mujoco.MjModel, context, name: str = "terrain") -> None:
    """Send the heightfield ``name`` of ``model`` to a renderer's GPU copy (``mujoco.mjr_uploadHField``),
    so it draws the map :func:`apply_map` wrote; without this a renderer keeps drawing the field
    it uploaded when its context was made.

    ``context``: a ``mujoco.MjrContext`` (its OpenGL context must be current), a
    ``mujoco.Renderer`` (its own context is made current), or Gymnasium's ``MujocoRenderer``
    (``env.unwrapped.mujoco_renderer``), which keeps no context itself: each of its viewer objects
    (``_viewers[render_mode]``, made on the first ``render()``) holds one as ``viewer.con``; every
    viewer made so far gets the upload (a later one uploads the current field when it is made),
    and so does a single such viewer object passed directly.
    """
    check_type("model", model, mujoco.MjModel)
    hid, _ = _hfield_geom(model, name)
    if isinstance(context, mujoco.MjrContext):
        mujoco.mjr_uploadHField(model, context, hid)
    elif hasattr(context, "_mjr_context") and hasattr(context, "_gl_context"):  # mujoco.Renderer
        if context._mjr_context is None:
            raise ValueError("upload_to_renderer: the mujoco.Renderer is closed")
        if context._gl_context is not None:
            context._gl_context.make_current()
        mujoco.mjr_uploadHField(model, context._mjr_context, hid)
    elif hasattr(context, "_viewers"):  # gymnasium MujocoRenderer
        for viewer in context._viewers.values():
            viewer.make_context_current()
            mujoco.mjr_uploadHField(model, viewer.con, hid)
    elif hasattr(context, "con") and hasattr(context, "make_context_current"):  # one gymnasium viewer
        context.make_context_current()
        mujoco.mjr_uploadHField(model, context.con, hid)
    else:
        raise TypeError(f"context must be a mujoco.MjrContext, a mujoco.Renderer or a Gymnasium MujocoRenderer "
                        f"(or one of its viewers), got {type(context).__name__}")


# ---------------------------------------------------------------------------- overview picture
def render_overview(terrain_map: TerrainMap, path, width: int = 1600, use_mujoco: bool = True) -> str:
    """Write a PNG of the map seen from straight above, with tile borders and labels; returns
    the method used, ``"mujoco"`` or ``"matplotlib"``.

    ``"mujoco"``: the map in a scene of its own (:func:`add_heightfield`, :func:`apply_map`)
    drawn by an offscreen ``mujoco.Renderer`` through an orthographic free camera, lit from a low
    angle so that edges and slopes show as shading; needs an OpenGL backend (headless:
    ``MUJOCO_GL=egl``, set before mujoco is imported; it works in this sandbox, software EGL). If
    making the renderer fails, or with ``use_mujoco=False``, the fallback ``"matplotlib"`` draws
    ``heights`` as a colour map with a hillshade instead. Either way matplotlib (its Agg canvas,
    no pyplot state) adds the tile grid and a ``type / level`` label per tile. ``width``: image
    width in pixels, 64 .. 8192 (the height follows the map's aspect).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    check_type("terrain_map", terrain_map, TerrainMap)
    width = check_int("width", width, 64, 8192)
    check_type("use_mujoco", use_mujoco, bool)
    p = terrain_map.params
    w, dep = p.extent
    height = max(16, round(width * dep / w))
    image = _render_mujoco(terrain_map, width, height) if use_mujoco else None
    method = "matplotlib" if image is None else "mujoco"
    fig = Figure(figsize=(width / 100, height / 100 + 0.6), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, height / (height + 60)))
    ext = (-w / 2, w / 2, -dep / 2, dep / 2)
    if image is not None:
        ax.imshow(image, extent=ext, origin="upper", interpolation="antialiased")
    else:  # the ground on a grid of a fifth of a cell: the field and the boxes
        gx_, gy_ = np.meshgrid(np.linspace(-w / 2, w / 2, 5 * (p.grid_shape[1] - 1) + 1),
                               np.linspace(-dep / 2, dep / 2, 5 * (p.grid_shape[0] - 1) + 1))
        h = terrain_map.height_at(gx_, gy_)
        gy, gx = np.gradient(h, p.cell / 5)
        shade = np.clip(0.5 + 0.5 * (gx - gy) / np.sqrt(1 + gx ** 2 + gy ** 2), 0.0, 1.0)
        ax.imshow(h, extent=ext, origin="lower", cmap="terrain", interpolation="antialiased")
        ax.imshow(shade, extent=ext, origin="lower", cmap="gray", alpha=0.35, interpolation="antialiased")
    tw, td = p.tiles_extent
    for k in range(len(p.types) + 1):
        ax.plot([-tw / 2 + k * p.tile_size] * 2, [-td / 2, td / 2], color="k", lw=0.5)
    for k in range(p.levels + 1):
        ax.plot([-tw / 2, tw / 2], [-td / 2 + k * p.tile_size] * 2, color="k", lw=0.5)
    size = max(4.0, min(10.0, 0.09 * width / len(p.types)))
    for t in terrain_map.tiles:
        ax.text(t.center[0], t.center[1] + 0.42 * p.tile_size, f"{t.type_name} L{t.level}", ha="center", va="top",
                fontsize=size, color="k", bbox=dict(fc="w", ec="none", alpha=0.6, pad=0.5))
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_axis_off()
    lo, hi = p.height_bounds
    fig.text(0.01, 1 - 0.3 / (height / 100 + 0.6), f"terrain map from above ({method}): x right, y up, "
             f"{w:g} x {dep:g} m, cell {p.cell:g} m, heights {terrain_map.heights.min():.3g} .. "
             f"{terrain_map.heights.max():.3g} m (range {lo:.3g} .. {hi:.3g})", fontsize=9, va="center")
    fig.savefig(Path(path), dpi=100)
    return method


def _render_mujoco(terrain_map: TerrainMap, width: int, height: int) -> np.ndarray | None:
    """(height, width, 3) uint8 picture from above, or None where no offscreen renderer can be made."""
    p = terrain_map.params
    w, dep = p.extent
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth = max(width, 640)
    spec.visual.global_.offheight = max(height, 480)
    spec.visual.global_.orthographic = True  # the free camera's projection
    spec.visual.global_.fovy = dep  # orthographic: the view's height, m
    spec.visual.map.zfar = 200.0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.2, 0.2, 0.2]
    add_heightfield(spec, p, name="terrain", rgba=(0.8, 0.75, 0.65, 1.0))
    lo, hi = p.height_bounds
    for b in terrain_map.boxes:  # all of them: no physics here, so no pool
        yaw = math.atan2(b[BOX.sin], b[BOX.cos])
        # lit from above every top looks alike: shade each by its height, so stairs show as rings
        shade = 0.35 + 0.6 * (b[BOX.top] - lo) / (hi - lo)
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, rgba=[shade, 0.8 * shade, 0.6 * shade, 1.0],
                                pos=[b[BOX.cx], b[BOX.cy], (b[BOX.top] + b[BOX.bottom]) / 2],
                                quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)],
                                size=[b[BOX.half_x], b[BOX.half_y], (b[BOX.top] - b[BOX.bottom]) / 2])
    # low sun from the -x, -y side: steps and slopes facing it light up, the others darken
    spec.worldbody.add_light(pos=[0, 0, 50], dir=[0.45, 0.6, -0.66], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                             diffuse=[0.8, 0.8, 0.8], castshadow=False)
    model = spec.compile()
    apply_map(model, terrain_map)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.orthographic = 1  # a free camera takes its projection from here, not from the model
    cam.lookat[:] = [0.0, 0.0, 0.0]
    cam.distance = 60.0
    cam.azimuth = 90.0  # image right = world +x, image up = world +y
    cam.elevation = -90.0
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception:  # no OpenGL backend (MUJOCO_GL unset or unusable): the caller falls back
        return None
    with renderer:
        renderer.update_scene(data, camera=cam)
        return renderer.render().copy()
