"""Shared base of the wheelleg Gymnasium tasks: spaces, leg command pipeline, sensing, rendering.

The tasks (:mod:`wheelleg.envs.tasks.step_climb`, :mod:`wheelleg.envs.tasks.turn`) add their terrain, command,
reward terms and success test. Everything follows Gymnasium's MuJoCo v5 environments: every reward
component is in ``info``, ``frame_skip``, ``default_camera_config``, ``reset_noise_scale``,
``render_mode``, ``width``/``height``; the reward weights are one ``reward_weights`` dict.

Reward: ``sum(weight[name] * _reward_<name>())`` over the task's terms, each weighted term in
``info["reward_<name>"]`` (:mod:`wheelleg.envs.tasks.rewards`). A term returns the raw quantity,
the signed weight carries the sign (penalties have negative weights). The terms of every task
(weights in :attr:`WheelLegEnv.default_reward_weights`):

* ``success`` (default 20): 1 on the first step the task succeeds (a step that falls never succeeds);
* ``fall`` (default -10): 1 on the step the robot falls;
* ``effort`` (default -0.1): mean squared screw force and RUPU drive torque over their limits,
  per second;
* ``action_rate`` (default -0.05): mean squared change of the (clipped) action, per second;
* ``action_smoothness`` (default 0): mean squared second difference of the action, per second;
* ``motor_power`` (default 0): the motors' electrical power over the robot's weight (m/s), per second;
* ``wheel_impact`` (default 0): wheel normal forces above ``wheel_impact_threshold`` robot weights,
  summed over the wheels (in weights), per second;
* ``roll_pitch_rate`` (default 0): squared trunk roll and pitch rate (rad²/s²), per second;
* ``roll_pitch_excess`` (default 0): squared excess of the trunk's roll-pitch angular speed over
  ``roll_pitch_rate_limit`` (rad²/s²), per second: a charge on the peaks the bar counts, which
  the squared rate barely sees (a 0.1 s peak is 0.5 % of an episode);
* ``motor_saturation`` (default 0): the share of the leg motors at their envelope, per second;
* ``action_bound`` (default 0): mean squared excess of the raw action over ``action_bound``, per second;
* ``remaining_charges`` (default 0): on the step a success ends the episode (``end_on_success``),
  the charges the rest of the time limit would cost at the episode's mean rate so far: minus the
  regularisation terms paid over the earlier steps, per step, times the steps left (>= 0 for
  charges with negative weights; weight -1 pays them). Meant to stop an end at success from paying
  for haste; measured, it pays for standing still instead, the climb's rate being far above a
  standing robot's (runs/sc23: the training success from 0.85-1.0 to 0.01 in 1 M steps; README);
* ``constraint`` (default 0): 1 on the step a constraint ends the episode (``constraints``,
  :mod:`wheelleg.envs.tasks.constraints`). ``early_end`` does not pay for it: the fall's price
  (seconds cut off times 6 in StepClimb's config, about 50 at a climb) made a climb that risked a
  constraint end worth less than standing still (``runs/sc27``);
* ``early_end`` (default 0): on a fall, the seconds of the episode's time limit it cuts off. With
  charges per second in the reward, a fall that ends the episode early also ends its charges: a
  weight at least the charges' rate keeps falling from being the cheap way out (a training
  without it learned to fall within 8 steps).

The regularisation terms and ``early_end`` are off by default (so the tasks' rewards are what they were); the
training configs turn them on. ``action_filter_hz`` puts a first-order low-pass filter between the
policy and the robot, and ``randomize`` draws the robot and its world per episode
(:mod:`wheelleg.envs.tasks.randomize`); both are off by default.

A step first updates the task's state (:meth:`WheelLegEnv._update_task_state`), then asks whether
the task succeeded (:meth:`WheelLegEnv._is_success`); the episode terminates on a fall, and on
success only with ``end_on_success`` (since 0.5 it runs to its time limit: a terminal bonus
rewards haste).
The reward terms only read that state, so the termination does not depend on the weights (all
zero, the episode still ends).

Action, ``Box(-1, 1, (10,), float32)``:

============  ==========================================================================
index         meaning (legs in the order fl, fr, rl, rr)
============  ==========================================================================
0, 2, 4, 6    lift of leg i: -1, 0, 1 map onto the low end of ``alpha_limits``, the stance
              ``stance_alpha`` and the high end, linearly in between (+ lifts the wheel)
1, 3, 5, 7    swing of leg i: -1, 0, 1 map onto the ends of ``beta_limits`` and 0; + swings
              the wheel forward on every leg (beta = side * swing, side = +1 left, -1 right)
8, 9          front and rear differential: -1..1 maps onto ± ``wheel_speed_max`` (rad/s of
              the carrier, i.e. the mean forward wheel speed); the drive's speed set-point
              ramps there at ``wheel_accel_max`` (rad/s², of ``RobotParams.actuators``)
============  ==========================================================================

The zero action is the standing robot with its wheels still. The leg targets go through :class:`~wheelleg.envs.control.commander.LegCommander` (feasible set ->
speed and Newton–Euler dynamics limits -> inverse kinematics -> servos). Out-of-range actions are
clipped (and counted in ``info["action_clipped"]``); NaN or inf raise ``ValueError``.

Observation, a flat ``Box`` of float64: the base observation of :mod:`wheelleg.envs.robot.sensing`
(``BASE_OBS_SIZE`` = 59 values; the table and the slices, ``OBSERVATION_LAYOUT``, are there),
then the task's command.

Checks. Every constructor argument and reset option is checked where it enters (the ranges are in
:class:`WheelLegEnv` and the tasks' docstrings; the robot's in :mod:`wheelleg.envs.robot.params`):
a value of the wrong type raises ``TypeError``, one out of range ``ValueError``, naming the
argument, the value and the allowed range; an unknown reset option raises ``ValueError`` listing
the known ones (:attr:`WheelLegEnv.reset_options`). Nothing is checked per step but the action and
one flag: ``step()`` before the first ``reset()``, or after the episode terminated (success, fall
or a diverged simulation), raises :class:`ResetNeeded`, also on the unwrapped env. Truncation
is the ``TimeLimit`` wrapper's: the env does not know about it.

Copies. ``pickle`` and ``copy.deepcopy`` of the (unwrapped) env give an independent env that goes
on bit for bit: the MuJoCo model and data are copied whole (MuJoCo pickles them), the views into
them (the commander's, the action's ``ctrl``, the warning counters) are made anew, the renderer is
left behind (a copy makes its own on its first ``render()``).

Rendering. ``rgb_array`` and ``depth_array`` render offscreen; on Linux with neither ``MUJOCO_GL``
nor a display (``DISPLAY``, ``WAYLAND_DISPLAY``) set, the first ``render()`` sets
``MUJOCO_GL=egl``. If no OpenGL context can be made it raises ``RuntimeError`` saying what to
set (``MUJOCO_GL=egl`` with a GPU's EGL, ``osmesa`` for software rendering, ``glfw`` with a
display); ``human`` needs a display.
"""

from __future__ import annotations

import copy
import math
import os
import sys
import time
from types import MappingProxyType
from typing import Any, Mapping

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from wheelleg.envs.compiled import entry_point, kernel
from wheelleg.envs.control.commander import LegCommander, LegReport
from wheelleg.envs.robot.model import RobotModel, yaw_of_quat
from wheelleg.envs.robot.motors import AT_LIMIT, LEG_MOTORS, READING as MOTOR
from wheelleg.envs.robot.params import RobotParams, check_bool, check_choice, check_int, check_real, check_type
from wheelleg.envs.robot.sensing import BASE_OBS_SIZE, OBSERVATION_LAYOUT, TERRAIN_LOOKAHEAD_M  # noqa: F401
from wheelleg.envs.robot import sensing
from wheelleg.envs.robot.mirror import Mirror, whole_mirror
from wheelleg.envs.robot.terrain import Terrain, apply_terrain
from wheelleg.envs.tasks.constraints import parse_constraints, termination_probability
from wheelleg.envs.tasks.randomize import Randomization, Randomizer
from wheelleg.envs.tasks.registry import TASKS
from wheelleg.envs.tasks.rewards import merge_weights, per_second, reject_removed_kwargs, term_table

DEFAULT_CAMERA_CONFIG = {
    "type": mujoco.mjtCamera.mjCAMERA_TRACKING,
    "trackbodyid": 1,  # the trunk: the first body after the world
    "distance": 2.2,
    "elevation": -20.0,
    "azimuth": 135.0,
}


MAX_RENDER_SIZE = 16384
"""Largest ``width`` or ``height``, pixels: the offscreen framebuffer grows to fit (the model's is
1280 × 960), up to this, about the largest render buffer OpenGL drivers make."""


class ResetNeeded(gym.error.ResetNeeded, RuntimeError):
    """``step()`` before the first ``reset()`` or after the episode terminated."""


ACTION_SCALE = np.dtype([("alpha_low", np.float64), ("alpha_stance", np.float64), ("alpha_high", np.float64),
                         ("beta_low", np.float64), ("beta_high", np.float64), ("wheel_speed_max", np.float64)])
"""What the action's -1, 0, 1 map onto (rad, rad/s): a record, read by field name in :func:`_map_action`."""


def action_filter_gain(cutoff_hz: float | None, dt: float) -> float:
    """The share of the gap to the policy's action that the executed action closes per control
    period ``dt`` (s) under ``action_filter_hz`` = ``cutoff_hz`` (Hz; None: no filter, 1): a
    first-order low-pass, exact for a step held over one control period."""
    return 1.0 if cutoff_hz is None else 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)


@kernel
def _map_action(action, scale, side, clipped, alpha, beta, ctrl, diff_adr):
    """The action table above, compiled: clip ``action`` (10,) into ``clipped``, write the leg
    targets ``alpha``, ``beta`` (4,) rad and the differential speeds into ``ctrl[diff_adr]``.
    ``scale``: an array of one :data:`ACTION_SCALE` record. Returns how many entries were clipped,
    or -1 if one is NaN or inf."""
    n = 0
    for i in range(10):
        u = action[i]
        if not math.isfinite(u):
            return -1
        if u > 1.0 or u < -1.0:
            u = min(max(u, -1.0), 1.0)
            n += 1
        clipped[i] = u
    s = scale[0]
    a_lo, a_mid, a_hi, b_lo, b_hi = s.alpha_low, s.alpha_stance, s.alpha_high, s.beta_low, s.beta_high
    for leg in range(4):
        u = clipped[2 * leg]
        alpha[leg] = a_mid + (u * (a_hi - a_mid) if u >= 0.0 else u * (a_mid - a_lo))
        u = clipped[2 * leg + 1]
        beta[leg] = side[leg] * (u * b_hi if u >= 0.0 else u * (0.0 - b_lo))
    for k in range(2):
        ctrl[diff_adr[k]] = clipped[8 + k] * s.wheel_speed_max
    return n


@kernel
def _ramp_limit(ctrl, adr, previous, step):
    """Hold each ``ctrl[adr[k]]`` within ``step`` of ``previous[k]`` (the drives' acceleration limit)."""
    for k in range(adr.shape[0]):
        ctrl[adr[k]] = min(max(ctrl[adr[k]], previous[k] - step), previous[k] + step)


@kernel
def _finite_sum(a, b):
    """Whether every entry of ``a`` and ``b`` is finite (one pass, no temporaries)."""
    total = 0.0
    for x in a:
        total += x
    for x in b:
        total += x
    return math.isfinite(total)


_BAD_STATE_WARNINGS = np.array([int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                                 mujoco.mjtWarning.mjWARN_BADQACC)], dtype=np.int64)
"""The MuJoCo warnings on which it resets a diverged state itself (mjtWarning ids)."""


@kernel
def _diverged(qpos, qvel, warning_number, bad_warnings):
    """Whether the simulation diverged: MuJoCo counted one of the warnings ``bad_warnings``
    (mjtWarning ids, into ``warning_number``, MjData's counters) and reset the state itself, or the
    last substep left ``qpos`` or ``qvel`` non-finite."""
    for w in bad_warnings:
        if warning_number[w]:
            return True
    return not _finite_sum(qpos, qvel)


@kernel
def _touching(contact_geom, contact_pos, ncon, a, others, x_past=-math.inf):
    """Whether any of the first ``ncon`` contacts is between geom ``a`` and one of ``others`` (ids)
    at a world x (``contact_pos[:, 0]``, m) beyond ``x_past``."""
    for c in range(ncon):
        g0, g1 = contact_geom[c, 0], contact_geom[c, 1]
        if contact_pos[c, 0] <= x_past:
            continue
        for b in others:
            if (g0 == a and g1 == b) or (g0 == b and g1 == a):
                return True
    return False


@kernel
def _mean_square_effort(force, effort_scale):
    """Mean squared effort over its limit: ``force`` (4, 2) (F, M), ``effort_scale`` (F_max, M_max)."""
    effort = 0.0
    for leg in range(force.shape[0]):
        for k in range(2):
            e = force[leg, k] / effort_scale[k]
            effort += e * e
    return effort / force.size


@kernel
def _mean_square_change(action, previous_action):
    """Mean squared change between two actions (10,)."""
    change = 0.0
    for i in range(action.shape[0]):
        c = action[i] - previous_action[i]
        change += c * c
    return change / action.size


class WheelLegEnv(gym.Env):
    """Base class; use :class:`~wheelleg.envs.tasks.step_climb.StepClimbEnv` or :class:`~wheelleg.envs.tasks.turn.TurnEnv`.

    Args (the allowed values in brackets; others raise ``ValueError``, wrong types ``TypeError``):
        frame_skip: physics steps per control step; default ``robot_params.sim.frame_skip``
            (5 steps of 4 ms: 50 Hz control). [a whole number from 1 to ``1 s / timestep``
            (a control period up to 1 s); 5.0 is taken as 5, 2.7 refused]
        robot_params: the robot; default ``RobotParams()``. [a ``RobotParams``, itself checked]
        reset_noise_scale: scale of the uniform noise on the initial attitudes (rad) and trunk
            position (m, times 0.1). [0 up to the stance's least margin from the joint limits,
            ``min(stance_alpha - alpha_low, alpha_high - stance_alpha, -beta_low, beta_high)``
            (0.35 rad for the default robot), so the initial attitudes stay inside them]
        observation_noise_scale: standard deviation of Gaussian noise added to the observation
            (in its units; 0 disables). [>= 0]
        dynamics_limit: apply the Newton–Euler effort limit in the leg command pipeline. [a bool]
        fall_tilt_rad: tilt of the trunk's up axis from vertical that counts as a fall (as does the
            trunk touching the floor). [(0, π] rad; π: only touching counts]
        reward_weights: weight of each reward term by name, over :attr:`default_reward_weights`
            (signed: penalties negative; 0 turns a term off). An unknown name or a non-finite
            weight raises ``ValueError``. The per-term kwargs of 0.2 (``success_reward``,
            ``fall_penalty``, ``effort_weight``, ``action_rate_weight``, the tasks' ``*_weight``)
            are removed in 0.3, use ``reward_weights``; passing one raises ``TypeError``.
        action_filter_hz: cut-off of a first-order low-pass filter between the policy's action and
            the actuators, Hz (None: off, the default). The observation's ``previous_action`` is
            then the filtered action the robot executes; the action-rate terms and the motion
            metrics see the policy's own. [None or (0, control rate / 2]]
        action_slew: the most the executed leg entries (action 0-7, after the filter) move in one
            control step, action units (None: no limit, the default). [None or (0, 2]]
        wheel_impact_threshold: wheel normal force, in robot weights, above which the
            ``wheel_impact`` term charges (standing, each wheel carries a quarter). [> 0]
        roll_pitch_rate_limit: trunk roll-pitch angular speed above which the ``roll_pitch_excess``
            term charges, rad/s (the StepClimb bar on its peak is 2). [> 0]
        action_bound: |action| beyond which the ``action_bound`` term charges, action units (the
            policy's raw action, before the clip to [-1, 1]). [(0, 1]]
        end_on_success: end the episode when the task succeeds (True), or run it to its time limit
            (False, the default since 0.5): ``info["is_success"]`` is then whether the task stands
            achieved at that step, and the ``success`` term pays once, at the first success. A
            terminal bonus discounted by gamma pays for arriving sooner however fast the motion;
            the 0.4 policies won by that haste. [a bool]
        randomize: domain randomisation (:mod:`~wheelleg.envs.tasks.randomize`): True for the
            defaults, a dict of :class:`~wheelleg.envs.tasks.randomize.Randomization` fields to
            change, None/False off (the default). Every draw comes from the episode's seed.
        constraints: constraints as terminations (:mod:`~wheelleg.envs.tasks.constraints`): name
            (``roll_pitch_rate``, ``wheel_force``, ``motor_load``) -> ``{"limit", "span",
            "p_max"}``; a step past a limit ends the episode at random (``info["constraint_end"]``;
            the ``constraint`` term pays 1 then), its probability scaled by the regularisation
            scale. None (the default): none. Training only: ``training.evaluate`` turns them off.
        default_camera_config, render_mode, width, height, camera_id, camera_name, visual_options:
            as in Gymnasium's MuJoCo environments; the default camera follows the trunk.
            [``default_camera_config``: a mapping of ``mujoco.MjvCamera`` fields, a tracked body
            that exists; ``render_mode``: one of ``metadata["render_modes"]`` or None;
            ``width``, ``height``: whole numbers from 1 to :data:`MAX_RENDER_SIZE`;
            ``camera_id``: -1 (the camera ``default_camera_config`` sets up) or the id of a
            camera of the model, ``0 .. model.ncam - 1``; ``camera_name``: the name of one
            (the model has ``"track"``); not both; ``visual_options``: ``mjtVisFlag`` -> bool]
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 50}

    command_size = 0

    task_observation: Mapping[str, int] = MappingProxyType({})
    """The task's part of the observation after the base one, by name -> size (the sizes sum to
    :attr:`command_size`); :attr:`observation_layout` names them, the randomisation's observation
    noise reads them by name (:data:`~wheelleg.envs.tasks.randomize.OBSERVATION_NOISE`)."""

    command_mirror: tuple[float, ...] | None = None
    """The sign each entry of the task's observation part takes in the robot's left-right mirror
    (:mod:`~wheelleg.envs.robot.mirror`, for a symmetry loss); None: the task defines no mirror."""

    terrain_ahead_along_heading = False
    """Sample the base observation's terrain ahead of the wheels along the trunk's heading (True)
    or along world x, the step's normal (False)."""

    default_reward_weights: Mapping[str, float] = MappingProxyType(
        {"success": 20.0, "fall": -10.0, "effort": -0.1, "action_rate": -0.05,
         "action_smoothness": 0.0, "motor_power": 0.0, "wheel_impact": 0.0, "roll_pitch_rate": 0.0,
         "roll_pitch_excess": 0.0, "motor_saturation": 0.0, "action_bound": 0.0, "early_end": 0.0,
         "remaining_charges": 0.0, "constraint": 0.0})
    """Term name -> default weight. A task puts its own terms first: the reward is summed in this
    order. The regularisation terms (``action_smoothness``, ``motor_power``, ``wheel_impact``,
    ``roll_pitch_rate``, ``roll_pitch_excess``, ``motor_saturation``, ``action_bound``) are off by default; the training configs set them."""

    regularisation_terms: frozenset[str] = frozenset(
        {"effort", "action_rate", "action_smoothness", "motor_power", "wheel_impact", "roll_pitch_rate",
         "roll_pitch_excess", "motor_saturation", "action_bound"})
    """The terms that :meth:`set_regularisation_scale` scales: the charges on how the robot moves,
    not on what the task asks (success, fall, early_end and the task's own terms stay whole)."""

    reset_options: tuple[str, ...] = ()
    """The keys ``reset(options=...)`` takes; another raises ``ValueError``."""

    def __init__(
        self,
        frame_skip: int | None = None,
        robot_params: RobotParams | None = None,
        reset_noise_scale: float = 0.02,
        observation_noise_scale: float = 0.0,
        dynamics_limit: bool = True,
        fall_tilt_rad: float = 1.0,
        reward_weights: Mapping[str, float] | None = None,
        action_filter_hz: float | None = None,
        action_slew: float | None = None,
        wheel_impact_threshold: float = 1.0,
        roll_pitch_rate_limit: float = 1.5,
        action_bound: float = 0.95,
        end_on_success: bool = False,
        randomize: bool | Mapping[str, Any] | None = None,
        constraints: Mapping[str, Mapping[str, float]] | None = None,
        default_camera_config: dict[str, Any] | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_id: int | None = None,
        camera_name: str | None = None,
        visual_options: dict[int, bool] | None = None,
        **unknown,
    ):
        reject_removed_kwargs(type(self).__name__, unknown)
        self.reward_weights = merge_weights(self.default_reward_weights, reward_weights)
        """Term name -> weight of this environment."""
        self.regularisation_scale = 1.0
        """The factor on the :attr:`regularisation_terms`' weights (:meth:`set_regularisation_scale`)."""
        self._held: frozenset[str] = frozenset()
        self._set_terms(self.reward_weights)
        self._reward_zeros = {f"reward_{name}": 0.0 for name in self.reward_weights}
        if render_mode is not None:
            check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.params = RobotParams() if robot_params is None else check_type("robot_params", robot_params, RobotParams)
        timestep = self.params.sim.timestep
        if frame_skip is None:
            frame_skip = self.params.sim.frame_skip
        self.frame_skip = check_int("frame_skip", frame_skip, 1, math.floor(1.0 / timestep))
        leg = self.params.leg
        margin = min(self.params.stance_alpha - leg.alpha_limits[0], leg.alpha_limits[1] - self.params.stance_alpha,
                     -leg.beta_limits[0], leg.beta_limits[1])
        self.reset_noise_scale = check_real("reset_noise_scale", reset_noise_scale, 0.0, margin,
                                            unit="rad (the stance's margin from the joint limits)")
        self.observation_noise_scale = check_real("observation_noise_scale", observation_noise_scale, 0.0)
        dynamics_limit = check_bool("dynamics_limit", dynamics_limit)
        self.fall_tilt_rad = check_real("fall_tilt_rad", fall_tilt_rad, 0.0, math.pi, low_open=True, unit="rad")
        self._fall_up_z = math.cos(self.fall_tilt_rad)
        self.width = check_int("width", width, 1, MAX_RENDER_SIZE)
        self.height = check_int("height", height, 1, MAX_RENDER_SIZE)
        self.robot = self._build_robot()
        self.model = self.robot.model
        self.data = mujoco.MjData(self.model)
        self.dt = self.frame_skip * self.model.opt.timestep
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.commander = LegCommander(self.robot, self.dt, dynamics_limit=dynamics_limit)
        self.action_filter_hz = None if action_filter_hz is None else check_real(
            "action_filter_hz", action_filter_hz, 0.0, 0.5 / self.dt, low_open=True, unit="Hz")
        self._filter_gain = action_filter_gain(self.action_filter_hz, self.dt)
        self.action_slew = None if action_slew is None else check_real(
            "action_slew", action_slew, 0.0, 2.0, low_open=True, unit="action units a step")
        self.wheel_impact_threshold = check_real("wheel_impact_threshold", wheel_impact_threshold, 0.0,
                                                 low_open=True, unit="robot weights")
        self.roll_pitch_rate_limit = check_real("roll_pitch_rate_limit", roll_pitch_rate_limit, 0.0,
                                                low_open=True, unit="rad/s")
        self.action_bound = check_real("action_bound", action_bound, 0.0, 1.0, low_open=True, unit="action units")
        self.end_on_success = check_bool("end_on_success", end_on_success)
        self.constraints = parse_constraints(constraints)
        """Constraint name -> :class:`~wheelleg.envs.tasks.constraints.Constraint` (empty: none)."""
        self._constraint_rng = None
        self.randomization = Randomization.from_option(randomize)
        """The domain randomisation in force (None: off)."""
        self._randomizer = None if self.randomization is None else \
            Randomizer(self.randomization, self.robot, self.commander, self.frame_skip)
        self.terrain = self._initial_terrain()
        self.wheel_radius = self.params.wheel.radius
        """Wheel radius, m."""

        scale = self._action_scale = np.zeros(1, ACTION_SCALE)
        scale["alpha_low"], scale["alpha_high"] = leg.alpha_limits
        scale["alpha_stance"] = self.params.stance_alpha
        scale["beta_low"], scale["beta_high"] = leg.beta_limits
        scale["wheel_speed_max"] = self.params.actuators.wheel_speed_max
        self._side = self.robot.side
        self._diff_adr = np.asarray(self.robot.act_diff, dtype=np.int64)
        self._wheel_step = self.params.actuators.wheel_accel_max * self.dt
        """The most a differential's speed set-point moves in one control step, rad/s."""
        self.action_space = spaces.Box(-1.0, 1.0, shape=(10,), dtype=np.float32)
        n = BASE_OBS_SIZE + self.command_size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)
        self.observation_layout = _full_layout(self.task_observation or {"command": self.command_size}, n)
        """Name -> slice of the whole observation: :data:`OBSERVATION_LAYOUT`, then the task's parts."""

        self.render_mode = render_mode
        vis = self.model.vis.global_
        vis.offwidth, vis.offheight = max(vis.offwidth, self.width), max(vis.offheight, self.height)
        self._camera = (self._camera_config(default_camera_config), *self._camera_choice(camera_id, camera_name),
                        _visual_options(visual_options))
        self._renderer = None
        self._floor_geom = self.model.geom("floor").id
        self._fall_geoms = np.array([self._floor_geom], dtype=np.int64)
        """The ground geoms the trunk must not touch (a task on the terrain map adds its boxes)."""
        act = self.params.actuators
        self._effort_scale = np.array([act.screw_force_max, act.drive_torque_max])
        self._clear_episode()
        self._charge_keys = frozenset(f"reward_{t}" for t in self.regularisation_terms)
        self._last_obs = np.zeros(n)
        self._obs_size = n
        self._bind_views()
        self._reset_needed = "step() before the first reset()"
        """Why step() must wait for a reset ("" while an episode runs): one flag, tested per step."""
        self._wheel_force_sensors = np.asarray(self.robot.wheel_force_sensors, dtype=np.int64)
        self.robot_weight_n = self.params.total_mass * self.params.gravity
        """The robot's weight, N (the unit of the wheel-force and cost-of-transport metrics)."""
        self._timing = {"physics_s": 0.0, "total_s": 0.0, "steps": 0}

    def _bind_views(self) -> None:
        """The views into MjData read per step (MjData's arrays stay where they are); a copy makes its own."""
        d = self.data
        self._ctrl, self._qpos, self._qvel = d.ctrl, d.qpos, d.qvel
        self._sensed = sensing.sensed_arrays(d, self.robot.trunk_body, self.robot.leg_indices, self._side,
                                             self._effort_scale)
        self._trunk_xmat = self._sensed[0]  # (9,) row-major, trunk -> world
        self._warning_number = d.warning.number  # a live (strided) view of MjData's warning counters
        # the kernels called each step, through entry points (their arguments keep their types):
        # numba's typing of the arguments cost as much as the kernels' work
        self._map_entry = entry_point(_map_action, np.zeros(10), self._action_scale, self._side, np.empty(10),
                                      np.empty(4), np.empty(4), self._ctrl, self._diff_adr)
        self._ramp_entry = entry_point(_ramp_limit, self._ctrl, self._diff_adr, np.zeros(2), 0.0)
        # the reward terms' kernels: compiled for any strides ('A' layout; the report's forces are a
        # strided view of the leg kernel's output)
        self._effort_entry = entry_point(_mean_square_effort, np.zeros((4, 4))[:, :2], self._effort_scale)
        self._change_entry = entry_point(_mean_square_change, np.zeros(20)[::2], np.zeros(20)[::2])
        self._diverged_entry = entry_point(_diverged, self._qpos, self._qvel, self._warning_number,
                                           _BAD_STATE_WARNINGS)
        # MjData's contact fields are strided views (of its array of contact structs), made anew at
        # each read: the entry point is compiled for any strides ('A' layout) from strided samples
        # (of two rows: numpy calls a one-row slice contiguous, and numba would type it so)
        self._touching_entry = entry_point(_touching, np.zeros((2, 4), np.int32)[:, :2], np.zeros((2, 6))[:, :3], 0,
                                           0, np.zeros(1, np.int64), 0.0)

    def _camera_config(self, config: Mapping[str, Any] | None) -> dict[str, Any]:
        """``default_camera_config`` tried on a scratch ``MjvCamera``: MuJoCo would fail on it at the
        first render (a bad tracked body ends the process), long after the mistake."""
        cam = dict(DEFAULT_CAMERA_CONFIG if config is None else check_type("default_camera_config", config, Mapping))
        if cam.get("trackbodyid") == 1:
            cam["trackbodyid"] = self.robot.trunk_body
        scratch = mujoco.MjvCamera()
        fields = [f for f in dir(scratch) if not f.startswith("_")]
        for key, value in cam.items():
            if key not in fields:
                raise ValueError(f"default_camera_config: unknown key {key!r}; mujoco.MjvCamera fields: {fields}")
            kind = type(getattr(scratch, key)).__name__
            try:  # the way Gymnasium's renderer sets them
                if isinstance(value, np.ndarray):
                    getattr(scratch, key)[:] = value
                else:
                    setattr(scratch, key, value)
            except (TypeError, ValueError):
                raise TypeError(f"default_camera_config[{key!r}] must fit MjvCamera.{key} (a {kind}"
                                f"{' of 3' if kind == 'ndarray' else ''}), got {value!r}") from None
            if not np.all(np.isfinite(getattr(scratch, key))):
                raise ValueError(f"default_camera_config[{key!r}] must be finite, got {value!r}")
        kinds = list(mujoco.mjtCamera.__members__)
        check_int("default_camera_config['type']", int(scratch.type), 0, len(kinds) - 1)
        # -1 is "none", which only the camera types that do not use the id may have
        tracking = scratch.type == mujoco.mjtCamera.mjCAMERA_TRACKING
        fixed = scratch.type == mujoco.mjtCamera.mjCAMERA_FIXED
        check_int("default_camera_config['trackbodyid']", scratch.trackbodyid, 0 if tracking else -1,
                  self.model.nbody - 1)
        check_int("default_camera_config['fixedcamid']", scratch.fixedcamid, 0 if fixed else -1, self.model.ncam - 1)
        check_real("default_camera_config['distance']", scratch.distance, 0.0, low_open=True, unit="m")
        return cam

    def _camera_choice(self, camera_id: int | None, camera_name: str | None) -> tuple[int | None, str | None]:
        """(camera_id, camera_name) checked against the model's cameras: MuJoCo ends the process on a
        camera id it does not have."""
        cameras = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(self.model.ncam)]
        known = f"-1 (the camera default_camera_config sets up) or the model's cameras {dict(enumerate(cameras))}"
        if camera_id is not None and camera_name is not None:
            raise ValueError(f"camera_id={camera_id!r} and camera_name={camera_name!r}: give one of them, not both")
        if camera_id is not None:
            try:
                camera_id = check_int("camera_id", camera_id, -1, self.model.ncam - 1)
            except ValueError as e:
                raise ValueError(f"{e}: {known}") from None
        if camera_name is not None:
            check_type("camera_name", camera_name, str)
            if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name) < 0:
                raise ValueError(f"camera_name {camera_name!r} is not a camera of the model; cameras: {cameras}")
        return camera_id, camera_name

    # ------------------------------------------------------------------ hooks for the tasks
    def _build_robot(self) -> RobotModel:
        """The compiled robot and its ground (a task on a heightfield map builds it with the map)."""
        return RobotModel.build(self.params)

    def _initial_terrain(self) -> Terrain:
        """The terrain the env holds before its first reset (that of :meth:`_build_robot`)."""
        return Terrain.flat(self.params.wheel.friction)

    def _ground(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(boxes, heights, geometry) of the ground the observation reads
        (:func:`~wheelleg.envs.robot.terrain_map.ground_height`): the episode's terrain's."""
        return (self.terrain.box_array, *self.terrain.surface_arrays)

    def _apply_terrain(self, terrain: Terrain) -> None:
        """Put the episode's terrain into the model (:func:`~wheelleg.envs.robot.terrain.apply_terrain`)."""
        apply_terrain(self.model, terrain)

    def _start_pose(self) -> tuple[float, float, float]:
        """World (x, y) of the episode's start, m, and its heading, rad; after :meth:`_sample_task`."""
        return 0.0, 0.0, 0.0

    def _after_set_const(self) -> None:
        """After ``mujoco.mj_setConst`` (a randomised reset): it recomputes every geom's frame flags
        (``geom_sameframe``) from the poses then, so a task whose geoms move sets its own again."""

    def _out_of_bounds(self) -> bool:
        """Whether the robot has left the terrain (the episode ends, not a fall)."""
        return False

    def _check_options(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """The reset options, checked (a task checks its values after this, and returns them)."""
        unknown = set(options) - set(self.reset_options)
        if unknown:
            raise ValueError(f"reset(options=...): unknown option(s) {', '.join(sorted(map(repr, unknown)))}; "
                             f"{type(self).__name__} takes {list(self.reset_options)}")
        return dict(options)

    def _sample_task(self, options: dict[str, Any]) -> Terrain:
        """Choose the episode's terrain and command; return the terrain."""
        return Terrain.flat(self.params.wheel.friction)

    def _command(self) -> np.ndarray:
        return np.zeros(0)

    def _update_task_state(self) -> None:
        """Advance the task's own state by the step just simulated; runs once per step, first."""

    def _is_success(self) -> bool:
        """Whether the task is done, from the state :meth:`_update_task_state` left."""
        return False

    def _task_info(self) -> dict[str, Any]:
        """The task's extra ``info`` entries."""
        return {}

    # ------------------------------------------------------------------ shared reward terms
    # (pure reads of the step's state: self._success, self._fell, self._last_report, self._action)
    def _reward_success(self) -> float:
        """1 at the first step the task succeeds (a held success is not paid again)."""
        return float(self._success and not self._succeeded_before)

    def _reward_fall(self) -> float:
        return float(self._fell)

    def _reward_constraint(self) -> float:
        """1 on the step a constraint ends the episode (:mod:`~wheelleg.envs.tasks.constraints`)."""
        return float(self._constraint_end)

    def _reward_early_end(self) -> float:
        """Seconds left to the time limit when a fall ends the episode, s (0 on any other step)."""
        if not self._reward_fall():
            return 0.0
        return max(self._time_limit_s() - self._steps_taken * self.dt, 0.0)

    def _reward_remaining_charges(self) -> float:
        """At a success that ends the episode: minus the mean regularisation charge paid per step
        before this one, times the steps left to the time limit (0 on any other step)."""
        if not (self._success and self.end_on_success and not self._succeeded_before) or not self._charged_steps:
            return 0.0
        left = max(self._time_limit_s() / self.dt - self._steps_taken, 0.0)
        return -self._charges_paid / self._charged_steps * left

    def _time_limit_s(self) -> float:
        """The episode's time limit, s: the registration's ``max_episode_steps`` (``gym.make`` sets
        ``spec``), else the task's :class:`~wheelleg.envs.tasks.registry.TaskSpec`; 0 if neither."""
        spec = getattr(self, "spec", None)
        if spec is not None and spec.max_episode_steps:
            return spec.max_episode_steps * self.dt
        entry = f"{type(self).__module__}:{type(self).__name__}"
        return next((t.episode_seconds for t in TASKS.values() if t.entry_point == entry), 0.0)

    @per_second
    def _reward_effort(self) -> float:
        return self._effort_entry(self._last_report.actuator_force, self._effort_scale)

    @per_second
    def _reward_action_rate(self) -> float:
        return self._change_entry(self._action, self._prev_action)

    @per_second
    def _reward_action_smoothness(self) -> float:
        """Mean squared second difference of the policy's action (Wheel-Legged-Gym's action_smooth)."""
        return self._change_entry(self._action - self._prev_action, self._prev_action - self._prev_prev_action)

    @per_second
    def _reward_motor_power(self) -> float:
        """Electrical power of all motors over the robot's weight, m/s (W per N)."""
        return float(self.commander.motors.power_elec().sum()) / self.robot_weight_n

    @per_second
    def _reward_wheel_impact(self) -> float:
        """Sum over wheels of the normal force above ``wheel_impact_threshold``, in robot weights."""
        excess = self._wheel_force / self.robot_weight_n - self.wheel_impact_threshold
        return float(np.maximum(excess, 0.0).sum())

    @per_second
    def _reward_roll_pitch_rate(self) -> float:
        """Squared trunk roll and pitch rate, rad²/s² (trunk frame)."""
        w = self.data.qvel
        return float(w[3] * w[3] + w[4] * w[4])

    @per_second
    def _reward_roll_pitch_excess(self) -> float:
        """Squared excess of sqrt(wx² + wy²) (trunk frame, what ``peak_roll_pitch_rate`` measures)
        over ``roll_pitch_rate_limit``, rad²/s²."""
        w = self.data.qvel
        excess = max(math.hypot(w[3], w[4]) - self.roll_pitch_rate_limit, 0.0)
        return excess * excess

    @per_second
    def _reward_motor_saturation(self) -> float:
        """1 when a leg motor reached its envelope (load >= ``AT_LIMIT``) in this step, else 0: the
        step that ``effort_at_limit_frac`` counts, as a rate the policy can be charged for. (0.5
        charged the share of the eight motors at it, so one saturated drive cost an eighth of what
        the bar counts, and the policies kept a drive there in 20-67 % of their steps.)"""
        load = self.commander.motors.load()[:LEG_MOTORS]
        return float(np.any(load >= AT_LIMIT))

    @per_second
    def _reward_action_bound(self) -> float:
        """Mean over the entries of the squared excess of the policy's raw action over
        ``action_bound``: the clip hides how far past ±1 a Gaussian policy's mean has gone, and a
        pinned action is a pinned joint or wheel."""
        excess = np.maximum(np.abs(self._raw_action) - self.action_bound, 0.0)
        return float(np.mean(excess * excess))

    def _sum_rewards(self, info: dict[str, Any]) -> float:
        """Sum the weighted terms into the reward, each into ``info["reward_<name>"]``."""
        info.update(self._reward_zeros)
        reward, dt = 0.0, self.dt
        charges = 0.0
        for key, weight, term, rate in self._reward_terms:
            value = weight * term(self)
            if rate:
                value *= dt
            info[key] = value
            reward += value
            if key in self._charge_keys:
                charges += value
        if self._counts_charges:  # only remaining_charges reads them
            self._charges_paid += charges  # after the terms: remaining_charges reads the earlier steps'
            self._charged_steps += 1
        return float(reward)

    def set_regularisation_scale(self, scale: float, held: tuple[str, ...] | list[str] = ()) -> None:
        """Pay the :attr:`regularisation_terms` at ``scale`` times their weights from the next step on
        (``info["reward_<name>"]`` is what is paid); the others stay as they are. For a curriculum
        on the costs (Hwangbo et al. 2019, Lee et al. 2020: a policy charged in full for its motion
        from the start learns to stand still before it learns the task), also through
        ``VecEnv.env_method``. ``held``: regularisation terms paid 0 for now, for a charge that
        starts once the skill is learned. [0 <= scale <= 1]"""
        scale = check_real("regularisation scale", scale, 0.0, 1.0)
        if not isinstance(held, (tuple, list, set, frozenset)):
            raise TypeError(f"held must be a list of term names, got {held!r} ({type(held).__name__})")
        held = frozenset(held)
        unknown = sorted(held - self.regularisation_terms, key=str)
        if unknown:
            raise ValueError(f"held: {unknown} are not regularisation terms; known: {sorted(self.regularisation_terms)}")
        self.regularisation_scale, self._held = scale, held
        self._apply_weights()

    def set_constraints(self, constraints: Mapping[str, Mapping[str, float]] | None) -> None:
        """Replace the constraints (as the ``constraints`` kwarg; None: none) from the next step on:
        a training's ``env_schedule`` (limits that start once the skill is learned). The draws come
        from a stream seeded from the env's generator, as at a reset."""
        self.constraints = parse_constraints(constraints)
        if self.constraints and self._constraint_rng is None:
            self._new_constraint_stream()

    def _new_constraint_stream(self) -> None:
        """The constraints' own generator, seeded from the env's: the robot's and the pushes' draws
        stay as without constraints."""
        self._constraint_rng = np.random.default_rng(int(self.np_random.integers(2**63)))

    def set_reward_weights(self, reward_weights: Mapping[str, float]) -> None:
        """Change some of the terms' weights (name -> signed weight, as the ``reward_weights``
        kwarg; the others stay) from the next step on, under the current regularisation scale: a
        training's ``env_schedule`` (a charge that grows once the skill is learned)."""
        self.reward_weights = merge_weights(self.reward_weights, reward_weights)
        self._apply_weights()

    def _apply_weights(self) -> None:
        scale, held = self.regularisation_scale, self._held
        weights = {name: (0.0 if name in held else w * scale) if name in self.regularisation_terms else w
                   for name, w in self.reward_weights.items()}
        self._set_terms(weights)

    def _set_terms(self, weights: Mapping[str, float]) -> None:
        """The table of the terms paid (nonzero weights) and whether the charges are counted for
        ``remaining_charges`` (only when it is paid: a sum per step otherwise thrown away)."""
        self._reward_terms = term_table(type(self), weights)
        self._counts_charges = any(k == "reward_remaining_charges" for k, *_ in self._reward_terms)

    def _clear_episode(self) -> None:
        """The per-episode counters and actions at an episode's start (the constructor sets them too,
        so that the attributes exist before the first reset)."""
        self._prev_action = np.zeros(10)
        self._action = self._prev_prev_action = self._prev_action
        self._applied = np.zeros(10)
        self._wheel_force = np.zeros(4)
        self._success = self._fell = self._succeeded_before = False
        self._raw_action = np.zeros(10)
        self._steps_taken = 0
        self._charges_paid, self._charged_steps = 0.0, 0
        self._constraint_end = False

    # ------------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        # everything is checked before anything changes: a refused reset leaves the env as it was
        if seed is not None:
            seed = check_int("seed", seed, 0)
        options = self._check_options({} if options is None else check_type("options", options, Mapping))
        super().reset(seed=seed)
        self.terrain = self._sample_task(options)
        self._apply_terrain(self.terrain)
        if self._randomizer is not None:
            self._randomizer.sample(self.np_random)
            mujoco.mj_setConst(self.model, self.data)  # the masses' derived quantities
            self._after_set_const()
        mujoco.mj_resetData(self.model, self.data)
        rng, s = self.np_random, self.reset_noise_scale
        p = self.params
        alpha = p.stance_alpha + rng.uniform(-s, s, 4)
        beta = rng.uniform(-s, s, 4)
        x0, y0, yaw0 = self._start_pose()
        z = p.nominal_ride_height + self.terrain.start_height(x0, y0) + 0.005
        xy = rng.uniform(-s, s, 2) * 0.1
        quat = (1.0, 0.0, 0.0, 0.0) if yaw0 == 0.0 else (math.cos(yaw0 / 2), 0.0, 0.0, math.sin(yaw0 / 2))
        self.robot.set_stance(self.data, alpha, beta, trunk_xyz=(x0 + xy[0], y0 + xy[1], z), trunk_quat=quat)
        self.commander.reset(self.data)
        self._clear_episode()
        if self.constraints:
            self._new_constraint_stream()
        self._start_xy = self.data.qpos[:2].copy()
        self._start_yaw = yaw_of_quat(self.data.qpos[3:7])
        self._yaw_unwrapped = self._start_yaw
        self._last_report = None
        obs = self._observation()
        self._last_obs = obs
        self._reset_needed = ""
        return obs, self._info_base(None, clipped=0)

    def step(self, action):
        if self._reset_needed:
            raise ResetNeeded(f"{type(self).__name__}.step(): {self._reset_needed}; call reset() first")
        t0 = time.perf_counter()
        a = np.ascontiguousarray(action, dtype=np.float64)  # the layout _map_action's entry point reads
        if a.shape != (10,):
            raise ValueError(f"action must have shape (10,), got {a.shape}")
        d = self.data
        clipped_a, alpha, beta = np.empty(10), np.empty(4), np.empty(4)
        latency = 0 if self._randomizer is None else self._randomizer.draw.latency_substeps
        # the differentials' speed set-points before this command: the latency holds them for its
        # first substeps, and the drives' acceleration limit ramps from them
        previous = self._ctrl[self._diff_adr]
        held = {int(i): float(v) for i, v in zip(self._diff_adr, previous)} if latency else None
        clipped = self._map_entry(a, self._action_scale, self._side, clipped_a, alpha, beta, self._ctrl, self._diff_adr)
        if clipped < 0:
            raise ValueError(f"action has NaN or inf entries: {a.tolist()}")
        self._raw_action = a
        a = applied = clipped_a
        if self._filter_gain != 1.0 or self.action_slew is not None:  # the robot gets the filtered action
            step = self._filter_gain * (a - self._applied)
            if self.action_slew is not None:
                np.clip(step[:8], -self.action_slew, self.action_slew, out=step[:8])
            self._applied = applied = self._applied + step
            self._map_entry(applied, self._action_scale, self._side, np.empty(10), alpha, beta, self._ctrl,
                            self._diff_adr)
        self._ramp_entry(self._ctrl, self._diff_adr, previous, self._wheel_step)
        if self._randomizer is not None:
            self._randomizer.push(d, self.np_random)
        report = self.commander.command(d, alpha, beta)
        t1 = time.perf_counter()
        diverged = False
        try:
            self.commander.advance(d, self.frame_skip, latency=latency, hold_ctrl=held)
        except mujoco.FatalError:  # pragma: no cover - MuJoCo raises on hard failures only
            diverged = True
        t2 = time.perf_counter()
        diverged = diverged or self._diverged_entry(self._qpos, self._qvel, self._warning_number, _BAD_STATE_WARNINGS)
        self._last_report = report
        if diverged:
            # keep the last good observation; the episode ends here
            info = self._info_base(report, clipped)
            info["diverged"] = True
            self._reset_needed = "the episode ended: the simulation diverged"
            self._account(t0, t1, t2)
            return self._last_obs.copy(), 0.0, True, False, info

        self._steps_taken += 1
        self._track_yaw()
        obs = self._observation(applied)
        self._fell = fell = self._fallen()
        self._update_task_state()
        # a fall is never a success: until 0.6 a robot that fell on top of the step (or tipped over
        # at the turn's target) kept its success and paid no fall penalty
        self._success = success = not fell and bool(self._is_success())
        terminated = fell or (success and self.end_on_success) or self._out_of_bounds()
        self._action = a
        info = self._info_base(report, clipped, self._yaw)
        info["is_success"] = success
        if self.constraints:
            info["constraint_p"], info["constraint_end"] = 0.0, ""
            self._constraint_end = ended = not terminated and self._constraint_draw(info)
            terminated = terminated or ended
        reward = self._sum_rewards(info)
        info.update(self._task_info())
        info["fell"] = fell
        self._prev_prev_action = self._prev_action
        self._prev_action = a  # after the reward: action_rate compares with the previous action
        self._succeeded_before = self._succeeded_before or success
        self._last_obs = obs
        if terminated:
            why = ("fall" if fell else "success" if success and self.end_on_success
                   else f"constraint {info['constraint_end']}" if self._constraint_end else "left the terrain")
            self._reset_needed = f"the episode ended ({why})"
        self._account(t0, t1, t2)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def _constraint_measures(self, info: dict[str, Any]) -> dict[str, float]:
        """The step's measures the constraints read (:data:`~wheelleg.envs.tasks.constraints.MEASURES`)."""
        w = self._qvel
        return {"roll_pitch_rate": math.hypot(w[3], w[4]),
                "wheel_force": float(self._wheel_force.max()) / self.robot_weight_n,
                "motor_load": float(info["motor_load"][:LEG_MOTORS].max())}

    def _constraint_draw(self, info: dict[str, Any]) -> bool:
        """Whether a constraint ends the episode at this step; puts the step's termination
        probability in ``info["constraint_p"]`` and the ending constraint's name (or "") in
        ``info["constraint_end"]``."""
        p, which = termination_probability(self.constraints, self._constraint_measures(info), self.regularisation_scale)
        ended = p > 0.0 and self._constraint_rng.random() < p
        info["constraint_p"], info["constraint_end"] = p, which if ended else ""
        return ended

    def _account(self, t0, t1, t2):
        t3 = time.perf_counter()
        self._timing["physics_s"] += t2 - t1
        self._timing["total_s"] += t3 - t0
        self._timing["steps"] += 1

    # ------------------------------------------------------------------ sensing
    def _observation(self, action: np.ndarray | None = None) -> np.ndarray:
        obs = np.empty(self._obs_size)
        self._fill_observation(obs, self._prev_action if action is None else action)
        if self.observation_noise_scale > 0:
            obs += self.np_random.normal(0.0, self.observation_noise_scale, obs.shape)
        if self._randomizer is not None:
            obs += self._randomizer.noise(self.observation_layout, obs.shape[0], self.np_random)
        return obs

    def _fill_observation(self, obs: np.ndarray, action: np.ndarray) -> None:
        """Write the observation into ``obs`` (``observation_space.shape``) before its noise: the
        base observation with ``action`` (10,) as its previous action, then :meth:`_command`. A
        task may fill the whole in one compiled call instead (Traverse does)."""
        sensing.fill_base_observation(obs, *self._sensed, action, *self._ground(), sensing.LOOKAHEAD,
                                      *self._terrain_ahead())
        obs[BASE_OBS_SIZE:] = self._command()

    def _terrain_ahead(self) -> tuple[float, float]:
        """The unit vector (world x, y) along which the base observation samples the terrain ahead."""
        if not self.terrain_ahead_along_heading:
            return 1.0, 0.0
        return math.cos(self._yaw_unwrapped), math.sin(self._yaw_unwrapped)

    def _task_mirror(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(index, sign) of the task's observation part in the mirror (:attr:`command_mirror`), or None."""
        if self.command_mirror is None:
            return None
        return np.arange(self.command_size), np.asarray(self.command_mirror, dtype=float)

    @property
    def mirror(self) -> Mirror | None:
        """How an observation and an action map onto the left-right mirrored robot's
        (:class:`~wheelleg.envs.robot.mirror.Mirror`); None where the task defines no mirror."""
        task = self._task_mirror()
        return None if task is None else whole_mirror(*task)

    def _trunk_yaw_rate(self) -> float:
        """The trunk's yaw rate, rad/s: its angular velocity's world z component."""
        R = self._trunk_xmat[6:9].tolist()  # R's last row (row-major, trunk -> world)
        w = self._qvel[3:6].tolist()
        return R[0] * w[0] + R[1] * w[1] + R[2] * w[2]

    def _track_yaw(self) -> None:
        self._yaw = yaw = yaw_of_quat(self._qpos[3:7])  # the heading, for info too
        step = (yaw - self._yaw_unwrapped + math.pi) % (2 * math.pi) - math.pi
        self._yaw_unwrapped += step

    @property
    def yaw_change(self) -> float:
        """Unwrapped yaw change since the reset, rad (+ = counter-clockwise)."""
        return self._yaw_unwrapped - self._start_yaw

    def _fallen(self) -> bool:
        if self._trunk_xmat[8] < self._fall_up_z:  # the trunk's up axis, world z component
            return True
        # the trunk box touching the ground is a fall (resting on a step's edge is not)
        return self._trunk_touches(self._fall_geoms)

    def _trunk_touches(self, geoms: np.ndarray, x_past: float = -math.inf) -> bool:
        """Whether a contact of this step is between the trunk and one of ``geoms`` (int64 ids) at a
        world x beyond ``x_past``, m (:func:`_touching`)."""
        d = self.data
        ncon = d.ncon
        if not ncon:
            return False
        c = d.contact  # a new view per access
        return self._touching_entry(c.geom, c.pos, ncon, self.robot.trunk_geom, geoms, x_past)

    def _info_base(self, report: LegReport | None, clipped: int, yaw: float | None = None) -> dict[str, Any]:
        """The ``info`` every step returns; ``yaw``: the heading already read this step (rad), if any."""
        d, motors = self.data, self.commander.motors
        if report is None:
            zeros = np.zeros((4, 2))
            att = np.stack([d.qpos[self.robot.qpos_alpha], d.qpos[self.robot.qpos_beta]], axis=-1)
            report = LegReport(att, att.copy(), zeros, zeros, np.ones(4), np.zeros(4, bool))
        readings = motors.readings()
        xyz = self._qpos[:3].tolist()
        # the wheels' peak over the control period's substeps (an impact lasts a few of them, and a
        # reading at the period's end missed most: a policy's worst episode read 5.3 weights, 7.8
        # over every substep); at a reset, the reset state's (no substep taken)
        self._wheel_force[:] = d.sensordata[self._wheel_force_sensors] if report is None else motors.peaks
        return {
            "attitude": report.attitude,
            "attitude_cmd": report.attitude_cmd,
            "actuator_force": report.actuator_force,
            "actuator_force_model": report.actuator_force_model,
            "x_position": xyz[0],
            "y_position": xyz[1],
            "z_position": xyz[2],
            "yaw": yaw_of_quat(d.qpos[3:7]) if yaw is None else yaw,
            "action_clipped": clipped,
            "diverged": False,
            "is_success": False,
            "motor_temperature": readings[MOTOR.temperature],
            "motor_power_mech": readings[MOTOR.power_mech],
            "motor_power_elec": readings[MOTOR.power_elec],
            "motor_load": readings[MOTOR.load],
            "wheel_normal_force": self._wheel_force.copy(),
            "trunk_angular_velocity": self._qvel[3:6].copy(),
        }

    # ------------------------------------------------------------------ rendering
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode= to gymnasium.make")
            return None
        if self._renderer is not None:
            return self._frame()
        from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

        backend = _pick_gl_backend(self.render_mode)
        cam, camera_id, camera_name, vopt = self._camera
        renderer = MujocoRenderer(self.model, self.data, cam, self.width, self.height,
                                  camera_id=camera_id, camera_name=camera_name, visual_options=vopt)
        self._renderer = renderer
        try:  # the GL context is made on the first frame
            return self._frame()
        except Exception as e:  # noqa: BLE001 - GL failures come as FatalError, RuntimeError, ImportError...
            self._renderer = None
            raise RuntimeError(
                f"render(): no OpenGL context with MUJOCO_GL={backend!r} ({type(e).__name__}: {e}). Set MUJOCO_GL "
                "before the first render: egl (headless, a GPU driver's libEGL), osmesa (headless, software "
                "libOSMesa) or glfw (a display); render_mode='human' needs a display") from e

    def _frame(self):
        """One frame. Gymnasium's renderer turns its default camera into a free one at every frame
        (a tracking ``type`` in the camera config is overwritten), so a tracking config would look
        at the scene's centre for ever: here the free camera is moved onto the tracked body's
        subtree centre of mass, where MuJoCo's tracking camera looks."""
        cam, camera_id, camera_name, _ = self._camera
        if cam.get("type") == mujoco.mjtCamera.mjCAMERA_TRACKING and camera_id in (None, -1) and camera_name is None:
            viewer = self._renderer._get_viewer(self.render_mode)  # made on demand, one per mode
            viewer.cam.lookat[:] = self.data.subtree_com[cam["trackbodyid"]]
        return self._renderer.render(self.render_mode)

    # ------------------------------------------------------------------ copies
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        # views into MjData and a GL context cannot be copied; __setstate__ makes the views anew
        for key in ("_ctrl", "_qpos", "_qvel", "_sensed", "_trunk_xmat", "_warning_number", "_map_entry",
                    "_ramp_entry", "_effort_entry", "_change_entry", "_diverged_entry", "_touching_entry"):
            del state[key]
        state["_renderer"] = None
        commander = state["commander"] = copy.copy(self.commander)
        commander._bound = None  # its cached views of MjData: it rebinds to the data it is given
        commander.motors = copy.copy(self.commander.motors)
        commander.motors._bound = None  # the same for the motors
        if self._randomizer is not None:
            state["_randomizer"] = copy.copy(self._randomizer)  # re-pointed at the copy's commander below
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_views()
        if self._randomizer is not None:
            self._randomizer.robot, self._randomizer.commander = self.robot, self.commander

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ diagnostics
    def timing(self) -> dict[str, float]:
        """Wall time spent per step so far: physics (mj_step) and total, seconds."""
        n = max(self._timing["steps"], 1)
        return {"physics_s_per_step": self._timing["physics_s"] / n,
                "total_s_per_step": self._timing["total_s"] / n, "steps": self._timing["steps"]}


def _full_layout(task_parts: Mapping[str, int], size: int) -> dict[str, slice]:
    """:data:`OBSERVATION_LAYOUT` followed by the task's named parts, checked to fill ``size``."""
    layout, start = dict(OBSERVATION_LAYOUT), BASE_OBS_SIZE
    for name, n in task_parts.items():
        if name in layout:
            raise TypeError(f"task observation part {name!r} repeats a name of the base observation")
        layout[name] = slice(start, start + n)
        start += n
    if start != size:
        raise TypeError(f"the task's observation parts {dict(task_parts)} fill {start - BASE_OBS_SIZE} values, "
                        f"command_size is {size - BASE_OBS_SIZE}")
    return layout  # a plain dict: the env pickles


def _visual_options(options: Mapping[Any, Any] | None) -> dict[int, bool]:
    """``visual_options`` checked: ``mjtVisFlag`` (or its int) -> bool."""
    checked = {}
    for flag, on in check_type("visual_options", {} if options is None else options, Mapping).items():
        if isinstance(flag, mujoco.mjtVisFlag):
            flag = int(flag)
        flag = check_int("visual_options key (an mjtVisFlag)", flag, 0, int(mujoco.mjtVisFlag.mjNVISFLAG) - 1)
        checked[flag] = check_bool(f"visual_options[{flag}]", on)
    return checked


def _pick_gl_backend(render_mode: str) -> str | None:
    """MUJOCO_GL for the first render: EGL where Linux has no display and none is set (Gymnasium's
    renderer would try GLFW first, and MuJoCo fails fatally on the context it leaves)."""
    headless = sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if headless and render_mode == "human":
        raise RuntimeError("render_mode='human' opens a window and needs a display (DISPLAY or WAYLAND_DISPLAY "
                           "is unset); use render_mode='rgb_array' on a headless machine")
    if headless and not os.environ.get("MUJOCO_GL"):
        os.environ["MUJOCO_GL"] = "egl"
    return os.environ.get("MUJOCO_GL")
