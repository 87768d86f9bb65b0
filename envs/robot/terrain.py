"""Floor and step obstacles, rebuilt per episode without recompiling the model.

The model holds ``MAX_BLOCKS`` box geoms; a :class:`Terrain` places some of them (the rest are
parked under the floor). A block is a raised slab from ``x_start`` to ``x_end`` (m, world x),
``height`` above the floor and ``width`` across. A step up is a block ahead of the robot; a step
down is a block the robot starts on; a course is several blocks.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import mujoco
import numba
import numpy as np

from wheelleg.envs.robot.params import POSITIVE, check_fields, check_real, check_type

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


@dataclass(frozen=True)
class Terrain:
    blocks: tuple[Block, ...] = ()
    friction: float = 1.0
    """Sliding friction of floor and blocks (MuJoCo combines it with the tyre's by max), > 0."""

    def __post_init__(self):
        for i, block in enumerate(check_type("Terrain.blocks", self.blocks, tuple)):
            check_type(f"Terrain.blocks[{i}]", block, Block)
        check_fields(self, friction=POSITIVE)
        if len(self.blocks) > MAX_BLOCKS:
            raise ValueError(f"at most {MAX_BLOCKS} terrain blocks, got {len(self.blocks)}")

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
        """(n, 4) float64, C-contiguous: x_start, x_end, height, half width of each block, m."""
        return np.array([[b.x_start, b.x_end, b.height, b.width / 2] for b in self.blocks],
                        dtype=float).reshape(-1, 4)

    def height_at(self, x, y=0.0) -> np.ndarray:
        """Ground height at world (x, y), m (broadcast over x and y; :func:`ground_height`)."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        out = np.empty(x.shape)
        _heights(self.block_array, np.ascontiguousarray(x).reshape(-1), np.ascontiguousarray(y).reshape(-1),
                 out.reshape(-1))
        return out

    def start_height(self) -> float:
        """Ground height under the robot's start (x = 0), m."""
        return float(self.height_at(0.0))


@numba.njit(cache=True)
def ground_height(blocks, x, y):
    """Terrain height at world (x, y), m: the highest block containing the point, else the floor (0).
    ``blocks``: :attr:`Terrain.block_array`. The observation's compiled sensing calls this too."""
    h = 0.0
    for k in range(blocks.shape[0]):
        b = blocks[k]
        if b[0] <= x <= b[1] and abs(y) <= b[3] and b[2] > h:
            h = b[2]
    return h


@numba.njit(cache=True)
def _heights(blocks, x, y, out):
    for i in range(x.shape[0]):
        out[i] = ground_height(blocks, x[i], y[i])


def add_terrain_geoms(spec: mujoco.MjSpec, friction: float = 1.0) -> None:
    """Floor plane and ``MAX_BLOCKS`` parked blocks: static bodies ``block{i}`` with one box geom each.

    Each block is its own body so that moving and resizing it after compilation only touches
    that body's one-node collision bounding tree (:func:`apply_terrain` updates it).
    """
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            friction=[friction, 0.005, 0.0001], material="grid")
    for i in range(MAX_BLOCKS):
        body = spec.worldbody.add_body(name=f"block{i}", pos=_parked(i))
        body.add_geom(name=f"block{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(_PARKED_SIZE),
                      friction=[friction, 0.005, 0.0001], rgba=[0.55, 0.45, 0.35, 1])


_PARKED_SIZE = (0.05, 0.05, 0.05)


def _parked(i: int) -> list[float]:
    # under the floor, close to the scene so it does not inflate the model's extent
    return [0.0, 0.2 * i, _PARK_Z]


def apply_terrain(model: mujoco.MjModel, terrain: Terrain) -> None:
    """Place the terrain's blocks in a compiled model (in place) and set frictions.

    Updates geom size, bounding radius and box, and the block body's collision bounding tree, which
    MuJoCo computes at compile time and its mid-phase collision filter relies on.
    """
    floor = model.geom("floor").id
    model.geom_friction[floor, 0] = terrain.friction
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
