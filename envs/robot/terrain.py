"""The ground: a floor and step obstacles, or a heightfield map, rebuilt per episode without recompiling.

The model holds ``MAX_BLOCKS`` box geoms; a :class:`Terrain` places some of them (the rest are
parked under the floor). A block is a raised slab from ``x_start`` to ``x_end`` (m, world x),
``height`` above the floor and ``width`` across. A step up is a block ahead of the robot; a step
down is a block the robot starts on; a course is several blocks.

A model built with a :class:`~wheelleg.envs.robot.terrain_map.TerrainMapParams` has a heightfield
geom named ``floor`` in place of the floor plane (:func:`add_terrain_geoms`), and a terrain with a
``surface`` (a :class:`~wheelleg.envs.robot.terrain_map.TerrainMap` of those parameters) writes its
heights there (its boxes go into the model's box pool, :class:`~wheelleg.envs.robot.terrain_map.BoxPool`).
:func:`~wheelleg.envs.robot.terrain_map.ground_height` is the one ground function of the package,
over boxes (the blocks here, written as :data:`~wheelleg.envs.robot.terrain_map.BOX` rows by
:attr:`Terrain.block_array`) and the surface: the observations, the height scan and the tasks'
tests read it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np

from wheelleg.envs.robot.params import POSITIVE, check_fields, check_real, check_type
from wheelleg.envs.robot.terrain_map import (BOX_COLUMNS, TerrainMap, TerrainMapParams, add_box_pool, add_flat_plane,
                                             add_heightfield, apply_map, ground_height, _ground_heights)

MAX_BLOCKS = 6
"""Box geoms reserved in the model for terrain blocks."""
_PARK_Z = -1.0


@dataclass(frozen=True)
class Block:
    """A slab; every field finite, ``x_end`` > ``x_start``, ``height`` and ``width`` > 0 (else ``ValueError``)."""

    x_start: float
    """Near edge, m."""
    x_end: float
    """Far edge, m."""
    height: float
    """Top above the floor, m."""
    width: float = 4.0
    """Extent across (world y), m."""

    def __post_init__(self):
        check_real("Block.x_start", self.x_start, unit="m")
        check_real("Block.x_end", self.x_end, self.x_start, low_open=True, unit="m (beyond x_start)")
        check_fields(self, height=POSITIVE, width=POSITIVE)


_NO_SURFACE = np.zeros((0, 0))
_NO_GEOMETRY = np.zeros(4)


@dataclass(frozen=True)
class Terrain:
    blocks: tuple[Block, ...] = ()
    friction: float = 1.0
    """Sliding friction of floor and blocks (MuJoCo combines it with the tyre's by max), > 0."""
    surface: TerrainMap | None = None
    """A heightfield map for a model built with its parameters (None: the flat floor at z = 0)."""

    def __post_init__(self):
        for i, block in enumerate(check_type("Terrain.blocks", self.blocks, tuple)):
            check_type(f"Terrain.blocks[{i}]", block, Block)
        check_fields(self, friction=POSITIVE)
        if len(self.blocks) > MAX_BLOCKS:
            raise ValueError(f"at most {MAX_BLOCKS} terrain blocks, got {len(self.blocks)}")
        if self.surface is not None:
            check_type("Terrain.surface", self.surface, TerrainMap)

    @cached_property
    def box_array(self) -> np.ndarray:
        """(n, 8) float64: every box of the ground, the blocks (:attr:`block_array`) and the
        surface map's boxes (:attr:`~wheelleg.envs.robot.terrain_map.TerrainMap.boxes`)."""
        if self.surface is None or not len(self.surface.boxes):
            return self.block_array
        return np.ascontiguousarray(np.concatenate([self.block_array, self.surface.boxes]))

    @property
    def surface_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(heights, geometry) of the surface for :func:`ground_height`: the map's
        :attr:`~TerrainMap.heights` and :attr:`~TerrainMap.geometry`, or a (0, 0) array (the flat floor)."""
        if self.surface is None:
            return _NO_SURFACE, _NO_GEOMETRY
        return self.surface.heights, self.surface.geometry

    @classmethod
    def flat(cls, friction: float = 1.0) -> "Terrain":
        return cls((), friction)

    @classmethod
    def step_up(cls, distance: float, height: float, length: float = 3.0, width: float = 4.0,
                friction: float = 1.0) -> "Terrain":
        """A step of ``height`` m whose edge is ``distance`` m ahead of x = 0."""
        return cls((Block(distance, distance + length, height, width),), friction)

    @classmethod
    def step_down(cls, distance: float, height: float, behind: float = 2.0, width: float = 4.0,
                  friction: float = 1.0) -> "Terrain":
        """The robot starts on a slab of ``height`` m that ends ``distance`` m ahead of x = 0."""
        return cls((Block(-behind, distance, height, width),), friction)

    @classmethod
    def course(cls, heights, first: float = 1.0, tread: float = 1.0, width: float = 4.0,
               friction: float = 1.0) -> "Terrain":
        """Steps of the given heights (m, each above the floor), ``tread`` m apart, first at ``first`` m."""
        blocks = tuple(Block(first + i * tread, first + (i + 1) * tread, h, width) for i, h in enumerate(heights) if h > 0)
        return cls(blocks, friction)

    @cached_property
    def block_array(self) -> np.ndarray:
        """(n, 8) float64, C-contiguous: the blocks as boxes (the columns of
        :data:`~wheelleg.envs.robot.terrain_map.BOX`: centre, half extents, unturned, top at the
        block's height, bottom at the floor), m."""
        return np.array([[(b.x_start + b.x_end) / 2, 0.0, (b.x_end - b.x_start) / 2, b.width / 2, 1.0, 0.0, b.height,
                          0.0] for b in self.blocks], dtype=float).reshape(-1, len(BOX_COLUMNS))

    def height_at(self, x, y=0.0) -> np.ndarray:
        """Ground height at world (x, y), m (broadcast over x and y; :func:`ground_height`)."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        out = np.empty(x.shape)
        _ground_heights(self.box_array, *self.surface_arrays, np.ascontiguousarray(x).reshape(-1),
                        np.ascontiguousarray(y).reshape(-1), out.reshape(-1))
        return out

    def start_height(self, x: float = 0.0, y: float = 0.0) -> float:
        """Ground height under the robot's start (default x = y = 0), m: :meth:`height_at` at one
        point, called as the scalar kernel (a reset pays for the array wrapping otherwise)."""
        return float(ground_height(self.box_array, *self.surface_arrays, float(x), float(y)))


def add_terrain_geoms(spec: mujoco.MjSpec, friction: float = 1.0, terrain_map: TerrainMapParams | None = None) -> None:
    """The floor and ``MAX_BLOCKS`` parked blocks: static bodies ``block{i}`` with one box geom each.

    The floor is a plane at z = 0, or with ``terrain_map`` a heightfield for maps of those
    parameters (asset and geom both named ``floor``, :func:`~wheelleg.envs.robot.terrain_map.add_heightfield`;
    flat at its lowest height until a terrain with a ``surface`` is applied), the plane that stands
    in for it where it is flat (``floor_plane``, :func:`~wheelleg.envs.robot.terrain_map.add_flat_plane`,
    switched by :class:`~wheelleg.envs.robot.terrain_map.GroundSwitch`) and the map's box pool
    (:func:`~wheelleg.envs.robot.terrain_map.add_box_pool`). Each block is its own
    body so that moving and resizing it after compilation only touches that body's one-node
    collision bounding tree (:func:`apply_terrain` updates it).
    """
    if terrain_map is None:
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                                friction=[friction, 0.005, 0.0001], material="grid")
    else:
        add_heightfield(spec, terrain_map, name="floor", friction=friction)
        add_flat_plane(spec, name="floor_plane", friction=friction)
        add_box_pool(spec, terrain_map.pool_capacity, friction=friction)
    for i in range(MAX_BLOCKS):
        body = spec.worldbody.add_body(name=f"block{i}", pos=_parked(i))
        body.add_geom(name=f"block{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(_PARKED_SIZE),
                      friction=[friction, 0.005, 0.0001], rgba=[0.55, 0.45, 0.35, 1])


_PARKED_SIZE = (0.05, 0.05, 0.05)


def _parked(i: int) -> list[float]:
    # under the floor, close to the scene so it does not inflate the model's extent
    return [0.0, 0.2 * i, _PARK_Z]


def apply_terrain(model: mujoco.MjModel, terrain: Terrain) -> None:
    """Place the terrain's blocks in a compiled model (in place), write its surface into the
    model's heightfield floor, and set frictions.

    Updates geom size, bounding radius and box, and the block body's collision bounding tree, which
    MuJoCo computes at compile time and its mid-phase collision filter relies on. A terrain with a
    ``surface`` needs a model built with its map's parameters, one without a flat floor plane
    (``ValueError`` otherwise; a renderer draws the new surface after
    :func:`~wheelleg.envs.robot.terrain_map.upload_to_renderer`).
    """
    floor = model.geom("floor").id
    is_field = model.geom_type[floor] == mujoco.mjtGeom.mjGEOM_HFIELD
    if terrain.surface is not None:
        if not is_field:
            raise ValueError("apply_terrain: the terrain has a surface map, but the model's floor is a plane; "
                             "build the model with its TerrainMapParams")
        apply_map(model, terrain.surface, name="floor")
    elif is_field:
        raise ValueError("apply_terrain: the model's floor is a heightfield; give the terrain a surface map")
    model.geom_friction[floor, 0] = terrain.friction
    plane = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor_plane")
    if plane >= 0:
        model.geom_friction[plane, 0] = terrain.friction
    for i in range(MAX_BLOCKS):
        g = model.geom(f"block{i}").id
        body = model.body(f"block{i}").id
        model.geom_friction[g, 0] = terrain.friction
        if i < len(terrain.blocks):
            b = terrain.blocks[i]
            size = np.array([(b.x_end - b.x_start) / 2, b.width / 2, b.height / 2])
            pos = np.array([(b.x_start + b.x_end) / 2, 0.0, b.height / 2])
        else:
            size, pos = np.array(_PARKED_SIZE), np.array(_parked(i))
        model.body_pos[body] = pos
        model.geom_size[g] = size
        model.geom_rbound[g] = np.linalg.norm(size)
        model.geom_aabb[g] = np.concatenate([np.zeros(3), size])
        if model.body_bvhnum[body] != 1:
            raise RuntimeError(f"terrain block body {i} should have a one-node bounding tree")
        model.bvh_aabb[model.body_bvhadr[body]] = np.concatenate([np.zeros(3), size])
