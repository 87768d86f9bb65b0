"""The terrain map (wheelleg.envs.robot.terrain_map): a coarse heightfield and boxes.

The ground is checked against MuJoCo itself: ``mujoco.mj_ray`` cast straight down on the robot's
own model with the box pool placed tile by tile, a sphere's contacts on a saddle cell (which
diagonal the collider uses), spheres dropped onto a turned box and onto the field after the map
was redrawn in the compiled model. The feature sizes are measured from the ground along rays from
the tile centres and compared with the ranges the parameters document, typed here again, not read
from the code under test.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from wheelleg.envs.robot import terrain_map as tm
from wheelleg.envs.robot.model import ROBOT_GEOM_GROUP, RobotModel
from wheelleg.envs.robot.terrain import Terrain, apply_terrain
from wheelleg.envs.robot.terrain_map import BOX, SCAN_POINTS, SCAN_SHAPE, TERRAIN_TYPES, TerrainMapParams

# the documented defaults (the docstrings of TerrainMapParams), (level 0, top level)
CELL, TILE, PLATFORM, BORDER, APRON = 0.1, 4.0, 1.4, 0.1, 2.0
EDGE = TILE / 2 - BORDER
ROUGH = (0.0, 0.04)
SLOPE_DEG = (0.0, 25.0)
RISE, TREAD = (0.04, 0.20), (0.6, 0.3)
STEP, STEP_TURN_DEG, STEP_DIST, CURB = (0.02, 0.24), (0.0, 45.0), 0.8, 0.5
DITCH_W, DITCH_DEPTH, DITCH_DIST = (0.05, 0.30), 0.20, 1.0
BOX_H, BOX_SIDE, BOX_COUNT = (0.02, 0.15), (0.3, 0.5), 16
TOL = 1e-6  # m: float32 storage of field heights spanning about 2 m
DX = 1e-3  # m: the sampling step along a ray


def lerp(pair, d):
    return pair[0] + d * (pair[1] - pair[0])


@pytest.fixture(scope="module")
def params():
    return TerrainMapParams()


@pytest.fixture(scope="module")
def tmap(params):
    return tm.generate(params, np.random.default_rng(0))


@pytest.fixture(scope="module")
def robot_scene(params, tmap):
    """The robot's model built for the map, the map applied, its box pool, and MjData."""
    rm = RobotModel.build(terrain=Terrain(surface=tmap), terrain_map=params)
    data = mujoco.MjData(rm.model)
    return rm.model, data, tm.BoxPool(rm.model, tmap)


@pytest.fixture(scope="module")
def scene(params):
    """A compiled model: the map's heightfield alone and a small free sphere (parked off the map)."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    tm.add_heightfield(spec, params)
    ball = spec.worldbody.add_body(name="ball", pos=[100.0, 0.0, 0.0])
    ball.add_freejoint()
    ball.add_geom(name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0], mass=0.5)
    model = spec.compile()
    return model, mujoco.MjData(model)


def ray_down(model, data, x, y, top=5.0, exclude=-1, groups=None):
    """(ground z, geom hit) under (x, y) from MuJoCo's ray cast straight down."""
    geom = np.zeros(1, np.int32)
    dist = mujoco.mj_ray(model, data, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), groups, 1, exclude, geom)
    assert dist >= 0
    return top - dist, int(geom[0])


def ground_only():
    g = np.ones(6, np.uint8)
    g[ROBOT_GEOM_GROUP] = 0
    g[tm.PLANE_GEOM_GROUP] = 0  # the plane standing in for a flat field runs on over pits
    return g


def profile(tmap, tile, psi, start=0.0, stop=TILE / 2):
    """Ground heights along the ray from the tile centre at angle ``psi`` (rad), every DX, and the distances."""
    t = np.arange(start, stop + DX / 2, DX)
    return tmap.height_at(tile.center[0] + t * math.cos(psi), tile.center[1] + t * math.sin(psi)), t


def edges(h, t, min_jump=1e-3):
    """(distances, signed jumps) where the profile jumps by more than ``min_jump`` between samples."""
    j = np.flatnonzero(np.abs(np.diff(h)) > min_jump)
    return t[j] + DX / 2, np.diff(h)[j]


def _edge_points(tile, rng, k):
    """Points within 3 cm of the tile's ring edges (Chebyshev distances where the features change)."""
    cx, cy = tile.center
    f, name = tile.features, tile.type_name
    if name.startswith("stairs"):
        rings = [PLATFORM / 2 + i * f["tread"] for i in range(f["steps"])]
    elif name == "ditch":
        rings = [f["distance"], f["distance"] + f["width"]]
    else:
        rings = [PLATFORM / 2, EDGE]
    r = np.array(rings)[rng.integers(0, len(rings), k)] + rng.uniform(-0.03, 0.03, k)
    s = rng.uniform(-1, 1, k) * r
    side = rng.integers(0, 4, k)
    u = np.where(side < 2, np.where(side == 0, r, -r), s)
    v = np.where(side < 2, s, np.where(side == 2, r, -r))
    phi = f.get("rotation", 0.0)
    if name.startswith("step"):  # the turned outline's sides
        u = u / np.maximum(np.abs(u), np.abs(v)) * STEP_DIST + rng.uniform(-0.03, 0.03, k)
    return np.stack([cx + math.cos(phi) * u - math.sin(phi) * v, cy + math.sin(phi) * u + math.cos(phi) * v], 1)


# ------------------------------------------------------------------------------ the ground

def test_height_at_is_the_ground_mj_ray_hits_on_the_robots_model(params, tmap, robot_scene):
    """Tile by tile, the pool placed for that tile: height_at (field and all boxes) is what a ray
    straight down hits in the robot's model (its own geoms excluded), field and boxes alike."""
    model, data, pool = robot_scene
    rng = np.random.default_rng(7)
    hits = {"field": 0, "box": 0}
    floor = model.geom("floor").id
    for tile in tmap.tiles:
        cx, cy = tile.center
        pool.update(cx, cy)
        mujoco.mj_forward(model, data)
        pts = np.concatenate([np.column_stack([cx + rng.uniform(-TILE / 2, TILE / 2, 12),
                                               cy + rng.uniform(-TILE / 2, TILE / 2, 12)]),
                              _edge_points(tile, rng, 12)])
        # and points next to grid lines and nodes, where a wrong field offset shows first (1 µm off:
        # a ray exactly through a node misses both of its triangles in mj_rayHfield)
        node = np.round((pts[:6] - [cx, cy]) / CELL) * CELL + [cx, cy] + 1e-6
        pts = np.concatenate([pts, node, node + [CELL / 2, 0], node + [0, CELL / 3]])
        for x, y in pts:
            z, geom = ray_down(model, data, x, y, groups=ground_only())
            assert float(tmap.height_at(x, y)) == pytest.approx(z, abs=TOL), (tile.type_name, tile.level, x, y)
            hits["field" if geom == floor else "box"] += 1
    assert hits["box"] > 500 and hits["field"] > 500  # both kinds of ground were sampled


def test_collider_cuts_each_cell_along_the_same_diagonal(params, tmap, scene):
    """A saddle cell: two opposite corners raised 1 cm. Over the cell centre the surface is 0 if
    the raised corners are off the diagonal and 1 cm if on it; a sphere hovering in between
    touches only in the second case, and height_at must say the same."""
    model, data = scene
    i, j = 150, 170  # any cell: the saddle is the only relief of these maps
    x0, y0 = -params.extent[0] / 2, -params.extent[1] / 2
    xc, yc = x0 + (j + 0.5) * CELL, y0 + (i + 0.5) * CELL
    radius, lift = 0.003, 0.004  # sphere bottom 4 mm above 0, below the 10 mm corners
    ball = model.body("ball")
    qadr = model.jnt_qposadr[ball.jntadr[0]]
    model.geom_size[model.geom("ball").id, 0] = radius
    model.geom_rbound[model.geom("ball").id] = radius
    try:
        for corners, on_diagonal in (([(i, j + 1), (i + 1, j)], False), ([(i, j), (i + 1, j + 1)], True)):
            h = np.zeros(params.grid_shape)
            for r, c in corners:
                h[r, c] = 0.01
            saddle = dataclasses.replace(tmap, heights=h, boxes=np.zeros((0, 8)), box_offsets=None)
            tm.apply_map(model, saddle)
            mujoco.mj_resetData(model, data)
            data.qpos[qadr:qadr + 3] = [xc, yc, lift + radius]
            mujoco.mj_forward(model, data)
            touching = any({data.contact.geom1[k], data.contact.geom2[k]} == {model.geom("ball").id,
                                                                            model.geom("terrain").id}
                           for k in range(data.ncon))
            assert touching == on_diagonal
            assert saddle.height_at(xc, yc) == pytest.approx(0.01 if on_diagonal else 0.0, abs=TOL)
    finally:
        model.geom_size[model.geom("ball").id, 0] = 0.03
        model.geom_rbound[model.geom("ball").id] = 0.03


def test_height_scan_is_height_at_in_the_heading_frame(tmap):
    assert SCAN_POINTS.shape == (165, 2) and SCAN_SHAPE == (15, 11)
    grid = SCAN_POINTS.reshape(*SCAN_SHAPE, 2)
    np.testing.assert_allclose(grid[:, 0, 0], np.linspace(-0.4, 1.0, 15), atol=1e-12)  # x forward
    np.testing.assert_allclose(grid[0, :, 1], np.linspace(-0.5, 0.5, 11), atol=1e-12)  # y left
    centre = tmap.tile_center(9, "stairs_down")
    for x, y, yaw in ((*centre, 0.0), (centre[0] + 0.9, centre[1] - 0.3, 0.7), (1.234, -5.6, -2.5),
                      (centre[0] + 1.5, centre[1], math.pi)):
        scan = tmap.height_scan(x, y, yaw)
        c, s = math.cos(yaw), math.sin(yaw)
        wx = x + c * SCAN_POINTS[:, 0] - s * SCAN_POINTS[:, 1]
        wy = y + s * SCAN_POINTS[:, 0] + c * SCAN_POINTS[:, 1]
        np.testing.assert_allclose(scan, tmap.height_at(wx, wy), rtol=0, atol=1e-12)
    # by hand: facing +y (yaw = π/2), 1 m ahead is world +y, 0.5 m to the left is world -x
    x, y = centre[0] + 0.3, centre[1] + 0.2
    scan = tmap.height_scan(x, y, math.pi / 2).reshape(SCAN_SHAPE)
    assert scan[14, 5] == pytest.approx(float(tmap.height_at(x, y + 1.0)), abs=1e-12)
    assert scan[4, 10] == pytest.approx(float(tmap.height_at(x - 0.5, y)), abs=1e-12)
    assert np.ptp(scan) > 0.1  # the scan sees the stairs
    custom = tmap.height_scan(x, y, 0.0, points=np.array([[0.0, 0.0], [2.0, 0.0]]))
    np.testing.assert_allclose(custom, tmap.height_at([x, x + 2.0], [y, y]), atol=1e-12)
    with pytest.raises(ValueError, match="points"):
        tmap.height_scan(x, y, 0.0, points=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="yaw"):
        tmap.height_scan(x, y, math.nan)


def test_tiles_are_where_the_grid_says(params, tmap):
    w, dep = len(TERRAIN_TYPES) * TILE, 10 * TILE
    assert params.tiles_extent == (w, dep) and params.extent == (w + 2 * APRON, dep + 2 * APRON)
    assert params.grid_shape == (round((dep + 2 * APRON) / CELL) + 1, round((w + 2 * APRON) / CELL) + 1)
    for level in range(10):
        for j, name in enumerate(TERRAIN_TYPES):
            x, y = tmap.tile_center(level, name)
            assert (x, y) == pytest.approx((-w / 2 + (j + 0.5) * TILE, -dep / 2 + (level + 0.5) * TILE))
            assert tmap.tile_of(x, y) == (level, j)
            assert tmap.tile_of(x - 0.49 * TILE, y + 0.49 * TILE) == (level, j)
            tile = tmap.tile(level, name)
            assert (tile.level, tile.type_name, tile.difficulty) == (level, name, pytest.approx(level / 9))
            boxes = tmap.tile_boxes(level, name)  # every box centred in its own tile
            assert np.all(np.abs(boxes[:, BOX.cx] - x) < TILE / 2) and np.all(np.abs(boxes[:, BOX.cy] - y) < TILE / 2)
    with pytest.raises(ValueError, match="outside the tiles"):
        tmap.tile_of(w / 2 + 0.1, 0.0)
    with pytest.raises(ValueError, match="type_name"):
        tmap.tile_center(0, "lava")
    # the apron: flat ground at 0 all round, so an edge tile can be left outward
    xs = np.linspace(-w / 2 - APRON, w / 2 + APRON, 200)
    for y in (-dep / 2 - APRON + 0.01, -dep / 2 - APRON / 2, dep / 2 + APRON / 2):
        assert np.all(tmap.height_at(xs, y) == 0.0)


# ------------------------------------------------------------------------------ the features

def test_platforms_are_flat_and_borders_at_the_base_height(params, tmap):
    rng = np.random.default_rng(3)
    for tile in tmap.tiles:
        cx, cy = tile.center
        u = rng.uniform(-1, 1, (400, 2))
        if tile.type_name.startswith("step"):  # the turned outline leaves the disc of the platform's half-side
            u *= (np.hypot(u[:, 0], u[:, 1]) <= 1.0)[:, None]
        plat = tmap.height_at(cx + u[:, 0] * PLATFORM / 2, cy + u[:, 1] * PLATFORM / 2)
        assert np.ptp(plat) == 0.0, tile
        assert tmap.start_height(tile.level, tile.type_name) == plat[0]
        # the border ring, sampled on all four sides
        r = rng.uniform(EDGE + 1e-6, TILE / 2, 400)
        s = rng.uniform(-1, 1, 400) * r
        side = rng.integers(0, 4, 400)
        bx = np.where(side < 2, np.where(side == 0, r, -r), s)
        by = np.where(side < 2, s, np.where(side == 2, r, -r))
        assert np.all(tmap.height_at(cx + bx, cy + by) == 0.0), tile


@pytest.mark.parametrize("level", [0, 4, 9])
def test_slopes(params, tmap, level):
    d = level / 9
    for name, sign in (("slope_up", 1), ("slope_down", -1)):
        tile = tmap.tile(level, name)
        for psi in (0.0, math.pi / 2, 1.1 * math.pi):  # along the axes and off them
            h, t = profile(tmap, tile, psi, PLATFORM / 2 / max(abs(math.cos(psi)), abs(math.sin(psi))) + 0.01,
                           EDGE - 0.01)
            # along an axis the face rises (up) outward at the slope angle
            if psi in (0.0, math.pi / 2):
                angle = np.degrees(np.arctan(sign * np.diff(h) / DX))
                np.testing.assert_allclose(angle, lerp(SLOPE_DEG, d), atol=1e-3)
        # the drop from the platform to the border
        f = tile.features
        assert tmap.start_height(level, name) == pytest.approx(-sign * math.tan(math.radians(lerp(SLOPE_DEG, d)))
                                                               * (EDGE - PLATFORM / 2), abs=TOL)
        assert f["angle"] == pytest.approx(math.radians(lerp(SLOPE_DEG, d)))


@pytest.mark.parametrize("level", [0, 4, 9])
def test_stairs(params, tmap, level):
    d = level / 9
    rise, tread = lerp(RISE, d), lerp(TREAD, d)
    for name, sign in (("stairs_up", 1), ("stairs_down", -1)):
        tile = tmap.tile(level, name)
        for psi in (0.0, math.pi / 2, math.pi, 1.5 * math.pi):
            h, t = profile(tmap, tile, psi)
            at, jumps = edges(h, t)
            np.testing.assert_allclose(sign * jumps, rise, atol=TOL)  # every step rises outward by the rise
            assert at[0] == pytest.approx(PLATFORM / 2, abs=DX)  # the first edge is the platform's edge
            np.testing.assert_allclose(np.diff(at), tread, atol=DX)  # sharp box edges: exact treads
            # the steps go on outward until the border: the last tread is no longer than a tread
            assert at[-1] <= EDGE + DX and EDGE - at[-1] <= tread + DX
            assert h[0] == pytest.approx(-sign * len(jumps) * rise, abs=TOL)


@pytest.mark.parametrize("level", [0, 4, 9])
def test_steps_and_curbs_height_and_turn(params, tmap, level):
    """step_down: a raised square of half-side STEP_DIST turned by phi; step_up: a curb band from
    STEP_DIST to STEP_DIST + CURB, turned the same. Along a ray at angle psi from the tile's x axis
    a turned square's edge lies at half-side / max(|cos(psi - phi)|, |sin(psi - phi)|)."""
    d = level / 9
    phi, height = math.radians(lerp(STEP_TURN_DEG, d)), lerp(STEP, d)
    for psi in np.radians([0.0, 20.0, 45.0, 80.0, 150.0, 260.0]):
        scale = 1.0 / max(abs(math.cos(psi - phi)), abs(math.sin(psi - phi)))
        h, t = profile(tmap, tmap.tile(level, "step_down"), psi)
        at, jumps = edges(h, t)
        assert len(at) == 1 and jumps[0] == pytest.approx(-height, abs=TOL)
        assert at[0] == pytest.approx(STEP_DIST * scale, abs=2 * DX)
        h, t = profile(tmap, tmap.tile(level, "step_up"), psi)
        at, jumps = edges(h, t)
        np.testing.assert_allclose(jumps, [height, -height], atol=TOL)  # up onto the curb, then down
        np.testing.assert_allclose(at, [STEP_DIST * scale, (STEP_DIST + CURB) * scale], atol=2 * DX)


@pytest.mark.parametrize("level", [0, 4, 9])
def test_ditch(params, tmap, level):
    d = level / 9
    width = lerp(DITCH_W, d)
    assert DITCH_DEPTH >= 0.15
    tile = tmap.tile(level, "ditch")
    for psi in (0.0, math.pi / 2, math.pi, 1.5 * math.pi, 0.3):
        h, t = profile(tmap, tile, psi)
        scale = 1.0 / max(abs(math.cos(psi)), abs(math.sin(psi)))
        at, jumps = edges(h, t)
        np.testing.assert_allclose(jumps, [-DITCH_DEPTH, DITCH_DEPTH], atol=TOL)  # one trench, level either side
        np.testing.assert_allclose(at, [DITCH_DIST * scale, (DITCH_DIST + width) * scale], atol=2 * DX)
        # level ground either side (to float rounding where the outer rim ends on the field's last ramp node)
        assert np.all(np.abs(h[t < DITCH_DIST * scale - DX]) <= TOL)
        assert np.all(np.abs(h[t > (DITCH_DIST + width) * scale + DX]) <= TOL)


@pytest.mark.parametrize("level", [0, 9])
def test_boxes(params, tmap, level):
    d = level / 9
    top = lerp(BOX_H, d)
    tile = tmap.tile(level, "boxes")
    boxes = tmap.tile_boxes(level, "boxes")
    assert len(boxes) == BOX_COUNT
    sides = 2 * boxes[:, [BOX.half_x, BOX.half_y]]
    assert np.all(sides >= BOX_SIDE[0] - 1e-12) and np.all(sides <= BOX_SIDE[1] + 1e-12)
    # on a fine grid over the tile: heights from the drawn range, none on the platform or the border
    a = np.arange(-TILE / 2, TILE / 2 + 1e-9, 0.01)
    X, Y = np.meshgrid(tile.center[0] + a, tile.center[1] + a)
    g = tmap.height_at(X, Y)
    raised = g[g != 0.0]
    assert raised.size > 0.05 * g.size  # boxes cover a good part of the tile
    assert raised.min() >= top / 2 - TOL and raised.max() <= top + TOL
    assert raised.max() >= 0.9 * top  # the drawn heights reach the top of their range
    R = np.maximum(np.abs(X - tile.center[0]), np.abs(Y - tile.center[1]))
    assert np.all(g[R < PLATFORM / 2] == 0.0) and np.all(g[R > EDGE] == 0.0)


def test_rough(params, tmap):
    tile0 = tmap.tile(0, "rough")
    a = np.arange(-TILE / 2, TILE / 2 + 1e-9, 0.05)
    X, Y = np.meshgrid(a, a)
    assert np.all(tmap.height_at(tile0.center[0] + X, tile0.center[1] + Y) == 0.0)  # ±0 at level 0
    tile = tmap.tile(9, "rough")
    g = tmap.height_at(tile.center[0] + X, tile.center[1] + Y)
    amp = ROUGH[1]
    assert np.abs(g).max() <= amp + TOL and np.abs(g).max() >= 0.8 * amp
    assert abs(g.mean()) < 0.1 * amp
    assert len(tmap.tile_boxes(9, "rough")) == 0


def test_flat(params, tmap):
    for level in (0, 9):
        tile = tmap.tile(level, "flat")
        a = np.linspace(-TILE / 2, TILE / 2, 81)
        assert np.all(tmap.height_at(tile.center[0] + a[:, None], tile.center[1] + a[None, :]) == 0.0)
        assert len(tmap.tile_boxes(level, "flat")) == 0


# ------------------------------------------------------------------------------ seeds

def test_same_seed_same_map_other_seed_other_random_tiles():
    p = TerrainMapParams(levels=3)
    a, b, c = (tm.generate(p, np.random.default_rng(s)) for s in (3, 3, 4))
    np.testing.assert_array_equal(a.heights, b.heights)
    np.testing.assert_array_equal(a.boxes, b.boxes)
    pts = np.random.default_rng(0).uniform(-TILE / 2, TILE / 2, (2000, 2))
    for level in range(3):
        for name in TERRAIN_TYPES:
            cx, cy = a.tile_center(level, name)
            ha, hc = a.height_at(cx + pts[:, 0], cy + pts[:, 1]), c.height_at(cx + pts[:, 0], cy + pts[:, 1])
            if name == "boxes" or (name == "rough" and level > 0):
                assert not np.array_equal(ha, hc), (level, name)
            else:
                np.testing.assert_array_equal(ha, hc)


# ------------------------------------------------------------------------------ MuJoCo

def _drop(model, data, x, y, z0, seconds=0.4):
    ball = model.body("ball")
    qadr, vadr = model.jnt_qposadr[ball.jntadr[0]], model.jnt_dofadr[ball.jntadr[0]]
    mujoco.mj_resetData(model, data)
    data.qpos[qadr:qadr + 3] = [x, y, z0]
    mujoco.mj_step(model, data, nstep=round(seconds / model.opt.timestep))
    return data.qpos[qadr + 2], np.abs(data.qvel[vadr:vadr + 6]).max()


def test_apply_map_redraws_the_collision_surface(params, tmap, scene):
    model, data = scene
    p2 = TerrainMapParams(levels=2, types=("slope_up", "slope_down"))
    # a map of other parameters with the same grid and range would fit; this one does not
    small = tm.generate(p2, np.random.default_rng(0))
    with pytest.raises(ValueError, match="does not fit"):
        tm.apply_map(model, small)
    with pytest.raises(ValueError, match="no hfield"):
        tm.apply_map(model, tmap, name="ground")
    other = dataclasses.replace(tmap, heights=-tmap.heights)  # every pit a hill and every hill a pit
    x, y = tmap.tile_center(9, "slope_up")
    radius = model.geom_size[model.geom("ball").id, 0]
    drop = math.tan(math.radians(25)) * (EDGE - PLATFORM / 2)
    for terrain_map, ground in ((tmap, -drop), (other, drop), (tmap, -drop)):
        tm.apply_map(model, terrain_map)
        g, _ = ray_down(model, data, x, y, exclude=model.body("ball").id)
        assert g == pytest.approx(ground, abs=1e-5)
        z, speed = _drop(model, data, x, y, g + radius + 0.05)
        assert abs(z - (g + radius)) < 2e-3 and speed < 0.05  # at rest on the new surface


def test_box_pool_holds_the_near_tiles_boxes_and_collides_turned(params, tmap, robot_scene):
    model, data, pool = robot_scene
    t, r = TILE, params.pool_radius
    w, dep = params.tiles_extent
    rng = np.random.default_rng(11)
    for x, y in rng.uniform([-w / 2 - 1, -dep / 2 - 1], [w / 2 + 1, dep / 2 + 1], (300, 2)):
        pool.update(x, y)
        want = []
        for k, tile in enumerate(tmap.tiles):  # tiles whose square comes within r along x and y
            cx, cy = tile.center
            if abs(x - cx) < t / 2 + r and abs(y - cy) < t / 2 + r:
                want.append(tmap.boxes[tmap.box_offsets[k]:tmap.box_offsets[k + 1]])
        want = np.concatenate(want) if want else np.zeros((0, 8))
        assert sorted(map(tuple, pool.active)) == sorted(map(tuple, want))
        placed = pool.geoms[:len(pool.active)]
        assert np.all(model.geom_contype[placed] == 1) and np.all(model.geom_contype[pool.geoms[len(placed):]] == 0)
    # the capacity bound: no 2 x 2 block of tiles holds more boxes than the pool
    counts = np.diff(tmap.box_offsets).reshape(params.levels, len(TERRAIN_TYPES))
    two = counts[:-1, :-1] + counts[1:, :-1] + counts[:-1, 1:] + counts[1:, 1:]
    assert two.max() <= len(pool.geoms) == params.pool_capacity
    # the turned box (step_down at 45°, a diamond) is turned in the physics too: a ray hits it on
    # the tile's x axis beyond the half-side, where an unturned square would not reach, and misses
    # it at (0.95, 0.95) half-sides, inside an unturned square's corner
    tile = tmap.tile(9, "step_down")
    pool.update(*tile.center)
    mujoco.mj_forward(model, data)
    for (u, v), on_box in (((0.95 * STEP_DIST * math.sqrt(2), 0.0), True), ((0.95 * STEP_DIST, 0.95 * STEP_DIST), False)):
        x, y = tile.center[0] + u, tile.center[1] + v
        z, geom = ray_down(model, data, x, y, groups=ground_only())
        expected = lerp(STEP, 1.0) if on_box else 0.0
        assert z == pytest.approx(expected, abs=TOL) and float(tmap.height_at(x, y)) == pytest.approx(expected)
        assert (geom in pool.geoms) == on_box


def test_renderer_shows_the_map_after_upload(tmp_path):
    p = TerrainMapParams(levels=2, types=("slope_up", "step_down"))
    a = tm.generate(p, np.random.default_rng(0))
    b = dataclasses.replace(a, heights=np.zeros(p.grid_shape))
    spec = mujoco.MjSpec()
    tm.add_heightfield(spec, p)
    spec.worldbody.add_light(pos=[0, 0, 10], dir=[0.3, 0.4, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    model = spec.compile()
    tm.apply_map(model, a)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = a.tile_center(1, "slope_up") + (0.0,)
    cam.distance, cam.azimuth, cam.elevation = 5.0, 60.0, -35.0
    try:
        renderer = mujoco.Renderer(model, 96, 128)
    except Exception as exc:  # no OpenGL backend on this machine
        pytest.skip(f"no offscreen renderer: {exc}")
    with renderer:
        def shot():
            renderer.update_scene(data, camera=cam)
            return renderer.render().astype(int)
        first = shot()
        tm.apply_map(model, b)
        assert np.array_equal(shot(), first)  # the GPU copy is stale until uploaded
        tm.upload_to_renderer(model, renderer)
        changed = np.any(shot() != first, axis=-1).mean()
        assert changed > 0.05, changed  # the slope is gone from the picture
    method = tm.render_overview(a, tmp_path / "map.png", width=300)
    assert method in ("mujoco", "matplotlib") and (tmp_path / "map.png").stat().st_size > 1000
    assert tm.render_overview(a, tmp_path / "map2.png", width=300, use_mujoco=False) == "matplotlib"


def test_terrain_blocks_and_surface_make_one_ground(params, tmap):
    """Terrain.height_at over StepClimb's blocks alone, and over a map with its boxes."""
    steps = Terrain.step_up(distance=0.5, height=0.12, length=1.0, width=2.0)
    np.testing.assert_array_equal(steps.height_at([0.49, 0.51, 1.49, 1.51], [0.0, 0.99, -0.99, 0.0]),
                                  [0.0, 0.12, 0.12, 0.0])
    assert float(steps.height_at(1.0, 1.01)) == 0.0  # beside the block
    with_map = Terrain(surface=tmap)
    pts = np.random.default_rng(5).uniform(-20, 20, (3000, 2))
    np.testing.assert_array_equal(with_map.height_at(pts[:, 0], pts[:, 1]), tmap.height_at(pts[:, 0], pts[:, 1]))
    # a model with a plane floor cannot take a surface, nor a heightfield model a terrain without one
    flat = RobotModel.build()
    with pytest.raises(ValueError, match="plane"):
        apply_terrain(flat.model, with_map)
    on_map = RobotModel.build(terrain=with_map, terrain_map=params)
    with pytest.raises(ValueError, match="heightfield"):
        apply_terrain(on_map.model, Terrain.flat())


# ------------------------------------------------------------------------------ validation

@pytest.mark.parametrize("changes, field", [
    (dict(levels=1), "levels"),
    (dict(cell=0.0), "cell"),
    (dict(cell=-0.02), "cell"),
    (dict(tile_size=4.01), "tile_size"),
    (dict(platform=3.9), "platform"),
    (dict(platform=1.45), "platform"),
    (dict(border=-0.1), "border"),
    (dict(border=0.15), "border"),
    (dict(apron=-1.0), "apron"),
    (dict(apron=0.25), "apron"),
    (dict(types=()), "types"),
    (dict(types=("flat", "stairs")), "types"),
    (dict(types=("flat", "flat")), "types"),
    (dict(rough_amplitude=(0.0, -0.01)), "rough_amplitude"),
    (dict(rough_cell=0.03), "rough_cell"),
    (dict(slope_angle=(0.0, 1.6)), "slope_angle"),
    (dict(stairs_rise=(0.0, 0.2)), "stairs_rise"),
    (dict(stairs_tread=(0.6, 0.0)), "stairs_tread"),
    (dict(step_height=(-0.02, 0.24)), "step_height"),
    (dict(step_distance=0.6), "step_distance"),  # inside the platform
    (dict(step_distance=1.0), "step_distance"),  # the turned curb's corners reach the border
    (dict(curb_width=0.0), "curb_width"),
    (dict(step_rotation=(0.0, 1.0)), "step_rotation"),
    (dict(ditch_width=(0.0, 0.3)), "ditch_width"),
    (dict(ditch_depth=0.1), "ditch_depth"),
    (dict(ditch_distance=1.8), "ditch_distance"),
    (dict(ditch_distance=0.6), "ditch_distance"),
    (dict(box_height=(0.02, -0.15)), "box_height"),
    (dict(box_side=(0.5, 0.3)), "box_side"),
    (dict(box_side=(0.3, 1.6)), "box_side"),
    (dict(box_count=-1), "box_count"),
    (dict(levels=2.5), "levels"),
    (dict(pool_radius=2.0), "pool_radius"),
    (dict(pool_radius=0.5), "pool_radius"),
])
def test_bad_parameters_name_the_field(changes, field):
    with pytest.raises(ValueError, match=rf"TerrainMapParams\.{field}\b"):
        TerrainMapParams(**changes)


def test_bad_arguments(tmap):
    with pytest.raises(TypeError, match="rng"):
        tm.generate(TerrainMapParams(levels=2), 42)
    with pytest.raises(TypeError, match="stairs_rise"):
        TerrainMapParams(stairs_rise=0.1)
    with pytest.raises(ValueError, match="TerrainMap.heights"):
        dataclasses.replace(tmap, heights=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="TerrainMap.heights"):
        dataclasses.replace(tmap, heights=np.full(tmap.heights.shape, 5.0))
    with pytest.raises(ValueError, match="box_offsets"):
        dataclasses.replace(tmap, box_offsets=None)
    bad = tmap.boxes.copy()
    bad[0, BOX.top] = bad[0, BOX.bottom] - 1.0
    with pytest.raises(ValueError, match="top above bottom"):
        dataclasses.replace(tmap, boxes=bad)
    with pytest.raises(ValueError, match="finite"):
        tmap.height_at(np.nan, 0.0)
    assert not tmap.heights.flags.writeable and not tmap.boxes.flags.writeable
