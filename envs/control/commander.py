"""The leg command pipeline: attitude targets (alpha, beta) for four legs -> actuator targets.

MECHANISM.md §7. Per control step:

1. **feasible set**: the target is clipped to the joint ranges, then, if still infeasible, pulled
   back along the segment from the measured attitude until it is feasible (bisection).
2. **rate limit**: the leg is asked for the velocity that approaches the target with the time
   constant ``attitude_time_constant``, cut so the screw moves at most ``screw_speed_max`` and the RUPU motor at most
   ``drive_speed_max``.
3. **dynamics limit**: the acceleration to that velocity is cut back until the Newton–Euler model
   (:func:`~wheelleg.envs.mechanism.inverse_dynamics`), loaded with the wheel's measured contact
   wrench and the leg-frame gravity, predicts |F| <= F_max and |M| <= M_max. F and M are affine
   in the acceleration, so the largest admissible fraction is solved in closed form; the
   commanded attitude is where that motion is at the end of the period.
4. **inverse kinematics** -> ctrl of the screw (l1) and RUPU (gamma = beta) position servos.

:class:`LegReport` gives, per leg, measured and commanded (alpha, beta), simulated (F, M) read
from MuJoCo's actuator forces, and model-predicted (F, M) at the measured state.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from wheelleg.envs.control import kernel as leg_kernel
from wheelleg.envs import mechanism as mech
from wheelleg.envs.robot.model import RobotModel


class LegState(NamedTuple):
    """Measured leg state, per leg (first axis 4), in each leg's frame {A}."""

    alpha: np.ndarray
    beta: np.ndarray
    dalpha: np.ndarray
    dbeta: np.ndarray
    ddalpha: np.ndarray
    ddbeta: np.ndarray
    gravity: np.ndarray
    """(4, 3) m/s²: gravity in each leg frame. The model is of a leg on a fixed base: the trunk's
    own acceleration and rotation are left out (feeding the hip's measured acceleration in, which
    spikes in wheel impacts, lowered a trained policy's 0.18 m climb rate from 8 to 7 in 10)."""
    f_ext: np.ndarray
    """(4, 3) N: ground contact force on the wheel, acting at P."""
    n_ext: np.ndarray
    """(4, 3) N·m: contact moment about P plus the wheel drive's reaction on the platform."""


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


def _admissible_fraction(c0: np.ndarray, c1: np.ndarray, limit: float) -> np.ndarray:
    """Largest s in [0, 1] with |c0 + s (c1 - c0)| <= limit.

    Where even s = 0 violates the limit, the s in [0, 1] that comes closest to it.
    """
    d = c1 - c0
    with np.errstate(divide="ignore", invalid="ignore"):
        s_hi = np.where(d > 0, (limit - c0) / d, np.where(d < 0, (-limit - c0) / d, np.inf))
        s_best = np.where(d != 0, -c0 / d, 0.0)
    return np.clip(np.where(np.abs(c0) <= limit, s_hi, s_best), 0.0, 1.0)


def _four(x) -> np.ndarray:
    """A scalar or 4 values as a contiguous float64 array of 4."""
    a = np.asarray(x, dtype=float)
    if a.shape != (4,) or not a.flags.c_contiguous:
        a = np.array(np.broadcast_to(a, (4,)))
    return a


class LegCommander:
    """Turns attitude targets for the four legs into actuator targets (see the module docstring).

    Args:
        robot: the compiled robot.
        control_dt: control period, s (the environment's ``frame_skip * timestep``).
        dynamics_limit: apply step 3 (on by default).
        max_lag: rad, how far the reference attitude may run ahead of the measured one.
        compiled: run each control step through the compiled kernel of
            :mod:`~wheelleg.envs.control.kernel` (default); False runs the numpy methods below
            (:meth:`measure`, :meth:`clamp_to_feasible`, :meth:`limit_step`), the same algorithm
            written step by step, which the kernel is tested against.

    Call :meth:`reset` after every state reset, then :meth:`step` (or :meth:`command` and
    :meth:`advance`) once per control period.
    """

    CLAMP_ITERATIONS = 12
    """Bisection steps of the feasible-set clamp (2^-12 of the way back to the reference)."""

    def __init__(self, robot: RobotModel, control_dt: float, dynamics_limit: bool = True, max_lag: float = 0.15,
                 compiled: bool = True):
        self.robot = robot
        self.compiled = bool(compiled)
        self.max_lag = max_lag
        self.params = robot.params.leg
        self.act = robot.params.actuators
        self.dt = float(control_dt)
        self.dynamics_limit = dynamics_limit
        self._wheel_root = robot.model.body_rootid[robot.wheel_bodies]
        self._g_world = np.asarray(robot.model.opt.gravity, dtype=float)
        # kv / kp / T per servo: the set-point lead per unit of set-point change in one period
        self._lead = np.repeat([self.act.screw_kv / self.act.screw_kp / self.dt,
                                self.act.drive_kv / self.act.drive_kp / self.dt], 4)
        self._kernel_constants = leg_kernel.constants(self.params, self.act, self.dt, max_lag, dynamics_limit,
                                                      self._g_world)
        self._kernel_indices = leg_kernel.indices(robot)
        l1_0, _ = mech.inverse_kinematics(0.0, 0.0, self.params, check=False)
        self._ctrl_from = self._ctrl_to = np.concatenate([np.full(4, l1_0), np.zeros(4)])
        # set-point (data.act) and rate (data.ctrl) addresses of the eight servos, screws first
        self._setpoint_adr = np.concatenate([robot.setpoint_screw, robot.setpoint_drive]).astype(np.int64)
        self._rate_adr = np.concatenate([robot.act_screw, robot.act_drive]).astype(np.int64)
        self._bound = None  # (data, its arrays the kernel reads): MjData hands out a new view per access

    def _views(self, data: mujoco.MjData) -> tuple:
        if self._bound is None or self._bound[0] is not data:
            self._bound = (data, (data.xmat, data.cfrc_ext, data.site_xpos, data.subtree_com, data.qfrc_actuator,
                                  data.qfrc_passive, data.qpos, data.qvel, data.qacc, data.actuator_force),
                           (data.act, data.ctrl))
        return self._bound

    # ------------------------------------------------------------------ sensing
    def measure(self, data: mujoco.MjData) -> LegState:
        r, m = self.robot, self.robot.model
        R = data.xmat[r.base_bodies].reshape(4, 3, 3)  # leg frame {A} -> world
        g = np.einsum("lji,j->li", R, self._g_world)
        # the ground's wrench on each wheel: MuJoCo's external force on the body (contacts), given
        # at the subtree centre of mass of its tree, moved to the wheel centre P
        mujoco.mj_rnePostConstraint(m, data)
        cf = data.cfrc_ext[r.wheel_bodies]
        P = data.site_xpos[r.site_p]
        f = cf[:, 3:]
        n = cf[:, :3] + np.cross(data.subtree_com[self._wheel_root] - P, f)
        # the wheel drive's torque on the wheel reacts on the platform about the platform z axis
        tau = data.qfrc_actuator[r.dof_wheel] + data.qfrc_passive[r.dof_wheel]
        ez = data.xmat[r.platform_bodies].reshape(4, 3, 3)[:, :, 2]
        n -= tau[:, None] * ez
        f = np.einsum("lji,lj->li", R, f)
        n = np.einsum("lji,lj->li", R, n)
        q, v, a = data.qpos, data.qvel, data.qacc
        return LegState(q[r.qpos_alpha].copy(), q[r.qpos_beta].copy(), v[r.dof_alpha].copy(),
                        v[r.dof_beta].copy(), a[r.dof_alpha].copy(), a[r.dof_beta].copy(), g, f, n)

    # ------------------------------------------------------------------ limits
    def clamp_to_feasible(self, alpha, beta, anchor_alpha, anchor_beta, iterations: int = CLAMP_ITERATIONS):
        """Targets clipped into the joint ranges, then pulled back towards the anchor until feasible."""
        p = self.params
        a = np.clip(alpha, *p.alpha_limits)
        b = np.clip(beta, *p.beta_limits)
        ok = mech.feasibility(a, b, p).ok
        clipped = ~ok | (a != alpha) | (b != beta)
        if ok.all():
            return a, b, clipped
        a0 = np.where(ok, a, anchor_alpha)
        b0 = np.where(ok, b, anchor_beta)
        anchor_ok = mech.feasibility(a0, b0, p).ok
        lo, hi = np.zeros(a.shape), np.ones(a.shape)
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            good = mech.feasibility(a0 + mid * (a - a0), b0 + mid * (b - b0), p).ok
            lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
        a_out = np.where(ok, a, np.where(anchor_ok, a0 + lo * (a - a0), a0))
        b_out = np.where(ok, b, np.where(anchor_ok, b0 + lo * (b - b0), b0))
        return a_out, b_out, clipped

    def limit_step(self, s: LegState, alpha_t, beta_t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance the reference attitude one control period T towards the target, within limits.

        The reference (attitude, rate) is a filter of the target, not anchored on the measured
        attitude (an outer loop on the lagging measurement would ring). It is asked for the rate
        ``(target - reference) / attitude_time_constant``, cut to the screw and RUPU speed limits;
        the acceleration that changes the reference rate to it within T is then scaled by the
        largest fraction in [0, 1] for which the Newton–Euler model at the measured attitude, with
        the measured loads, predicts |F| <= F_max and |M| <= M_max (fraction 0: the reference
        coasts). The reference is kept within ``max_lag`` of the measured attitude, so a blocked
        leg does not wind it up. Returns the new reference attitude, the fraction, and the
        predicted (F, M) at the measured state.
        """
        p, act, T = self.params, self.act, self.dt
        q_a, q_b, v_a, v_b = self._ref
        da, db = alpha_t - q_a, beta_t - q_b
        l1_now = mech.chain_length(q_a, q_b, p)
        l1_t = mech.chain_length(alpha_t, beta_t, p)
        tau = max(act.attitude_time_constant, T)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            rate = np.minimum(1.0, np.minimum(act.screw_speed_max * tau / np.abs(l1_t - l1_now),
                                              act.drive_speed_max * tau / np.abs(db)))
        rate = np.nan_to_num(rate, nan=1.0)
        acc_a = (rate * da / tau - v_a) / T
        acc_b = (rate * db / tau - v_b) / T
        # one batched call: rows 0-3 coasting, 4-7 the full acceleration, 8-11 the measured motion,
        # 12-15 coasting without the wheel load (F and M are affine in acceleration and load)
        four = lambda x: np.concatenate([x, x, x, x])  # noqa: E731
        zero, zero3 = np.zeros(4), np.zeros((4, 3))
        w = mech.inverse_dynamics(four(s.alpha), four(s.beta), np.concatenate([v_a, v_a, s.dalpha, v_a]),
                                  np.concatenate([v_b, v_b, s.dbeta, v_b]),
                                  np.concatenate([zero, acc_a, s.ddalpha, zero]),
                                  np.concatenate([zero, acc_b, s.ddbeta, zero]), p,
                                  f_ext=np.concatenate([s.f_ext, s.f_ext, s.f_ext, zero3]),
                                  n_ext=np.concatenate([s.n_ext, s.n_ext, s.n_ext, zero3]),
                                  gravity=four(s.gravity), check=False)
        frac = np.ones(4)
        if self.dynamics_limit:
            frac = np.minimum(_admissible_fraction(w.F[:4], w.F[4:8], act.screw_force_max),
                              _admissible_fraction(w.M[:4], w.M[4:8], act.drive_torque_max))
        acc_a, acc_b = frac * acc_a, frac * acc_b
        # the servos' feed-forward: the model's efforts for the reference motion, without the wheel
        # load (feeding the measured load forward would close a loop with no restoring force)
        self._feedforward = (w.F[12:] + frac * (w.F[4:8] - w.F[:4]), w.M[12:] + frac * (w.M[4:8] - w.M[:4]))
        q_a = q_a + v_a * T + 0.5 * acc_a * T * T
        q_b = q_b + v_b * T + 0.5 * acc_b * T * T
        v_a, v_b = v_a + acc_a * T, v_b + acc_b * T
        # anti-windup: a leg held back (wheel against an obstacle) drags its reference along
        lag = self.max_lag
        q_a_c = np.clip(q_a, s.alpha - lag, s.alpha + lag)
        q_b_c = np.clip(q_b, s.beta - lag, s.beta + lag)
        v_a = np.where(q_a_c != q_a, 0.0, v_a)
        v_b = np.where(q_b_c != q_b, 0.0, v_b)
        self._ref = np.array([q_a_c, q_b_c, v_a, v_b])
        return q_a_c, q_b_c, frac, np.stack([w.F[8:12], w.M[8:12]], axis=-1)

    @property
    def reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The reference (alpha, beta, alpha rate, beta rate), each (4,), rad and rad/s."""
        return tuple(x.copy() for x in self._ref)

    # ------------------------------------------------------------------ the pipeline
    def reset(self, data: mujoco.MjData) -> None:
        """Start the reference and the set-point ramps from the current state (after a state reset)."""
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
        if self.compiled:
            return self._command_compiled(data, alpha_target, beta_target)
        s = self.measure(data)
        a_t, b_t, clipped = self.clamp_to_feasible(alpha_target, beta_target, self._ref[0], self._ref[1])
        a_c, b_c, frac, predicted = self.limit_step(s, a_t, b_t)
        l1, gamma = mech.chain_length(a_c, b_c, self.params), b_c
        r = self.robot
        self._ctrl_from = self._ctrl_to  # the previous set-point, without its lead
        F_ff, M_ff = self._feedforward
        self._ctrl_to = np.concatenate([l1 + F_ff / self.act.screw_kp, gamma + M_ff / self.act.drive_kp])
        return LegReport(
            attitude=np.stack([s.alpha, s.beta], axis=-1),
            attitude_cmd=np.stack([a_c, b_c], axis=-1),
            actuator_force=np.stack([data.actuator_force[r.act_screw], data.actuator_force[r.act_drive]], axis=-1),
            actuator_force_model=predicted, step_fraction=frac, clipped=clipped,
        )

    def _command_compiled(self, data: mujoco.MjData, alpha_target, beta_target) -> LegReport:
        k = leg_kernel
        mujoco.mj_rnePostConstraint(self.robot.model, data)  # fills cfrc_ext, the wheel loads
        out = np.empty((4, k.N_OUT))
        if not k.command_kernel(self._kernel_constants, self.params._float_constants, self._kernel_indices,
                                *self._views(data)[1], alpha_target, beta_target,
                                self._ref, out, self.CLAMP_ITERATIONS):
            raise ValueError("leg pose is singular for the dynamics (B1 force not determined)")
        self._ctrl_from = self._ctrl_to
        self._ctrl_to = np.concatenate([out[:, k.OUT_CTRL_SCREW], out[:, k.OUT_CTRL_DRIVE]])
        return LegReport(
            attitude=out[:, k.OUT_ALPHA:k.OUT_BETA + 1], attitude_cmd=out[:, k.OUT_ALPHA_CMD:k.OUT_BETA_CMD + 1],
            actuator_force=out[:, k.OUT_F_SIM:k.OUT_M_SIM + 1],
            actuator_force_model=out[:, k.OUT_F_MODEL:k.OUT_M_MODEL + 1],
            step_fraction=out[:, k.OUT_FRACTION], clipped=out[:, k.OUT_CLIPPED] != 0.0,
        )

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
        act, ctrl = self._views(data)[2]
        leg_kernel.ramp_setpoints(act, ctrl, self._setpoint_adr, self._rate_adr, self._ctrl_from, self._ctrl_to,
                                  self._lead, n_substeps * self.robot.model.opt.timestep)

    def step(self, data: mujoco.MjData, alpha_target, beta_target, n_substeps: int) -> LegReport:
        """Command, then advance the physics ``n_substeps`` steps with ramped set-points."""
        report = self.command(data, alpha_target, beta_target)
        self.advance(data, n_substeps)
        return report

    def advance(self, data: mujoco.MjData, n_substeps: int) -> None:
        """Advance the physics one control period in ``n_substeps`` steps, ramping the set-points."""
        self.start_period(data, n_substeps)
        mujoco.mj_step(self.robot.model, data, nstep=n_substeps)
