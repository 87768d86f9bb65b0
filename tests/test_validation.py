"""Nothing silent: bad inputs are refused where they enter, episodes end for good, envs copy and render.

The table :data:`ROWS` holds one bad input per row: (what it goes to, the arguments, the exception
expected, a substring of the message that names the argument). Each must raise that exception
type, naming the argument. :data:`INPUTS_TRIED` is the row count the README cites.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import wheelleg  # noqa: F401  (registers the ids)
from wheelleg.envs.robot.params import (ActuatorParams, LegGeometry, LegMasses, RobotParams, SimParams, TrunkParams,
                                        WheelParams)
from wheelleg.envs.robot.terrain import Block, Terrain
from wheelleg.envs.tasks.step_climb import StepClimbEnv, max_step_height
from wheelleg.envs.tasks.traverse import TraverseEnv
from wheelleg.envs.tasks.turn import TurnEnv

nan, inf = math.nan, math.inf
V, T = ValueError, TypeError

ENV_CLASSES = {"StepClimbEnv": StepClimbEnv, "TurnEnv": TurnEnv, "TraverseEnv": TraverseEnv}
PARAM_DEFAULTS = {
    "TrunkParams": TrunkParams(), "WheelParams": WheelParams(), "LegGeometry": LegGeometry(), "LegMasses": LegMasses(),
    "MotorParams": ActuatorParams().screw_motor, "ActuatorParams": ActuatorParams(), "SimParams": SimParams(),
    "RobotParams": RobotParams(), "Block": Block(0.0, 1.0, 0.1), "Terrain": Terrain(),
}


def row(target: str, exc: type, names: str | None = None, **kwargs):
    """A row; ``names`` defaults to the one keyword's name (with the class for a parameter set)."""
    if names is None:
        (key,) = kwargs
        names = f"{target}.{key}" if target in PARAM_DEFAULTS else key
    return (target, kwargs, exc, names)


def option(target: str, exc: type, names: str | None = None, **options):
    """A row of ``target.reset(options=options)``."""
    if names is None:
        (key,) = options
        names = f"reset option {key!r}"
    return (f"{target}.reset", {"options": options}, exc, names)


# ------------------------------------------------------------------ constructor arguments of every env
_BASE_KWARGS = [
    ("frame_skip", V, [2.7, 0, -1, 10 ** 6, nan]), ("frame_skip", T, ["5", True, [5]]),
    ("robot_params", T, ["default", {}, RobotParams]),
    ("reset_noise_scale", V, [-1.0, nan, inf, 0.5]), ("reset_noise_scale", T, ["0.02", [0.02]]),
    ("observation_noise_scale", V, [-1.0, nan, inf]), ("observation_noise_scale", T, ["0", [0.1]]),
    ("dynamics_limit", T, [1, "yes", None]),
    ("fall_tilt_rad", V, [-1.0, 0.0, 4.0, nan]), ("fall_tilt_rad", T, ["1"]),
    ("render_mode", V, ["rgb", "RGB_ARRAY", 3]),
    ("width", V, [0, -5, 2.5, 10 ** 6]), ("width", T, ["640", None]),
    ("height", V, [0, -5, 2.5, 10 ** 6]), ("height", T, ["480", None]),
    ("camera_id", V, [99, -2, 1, 1.5]), ("camera_id", T, ["0"]),
    ("camera_name", V, ["nope", ""]), ("camera_name", T, [3]),
    ("visual_options", V, [{999: True}, {-1: True}]), ("visual_options", T, [{0: "yes"}, {"a": True}, "x"]),
    ("action_filter_hz", V, [0.0, -1.0, 26.0, nan, inf]), ("action_filter_hz", T, ["4"]),
    ("action_slew", V, [0.0, -0.1, 2.5, nan, inf]), ("action_slew", T, ["0.03"]),
    ("wheel_impact_threshold", V, [0.0, -1.0, nan]), ("wheel_impact_threshold", T, ["1"]),
    ("roll_pitch_rate_limit", V, [0.0, -1.0, nan]), ("roll_pitch_rate_limit", T, ["1.5"]),
    ("action_bound", V, [0.0, -0.5, 1.5, nan]), ("action_bound", T, ["0.9"]),
    ("end_on_success", T, ["yes", 1]),
    ("randomize", T, ["yes", 1, [("friction", (0.4, 1.0))]]),
    ("constraints", T, ["roll_pitch_rate", [("wheel_force", {})]]),
    ("constraints", V, [{"trunk_rate": {"limit": 1.0, "span": 1.0, "p_max": 0.1}},
                        {"wheel_force": {"limit": 1.0, "span": -1.0, "p_max": 0.1}}]),
]
ENV_KWARG_ROWS = [row(cls, exc, **{key: value}) for cls in ENV_CLASSES for key, exc, values in _BASE_KWARGS
                  for value in values]
for cls in ENV_CLASSES:
    ENV_KWARG_ROWS += [
        row(cls, V, "'fall'", reward_weights={"fall": nan}), row(cls, V, "'fall'", reward_weights={"fall": inf}),
        row(cls, V, "'efort'", reward_weights={"efort": -1.0}), row(cls, T, "'fall'", reward_weights={"fall": "x"}),
        row(cls, T, "reward_weights", reward_weights=[("fall", 1.0)]), row(cls, T, "reward_weights", reward_weights="fall"),
        row(cls, V, "'nope'", default_camera_config={"nope": 1}),
        row(cls, V, "'distance'", default_camera_config={"distance": -1.0}),
        row(cls, V, "'distance'", default_camera_config={"distance": nan}),
        row(cls, V, "'trackbodyid'", default_camera_config={"trackbodyid": 999}),
        row(cls, V, "'type'", default_camera_config={"type": 9}),
        row(cls, T, "'distance'", default_camera_config={"distance": "far"}),
        row(cls, T, "'lookat'", default_camera_config={"lookat": np.zeros(2)}),
        row(cls, T, "default_camera_config", default_camera_config="cam"),
        row(cls, V, "camera_id", camera_id=0, camera_name="track"),
        row(cls, T, "no_such_kwarg", no_such_kwarg=1), row(cls, T, "success_reward", success_reward=20.0),
    ]
_TASK_KWARGS = [
    ("StepClimbEnv", "step_height_range", V, [(5, 5), (0.1, inf), (0.2, 0.1), (0, 0.1), (-0.1, 0.1), (nan, 0.1), (0.1, 0.5)]),
    ("StepClimbEnv", "step_height_range", T, ["0.1", (0.1,), (0.1, 0.2, 0.3), 0.1, (0.1, "0.2"), None]),
    ("StepClimbEnv", "step_distance_range", V, [(0.01, 0.5), (0.5, 0.2), (0.1, 100.0), (0.1, nan)]),
    ("StepClimbEnv", "step_distance_range", T, ["x", 0.3]),
    ("StepClimbEnv", "max_speed", V, [0.0, -1.0, nan, inf]), ("StepClimbEnv", "max_speed", T, ["fast"]),
    ("StepClimbEnv", "max_climb_rate", V, [0.0, -0.1, nan, inf]), ("StepClimbEnv", "max_climb_rate", T, ["0.2"]),
    ("TurnEnv", "turn_angle_range", V, [(0, 1), (1, 7), (2, 1), (nan, 1), (-1, 1)]),
    ("TurnEnv", "turn_angle_range", T, ["pi", (1,), 3.0]),
    ("TurnEnv", "success_radius", V, [0.0, -1.0, nan, inf]), ("TurnEnv", "success_radius", T, ["0.1"]),
    ("TurnEnv", "max_yaw_rate", V, [0.0, -1.5, nan, inf]), ("TurnEnv", "max_yaw_rate", T, ["1.5"]),
    ("TurnEnv", "heading_tolerance", V, [0.0, -0.1, 4.0, nan]), ("TurnEnv", "heading_tolerance", T, ["0.1"]),
    ("TraverseEnv", "terrain_map", T, [{"levels": 3}, "default", 10]),
    ("TraverseEnv", "map_seed", V, [-1, 1.5]), ("TraverseEnv", "map_seed", T, ["0"]),
    ("TraverseEnv", "terrain_types", V, [(), ("lava",), ("flat", 3)]), ("TraverseEnv", "terrain_types", T, ["flat", 3]),
    ("TraverseEnv", "start_level", V, [-1, 10, 2.5]), ("TraverseEnv", "start_level", T, ["0"]),
    ("TraverseEnv", "curriculum", T, [1, "yes"]),
    ("TraverseEnv", "speed_range", V, [(1.0, -1.0), (nan, 1.0), (0.0, inf)]), ("TraverseEnv", "speed_range", T, [1.0, "x"]),
    ("TraverseEnv", "yaw_rate_range", V, [(1.0, -1.0), (nan, 0.0)]), ("TraverseEnv", "yaw_rate_range", T, [(1.0,)]),
    ("TraverseEnv", "command_interval_s", V, [(0.0, 4.0), (8.0, 4.0), (-1.0, 4.0)]),
    ("TraverseEnv", "command_interval_s", T, [4.0]),
    ("TraverseEnv", "zero_command_prob", V, [-0.1, 1.5, nan]), ("TraverseEnv", "zero_command_prob", T, ["0.1"]),
    ("TraverseEnv", "tracking_sigma", V, [(0.0, 0.25), (0.25, -1.0), (nan, 0.25)]),
    ("TraverseEnv", "tracking_sigma", T, [0.25, (0.25,)]),
    ("TraverseEnv", "crossing_time_s", V, [0.0, -1.0, nan]), ("TraverseEnv", "crossing_time_s", T, ["10"]),
]
# the randomisation's own keys and ranges (named in the message by their key)
for cls in ENV_CLASSES:
    ENV_KWARG_ROWS += [
        row(cls, V, "'frction'", randomize={"frction": (0.4, 1.0)}),
        row(cls, V, "'friction'", randomize={"friction": (1.0, 0.4)}),
        row(cls, V, "'friction'", randomize={"friction": (0.0, 1.0)}),
        row(cls, T, "'friction'", randomize={"friction": 0.5}),
        row(cls, V, "'latency_s'", randomize={"latency_s": (-0.01, 0.02)}),
        row(cls, V, "'payload_kg'", randomize={"payload_kg": (nan, 1.0)}),
        row(cls, V, "'motor_strength'", randomize={"motor_strength": (1.1, 0.9)}),
        row(cls, V, "'push_speed_m_s'", randomize={"push_speed_m_s": -0.5}),
        row(cls, V, "'noise_scale'", randomize={"noise_scale": nan}),
        row(cls, V, "'push_interval_s'", randomize={"push_interval_s": (0.0, 1.0)}),
    ]
ENV_KWARG_ROWS += [row(cls, exc, **{key: value}) for cls, key, exc, values in _TASK_KWARGS for value in values]

# ------------------------------------------------------------------ reset arguments
RESET_ROWS = [
    option("StepClimbEnv", V, "'step_heigth'", step_heigth=0.1), option("StepClimbEnv", V, "'turn_angle'", turn_angle=1.0),
    option("TurnEnv", V, "'turn_angel'", turn_angel=1.0), option("TurnEnv", V, "'step_height'", step_height=0.1),
    option("StepClimbEnv", V, "'step_height'", step_height=0.1, step_height_range=(0.1, 0.1)),
    *(option("StepClimbEnv", V, step_height=v) for v in (-1.0, 0.0, 5.0, nan, inf)),
    *(option("StepClimbEnv", T, step_height=v) for v in ("0.1", None, [0.1])),
    *(option("StepClimbEnv", V, step_distance=v) for v in (-1.0, 0.0, 0.01, 1000.0, nan)),
    *(option("StepClimbEnv", T, step_distance=v) for v in ("far", None)),
    *(option("StepClimbEnv", V, step_height_range=v) for v in ((5, 5), (0.2, 0.1), (0.1, inf))),
    *(option("StepClimbEnv", T, step_height_range=v) for v in ("0.1", 0.1)),
    *(option("TurnEnv", V, turn_angle=v) for v in (nan, inf, 0.0, 7.0, -7.0)),
    *(option("TurnEnv", T, turn_angle=v) for v in ("1", None)),
    option("TraverseEnv", V, "'turn_angle'", turn_angle=1.0),
    *(option("TraverseEnv", V, command=v) for v in ((nan, 0.0), (0.0, inf))),
    *(option("TraverseEnv", T, command=v) for v in (1.0, (1.0,), "fast")),
    *(option("TraverseEnv", V, level=v) for v in (-1, 10, 2.5)), option("TraverseEnv", T, level="3"),
    *(option("TraverseEnv", V, terrain_type=v) for v in ("lava", 3)),
    *(option("TraverseEnv", V, heading=v) for v in (nan, inf)), option("TraverseEnv", T, heading="north"),
    *(option("TraverseEnv", V, map_seed=v) for v in (-1, 0.5)), option("TraverseEnv", T, map_seed="1"),
    *((f"{cls}.reset", {"options": v}, T, "options") for cls in ENV_CLASSES for v in ([("step_height", 0.1)], "x")),
    *((f"{cls}.reset", {"seed": v}, V, "seed") for cls in ENV_CLASSES for v in (-1, 1.5)),
    *((f"{cls}.reset", {"seed": "0"}, T, "seed") for cls in ENV_CLASSES),
    ("StepClimbEnv.set_step_height_range", {"step_height_range": (5, 5)}, V, "step_height_range"),
    ("StepClimbEnv.set_step_height_range", {"step_height_range": "0.1"}, T, "step_height_range"),
    *((f"{cls}.set_regularisation_scale", {"scale": 1.0, "held": v}, V, "held")
      for cls in ENV_CLASSES for v in (["progress"], ["effrot"])),
    *((f"{cls}.set_regularisation_scale", {"scale": 1.0, "held": "effort"}, T, "held") for cls in ENV_CLASSES),
]

# ------------------------------------------------------------------ the robot's parameters
_PARAMS = [
    ("TrunkParams", V, {"length": [0.0, -1.0], "width": [-1.0], "height": [nan], "mass": [0.0, inf], "hip_x": [0.5, 0.0]}),
    ("TrunkParams", T, {"mass": ["11"], "hip_x": [None]}),
    ("WheelParams", V, {"radius": [0.0], "width": [-0.1], "mass": [0.0], "friction": [-1.0, 0.0, nan, inf]}),
    ("WheelParams", T, {"friction": ["1"], "radius": [True]}),
    ("LegGeometry", V, {"R": [0.0], "r": [-1.0], "h": [0.0], "l1_min": [0.0], "l1_max": [0.1, nan],
                        "alpha_limits": [(0.5, -0.5), (-2.0, 1.0), (0.2, 0.2)], "beta_limits": [(0.1, 0.5), (-2, 2)],
                        "chain_joint_limit": [0.0, 2.0], "transmission_margin": [-0.1, 2.0],
                        "trunk_clearance": [-0.01]}),
    ("LegGeometry", T, {"alpha_limits": ["ab", 0.9], "beta_limits": [(-0.7,)], "h": ["0.25"]}),
    ("LegMasses", V, {"platform_mass": [0.0], "platform_com": [1.5, -0.1], "cylinder_mass": [-1.0], "cylinder_com": [0.0],
                      "piston_mass": [nan], "piston_com": [-0.1], "rod_radius": [0.0]}),
    ("LegMasses", T, {"piston_mass": ["0.15"]}),
    ("MotorParams", V, {"kind": [""], "torque_constant": [0.0], "resistance": [-1.0], "peak_current": [0.0],
                        "rated_current": [100.0, 0.0], "ratio": [0.0], "efficiency": [1.5, 0.0], "rotor_inertia": [-1.0],
                        "thermal_time_constant": [0.0], "max_temperature": [20.0], "derate_start": [130.0, 10.0],
                        "bus_voltage": [0.0], "ambient_temperature": [-300.0]}),
    ("MotorParams", T, {"kind": [3], "ratio": ["1000"]}),
    ("ActuatorParams", V, {"screw_speed_max": [0.0, 1.0], "screw_kp": [0.0], "screw_kv": [-1.0], "drive_speed_max": [100.0],
                           "drive_kp": [-1.0], "drive_kv": [nan], "attitude_time_constant": [0.0],
                           "wheel_speed_max": [0.0, 100.0], "wheel_kv": [0.0], "wheel_damping": [-1.0],
                           "wheel_accel_max": [0.0, -5.0]}),
    ("ActuatorParams", T, {"screw_motor": ["m"], "drive_motor": [None], "wheel_motor": [3], "screw_kp": ["1e5"]}),
    ("SimParams", V, {"timestep": [0.0, -0.004, nan, 0.05], "control_period": [0.0], "integrator": ["Euler", 3],
                      "iterations": [0, 2.5], "loop_solref": [(0.0, 1.0), (0.008, -1.0)],
                      "loop_solimp": [(0.99, 0.98, 0.001), (0.99, 1.0, 0.001), (0.0, 0.5, 0.001), (0.99, 0.999, 0.0)]}),
    ("SimParams", T, {"timestep": ["0.004"], "iterations": ["50"], "loop_solref": [(0.008,)], "loop_solimp": [(0.99, 0.999)]}),
    ("RobotParams", V, {"gravity": [-9.81, 0.0, nan], "stance_alpha": [1.2, -1.0, nan]}),
    ("RobotParams", T, {"gravity": ["9.81"], "trunk": ["x"], "wheel": [None], "geometry": [3], "masses": [{}],
                        "actuators": [SimParams()], "sim": [ActuatorParams()]}),
    ("Block", V, {"x_end": [0.0, inf], "height": [0.0, nan], "width": [-1.0], "x_start": [nan]}),
    ("Terrain", V, {"friction": [-1.0, 0.0, nan]}),
    ("Terrain", T, {"surface": ["map", 3, np.zeros((3, 3))]}),
    ("Terrain", T, {"blocks": [(1,), [Block(0.0, 1.0, 0.1)]], "friction": ["1"]}),
]
PARAM_ROWS = [row(cls, exc, **{key: value}) for cls, exc, fields in _PARAMS for key, values in fields.items()
              for value in values]

ROWS = ENV_KWARG_ROWS + RESET_ROWS + PARAM_ROWS

_envs: dict[str, gym.Env] = {}


def apply(target: str, kwargs: dict):
    """Give ``kwargs`` to ``target``: an env class, an env's ``reset``/method, or a parameter set."""
    cls, _, method = target.partition(".")
    if cls in PARAM_DEFAULTS:
        return dataclasses.replace(PARAM_DEFAULTS[cls], **kwargs)
    if not method:
        return ENV_CLASSES[cls](**kwargs)
    env = _envs.get(cls) or _envs.setdefault(cls, ENV_CLASSES[cls]())  # a refused call leaves it unchanged
    return getattr(env, method)(**kwargs) if method == "reset" else getattr(env, method)(*kwargs.values())


def _row_id(r) -> str:
    target, kwargs, exc, _ = r
    return f"{target}({', '.join(f'{k}={v!r}' for k, v in kwargs.items())})->{exc.__name__}"


@pytest.mark.parametrize("target, kwargs, exc, names", ROWS, ids=[_row_id(r) for r in ROWS])
def test_bad_input_is_refused_naming_the_argument(target, kwargs, exc, names):
    with pytest.raises(Exception) as info:
        apply(target, kwargs)
    assert type(info.value) is exc, f"{type(info.value).__name__}: {info.value}"
    assert names in str(info.value), str(info.value)


def test_the_table_covers_every_argument():
    import inspect

    from wheelleg.envs.tasks.base import WheelLegEnv

    tried = set()
    for target, kwargs, _, _ in ROWS:
        options = kwargs.get("options")
        tried.update((target.partition(".")[0], key) for key in (options if isinstance(options, dict) else kwargs))
    for name, cls in ENV_CLASSES.items():
        for base in (cls, WheelLegEnv):
            for arg in inspect.signature(base.__init__).parameters:
                if arg not in ("self", "kwargs", "unknown"):
                    assert (name, arg) in tried, (name, arg)
        for opt in cls.reset_options:
            assert (name, opt) in tried, (name, opt)
    for name, default in PARAM_DEFAULTS.items():
        for f in dataclasses.fields(default):
            assert (name, f.name) in tried, (name, f.name)


def test_good_inputs_at_the_edges_are_taken():
    env = StepClimbEnv(frame_skip=5.0, step_height_range=np.array([0.05, 0.2]), max_speed=np.float32(0.8),
                       dynamics_limit=np.bool_(True), camera_name="track", width=1600, height=1000)
    assert env.frame_skip == 5 and type(env.frame_skip) is int
    h = max_step_height(env.params)
    assert 0.3 < h < 0.45 and env.max_step_height == h  # 0.378 m for the default robot
    env.reset(seed=np.int64(3), options={"step_height": h, "step_distance": 0.05})
    assert env.step_height == h
    env.reset(options={"step_height_range": (0.1, 0.1)})
    turn = TurnEnv(turn_angle_range=(0.1, 2 * np.pi), camera_id=-1, fall_tilt_rad=np.pi, reset_noise_scale=0.0)
    turn.reset(seed=0, options={"turn_angle": -2 * np.pi})
    turn.reset(options=None)
    RobotParams().replace(gravity=1.62)  # the moon


# ------------------------------------------------------------------ episode state
def _fall(env):
    env.reset(seed=1)
    u = env.unwrapped
    u.data.qpos[3:7] = [0.0, 1.0, 0.0, 0.0]
    u.data.qpos[2] = 0.5


@pytest.mark.parametrize("wrapped", [False, True])
def test_step_after_termination_raises_until_reset(wrapped):
    from wheelleg.envs.tasks.base import ResetNeeded

    env = gym.make("WheelLeg/StepClimb-v0") if wrapped else StepClimbEnv()
    zero = np.zeros(10, np.float32)
    with pytest.raises(gym.error.ResetNeeded):  # before the first reset (OrderEnforcing's own when wrapped)
        env.step(zero)
    _fall(env)
    _, _, terminated, _, info = env.step(zero)
    assert terminated and info["fell"]
    for _ in range(2):
        with pytest.raises(ResetNeeded, match="episode ended.*reset"):
            env.step(zero)
    env.reset(seed=0)
    env.step(zero)
    env.unwrapped.data.qvel[:] = 1e12  # diverge
    _, _, terminated, _, info = env.step(zero)
    assert terminated and info["diverged"]
    with pytest.raises(ResetNeeded, match="diverged"):
        env.step(zero)
    env.reset()
    env.step(zero)


def test_a_refused_reset_changes_nothing():
    env, twin = StepClimbEnv(), StepClimbEnv()
    for e in (env, twin):
        e.reset(seed=2)
    with pytest.raises(ValueError, match="step_heigth"):
        env.reset(seed=9, options={"step_heigth": 0.1})
    a = np.full(10, 0.3)
    np.testing.assert_array_equal(env.step(a)[0], twin.step(a)[0])


# ------------------------------------------------------------------ copies
@pytest.mark.parametrize("env_id", ["WheelLeg/StepClimb-v0", "WheelLeg/Turn-v0"])
def test_pickle_and_deepcopy_continue_bit_for_bit(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(10):
        env.step(rng.uniform(-1, 1, 10))
    copies = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    for c in copies:
        assert c.data is not env.data and c.commander.motors.state is not env.commander.motors.state
    ended = 0
    for k in range(80):
        action = rng.uniform(-1, 1, 10)
        ref = env.step(action)
        for c in copies:
            obs, reward, terminated, truncated, info = c.step(action)
            np.testing.assert_array_equal(obs, ref[0])
            assert (reward, terminated) == (ref[1], ref[2])
            np.testing.assert_array_equal(info["motor_temperature"], ref[4]["motor_temperature"])
        if ref[2]:
            ended += 1
            for e in (env, *copies):
                e.reset(seed=k)
    # the copies are independent: stepping one leaves the others where they were
    before = env.data.qpos.copy()
    copies[0].step(np.ones(10))
    np.testing.assert_array_equal(env.data.qpos, before)
    # a wrapped env pickles too
    wrapped = gym.make(env_id)
    wrapped.reset(seed=1)
    again = pickle.loads(pickle.dumps(wrapped))
    a = np.zeros(10, np.float32)
    np.testing.assert_array_equal(again.step(a)[0], wrapped.step(a)[0])


# ------------------------------------------------------------------ rendering
def test_cameras_and_sizes_are_checked_before_mujoco_sees_them():
    for bad in ({"camera_name": "nope"}, {"camera_id": 99}, {"width": 0}, {"height": 0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            StepClimbEnv(render_mode="rgb_array", **bad)
    env = StepClimbEnv(render_mode="rgb_array", camera_name="track", width=1400, height=1000)
    env.reset(seed=0)
    frame = env.render()  # larger than the model's 1280 x 960 offscreen buffer: it grew
    assert frame.shape == (1000, 1400, 3) and frame[900:, 1300:].std() > 0
    env.close()


HEADLESS = """
import os, gymnasium as gym, wheelleg
env = gym.make("WheelLeg/StepClimb-v0", render_mode="rgb_array", width=64, height=48)
env.reset(seed=0)
try:
    frame = env.render()
    print("FRAME", frame.shape, float(frame.std()), os.environ.get("MUJOCO_GL"))
except RuntimeError as e:
    print("ERROR", e)
"""


def test_headless_render_picks_egl_or_says_what_to_set():
    environ = {k: v for k, v in os.environ.items()
               if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", HEADLESS], capture_output=True, text=True, env=environ, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    line = out.stdout.strip().splitlines()[-1]
    if line.startswith("FRAME"):
        assert "(48, 64, 3)" in line and line.endswith("egl") and float(line.split()[-2]) > 0
    else:
        assert line.startswith("ERROR") and "MUJOCO_GL" in line and "egl" in line


INPUTS_TRIED = 658
"""The number of bad inputs in :data:`ROWS` (the README cites it); test_inputs_tried keeps it true."""


def test_inputs_tried():
    assert len(ROWS) == INPUTS_TRIED, len(ROWS)
    assert len(ENV_KWARG_ROWS) + len(RESET_ROWS) >= 120
