"""The leg command pipeline: attitude targets (alpha, beta) for four legs -> actuator targets.

docs/mechanism.md §7. Per control step, for the four legs in one compiled call
(:mod:`~wheelleg.envs.control.kernel`):

1. **feasible set**: the target is clipped to the joint ranges, then, if still infeasible, pulled
   back along the segment from the measured attitude until it is feasible (bisection).
2. **rate limit**: the leg is asked for the velocity that approaches the target with the time
   constant ``attitude_time_constant``, cut so the screw moves at most ``screw_speed_max`` and the RUPU motor at most
   ``drive_speed_max``.
3. **dynamics limit**: the acceleration to that velocity is cut back until the Newton–Euler model
   (:func:`~wheelleg.envs.mechanism.inverse_dynamics`, the same compiled equations), loaded with the wheel's measured contact
   wrench and the leg-frame gravity, predicts screw force F and RUPU torque M inside the motors'
   envelope (:mod:`~wheelleg.envs.robot.motors`: the force each motor can give at its temperature,
   at both its current and its planned speed). F and M are affine in the acceleration, so the
   largest admissible fraction is solved in closed form; the commanded attitude is where that
   motion is at the end of the period.
4. **inverse kinematics** -> ctrl of the screw (l1) and RUPU (gamma = beta) position servos.

:class:`LegReport` gives, per leg, measured and commanded (alpha, beta), simulated (F, M) read
from MuJoCo's actuator forces, and model-predicted (F, M) at the measured state.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from wheelleg.envs.compiled import entry_point
from wheelleg.envs.control import kernel as leg_kernel
from wheelleg.envs import mechanism as mech
from wheelleg.envs.robot.model import RobotModel
from wheelleg.envs.robot.motors import MotorBank


class LegReport(NamedTuple):
    """What the pipeline reports each control step; arrays (4, 2) = per leg (alpha, beta) or (F, M)."""

    attitude: np.ndarray
    """Measured (alpha, beta), rad."""
    attitude_cmd: np.ndarray
    """Commanded (alpha, beta) after all limits, rad."""
    actuator_force: np.ndarray
    """Simulated (F, M) from MuJoCo's actuators, N and N·m."""
    actuator_force_model: np.ndarray
    """Model-predicted (F, M) at the measured state, accelerations and loads, N and N·m."""
    step_fraction: np.ndarray
    """(4,) fraction of the requested (rate-limited) acceleration that passed the dynamics limit."""
    clipped: np.ndarray
    """(4,) True where the target was outside the feasible set."""


def _pair(first: str, second: str) -> slice:
    a, b = getattr(leg_kernel.OUT, first), getattr(leg_kernel.OUT, second)
    assert b == a + 1, f"kernel outputs {first} and {second} must be neighbours"
    return slice(a, b + 1)


_PAIRS = {"attitude": _pair("alpha", "beta"), "attitude_cmd": _pair("alpha_cmd", "beta_cmd"),
          "actuator_force": _pair("F_sim", "M_sim"), "actuator_force_model": _pair("F_model", "M_model")}
"""The kernel's output columns that form each (4, 2) field of :class:`LegReport`."""


def _four(x) -> np.ndarray:
    """A scalar or 4 values as a contiguous float64 array of 4."""
    if (type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (4,) and x.flags.c_contiguous
            and x.flags.writeable):
        return x  # the environment's own arrays, every step: no conversion to pay for
    a = np.asarray(x, dtype=float)
    if a.shape != (4,) or not a.flags.c_contiguous or not a.flags.writeable:  # the one type the kernel's entry takes
        a = np.array(np.broadcast_to(a, (4,)))
    return a


class LegCommander:
    """Turns attitude targets for the four legs into actuator targets (see the module docstring).

    Args:
        robot: the compiled robot.
        control_dt: control period, s (the environment's ``frame_skip * timestep``).
        dynamics_limit: apply step 3 (on by default).
        max_lag: rad, how far the reference attitude may run ahead of the measured one.

    Call :meth:`reset` after every state reset, then :meth:`step` (or :meth:`command` and
    :meth:`advance`) once per control period.
    """

    CLAMP_ITERATIONS = 12
    """Bisection steps of the feasible-set clamp (2^-12 of the way back to the reference)."""

    def __init__(self, robot: RobotModel, control_dt: float, dynamics_limit: bool = True, max_lag: float = 0.15):
        self.robot = robot
        self.max_lag = max_lag
        self.params = robot.params.leg
        self.act = robot.params.actuators
        self.dt = float(control_dt)
        self.dynamics_limit = dynamics_limit
        self._g_world = np.asarray(robot.model.opt.gravity, dtype=float)
        # kv / kp / T per servo: the set-point lead per unit of set-point change in one period
        self._lead = np.repeat([self.act.screw_kv / self.act.screw_kp / self.dt,
                                self.act.drive_kv / self.act.drive_kp / self.dt], 4)
        self._kernel_constants = leg_kernel.constants(self.act, self.dt, max_lag, dynamics_limit, self._g_world)
        self._kernel_indices = robot.leg_indices
        l1_0, _ = mech.inverse_kinematics(0.0, 0.0, self.params, check=False)
        self._ctrl_from = self._ctrl_to = np.concatenate([np.full(4, l1_0), np.zeros(4)])
        # set-point (data.act) and rate (data.ctrl) addresses of the eight servos, screws first
        self._setpoint_adr = np.concatenate([robot.setpoint_screw, robot.setpoint_drive]).astype(np.int64)
        self._rate_adr = np.concatenate([robot.act_screw, robot.act_drive]).astype(np.int64)
        width = len(leg_kernel.OUTPUT_FIELDS)  # the kernel's (4, width) output, row-major
        self._ctrl_index = np.concatenate([np.arange(4) * width + leg_kernel.OUT.ctrl_screw,
                                           np.arange(4) * width + leg_kernel.OUT.ctrl_drive])
        self._bound = None  # (data, its arrays the kernel reads): MjData hands out a new view per access
        self.motors = MotorBank(robot, peak_sensors=robot.wheel_force_sensors)
        """The ten motors: their envelope inside every physics substep (:meth:`advance`), their
        temperatures; its ``peaks``: each wheel's largest normal force over the last period's substeps, N."""

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_bound"] = None  # views of one MjData and a compiled entry point: a copy binds its own
        return state

    def _views(self, data: mujoco.MjData) -> tuple:
        """(data, the kernel's MjViews, (act, ctrl), the entry points of the command kernel and of
        the set-point ramps), bound once per MjData."""
        if self._bound is None or self._bound[0] is not data:
            views = leg_kernel.MjViews(**{name: getattr(data, name) for name in leg_kernel.MjViews._fields})
            # the command kernel's arguments keep their types (the targets through _four, the
            # reference as reset() makes it): its entry point skips the typing of its named tuple
            # of ten views and its records, 2.7 of its 8.7 µs a call
            command = entry_point(leg_kernel.command_kernel, self._kernel_constants, self.params.record,
                                  self._kernel_indices, views, self.motors.table, self.motors.state, np.zeros(4),
                                  np.zeros(4), np.zeros((4, 4)), np.empty((4, len(leg_kernel.OUTPUT_FIELDS))),
                                  self.CLAMP_ITERATIONS)
            act, ctrl = data.act, data.ctrl
            ramp = entry_point(leg_kernel.ramp_setpoints, act, ctrl, self._setpoint_adr, self._rate_adr,
                               self._ctrl_from, self._ctrl_to, self._lead, 0.0)
            self._bound = (data, views, (act, ctrl), command, ramp)
        return self._bound

    @property
    def reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The reference (alpha, beta, alpha rate, beta rate), each (4,), rad and rad/s."""
        return tuple(x.copy() for x in self._ref)

    # ------------------------------------------------------------------ the pipeline
    def reset(self, data: mujoco.MjData, motor_temperature=None) -> None:
        """Start the reference and the set-point ramps from the current state (after a state reset);
        the motor windings at ``motor_temperature`` (°C; default ambient)."""
        self.motors.reset(motor_temperature)
        r = self.robot
        self._ctrl_to = np.concatenate([data.act[r.setpoint_screw], data.act[r.setpoint_drive]])
        q, v = data.qpos, data.qvel
        self._ref = np.array([q[r.qpos_alpha], q[r.qpos_beta], v[r.dof_alpha], v[r.dof_beta]])

    def command(self, data: mujoco.MjData, alpha_target, beta_target) -> LegReport:
        """Run the pipeline for targets (4,) rad; the servo set-points go to :meth:`advance`.

        The screw and RUPU set-points are ramped from their current values to the new ones over
        the control period (:meth:`advance`, or :meth:`start_period` before stepping the physics
        yourself), so the position servos track a moving set-point instead of a jump.
        """
        alpha_target, beta_target = _four(alpha_target), _four(beta_target)
        mujoco.mj_rnePostConstraint(self.robot.model, data)  # fills cfrc_ext, the wheel loads
        k = leg_kernel
        out = np.empty((4, len(k.OUTPUT_FIELDS)))
        _, views, _, command_kernel, _ = self._views(data)
        if not command_kernel(self._kernel_constants, self.params.record, self._kernel_indices, views,
                              self.motors.table, self.motors.state, alpha_target, beta_target, self._ref, out,
                              self.CLAMP_ITERATIONS):
            raise ValueError("leg pose is singular for the dynamics (B1 force not determined)")
        c = k.OUT
        self._ctrl_from = self._ctrl_to  # the previous set-point, without its lead
        self._ctrl_to = out.ravel()[self._ctrl_index]  # screws, then drives
        return LegReport(attitude=out[:, _PAIRS["attitude"]], attitude_cmd=out[:, _PAIRS["attitude_cmd"]],
                         actuator_force=out[:, _PAIRS["actuator_force"]],
                         actuator_force_model=out[:, _PAIRS["actuator_force_model"]],
                         step_fraction=out[:, c.fraction], clipped=out[:, c.clipped] != 0.0)

    def start_period(self, data: mujoco.MjData, n_substeps: int) -> None:
        """Set up the servo set-point ramps for the next ``n_substeps`` physics steps.

        The set-points (``data.act``) ramp from their previous values to the new ones
        (:meth:`command`) at a constant rate (``data.ctrl``), which MuJoCo integrates. A PD
        servo tracking a ramp lags it by ``kv / kp * v``; the set-point is led by that much
        (velocity feed-forward), so the servo's damping acts on the tracking error only. The
        set-points also carry the Newton–Euler effort of the reference motion without the wheel
        load, ``F / kp`` and ``M / kp`` (effort feed-forward): at zero tracking error the servos push
        what the leg's own gravity and inertia need; the wheel load is taken by the servo stiffness.
        """
        _, _, (act, ctrl), _, ramp_setpoints = self._views(data)
        ramp_setpoints(act, ctrl, self._setpoint_adr, self._rate_adr, self._ctrl_from, self._ctrl_to,
                       self._lead, n_substeps * self.robot.model.opt.timestep)

    def step(self, data: mujoco.MjData, alpha_target, beta_target, n_substeps: int) -> LegReport:
        """Command, then advance the physics ``n_substeps`` steps with ramped set-points."""
        report = self.command(data, alpha_target, beta_target)
        self.advance(data, n_substeps)
        return report

    def advance(self, data: mujoco.MjData, n_substeps: int, latency: int = 0, hold_ctrl=None) -> None:
        """Advance the physics one control period in ``n_substeps`` steps, ramping the set-points.

        ``latency`` (substeps, 0 to ``n_substeps``): the new command arrives that late. Until then
        the last period's command goes on: its set-point ramps run on at their rates (a ramp spans
        one period from its command's arrival, so it ends just as the new one arrives) and the
        actuators in ``hold_ctrl`` (a dict of actuator id -> ctrl, e.g. the differentials' previous
        speeds) keep those values. Then the new ramps start, each again over a whole period, into
        the next period's first ``latency`` substeps. So every command acts exactly ``latency``
        substeps later than without latency, up to a whole period (``latency = n_substeps``)."""
        if latency:
            if latency > n_substeps:
                raise ValueError(f"latency = {latency} substeps is more than the period's {n_substeps}")
            ctrl = self._views(data)[2][1]
            new = {a: float(ctrl[a]) for a in (hold_ctrl or {})}
            for a, value in (hold_ctrl or {}).items():
                ctrl[a] = value
            self.motors.step(data, latency)  # the previous ramps' rates are still in ctrl
            for a, value in new.items():
                ctrl[a] = value
            self.start_period(data, n_substeps)
            if latency < n_substeps:
                self.motors.step(data, n_substeps - latency, continue_period=True)
            return
        self.start_period(data, n_substeps)
        self.motors.step(data, n_substeps)
