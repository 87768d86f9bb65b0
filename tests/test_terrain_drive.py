"""Traverse's teacher ``scripted:terrain_drive``: its stance follows the height scan as its docstring
says (hand-made scans, the geometry written out here), it crosses step-down tiles that the command
drive falls on, and its capped steer keeps the swing drives off their force limit."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import wheelleg  # noqa: F401  (registers the ids)
from wheelleg.envs.robot.motors import AT_LIMIT
from wheelleg.envs.robot.params import RobotParams
from wheelleg.envs.robot.sensing import BASE_OBS_SIZE, OBSERVATION_LAYOUT
from wheelleg.policies.scripted import SCRIPTED_POLICIES, CommandDrive, TerrainDrive

# the scan grid written out: 15 rows from 0.4 m behind to 1.0 m ahead, 11 columns of ±0.5 m, 0.1 m apart
X = np.arange(15) * 0.1 - 0.4
Y = np.arange(11) * 0.1 - 0.5
TRUNK_HEIGHT = 0.30
LIFTS = [0, 2, 4, 6]


def observation(ground_of_x, lift: float = 0.0, command=(1.0, 0.0)) -> np.ndarray:
    """A raw Traverse observation: the ground at ``ground_of_x(x)`` m under every column, the
    executed lift ``lift`` on every leg, the rest zero."""
    obs = np.zeros(BASE_OBS_SIZE + 2 + 165)
    obs[OBSERVATION_LAYOUT["previous_action"]][LIFTS] = lift
    obs[BASE_OBS_SIZE:BASE_OBS_SIZE + 2] = command
    heights = np.array([ground_of_x(x) for x in X]) - TRUNK_HEIGHT
    obs[BASE_OBS_SIZE + 2:] = np.repeat(heights, 11)  # x outer: 11 columns a row
    return obs


def step(at: float, height: float):
    """The ground of a step of ``height`` m (negative: down) whose edge is ``at`` m ahead."""
    return lambda x: height if x > at else 0.0


def test_it_is_registered_as_terrain_drive():
    assert SCRIPTED_POLICIES["terrain_drive"] is TerrainDrive


@pytest.mark.parametrize("ground, lift, expected", [
    (lambda x: 0.0, 0.0, "stance"),                   # level ground
    (step(0.45, -0.12), 0.0, "high"),                 # a drop 0.45 m ahead: raise the trunk
    (step(0.45, -0.04), 0.0, "stance"),               # 4 cm down is not a drop (0.06 m)
    (step(0.95, -0.12), 0.0, "stance"),               # at the scan's far end: not yet ...
    (step(0.95, -0.12), -0.9, "high"),                # ... but held there once raised
    (step(-0.35, -0.12), -0.9, "high"),               # behind the rear wheels, still held
    (step(0.25, 0.12), 0.0, "stance"),                # a rise ahead: the stance
    (step(-0.15, 0.12), -0.9, "stance"),              # a rise under the robot: back to the stance
    (lambda x: 0.12 if 0.2 < x < 0.7 else 0.0, -0.9, "stance"),  # a curb: its rise wins over its drop
    (lambda x: -np.tan(np.radians(10)) * x, 0.0, "stance"),      # a 10° slope down is no drop
    (lambda x: -np.tan(np.radians(25)) * x, 0.0, "high"),        # a 25° one is (0.093 m over 0.2 m)
])
def test_the_stance_follows_the_scan(ground, lift, expected):
    assert TerrainDrive().stance(observation(ground, lift)) == expected


def test_it_approaches_a_rise_higher_than_the_nose_slowly():
    # a 0.15 m rise (over the 0.135 m nose, under the 0.16 m stop) 0.9 m ahead: 0.3 m/s, in wheel
    # actions (1 m/s is 0.5); 0.10 m: the command's 1.5 m/s
    drive = TerrainDrive(max_rise=0.16, nose_rise=0.135, approach_speed=0.3, stop_x=0.37, stop_gain=2.0)
    np.testing.assert_allclose(drive.action_for(observation(step(0.95, 0.15), command=(1.5, 0.0)), 0, False)[8:],
                               0.3 * 0.5, rtol=1e-6)
    np.testing.assert_allclose(drive.action_for(observation(step(0.55, 0.10), command=(1.5, 0.0)), 0, False)[8:],
                               0.75, rtol=1e-6)


def test_the_approach_cap_has_its_own_threshold_when_given():
    # a 0.142 m curb (level 5) 0.9 m ahead: over the 0.135 m nose, so capped at 0.3 m/s by default
    # and with approach_rise 0.14; not with approach_rise 0.15, which still caps a 0.16 m one
    ahead = observation(step(0.95, 0.142), command=(1.5, 0.0))
    kwargs = dict(max_rise=0.16, nose_rise=0.135, approach_speed=0.3, stop_x=0.37, stop_gain=2.0)
    for approach_rise, expected in ((None, 0.15), (0.14, 0.15), (0.15, 0.75)):
        np.testing.assert_allclose(TerrainDrive(**kwargs, approach_rise=approach_rise).action_for(ahead, 0, False)[8:],
                                   expected, rtol=1e-6)
    np.testing.assert_allclose(TerrainDrive(**kwargs, approach_rise=0.15).action_for(
        observation(step(0.95, 0.158), command=(1.5, 0.0)), 0, False)[8:], 0.15, rtol=1e-6)


@pytest.mark.parametrize("ground, edge", [
    (step(0.55, 0.15), 0.5),        # a 0.15 m rise between rows 0.5 and 0.6: too high to roll up
    (step(0.55, 0.10), None),       # a 0.10 m one is rolled up
    (lambda x: -0.20 if 0.35 < x < 0.65 else 0.0, None),  # a ditch's far wall rises from its floor
    (step(0.55, -0.15), None),      # a drop is driven off
    (step(-0.25, 0.15), None),      # behind the trunk centre: the robot is on it
    (step(0.25, 0.15), 0.2),        # a row (0.1 m) inside 0.37 m: back off at 0.2 m/s
    (step(0.35, 0.15), 0.3),        # within a row of it: stay
])
def test_it_stops_short_of_a_rise_it_cannot_roll_up(ground, edge):
    drive = TerrainDrive(max_rise=0.125, nose_rise=0.3, stop_x=0.37, stop_gain=2.0)
    obs = observation(ground, command=(1.5, 0.0))
    assert drive.blocking_rise(obs) == (None if edge is None else pytest.approx(edge))
    # 1.5 m/s on 0.1 m wheels of 20 rad/s is 0.75; near the rise, 2 /s times the gap to 0.37 m
    expected = 0.75 if edge is None else (-0.2 if edge < 0.27 else 2.0 * max(edge - 0.37, 0.0)) * 0.5
    np.testing.assert_allclose(drive.action_for(obs, 0, False)[8:], expected, rtol=1e-6)  # float32 actions


def test_the_lift_moves_towards_the_stance_at_its_rate_through_the_filter():
    from wheelleg.envs.tasks.base import action_filter_gain

    drive = TerrainDrive(lift_rate=0.04, filter_hz=4.0)
    gain = action_filter_gain(4.0, 0.02)
    a = drive.action_for(observation(step(0.45, -0.12), lift=-0.5), 0, False)
    # the filter moves the executed lift by gain * (a - previous): exactly the rate towards -0.9
    np.testing.assert_allclose(-0.5 + gain * (a[LIFTS] + 0.5), -0.54, atol=1e-9)
    # the wheels and the steer are the command drive's
    np.testing.assert_array_equal(a[[1, 3, 5, 7, 8, 9]], CommandDrive(max_swing=0.5).action_for(
        observation(step(0.45, -0.12)), 0, False)[[1, 3, 5, 7, 8, 9]])


def _crosses(policy, seed: int, terrain: str = "step_down", level: int = 4, steps: int = 500,
             heading: float | None = None) -> bool:
    """Whether ``policy`` crosses one tile of the capability map's (1 m/s straight ahead), the start
    heading ``heading`` rad (None: the seed's)."""
    from wheelleg.training.capability import tile_kwargs

    env = gym.make("WheelLeg/Traverse-v0", action_filter_hz=4.0, **tile_kwargs(terrain, level))
    obs, _ = env.reset(seed=seed, options=None if heading is None else {"heading": heading})
    for t in range(steps):
        action, _ = policy.predict(obs[None], episode_start=np.array([t == 0]))
        obs, _, terminated, truncated, info = env.step(action[0])
        if terminated or truncated:
            break
    env.close()
    return bool(info["is_success"])


@pytest.mark.parametrize("seed", [9002, 9004])
def test_it_crosses_a_step_down_where_the_command_drive_falls(seed):
    # 0.118 m down at 1 m/s, met at an angle: at the stance the trunk's underside meets the edge
    assert not _crosses(CommandDrive(), seed)
    assert _crosses(TerrainDrive(), seed)


def _swing_drives_at_limit(policy) -> float:
    env = gym.make("WheelLeg/Traverse-v0", terrain_types=("flat",), curriculum=False, action_filter_hz=4.0)
    obs, _ = env.reset(seed=1, options={"command": (0.3, 1.0)})
    at_limit = []
    for t in range(200):
        action, _ = policy.predict(obs[None], episode_start=np.array([t == 0]))
        obs, _, _, _, info = env.step(action[0])
        at_limit.append(np.any(info["motor_load"][4:8] >= AT_LIMIT))  # the four RUPU drives
    env.close()
    return float(np.mean(at_limit[50:]))


def test_its_capped_steer_keeps_the_swing_drives_off_their_limit():
    # a tight turn asked at 0.3 m/s: steer atan(1.0 * 0.44 / 0.6) = 0.63 rad, past what the drives hold
    assert _swing_drives_at_limit(CommandDrive()) > 0.5
    assert _swing_drives_at_limit(TerrainDrive()) == 0.0


def test_scan_at_interpolates_a_plane_exactly_and_holds_it_at_the_edges():
    from wheelleg.envs.robot.terrain_map import SCAN_SHAPE, SCAN_X, SCAN_Y
    from wheelleg.policies.scripted import scan_at

    X_, Y_ = np.meshgrid(SCAN_X, SCAN_Y, indexing="ij")
    scan = 0.3 - 0.2 * X_ + 0.05 * Y_
    assert scan.shape == SCAN_SHAPE
    inside = np.array([[0.22, 0.385], [-0.22, -0.385], [0.95, -0.45], [-0.4, 0.5]])
    np.testing.assert_allclose(scan_at(scan, inside), 0.3 - 0.2 * inside[:, 0] + 0.05 * inside[:, 1], atol=1e-12)
    # beyond the grid: the edge's value (x = 1.0 and y = -0.5)
    np.testing.assert_allclose(scan_at(scan, np.array([[1.3, -0.9]])), [0.3 - 0.2 * 1.0 + 0.05 * -0.5], atol=1e-12)


def _unloaded_front_left(ground_of_xy) -> np.ndarray:
    """A raw observation of the robot at the stance, its front left wheel carrying nothing (its
    screw's effort 0, the others' 0.25 of their force limit), the ground ``ground_of_xy(x, y)``."""
    from wheelleg.envs.robot.terrain_map import SCAN_POINTS

    obs = observation(lambda x: 0.0)
    obs[OBSERVATION_LAYOUT["effort"]][0::2] = [0.0, 0.25, 0.25, 0.25]
    obs[BASE_OBS_SIZE + 2:] = [ground_of_xy(x, y) - TRUNK_HEIGHT for x, y in SCAN_POINTS]
    return obs


def test_the_lightly_loaded_diagonal_is_pressed_down_but_never_into_a_hole():
    drive = TerrainDrive(warp_gain=0.1, warp_dead=0.02, warp_rate=0.1, hole_m=0.04)
    # the efforts' warp: (0 - 0.25 - 0.25 + 0.25) / 4, less the dead band, times the gain
    expected = 0.1 * (-0.0625 + 0.02)
    flat = _unloaded_front_left(lambda x, y: 0.0)
    assert drive.warp_step(flat) == pytest.approx(expected)
    lifts = drive.action_for(flat, 0, False)[LIFTS]
    assert lifts[0] < lifts[1] and lifts[3] < lifts[2]  # fl and rr pressed down, fr and rl drawn up
    # the same loads over a 0.2 m deep hole under the front left wheel's whole quadrant
    hole = _unloaded_front_left(lambda x, y: -0.2 if x > 0 and y > 0 else 0.0)
    assert drive.warp_step(hole) == 0.0
    lifts = drive.action_for(hole, 0, False)[LIFTS]
    np.testing.assert_allclose(lifts, lifts[0], atol=1e-7)  # all four alike: no warp (the hole ahead raises them)
    # off: the lifts stay at the stance whatever the loads
    np.testing.assert_allclose(TerrainDrive(warp_gain=0.0).action_for(flat, 0, False)[LIFTS], 0.0, atol=1e-7)


def _slope_crossing(policy, seed: int) -> tuple[bool, int]:
    """(crossed, control steps with two wheels off the ground) on a 15° slope up (level 6) at 1 m/s;
    the wheel loads are MuJoCo's (the touch sensors of ``info``), not the efforts the teacher reads."""
    env = gym.make("WheelLeg/Traverse-v0", terrain_types=("slope_up",), start_level=6, curriculum=False,
                   end_on_success=True, zero_command_prob=0.0, action_filter_hz=4.0)
    obs, _ = env.reset(seed=seed, options={"command": (1.0, 0.0)})
    weight, two_off = env.unwrapped.robot_weight_n, 0
    for t in range(600):
        action, _ = policy.predict(obs[None], episode_start=np.array([t == 0]))
        obs, _, terminated, truncated, info = env.step(action[0])
        two_off += int(np.sort(info["wheel_normal_force"])[1] < 0.02 * weight)
        if terminated or truncated:
            break
    env.close()
    return bool(info["is_success"]), two_off


def test_keeping_four_wheels_loaded_crosses_a_slope_where_the_rigid_stance_rocks_and_stalls():
    # without the warp the robot rocks on a diagonal at the slope's foot and its two loaded wheels stall
    crossed, two_off = _slope_crossing(TerrainDrive(warp_gain=0.0), 9003)
    assert not crossed and two_off > 100
    crossed, two_off = _slope_crossing(TerrainDrive(), 9003)
    assert crossed and two_off < 20


@pytest.mark.parametrize("name, value", [("warp_gain", -0.1), ("warp_dead", -0.01), ("warp_rate", 0.0), ("hole_m", -0.04)])
def test_a_bad_warp_argument_is_named(name, value):
    with pytest.raises(ValueError, match=name):
        TerrainDrive(**{name: value})


@pytest.mark.parametrize("ground, command, expected", [
    (step(-0.15, 0.12), (1.0, 0.0), True),     # a riser just ahead of the rear wheels (x -0.22)
    (step(-0.15, 0.12), (-0.4, 0.0), False),   # ... driving backward: they are not climbing it
    (step(0.45, 0.12), (1.0, 0.0), False),     # ahead of the front wheels: the front axle's rise
    (step(-0.15, -0.12), (1.0, 0.0), False),   # a drop is no climb
    (step(-0.15, 0.09), (1.0, 0.0), False),    # lower than the wheel's radius (0.1 m): it rolls up it
    (lambda x: 0.0, (1.0, 0.0), False),
])
def test_the_rear_climb_is_read_from_the_scan_at_the_rear_wheels(ground, command, expected):
    # at the zero attitude the rear wheel centres are 0.22 m behind the trunk centre (the hips'
    # x); the step at -0.15 m changes the profile at rows -0.2 and -0.1: 0.02 and 0.12 m ahead of them
    assert TerrainDrive().rear_climb(observation(ground, command=command)) is expected


def test_the_rear_climb_waits_for_risers_higher_than_the_wheel_radius():
    # level 3's stairs rise 0.093 m: rolled up without the swing, which cost 18 % of their steps at
    # a leg motor's envelope when the rule took risers from 0.06 m
    low = observation(step(-0.15, 0.093))
    assert not TerrainDrive().rear_climb(low) and TerrainDrive(climb_rise=0.06).rear_climb(low)
    small = RobotParams(wheel=dataclasses.replace(RobotParams().wheel, radius=0.08))
    assert TerrainDrive(params=small).climb_rise == pytest.approx(0.08)


def stairs(*edges: float, rise: float = 0.12):
    """The ground of stairs of ``rise`` m whose risers are ``edges`` m ahead."""
    return lambda x: rise * sum(x > e for e in edges)


@pytest.mark.parametrize("ground, expected", [
    (stairs(-0.15, 0.35), ("stairs", False)),  # the front wheels (x 0.22) meet the next riser
    (step(-0.15, 0.12), ("curb", False)),      # nothing ahead of them: the last riser, a curb
    (stairs(-0.15, 0.85), ("curb", False)),    # the next riser 0.63 m ahead of them: not yet
    (step(0.4, 0.15), (None, True)),           # a curb higher than the nose, 0.18 m ahead of them
    (step(0.4, 0.12), (None, False)),          # ... lower than it
    (step(0.4, 0.2), (None, False)),           # ... higher than the stop (0.16 m): not climbed
    (lambda x: 0.0, (None, False)),
])
def test_the_climb_tells_stairs_from_a_curb_and_the_nose_from_the_front_wheels(ground, expected):
    assert TerrainDrive().climb(observation(ground)) == expected


def oblique_observation(edge_of_y, rise: float) -> np.ndarray:
    """A raw Traverse observation on a riser of ``rise`` m whose edge lies ``edge_of_y(y)`` m ahead
    under the scan's column at y (the executed actions zero, the command 1 m/s)."""
    obs = observation(lambda x: 0.0)
    heights = np.array([[rise if x > edge_of_y(y) else 0.0 for y in Y] for x in X]) - TRUNK_HEIGHT
    obs[BASE_OBS_SIZE + 2:] = heights.ravel()  # x outer, as the scan
    return obs


def test_a_riser_met_at_44_degrees_is_read_under_the_side_columns():
    # the edge runs at 44° across the heading: x = y tan 44° - 0.487, so under the left wheels'
    # columns (y 0.3-0.5) it lies at x -0.20, -0.10 and -0.00, between two profile rows 0.2 m apart
    # (-0.2 and 0.0), 0.12 m up, 0.12 m ahead of the rear wheels (x -0.22); under the centre
    # columns (|y| <= 0.2) it spreads over x -0.68 to -0.29 and no two rows 0.2 m apart differ by
    # more than two of their five columns' rise, 0.048 m, under the wheel's radius
    obs = oblique_observation(lambda y: y * np.tan(np.radians(44)) - 0.487, 0.12)
    assert TerrainDrive().climb(obs) == (None, False)
    assert TerrainDrive(side_columns=(0.25, 0.5)).climb(obs) == ("curb", False)
    # square to the heading the side columns read what the centre ones do
    square = observation(stairs(-0.15, 0.35))
    assert TerrainDrive(side_columns=(0.25, 0.5)).climb(square) == TerrainDrive().climb(square) == ("stairs", False)


def test_stairs_of_level_5_met_at_44_degrees_are_climbed_with_the_side_columns():
    # the start heading pinned at 44° (docs/approach_angle.py's seed 100): on the centre profile the
    # risers read as a ramp and no climb starts (session 25)
    assert not _crosses(TerrainDrive(), 100, "stairs_up", 5, 1000, heading=np.radians(44))
    assert _crosses(TerrainDrive(side_columns=(0.25, 0.5)), 100, "stairs_up", 5, 1000, heading=np.radians(44))


@pytest.mark.parametrize("yaw_rate", [0.0, 1.0])
def test_climbing_stairs_swings_the_front_legs_back_and_presses_them_at_their_rates(yaw_rate):
    from wheelleg.envs.tasks.base import action_filter_gain

    gain = action_filter_gain(4.0, 0.02)
    drive = TerrainDrive(climb_swing=0.6, climb_lift=-0.9, climb_rate=0.03, lift_rate=0.04, filter_hz=4.0)
    obs = observation(stairs(-0.15, 0.35), command=(1.0, yaw_rate))
    a = drive.action_for(obs, 0, False)
    steer = CommandDrive(max_swing=0.5).action_for(obs, 0, False)
    # through the filter (executed = previous + gain * (action - previous), previous 0) the front
    # swings move 0.03 back on top of the steer, the rear ones are the steer's
    np.testing.assert_allclose(gain * (a[[1, 3]] - steer[[1, 3]]), -0.03, atol=1e-6)
    np.testing.assert_allclose(a[[5, 7]], steer[[5, 7]], atol=1e-7)
    # the front lifts move 0.04 towards -0.9, the rear ones stay at the stance (no load warp: efforts 0)
    np.testing.assert_allclose(gain * a[LIFTS], [-0.04, -0.04, 0.0, 0.0], atol=1e-6)
    # press_rate moves the pressed front lifts alone
    pressing = TerrainDrive(climb_swing=0.6, climb_lift=-0.9, climb_rate=0.03, lift_rate=0.04, press_rate=0.2,
                            filter_hz=4.0)
    np.testing.assert_allclose(gain * pressing.action_for(obs, 0, False)[LIFTS], [-0.2, -0.2, 0.0, 0.0], atol=1e-6)
    # once the rise is behind them, the swing returns at the same rate from where it is
    obs = observation(lambda x: 0.0, command=(1.0, yaw_rate))
    obs[OBSERVATION_LAYOUT["previous_action"]][[1, 3]] = [-0.3, -0.3]
    a = drive.action_for(obs, 0, False)
    np.testing.assert_allclose(-0.3 + gain * (a[[1, 3]] + 0.3) - steer[[1, 3]] * gain, -0.27, atol=1e-6)


def test_climbing_a_curb_swings_both_axles_back_at_the_stance():
    from wheelleg.envs.tasks.base import action_filter_gain

    gain = action_filter_gain(4.0, 0.02)
    drive = TerrainDrive(climb_swing=0.6, curb_swing=0.6, climb_rate=0.03, filter_hz=4.0)
    obs = observation(step(-0.15, 0.12))
    a = drive.action_for(obs, 0, False)
    steer = CommandDrive(max_swing=0.5).action_for(obs, 0, False)
    np.testing.assert_allclose(gain * (a[[1, 3, 5, 7]] - steer[[1, 3, 5, 7]]), -0.03, atol=1e-6)
    np.testing.assert_allclose(a[LIFTS], 0.0, atol=1e-7)  # no press: the trunk stays level
    # the rear swing returns once the riser is behind the rear wheels
    obs = observation(lambda x: 0.0)
    obs[OBSERVATION_LAYOUT["previous_action"]][[5, 7]] = [-0.3, -0.3]
    a = drive.action_for(obs, 0, False)
    np.testing.assert_allclose(-0.3 + gain * (a[[5, 7]] + 0.3), -0.27, atol=1e-6)


def test_a_curb_higher_than_the_nose_is_met_with_the_front_pressed():
    from wheelleg.envs.tasks.base import action_filter_gain

    gain = action_filter_gain(4.0, 0.02)
    a = TerrainDrive(climb_lift=-0.9, lift_rate=0.04, filter_hz=4.0).action_for(observation(step(0.4, 0.15)), 0, False)
    np.testing.assert_allclose(gain * a[LIFTS], [-0.04, -0.04, 0.0, 0.0], atol=1e-6)


def test_stairs_whose_tread_is_near_the_wheelbase_are_climbed_with_the_front_axle_helping():
    # level 4: 0.111 m risers 0.467 m apart, the wheelbase 0.44 m; without the rule the front wheels
    # meet riser 2 while the rear ones sit on riser 1's corner, and neither axle can push the other
    assert not _crosses(TerrainDrive(climb_swing=0.0, climb_lift=0.0), 9000, "stairs_up", 4, 600)
    assert _crosses(TerrainDrive(), 9000, "stairs_up", 4, 600)


def test_a_curb_of_level_5_is_climbed_with_both_axles_swung_back():
    # 0.142 m (1.42 wheel radii): with the rear legs held the rear wheels stay against the face
    assert not _crosses(TerrainDrive(curb_swing=0.0), 9001, "step_up", 5, 600)
    assert _crosses(TerrainDrive(), 9001, "step_up", 5, 600)


@pytest.mark.parametrize("name, value", [("climb_window", (0.3, -0.05)), ("climb_window", (0.1,)),
                                         ("climb_rise", 0.0), ("climb_swing", 1.5), ("climb_lift", -2.0),
                                         ("climb_rate", 0.0), ("stairs_window", (0.5, 0.0)), ("curb_swing", -0.1),
                                         ("nose_rise", 0.0), ("nose_window", (0.4,)),
                                         ("approach_speed", -0.1), ("stop_reverse", -0.1),
                                         ("approach_rise", 0.0), ("press_rate", 0.0),
                                         ("side_columns", (0.5, 0.3)), ("side_columns", (0.25, 0.28)),
                                         ("side_columns", (0.3, 0.7))])
def test_a_bad_climb_argument_is_named(name, value):
    with pytest.raises((ValueError, TypeError), match=name):
        TerrainDrive(**{name: value})


def test_a_slope_is_no_riser_to_climb():
    # the steepest slope (25°) changes the profile by 0.093 m every 0.2 m, under the rear wheels too;
    # a riser is a change over the slope around it
    grade = np.tan(np.radians(25))
    slope = lambda x: grade * (x + 0.4)
    assert not TerrainDrive(climb_rise=0.02).rear_climb(observation(slope))
    assert TerrainDrive(climb_rise=0.06).rear_climb(observation(lambda x: slope(x) + (0.08 if x > -0.15 else 0.0)))


def _ringing(warp_rate: float, stiffness: float) -> float:
    """The largest screw effort (F / F_max) over steps 50-99 of the warp loop closed on a stiff
    robot written out here: the efforts' warp is -stiffness times the executed lifts' warp (a rigid
    trunk on four wheels on flat ground), about 0.25 a leg, clipped at the force limit."""
    from wheelleg.envs.tasks.base import action_filter_gain

    drive, gain, mode = TerrainDrive(warp_rate=warp_rate), action_filter_gain(4.0, 0.02), TerrainDrive.WARP
    warp, peaks = 0.05, []
    for _ in range(100):
        obs = observation(lambda x: 0.0, command=(0.0, 0.0))
        obs[OBSERVATION_LAYOUT["previous_action"]][LIFTS] = warp * mode
        effort = np.clip(0.25 - stiffness * warp * mode, -1.0, 1.0)
        obs[OBSERVATION_LAYOUT["effort"]][0::2] = effort
        lifts = drive.action_for(obs, 0, False)[LIFTS]
        warp = float((warp * mode + gain * (lifts - warp * mode)) @ mode) / 4  # through the filter
        peaks.append(np.abs(effort).max())
    return max(peaks[50:])


def test_the_warp_rings_no_screw_to_its_force_limit_on_a_stiff_robot():
    # the randomised robot that rang swung its efforts' warp by 1.6 for 0.08 of executed warp, both
    # clipped by the force limit: stiffer than 20. At 0.1 a step the loop rings at the limit
    assert _ringing(0.1, 25.0) == pytest.approx(1.0)
    assert _ringing(0.02, 25.0) < 0.6
    assert _ringing(0.02, 10.0) < 0.35  # a softer robot settles into the dead band


def test_without_the_ramp_the_legs_are_sent_their_targets():
    """``ramp=False`` (for an env whose ``action_slew`` moves the legs): the climb's swings and
    presses are the targets themselves, from any previous action, and the rear legs keep the
    steer; a state without a climb sends the stance and the steer (efforts 0: no warp)."""
    drive = TerrainDrive(climb_swing=0.6, climb_lift=-0.9, curb_swing=0.5, ramp=False)
    for previous in (0.0, -0.3):
        obs = observation(stairs(-0.15, 0.35), command=(1.0, 0.5))
        obs[OBSERVATION_LAYOUT["previous_action"]][:8] = previous
        obs[OBSERVATION_LAYOUT["previous_action"]][LIFTS] = previous  # no warp: all four alike
        a = drive.action_for(obs, 0, False)
        steer = CommandDrive(max_swing=0.5).action_for(obs, 0, False)
        np.testing.assert_allclose(a[[1, 3]], steer[[1, 3]] - 0.6, atol=1e-7)
        np.testing.assert_allclose(a[[5, 7]], steer[[5, 7]], atol=1e-7)
        np.testing.assert_allclose(a[LIFTS], [-0.9, -0.9, 0.0, 0.0], atol=1e-7)
    a = drive.action_for(observation(step(-0.15, 0.12)), 0, False)  # a curb: both axles, no press
    np.testing.assert_allclose(a[[1, 3, 5, 7]], [-0.6, -0.6, -0.5, -0.5], atol=1e-7)
    np.testing.assert_allclose(a[LIFTS], 0.0, atol=1e-7)
    obs = observation(lambda x: 0.0)
    obs[OBSERVATION_LAYOUT["previous_action"]][:8] = -0.3
    np.testing.assert_allclose(drive.action_for(obs, 0, False)[:8], 0.0, atol=1e-7)
