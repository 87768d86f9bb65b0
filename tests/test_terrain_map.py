"""The heightfield terrain map (wheelleg.envs.robot.terrain_map).

The surface is checked against MuJoCo itself: ``mujoco.mj_ray`` cast straight down, a sphere's
contacts on a saddle cell (which diagonal the collider uses) and a sphere dropped onto the map
after the map was redrawn in the compiled model. The feature sizes are measured from the height
grid and compared with the ranges the parameters document, typed here again, not read from the
code under test.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from wheelleg.envs.robot import terrain_map as tm
from wheelleg.envs.robot.terrain_map import SCAN_POINTS, SCAN_SHAPE, TERRAIN_TYPES, TerrainMapParams

# the documented defaults (the docstrings of TerrainMapParams), (level 0, top level)
CELL, TILE, PLATFORM, BORDER = 0.02, 4.0, 1.0, 0.1
ROUGH = (0.0, 0.04)
SLOPE_DEG = (0.0, 25.0)
RISE, TREAD = (0.04, 0.20), (0.6, 0.3)
STEP, STEP_TURN_DEG, STEP_DIST = (0.02, 0.24), (0.0, 45.0), 1.0
DITCH_W, DITCH_DEPTH, DITCH_DIST = (0.05, 0.30), 0.20, 1.0
BOX_H, BOX_SIDE = (0.02, 0.15), (0.3, 0.5)
TOL = 1e-6  # m: float32 storage of heights spanning about 2 m


def lerp(pair, d):
    return pair[0] + d * (pair[1] - pair[0])


@pytest.fixture(scope="module")
def params():
    return TerrainMapParams()


@pytest.fixture(scope="module")
def tmap(params):
    return tm.generate(params, np.random.default_rng(0))


@pytest.fixture(scope="module")
def scene(params):
    """A compiled model: the map's heightfield and a small free sphere (parked off the map)."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    tm.add_heightfield(spec, params)
    ball = spec.worldbody.add_body(name="ball", pos=[100.0, 0.0, 0.0])
    ball.add_freejoint()
    ball.add_geom(name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0], mass=0.5)
    model = spec.compile()
    return model, mujoco.MjData(model)


def ray_height(model, data, x, y, top=5.0):
    """Ground z under (x, y) from MuJoCo's ray cast straight down (the ball excluded)."""
    geom = np.zeros(1, np.int32)
    dist = mujoco.mj_ray(model, data, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), None, 1,
                         model.body("ball").id, geom)
    assert dist >= 0 and geom[0] == model.geom("terrain").id
    return top - dist


def tile_grid(params, terrain_map, level, type_name):
    """(n+1, n+1) node heights of one tile and the node offsets from its centre, m."""
    n = round(params.tile_size / params.cell)
    j = params.types.index(type_name)
    h = terrain_map.heights[level * n:(level + 1) * n + 1, j * n:(j + 1) * n + 1]
    offs = (np.arange(n + 1) - n // 2) * params.cell
    return h, offs


def axis_profile(params, terrain_map, level, type_name):
    """Node heights along the tile's +x axis from its centre outward, and their distances, m."""
    h, offs = tile_grid(params, terrain_map, level, type_name)
    mid = len(offs) // 2
    return h[mid, mid:], offs[mid:]


def chebyshev(offs):
    return np.maximum(np.abs(offs)[None, :], np.abs(offs)[:, None])


# ------------------------------------------------------------------------------ the surface

def _feature_points(tile, rng, k):
    """Points near the tile's edges: step outlines, the trench, stair edges (world x, y)."""
    cx, cy = tile.center
    f, name = tile.features, tile.type_name
    pts = []
    if name.startswith("step"):
        phi = math.radians(lerp(STEP_TURN_DEG, tile.difficulty))
        s = rng.uniform(-STEP_DIST, STEP_DIST, k)
        side = rng.integers(0, 4, k)
        u = np.where(side < 2, np.where(side == 0, STEP_DIST, -STEP_DIST), s)
        v = np.where(side < 2, s, np.where(side == 2, STEP_DIST, -STEP_DIST))
        u, v = u + rng.uniform(-0.03, 0.03, k), v + rng.uniform(-0.03, 0.03, k)
        pts = np.stack([cx + math.cos(phi) * u - math.sin(phi) * v, cy + math.sin(phi) * u + math.cos(phi) * v], 1)
    else:
        if name == "ditch":
            r = rng.uniform(DITCH_DIST - 0.03, DITCH_DIST + lerp(DITCH_W, tile.difficulty) + 0.05, k)
        elif name.startswith("stairs"):
            r = PLATFORM / 2 + rng.integers(0, 4, k) * lerp(TREAD, tile.difficulty) + rng.uniform(-0.03, 0.03, k)
        else:
            r = rng.uniform(PLATFORM / 2 - 0.03, TILE / 2, k)
        r = np.minimum(r, TILE / 2)
        # a point at Chebyshev distance r: on one of the four sides of the square ring
        s = rng.uniform(-1, 1, k) * r
        side = rng.integers(0, 4, k)
        u = np.where(side < 2, np.where(side == 0, r, -r), s)
        v = np.where(side < 2, s, np.where(side == 2, r, -r))
        pts = np.stack([cx + u, cy + v], 1)
    return pts


def test_height_at_is_the_surface_mj_ray_hits(params, tmap, scene):
    model, data = scene
    tm.apply_map(model, tmap)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(7)
    pts = []
    for tile in tmap.tiles:
        cx, cy = tile.center
        pts.append(np.column_stack([cx + rng.uniform(-TILE / 2, TILE / 2, 12),
                                    cy + rng.uniform(-TILE / 2, TILE / 2, 12)]))
        pts.append(_feature_points(tile, rng, 12))
    pts = np.concatenate(pts)
    # points on grid lines, nodes and cell diagonals, where a wrong triangulation or offset shows first
    node = rng.integers(0, params.grid_shape[1] - 1, (300, 2)) * CELL - 20.0
    pts = np.concatenate([pts, node, node + [CELL / 2, 0], node + [0, CELL / 3], node + CELL * 0.5])
    expected = np.array([ray_height(model, data, x, y) for x, y in pts])
    got = tmap.height_at(pts[:, 0], pts[:, 1])
    assert got.shape == (len(pts),)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)
    # the sample does reach the features: deep trench bottoms and high stair tops among them
    assert expected.min() < -0.9 and expected.max() > 0.9 and np.any(np.isclose(expected, -DITCH_DEPTH, atol=1e-6))


def test_collider_cuts_each_cell_along_the_same_diagonal(params, tmap, scene):
    """A saddle cell: two opposite corners raised 1 cm. Over the cell centre the surface is 0 if
    the raised corners are off the diagonal and 1 cm if on it; a sphere hovering in between
    touches only in the second case, and height_at must say the same."""
    model, data = scene
    i, j = 1000, 1000  # any cell: the saddle is the only relief of these maps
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
            saddle = dataclasses.replace(tmap, heights=h)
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
    assert params.extent == (w, dep) and params.grid_shape == (round(dep / CELL) + 1, round(w / CELL) + 1)
    for level in range(10):
        for j, name in enumerate(TERRAIN_TYPES):
            x, y = tmap.tile_center(level, name)
            assert (x, y) == pytest.approx((-w / 2 + (j + 0.5) * TILE, -dep / 2 + (level + 0.5) * TILE))
            assert tmap.tile_of(x, y) == (level, j)
            assert tmap.tile_of(x - 0.49 * TILE, y + 0.49 * TILE) == (level, j)
            tile = tmap.tile(level, name)
            assert (tile.level, tile.type_name, tile.difficulty) == (level, name, pytest.approx(level / 9))
    with pytest.raises(ValueError, match="outside the map"):
        tmap.tile_of(w / 2 + 0.1, 0.0)
    with pytest.raises(ValueError, match="type_name"):
        tmap.tile_center(0, "lava")


# ------------------------------------------------------------------------------ the features

def test_platforms_are_flat_and_borders_at_the_base_height(params, tmap):
    n = round(TILE / CELL)
    h = tmap.heights
    # every tile edge line of the grid is at 0: tiles meet at the common base height
    np.testing.assert_array_equal(h[::n, :], 0.0)
    np.testing.assert_array_equal(h[:, ::n], 0.0)
    for tile in tmap.tiles:
        g, offs = tile_grid(params, tmap, tile.level, tile.type_name)
        r = chebyshev(offs)
        assert np.all(g[r >= TILE / 2 - BORDER - 1e-9] == 0.0), tile
        plat = g[r <= PLATFORM / 2 + 1e-9]
        assert np.ptp(plat) == 0.0, tile
        assert tmap.start_height(tile.level, tile.type_name) == pytest.approx(plat[0], abs=1e-12)


@pytest.mark.parametrize("level", [0, 4, 9])
def test_slopes(params, tmap, level):
    d = level / 9
    for name, sign in (("slope_up", 1), ("slope_down", -1)):
        prof, r = axis_profile(params, tmap, level, name)
        face = (r >= PLATFORM / 2 - 1e-9) & (r <= TILE / 2 - BORDER + 1e-9)
        grad = np.diff(prof[face]) / CELL
        angle = np.degrees(np.arctan(sign * grad))  # "up": rising outward
        np.testing.assert_allclose(angle, lerp(SLOPE_DEG, d), atol=1e-3)
        # no steeper face anywhere in the tile (along x or y)
        g, _ = tile_grid(params, tmap, level, name)
        steepest = max(np.abs(np.diff(g, axis=0)).max(), np.abs(np.diff(g, axis=1)).max()) / CELL
        assert math.degrees(math.atan(steepest)) <= lerp(SLOPE_DEG, d) + 1e-3


@pytest.mark.parametrize("level", [0, 4, 9])
def test_stairs(params, tmap, level):
    d = level / 9
    for name, sign in (("stairs_up", 1), ("stairs_down", -1)):
        prof, r = axis_profile(params, tmap, level, name)
        jumps = np.flatnonzero(np.abs(np.diff(prof)) > 1e-4)
        rises = sign * np.diff(prof)[jumps]
        np.testing.assert_allclose(rises, lerp(RISE, d), atol=TOL)  # every step rises outward by the rise
        assert r[jumps[0]] == pytest.approx(PLATFORM / 2)  # the first edge is the platform's edge
        treads = np.diff(r[jumps])
        assert np.all(np.abs(treads - lerp(TREAD, d)) <= CELL / 2 + 1e-9)
        # the steps go on outward until the border: the last tread is no longer than a tread
        assert TILE / 2 - BORDER - r[jumps[-1]] <= lerp(TREAD, d) + CELL / 2
        assert prof[0] == pytest.approx(-sign * len(jumps) * lerp(RISE, d), abs=TOL)


@pytest.mark.parametrize("level", [0, 4, 9])
def test_steps_height_and_turn(params, tmap, level):
    d = level / 9
    phi = math.radians(lerp(STEP_TURN_DEG, d))
    for name, sign in (("step_up", 1), ("step_down", -1)):
        prof, r = axis_profile(params, tmap, level, name)
        jumps = np.flatnonzero(np.abs(np.diff(prof)) > 1e-4)
        assert len(jumps) == 1
        assert sign * np.diff(prof)[jumps[0]] == pytest.approx(lerp(STEP, d), abs=TOL)
        # the outline: a square of half-side STEP_DIST turned by phi; along a ray at angle psi from
        # the tile's x axis its edge lies STEP_DIST / max(|cos(psi - phi)|, |sin(psi - phi)|) out
        tile = tmap.tile(level, name)
        t = np.arange(0.6, 1.9, 0.001)
        mid = prof[0] + sign * lerp(STEP, d) / 2
        for psi in np.radians([0.0, 20.0, 45.0, 80.0, 150.0, 260.0]):
            h = tmap.height_at(tile.center[0] + t * math.cos(psi), tile.center[1] + t * math.sin(psi))
            crossing = t[np.flatnonzero(sign * (h - mid) > 0)[0]]
            edge = STEP_DIST / max(abs(math.cos(psi - phi)), abs(math.sin(psi - phi)))
            assert abs(crossing - edge) <= 1.5 * CELL, (name, level, math.degrees(psi))


@pytest.mark.parametrize("level", [0, 4, 9])
def test_ditch(params, tmap, level):
    d = level / 9
    g, offs = tile_grid(params, tmap, level, "ditch")
    assert -g.min() == pytest.approx(DITCH_DEPTH, abs=TOL) and DITCH_DEPTH >= 0.15
    prof, r = axis_profile(params, tmap, level, "ditch")
    bottom = np.flatnonzero(np.abs(prof + DITCH_DEPTH) < TOL)
    assert np.all(prof[np.abs(prof + DITCH_DEPTH) >= TOL] == 0.0)  # one trench, level ground either side
    assert np.all(np.diff(bottom) == 1)
    # width at half depth: the nodes at the bottom times the spacing
    assert abs(len(bottom) * CELL - lerp(DITCH_W, d)) <= CELL / 2 + 1e-9
    assert r[bottom[0] - 1] == pytest.approx(DITCH_DIST)  # the inner edge
    # a square ring: the same trench on every side
    rr = chebyshev(offs)
    ring = g[(rr > DITCH_DIST + 1e-9) & (rr < DITCH_DIST + len(bottom) * CELL + 1e-9)]
    np.testing.assert_allclose(ring, -DITCH_DEPTH, atol=TOL)


@pytest.mark.parametrize("level", [0, 9])
def test_boxes(params, tmap, level):
    d = level / 9
    top = lerp(BOX_H, d)
    g, offs = tile_grid(params, tmap, level, "boxes")
    raised = g[g != 0.0]
    assert raised.size > 0.05 * g.size  # boxes cover a good part of the tile
    assert raised.min() >= top / 2 - TOL and raised.max() <= top + TOL
    assert raised.max() >= 0.9 * top  # the drawn heights reach the top of their range
    rr = chebyshev(offs)
    assert np.all(g[rr <= PLATFORM / 2 + 1e-9] == 0.0) and np.all(g[rr >= TILE / 2 - BORDER - 1e-9] == 0.0)
    # each box is at least the smallest side across: so is every raised run along a row or a column
    for arr in (g, g.T):
        for row in arr:
            on = np.concatenate([[0], (row != 0).astype(int), [0]])
            starts, ends = np.flatnonzero(np.diff(on) == 1), np.flatnonzero(np.diff(on) == -1)
            assert np.all((ends - starts - 1) * CELL >= BOX_SIDE[0] - CELL / 2 - 1e-9)


def test_rough(params, tmap):
    g0, _ = tile_grid(params, tmap, 0, "rough")
    assert np.all(g0 == 0.0)  # ±0 at level 0
    g, offs = tile_grid(params, tmap, 9, "rough")
    amp = ROUGH[1]
    assert np.abs(g).max() <= amp + TOL and np.abs(g).max() >= 0.8 * amp
    assert abs(g.mean()) < 0.1 * amp
    # noise on a 0.1 m grid, interpolated: along a row the profile bends only at every fifth node
    k = round(0.1 / CELL)
    bend = np.abs(np.diff(g, 2, axis=1))  # bend[:, i] is at node i + 1
    at_coarse = ((np.arange(bend.shape[1]) + 1 - len(offs) // 2) % k) == 0
    assert bend[:, ~at_coarse].max() < 1e-6 and bend[:, at_coarse].max() > 0.01 * amp


def test_flat(params, tmap):
    for level in (0, 9):
        g, _ = tile_grid(params, tmap, level, "flat")
        assert np.all(g == 0.0)


# ------------------------------------------------------------------------------ seeds

def test_same_seed_same_map_other_seed_other_random_tiles():
    p = TerrainMapParams(levels=3)
    a, b, c = (tm.generate(p, np.random.default_rng(s)) for s in (3, 3, 4))
    np.testing.assert_array_equal(a.heights, b.heights)
    for level in range(3):
        for name in TERRAIN_TYPES:
            ga, gc = tile_grid(p, a, level, name)[0], tile_grid(p, c, level, name)[0]
            if name == "boxes" or (name == "rough" and level > 0):
                assert not np.array_equal(ga, gc), (level, name)
            else:
                np.testing.assert_array_equal(ga, gc)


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
    other = tm.generate(dataclasses.replace(params, types=tuple(reversed(TERRAIN_TYPES))), np.random.default_rng(1))
    x, y = tmap.tile_center(9, "slope_up")
    assert other.tile_of(x, y) == (9, TERRAIN_TYPES[::-1].index("step_down"))
    radius = model.geom_size[model.geom("ball").id, 0]
    for terrain_map, ground in ((tmap, -math.tan(math.radians(25)) * 1.4), (other, 0.24), (tmap, None)):
        tm.apply_map(model, terrain_map)
        g = ray_height(model, data, x, y)
        if ground is not None:
            assert g == pytest.approx(ground, abs=1e-3)
        z, speed = _drop(model, data, x, y, g + radius + 0.05)
        assert abs(z - (g + radius)) < 2e-3 and speed < 0.05  # at rest on the new surface
    # a map of another grid does not fit this model
    small = tm.generate(TerrainMapParams(levels=2), np.random.default_rng(0))
    with pytest.raises(ValueError, match="does not fit"):
        tm.apply_map(model, small)
    with pytest.raises(ValueError, match="no hfield"):
        tm.apply_map(model, tmap, name="ground")


def test_renderer_shows_the_map_after_upload(tmp_path):
    p = TerrainMapParams(levels=2, types=("stairs_up", "step_down"))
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
    cam.lookat[:] = a.tile_center(1, "stairs_up") + (0.0,)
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
        assert changed > 0.05, changed  # the stairs are gone from the picture
    method = tm.render_overview(a, tmp_path / "map.png", width=300)
    assert method in ("mujoco", "matplotlib") and (tmp_path / "map.png").stat().st_size > 1000
    assert tm.render_overview(a, tmp_path / "map2.png", width=300, use_mujoco=False) == "matplotlib"


# ------------------------------------------------------------------------------ validation

@pytest.mark.parametrize("changes, field", [
    (dict(levels=1), "levels"),
    (dict(cell=0.0), "cell"),
    (dict(cell=-0.02), "cell"),
    (dict(tile_size=4.01), "tile_size"),
    (dict(platform=3.9), "platform"),
    (dict(border=-0.1), "border"),
    (dict(types=()), "types"),
    (dict(types=("flat", "stairs")), "types"),
    (dict(types=("flat", "flat")), "types"),
    (dict(rough_amplitude=(0.0, -0.01)), "rough_amplitude"),
    (dict(rough_cell=0.03), "rough_cell"),
    (dict(slope_angle=(0.0, 1.6)), "slope_angle"),
    (dict(stairs_rise=(0.0, 0.2)), "stairs_rise"),
    (dict(stairs_tread=(0.6, 0.01)), "stairs_tread"),
    (dict(step_height=(-0.02, 0.24)), "step_height"),
    (dict(step_distance=0.4), "step_distance"),
    (dict(step_distance=1.5), "step_distance"),  # the turned outline's corners reach the border
    (dict(step_rotation=(0.0, 1.0)), "step_rotation"),
    (dict(ditch_width=(0.0, 0.3)), "ditch_width"),
    (dict(ditch_depth=0.1), "ditch_depth"),
    (dict(ditch_distance=1.8), "ditch_distance"),
    (dict(box_height=(0.02, -0.15)), "box_height"),
    (dict(box_side=(0.5, 0.3)), "box_side"),
    (dict(box_side=(0.3, 1.6)), "box_side"),
    (dict(box_count=-1), "box_count"),
    (dict(levels=2.5), "levels"),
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
    with pytest.raises(ValueError, match="finite"):
        tmap.height_at(np.nan, 0.0)
    assert not tmap.heights.flags.writeable
