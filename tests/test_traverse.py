"""WheelLeg/Traverse-v0: the height scan against mj_ray, commands, the terrain curriculum, success,
the box pool under a moving robot, rendering of the terrain, and bad input."""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import wheelleg  # noqa: F401
from wheelleg.envs.robot.model import ROBOT_GEOM_GROUP
from wheelleg.envs.robot.terrain_map import PLANE_GEOM_GROUP, SCAN_POINTS, TerrainMapParams

ID = "WheelLeg/Traverse-v0"
TILE, BORDER = 4.0, 0.1  # the documented map defaults


def make(**kwargs):
    return gym.make(ID, **kwargs)


def ground_groups():
    g = np.ones(6, np.uint8)
    g[ROBOT_GEOM_GROUP] = 0
    g[PLANE_GEOM_GROUP] = 0  # the plane standing in for a flat field runs on over pits
    return g


def test_height_scan_is_the_ground_mj_ray_hits_under_the_scan_points():
    """The observation's scan (ground minus trunk height at the scan points in the heading frame)
    against rays cast straight down in the env's own model, on every box type and slopes, at poses
    reached by driving (not only at the start)."""
    env = make()
    u = env.unwrapped
    sl = u.observation_layout["height_scan"]
    rng = np.random.default_rng(0)
    checked = 0
    for type_name in ("stairs_up", "stairs_down", "step_up", "step_down", "ditch", "boxes", "slope_up", "rough"):
        obs, _ = env.reset(seed=int(rng.integers(1000)), options={"terrain_type": type_name, "level": 7,
                                                                  "command": (0.8, 0.3)})
        for k in range(60):
            if k % 20 == 0:
                q = u.data.qpos
                yaw = u._yaw_unwrapped
                c, s = math.cos(yaw), math.sin(yaw)
                wx = q[0] + c * SCAN_POINTS[:, 0] - s * SCAN_POINTS[:, 1]
                wy = q[1] + s * SCAN_POINTS[:, 0] + c * SCAN_POINTS[:, 1]
                geom = np.zeros(1, np.int32)
                for i in range(len(SCAN_POINTS)):
                    d = mujoco.mj_ray(u.model, u.data, np.array([wx[i], wy[i], 5.0]), np.array([0, 0, -1.0]),
                                      ground_groups(), 1, -1, geom)
                    assert obs[sl][i] == pytest.approx(5.0 - d - q[2], abs=1e-6), (type_name, k, i)
                checked += 1
            obs, _, term, trunc, _ = env.step(np.r_[np.zeros(8), 0.4, 0.4].astype(np.float32))
            if term or trunc:
                break
    assert checked >= 16


@pytest.mark.parametrize("randomize", [False, True])
def test_the_wheels_touch_the_ground_where_the_map_has_it(randomize):
    """Every wheel contact on a top (normal within 25° of vertical) lies on the map's ground
    (:meth:`TerrainMap.height_at`, the map's own description) on turned curbs and steps, ditches
    and stairs down, driving. A randomised reset calls ``mj_setConst``, which recomputed the pool's
    and the plane's frame flags from their poses then: turned boxes collided unturned and the plane
    stayed at 0 under a box whose top it stood in for, while the height scan showed the map."""
    env = make(randomize=randomize, curriculum=False)
    u = env.unwrapped
    wheels, ground = set(u.robot.wheel_geoms), set(u._fall_geoms.tolist())
    checked, worst = 0, 0.0
    for type_name in ("step_up", "step_down", "ditch", "stairs_down"):
        for level in (5, 8):
            env.reset(seed=level, options={"terrain_type": type_name, "level": level, "command": (0.6, 0.2)})
            for _ in range(150):
                _, _, term, trunc, _ = env.step(np.r_[np.zeros(8), 0.3, 0.3].astype(np.float32))
                for c in u.data.contact[:u.data.ncon]:
                    if {c.geom1, c.geom2} & wheels and {c.geom1, c.geom2} & ground and abs(c.frame[2]) > 0.9:
                        x, y, z = c.pos
                        near = u.terrain_map.height_at(x + np.array([-0.02, 0.02, 0.0, 0.0]),
                                                       y + np.array([0.0, 0.0, -0.02, 0.02]))
                        h = float(u.terrain_map.height_at(x, y))
                        if np.ptp(near) > 1e-9 or abs(near[0] - h) > 1e-9:
                            continue  # on an edge (a wheel on a corner): the map's height there is either side's
                        # the contact point lies halfway into the overlap of the two surfaces
                        worst = max(worst, abs(z - h) - abs(c.dist) / 2)
                        checked += 1
                if term or trunc:
                    break
    assert checked > 2000 and worst < 0.002, (checked, worst)


def test_commands_are_drawn_held_and_resampled():
    env = make(command_interval_s=(0.2, 0.2), zero_command_prob=0.0, speed_range=(0.2, 1.0),
               yaw_rate_range=(-0.5, 0.5))
    env.reset(seed=3)
    cmds = []
    for _ in range(60):
        obs, *_, info = env.step(np.zeros(10, np.float32))
        cmds.append((info["command_speed"], info["command_yaw_rate"]))
        assert tuple(obs[env.unwrapped.observation_layout["command"]]) is not None
    cmds = np.array(cmds)
    changes = np.flatnonzero(np.any(np.diff(cmds, axis=0) != 0, axis=1))
    assert len(changes) >= 5 and np.all(np.diff(changes) == 10)  # every 0.2 s = 10 control steps
    assert np.all((cmds[:, 0] >= 0.2) & (cmds[:, 0] <= 1.0)) and np.all(np.abs(cmds[:, 1]) <= 0.5)
    # the observation carries the command of the step to come
    env.reset(seed=4, options={"command": (0.7, -0.2)})
    for _ in range(30):
        obs, *_, info = env.step(np.zeros(10, np.float32))
        assert (info["command_speed"], info["command_yaw_rate"]) == (0.7, -0.2)
        np.testing.assert_array_equal(obs[env.unwrapped.observation_layout["command"]], [0.7, -0.2])
    zero = make(zero_command_prob=1.0, command_interval_s=(0.1, 0.1))
    zero.reset(seed=0)
    for _ in range(20):
        *_, info = zero.step(np.zeros(10, np.float32))
        assert info["command_speed"] == 0.0 and info["command_yaw_rate"] == 0.0
    # about the asked share of zero commands over many draws
    share = make(zero_command_prob=0.3, command_interval_s=(0.02, 0.02))
    share.reset(seed=1)
    zeros = [share.step(np.zeros(10, np.float32))[4]["command_speed"] == 0.0 for _ in range(400)]
    assert 0.2 < np.mean(zeros) < 0.4


def _teleport(env, dx, dy):
    """Move the standing robot by (dx, dy) m from its tile centre, at its stance over the ground there."""
    u = env.unwrapped
    cx, cy = u._tile.center
    x, y = cx + dx, cy + dy
    z = u.params.nominal_ride_height + float(u.terrain_map.height_at(x, y)) + 0.002
    u.robot.set_stance(u.data, u.params.stance_alpha, trunk_xyz=(x, y, z), trunk_quat=u.data.qpos[3:7].copy())
    u.commander.reset(u.data)


def test_curriculum_moves_the_level_by_legged_gyms_rule():
    env = make(start_level=4, command_interval_s=(30.0, 30.0))
    u = env.unwrapped
    env.reset(seed=0, options={"terrain_type": "flat"})
    assert u.terrain_level == 4
    # far from the start (more than half a tile): up a level
    env.step(np.zeros(10, np.float32))
    _teleport(env, 2.3, 0.0)
    *_, info = env.step(np.zeros(10, np.float32))
    assert info["distance_from_start_m"] > TILE / 2
    # (the probing episodes ask for nothing, so they move the level neither way)
    env.reset(seed=1, options={"terrain_type": "flat", "command": (0.0, 0.0)})
    assert u.terrain_level == 5 and env.step(np.zeros(10, np.float32))[4]["terrain_level"] == 5
    # standing still while 1.5 m/s is asked for 2 s: down a level
    env.reset(seed=2, options={"terrain_type": "flat", "command": (1.5, 0.0)})
    for _ in range(100):
        env.step(np.zeros(10, np.float32))
    env.reset(seed=3, options={"terrain_type": "flat", "command": (0.0, 0.0)})
    assert u.terrain_level == 4
    # neither: stays
    env.step(np.zeros(10, np.float32))
    env.reset(seed=5, options={"terrain_type": "flat", "command": (0.0, 0.0)})
    assert u.terrain_level == 4
    # the commanded distance is where the commands lead, not their path length: one full circle
    # (1 m/s at π rad/s for 2 s) asks to end where it began, so standing still keeps the level
    env.reset(seed=6, options={"terrain_type": "flat", "command": (1.0, math.pi)})
    for _ in range(100):
        env.step(np.zeros(10, np.float32))
    env.reset(seed=7, options={"terrain_type": "flat", "command": (0.0, 0.0)})
    assert u.terrain_level == 4
    # half that circle ends 0.64 m away (its diameter): standing still is down a level
    env.reset(seed=8, options={"terrain_type": "flat", "command": (1.0, math.pi)})
    for _ in range(50):
        env.step(np.zeros(10, np.float32))
    env.reset(seed=9, options={"terrain_type": "flat", "command": (0.0, 0.0)})
    assert u.terrain_level == 3
    u.set_terrain_level(4)
    # past the top level: a random level
    u.set_terrain_level(9)
    levels = set()
    for seed in range(12):
        env.reset(seed=10 + seed, options={"terrain_type": "flat", "command": (0.0, 0.0)})
        u.set_terrain_level(9)
        env.step(np.zeros(10, np.float32))
        _teleport(env, 2.3, 0.0)
        env.step(np.zeros(10, np.float32))
        env.reset(seed=100 + seed, options={"terrain_type": "flat", "command": (0.0, 0.0)})
        levels.add(u.terrain_level)
    assert len(levels) >= 4 and levels <= set(range(10))
    # curriculum off: the level stays whatever happened
    fixed = make(start_level=2, curriculum=False)
    fixed.reset(seed=0, options={"terrain_type": "flat"})
    fixed.step(np.zeros(10, np.float32))
    _teleport(fixed, 2.3, 0.0)
    fixed.step(np.zeros(10, np.float32))
    fixed.reset(seed=1)
    assert fixed.unwrapped.terrain_level == 2
    with pytest.raises(ValueError, match="level"):
        u.set_terrain_level(10)


def test_success_is_crossing_the_tile_in_time_and_leaving_the_map_ends_the_episode():
    env = make(crossing_time_s=1.0)
    env.reset(seed=0, options={"terrain_type": "flat", "level": 3, "command": (1.0, 0.0)})
    *_, info = env.step(np.zeros(10, np.float32))
    assert not info["is_success"] and not info["crossed"]
    _teleport(env, TILE / 2 - BORDER / 2, 0.3)  # on the border ring: the features are behind
    *_, info = env.step(np.zeros(10, np.float32))
    assert info["is_success"] and info["crossed"]
    _teleport(env, 0.0, 0.0)  # it stays crossed
    assert env.step(np.zeros(10, np.float32))[4]["is_success"]
    # too late: after crossing_time_s
    env.reset(seed=1, options={"terrain_type": "flat", "level": 3, "command": (1.0, 0.0)})
    for _ in range(55):
        env.step(np.zeros(10, np.float32))
    _teleport(env, TILE / 2 - BORDER / 2, 0.0)
    assert not env.step(np.zeros(10, np.float32))[4]["is_success"]
    # off the apron at the map's edge: the episode ends, and it is not a fall
    u = env.unwrapped
    env.reset(seed=2, options={"terrain_type": "flat", "level": 0})
    w, dep = u.map_params.extent
    cx, cy = u._tile.center
    _teleport(env, 0.0, -dep / 2 - 0.3 - cy)
    _, _, term, _, info = env.step(np.zeros(10, np.float32))
    assert term and not info["fell"]


def test_the_trunk_on_a_box_is_a_fall():
    """Terrain contact ends the episode: the robot at its stance over the tallest box of a boxes
    tile of level 9 (taller than the trunk's 0.126 m clearance), its wheels round the box on the
    ground, rests its trunk on the box: a fall; beside the box it is not."""
    from wheelleg.envs.robot.terrain_map import BOX

    env = make()
    u = env.unwrapped
    env.reset(seed=0, options={"terrain_type": "boxes", "level": 9, "heading": 0.0})
    boxes = u.terrain_map.tile_boxes(9, "boxes")
    b = boxes[np.argmax(boxes[:, BOX.top])]
    assert b[BOX.top] > 0.13
    *_, info = env.step(np.zeros(10, np.float32))
    assert not info["fell"]
    u.robot.set_stance(u.data, u.params.stance_alpha,
                       trunk_xyz=(b[BOX.cx], b[BOX.cy], u.params.nominal_ride_height + 0.002))
    u.commander.reset(u.data)
    fell = False
    for _ in range(10):
        _, _, term, _, info = env.step(np.zeros(10, np.float32))
        fell = fell or info["fell"]
        if term:
            break
    assert fell and term


def test_the_field_range_round_the_robot_is_that_of_the_nodes_within_reach():
    """GroundSwitch's lookup against a direct reading of the field: the lowest and highest node
    within reach (and of the cells the reach touches), on 4,000 random points over the whole map;
    where both are 0 the plane stands in at 0."""
    env = make()
    u = env.unwrapped
    switch, tmap = u.ground_switch, u.terrain_map
    p = tmap.params
    (w, dep), (nrow, ncol) = p.extent, p.grid_shape
    xs, ys = np.linspace(-w / 2, w / 2, ncol), np.linspace(-dep / 2, dep / 2, nrow)  # node coordinates
    r, eps = switch.reach, 1e-9
    rng = np.random.default_rng(0)
    answers = []
    for x, y in rng.uniform([-w / 2, -dep / 2], [w / 2, dep / 2], size=(4000, 2)):
        # the nodes of every cell the square [x +- r] x [y +- r] touches
        cols = (xs >= xs[xs <= x - r + eps].max(initial=xs[0]) - eps) & (xs <= xs[xs >= x + r - eps].min(initial=xs[-1]) + eps)
        rows = (ys >= ys[ys <= y - r + eps].max(initial=ys[0]) - eps) & (ys <= ys[ys >= y + r - eps].min(initial=ys[-1]) + eps)
        block = tmap.heights[np.ix_(rows, cols)]
        assert switch.field_range(x, y) == (block.min(), block.max()), (x, y)
        answers.append(not np.any(block))
    assert 0.2 < np.mean(answers) < 0.9  # both answers are tried


def _drive(switch_on: bool, options: dict, action: np.ndarray, steps: int, each_step=None):
    """(trunk path (steps, 3) m, the ids of every geom a contact touched, the env, still open) of
    ``action`` held for ``steps`` control steps from ``reset(seed=3, options=options)`` on the
    nominal robot, with the ground switch on or off; ``each_step(env.unwrapped)`` after every
    step. No step may end the episode."""
    env = make(randomize=False)
    u = env.unwrapped
    u.ground_switch.enabled = switch_on
    env.reset(seed=3, options=options)
    path, geoms = [], set()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(action)
        assert not (term or trunc)
        path.append(u.data.qpos[:3].copy())
        geoms |= {int(g) for c in u.data.contact[:u.data.ncon] for g in (c.geom1, c.geom2)}
        if each_step is not None:
            each_step(u)
    return np.array(path), geoms, env


SLOW_DRIVE = np.array([0, 0.1, 0, -0.1, 0, -0.1, 0, 0.1, 0.15, 0.15], np.float32)
"""Straight on at a crawl, the legs swung a little: 1.5 s of it stay on a tile's start platform."""


@pytest.mark.parametrize("type_name", ["flat", "boxes"])
def test_the_robot_drives_alike_on_the_plane_and_on_the_flat_field(type_name):
    """The plane is the same surface as the flat field: the same drive over 3 s on a tile of
    level 5, once with the switch (wheels touch the plane) and once on the field everywhere,
    keeps the trunk's paths within 3 cm of each other over about 2 m."""
    paths, touched = [], []
    action = np.array([0, 0.2, 0, -0.2, 0, -0.2, 0, 0.2, 0.4, 0.4], np.float32)
    for field_only in (False, True):
        path, geoms, env = _drive(not field_only, {"level": 5, "terrain_type": type_name, "command": (0.8, 0.3),
                                                   "heading": 0.3}, action, 150)
        switch = env.unwrapped.ground_switch
        paths.append(path)
        touched.append((switch.plane in geoms, switch.field in geoms))
        env.close()
    assert touched[0][0] and touched[1] == (False, True)
    assert np.linalg.norm(paths[0][-1, :2] - paths[0][0, :2]) > 1.5
    assert np.abs(paths[0] - paths[1]).max() < 0.03


def _plane_z(u) -> float:
    """Where MuJoCo's kinematics puts the plane for the next physics step (a scratch MjData)."""
    d = mujoco.MjData(u.model)
    d.qpos[:] = u.data.qpos
    mujoco.mj_kinematics(u.model, d)
    return float(d.geom_xpos[u.ground_switch.plane, 2])


def test_the_plane_stands_in_for_the_box_whose_top_covers_the_reach():
    """``covering_box`` against a direct test of the reach square's four corners in each box's
    footprint (and the highest such box), on 3,000 squares round the map's boxes."""
    from wheelleg.envs.robot.terrain_map import BOX, covering_box

    env = make()
    u = env.unwrapped
    boxes, r = u.terrain_map.boxes, u.ground_switch.reach
    big = boxes[(boxes[:, BOX.half_x] > r) & (boxes[:, BOX.half_y] > r)]
    rng = np.random.default_rng(1)
    found = 0
    for k in range(3000):
        pick = big if k % 2 else boxes  # half round the boxes that can cover the reach
        b = pick[rng.integers(len(pick))]
        x, y = b[BOX.cx] + rng.uniform(-1.5, 1.5), b[BOX.cy] + rng.uniform(-1.5, 1.5)
        corners = np.array([[x + sx * r, y + sy * r] for sx in (-1, 1) for sy in (-1, 1)])
        d = corners[None, :, :] - boxes[:, None, [BOX.cx, BOX.cy]]  # (box, corner, xy)
        c, s = boxes[:, None, BOX.cos], boxes[:, None, BOX.sin]
        along, across = c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]
        inside = ((np.abs(along) <= boxes[:, None, BOX.half_x] + 1e-12)
                  & (np.abs(across) <= boxes[:, None, BOX.half_y] + 1e-12)).all(axis=1)
        want = int(np.argmax(np.where(inside, boxes[:, BOX.top], -np.inf))) if inside.any() else -1
        got = covering_box(boxes, x, y, r)
        assert got == want or boxes[got, BOX.top] == boxes[want, BOX.top], (x, y, got, want)
        found += got >= 0
    assert 300 < found < 2700  # both answers are tried


@pytest.mark.parametrize("type_name", ["ditch", "stairs_down"])
def test_the_robot_drives_alike_on_the_plane_and_on_the_box_it_stands_in_for(type_name):
    """Where one box's top covers the reach, the plane at that top is the same surface: 1.5 s of
    the same drive from the start platform, once with the switch and once on the boxes (the
    switch off), keep the trunk's paths within 1 cm; a box the plane no longer covers collides
    again. On the ditch tile the robot nears the ditch, and the box takes over again; on stairs
    down it stands on the top step, which covers less than the reach and stays a box on the
    lower step the plane stands in for."""
    from wheelleg.envs.robot.terrain_map import BOX

    paths, touched = [], []
    for field_only in (False, True):
        covered = []

        def check(u):
            switch = u.ground_switch
            covered.append(switch.covered_box)
            if switch.covered_box >= 0:  # out of the physics while the plane stands in, at its top
                row = int(np.flatnonzero(u._pool.geoms == switch.covered_box)[0])
                assert u.model.geom_contype[switch.covered_box] == 0
                assert _plane_z(u) == switch.plane_height == u._pool.active[row, BOX.top]

        path, geoms, env = _drive(not field_only, {"level": 3, "terrain_type": type_name, "command": (0.3, 0.0),
                                                   "heading": 0.0}, SLOW_DRIVE, 75, check)
        u = env.unwrapped
        switch = u.ground_switch
        paths.append(path)
        touched.append(switch.plane in geoms)
        if not field_only:
            assert covered[0] >= 0
            last = next(c for c in reversed(covered) if c >= 0)
            switch.update(1e3, 1e3, u._pool)  # far off the map: nothing covers the reach
            assert switch.covered_box == -1 and u.model.geom_contype[last] == u._pool.contype[0]
        else:
            assert set(covered) == {-1}
        env.close()
    assert touched == [type_name == "ditch", False]
    assert np.abs(paths[0] - paths[1]).max() < 0.01


def test_the_plane_stands_in_for_a_pit_floor_at_its_depth():
    """Stairs up start in a pit whose floor is the field at one depth below 0: the plane moves
    down to it, and 1.5 s of the same drive keep the trunk's paths within 1 cm of the drive on
    the field (the switch off)."""
    paths = []
    for field_only in (False, True):
        path, geoms, env = _drive(not field_only, {"level": 3, "terrain_type": "stairs_up", "command": (0.3, 0.0),
                                                   "heading": 0.0}, SLOW_DRIVE, 75)
        u = env.unwrapped
        switch = u.ground_switch
        geomid = np.zeros(1, np.int32)  # the pit's floor under the start, by MuJoCo's own ray
        x, y = path[0, :2]
        floor = 2.0 - mujoco.mj_ray(u.model, u.data, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]),
                                    ground_groups(), 1, -1, geomid)
        assert geomid[0] == switch.field
        if not field_only:
            assert floor < -0.05 and switch.on_plane
            assert _plane_z(u) == switch.plane_height == pytest.approx(floor, abs=1e-6)
        assert (switch.plane in geoms, switch.field in geoms) == ((True, False) if not field_only else (False, True))
        paths.append(path)
        env.close()
    assert np.abs(paths[0] - paths[1]).max() < 0.01


def test_a_redrawn_map_puts_its_own_boxes_in_the_pool():
    from wheelleg.envs.robot.terrain_map import BOX, TerrainMapParams, generate

    env = make(randomize=False)
    u = env.unwrapped
    env.reset(seed=0, options={"terrain_type": "boxes", "level": 4})
    before = u._pool.active.copy()
    env.reset(seed=0, options={"terrain_type": "boxes", "level": 4, "map_seed": 9})
    mine = u.terrain_map.tile_boxes(4, "boxes")
    placed = {tuple(np.round(b[[BOX.cx, BOX.cy, BOX.top]], 9)) for b in u._pool.active}
    assert {tuple(np.round(b[[BOX.cx, BOX.cy, BOX.top]], 9)) for b in mine} <= placed
    assert not np.array_equal(before, u._pool.active)  # the boxes tiles are drawn from the seed
    other = generate(TerrainMapParams(levels=5), np.random.default_rng(0))
    with pytest.raises(ValueError, match="parameters"):
        u._pool.set_map(other)


def test_no_box_appears_inside_the_robot_as_it_drives_across_tiles():
    """Driving straight across a row of tiles (the heading pinned along +x), the pool changes as
    the robot nears each tile; no pool box ever penetrates a wheel by more than a settled contact."""
    from wheelleg.policies.scripted import CommandDrive

    env = make(terrain_types=("stairs_down",), start_level=0, curriculum=False)
    u = env.unwrapped
    policy = CommandDrive()
    obs, _ = env.reset(seed=0, options={"terrain_type": "boxes", "level": 0, "command": (1.0, 0.0), "heading": 0.0})
    changes, worst = 0, 0.0
    before = None
    for _ in range(250):
        obs, _, term, trunc, info = env.step(policy.predict(obs)[0])
        now = tuple(map(tuple, u._pool.active))
        changes += now != before
        before = now
        pool = set(u._pool.geoms.tolist())
        for k in range(u.data.ncon):
            if pool & set(u.data.contact.geom[k].tolist()):
                worst = max(worst, -u.data.contact.dist[k])
        if term or trunc:
            break
    assert changes >= 2  # it did drive into the neighbourhood of other tiles
    assert worst < 0.01


def test_render_shows_the_terrain_and_a_redrawn_map():
    env = make(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0, options={"terrain_type": "flat", "level": 5})
    flat = env.render().astype(int)
    env.reset(seed=0, options={"terrain_type": "stairs_down", "level": 9})
    stairs = env.render().astype(int)
    assert np.any(flat != stairs, axis=-1).mean() > 0.05  # the boxes of the stairs are drawn
    env.reset(seed=0, options={"terrain_type": "rough", "level": 9, "heading": 0.0})
    a = env.render().astype(int)
    env.reset(seed=0, options={"terrain_type": "rough", "level": 9, "heading": 0.0, "map_seed": 5})
    b = env.render().astype(int)
    assert np.any(a != b, axis=-1).mean() > 0.02  # the redrawn rough ground reached the renderer
    env.close()


@pytest.mark.parametrize("kwargs, name", [
    (dict(terrain_types=("lava",)), "terrain_types"),
    (dict(terrain_types=()), "terrain_types"),
    (dict(start_level=10), "start_level"),
    (dict(start_level=-1), "start_level"),
    (dict(speed_range=(1.0, 0.5)), "speed_range"),
    (dict(yaw_rate_range=(0.0, math.nan)), "yaw_rate_range"),
    (dict(command_interval_s=(0.0, 4.0)), "command_interval_s"),
    (dict(zero_command_prob=1.5), "zero_command_prob"),
    (dict(tracking_sigma=(0.25, 0.0)), "tracking_sigma"),
    (dict(crossing_time_s=0.0), "crossing_time_s"),
    (dict(map_seed=-1), "map_seed"),
    (dict(terrain_map=TerrainMapParams(pool_radius=1.1)), "pool_radius"),
])
def test_bad_kwargs_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        make(**kwargs)


@pytest.mark.parametrize("options, name", [
    ({"level": 10}, "level"),
    ({"terrain_type": "lava"}, "terrain_type"),
    ({"command": (math.nan, 0.0)}, "command"),
    ({"heading": math.inf}, "heading"),
    ({"map_seed": -3}, "map_seed"),
    ({"step_height": 0.1}, "step_height"),
])
def test_bad_reset_options_name_the_option(options, name):
    env = make()
    with pytest.raises(ValueError, match=name):
        env.reset(seed=0, options=options)
    with pytest.raises(TypeError, match="terrain_map"):
        make(terrain_map={"levels": 3})


def test_set_terrain_types_moves_the_next_starts_and_a_repeated_type_is_drawn_more_often():
    """Through ``VecEnv.env_method`` as the warm start's DAgger rounds call it: the next resets
    start on the new types only, a type named three times drawn about three times as often as one
    named once (400 starts: 300 expected against 100, a binomial sd of 8.7)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: gym.make("WheelLeg/Traverse-v0", curriculum=False, start_level=0)])
    venv.env_method("set_terrain_types", ("slope_up", "slope_up", "slope_up", "ditch"))
    env = venv.envs[0].unwrapped
    drawn = []
    for seed in range(400):
        env.reset(seed=seed)
        drawn.append(env._tile.type_name)
    assert set(drawn) == {"slope_up", "ditch"}
    assert 65 <= drawn.count("ditch") <= 135
    with pytest.raises(ValueError, match=r"terrain_types\[1\]"):
        env.set_terrain_types(("flat", "lava"))
    with pytest.raises(TypeError, match="terrain_types"):
        env.set_terrain_types("flat")
    assert env.terrain_types == ("slope_up", "slope_up", "slope_up", "ditch")  # a refused set changes nothing
    venv.close()
