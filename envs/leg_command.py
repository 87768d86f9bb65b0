"""The leg command pipeline: attitude targets (alpha, beta) for four legs -> actuator targets.

MECHANISM.md §7. Per control step:

1. **feasible set**: the target is clipped to the joint ranges, then, if still infeasible, pulled
   back along the segment from the measured attitude until it is feasible (bisection).
2. **rate limit**: the step is shortened so the screw moves at most ``screw_speed_max`` and the
   RUPU motor at most ``drive_speed_max`` in one control period.
3. **dynamics limit**: the step is shortened until the Newton–Euler model
   (:func:`~wheelleg.envs.mechanism.inverse_dynamics`), loaded with the wheel's measured contact
   wrench and the leg-frame gravity, predicts |F| <= F_max and |M| <= M_max for the
   constant-acceleration motion that reaches the target at the end of the control period.
   F and M are affine in the step fraction, so the largest admissible fraction is solved in
   closed form.
4. **inverse kinematics** -> ctrl of the screw (l1) and RUPU (gamma = beta) position servos.

:class:`LegReport` gives, per leg, measured and commanded (alpha, beta), simulated (F, M) read
from MuJoCo's actuator forces, and model-predicted (F, M) at the measured state.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from wheelleg.envs import mechanism as mech
from wheelleg.envs.robot_model import RobotModel


class LegState(NamedTuple):
    """Measured leg state, per leg (first axis 4), in each leg's frame {A}."""

    alpha: np.ndarray
    beta: np.ndarray
    dalpha: np.ndarray
    dbeta: np.ndarray
    ddalpha: np.ndarray
    ddbeta: np.ndarray
    gravity: np.ndarray
    """(4, 3) m/s²."""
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
    """(4,) fraction of the requested step that passed the rate and dynamics limits."""
    clipped: np.ndarray
    """(4,) True where the target was outside the feasible set."""


def _admissible_fraction(c0: np.ndarray, c1: np.ndarray, limit: float) -> np.ndarray:
    """Largest s in [0, 1] with |c0 + s (c1 - c0)| <= limit (0 if even s = 0 violates)."""
    d = c1 - c0
    with np.errstate(divide="ignore", invalid="ignore"):
        s_hi = np.where(d > 0, (limit - c0) / d, np.where(d < 0, (-limit - c0) / d, np.inf))
    ok0 = np.abs(c0) <= limit
    return np.where(ok0, np.clip(s_hi, 0.0, 1.0), 0.0)


class LegCommander:
    """Turns attitude targets for the four legs into actuator targets (see the module docstring).

    Args:
        robot: the compiled robot.
        control_dt: control period, s (the environment's ``frame_skip * timestep``).
        dynamics_limit: apply step 3 (on by default).
    """

    def __init__(self, robot: RobotModel, control_dt: float, dynamics_limit: bool = True):
        self.robot = robot
        self.params = robot.params.leg
        self.act = robot.params.actuators
        self.dt = float(control_dt)
        self.dynamics_limit = dynamics_limit
        self._force = np.zeros(6)
        self._g_world = np.asarray(robot.model.opt.gravity, dtype=float)
        # kv / kp / T per servo: the set-point lead per unit of set-point change in one period
        self._lead = np.repeat([self.act.screw_kv / self.act.screw_kp / self.dt,
                                self.act.drive_kv / self.act.drive_kp / self.dt], 4)
        l1_0, _ = mech.inverse_kinematics(0.0, 0.0, self.params, check=False)
        self._ctrl_from = self._ctrl_to = np.concatenate([np.full(4, l1_0), np.zeros(4)])

    # ------------------------------------------------------------------ sensing
    def measure(self, data: mujoco.MjData) -> LegState:
        r, m = self.robot, self.robot.model
        R = data.xmat[r.base_bodies].reshape(4, 3, 3)  # leg frame {A} -> world
        g = np.einsum("lji,j->li", R, self._g_world)
        f = np.zeros((4, 3))
        n = np.zeros((4, 3))
        P = data.site_xpos[r.site_p]
        for i in range(data.ncon):
            con = data.contact[i]
            for sign, geom in ((-1.0, con.geom1), (1.0, con.geom2)):
                hit = np.nonzero(r.wheel_geoms == geom)[0]
                if hit.size:
                    mujoco.mj_contactForce(m, data, i, self._force)
                    # contact frame rows: normal, tangents; the force acts on geom2, minus on geom1
                    fw = sign * (con.frame.reshape(3, 3).T @ self._force[:3])
                    leg = hit[0]
                    f[leg] += fw
                    n[leg] += np.cross(con.pos - P[leg], fw)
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
    def clamp_to_feasible(self, alpha, beta, anchor_alpha, anchor_beta, iterations: int = 12):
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
        """Rate and dynamics limits on the step from the measured to the target attitude.

        The set-point moves at constant velocity ``step / T`` through the control period; the
        leg's velocity changes to it in one period, ``acc = (step / T - v) / T``. Returns the
        commanded attitude, the step fraction and the predicted (F, M) at the measured state.
        """
        p, act, T = self.params, self.act, self.dt
        da, db = alpha_t - s.alpha, beta_t - s.beta
        l1_now, _ = mech.inverse_kinematics(s.alpha, s.beta, p, check=False)
        l1_t, _ = mech.inverse_kinematics(alpha_t, beta_t, p, check=False)
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.minimum(1.0, np.minimum(act.screw_speed_max * T / np.abs(l1_t - l1_now),
                                              act.drive_speed_max * T / np.abs(db)))
        frac = np.nan_to_num(frac, nan=1.0)
        # one batched call: rows 0-3 no step, 4-7 the rate-limited step, 8-11 the measured motion
        acc = lambda x, v: (x / T - v) / T  # noqa: E731
        three = lambda x: np.concatenate([x, x, x])  # noqa: E731
        dda = np.concatenate([acc(0.0, s.dalpha), acc(frac * da, s.dalpha), s.ddalpha])
        ddb = np.concatenate([acc(0.0, s.dbeta), acc(frac * db, s.dbeta), s.ddbeta])
        w = mech.inverse_dynamics(three(s.alpha), three(s.beta), three(s.dalpha), three(s.dbeta), dda, ddb, p,
                                  f_ext=three(s.f_ext), n_ext=three(s.n_ext), gravity=three(s.gravity),
                                  check=False)
        if self.dynamics_limit:
            sF = _admissible_fraction(w.F[:4], w.F[4:8], act.screw_force_max)
            sM = _admissible_fraction(w.M[:4], w.M[4:8], act.drive_torque_max)
            frac = frac * np.minimum(sF, sM)
        predicted = np.stack([w.F[8:], w.M[8:]], axis=-1)
        return s.alpha + frac * da, s.beta + frac * db, frac, predicted

    # ------------------------------------------------------------------ the pipeline
    def reset(self, data: mujoco.MjData) -> None:
        """Start the set-point ramps from the servos' current ctrl (call after a state reset)."""
        r = self.robot
        self._ctrl_to = np.concatenate([data.ctrl[r.act_screw], data.ctrl[r.act_drive]])

    def command(self, data: mujoco.MjData, alpha_target, beta_target) -> LegReport:
        """Run the pipeline for targets (4,) rad; the servo set-points go to :meth:`apply`.

        The screw and RUPU set-points are ramped from their current values to the new ones over
        the control period (call :meth:`apply` before each physics substep), so the position
        servos track a moving set-point instead of a jump.
        """
        alpha_target = np.broadcast_to(np.asarray(alpha_target, float), (4,))
        beta_target = np.broadcast_to(np.asarray(beta_target, float), (4,))
        s = self.measure(data)
        a_t, b_t, clipped = self.clamp_to_feasible(alpha_target, beta_target, s.alpha, s.beta)
        a_c, b_c, frac, predicted = self.limit_step(s, a_t, b_t)
        l1, gamma = mech.inverse_kinematics(a_c, b_c, self.params, check=False)
        r = self.robot
        self._ctrl_from = self._ctrl_to  # the previous set-point, without its lead
        self._ctrl_to = np.concatenate([l1, gamma])
        return LegReport(
            attitude=np.stack([s.alpha, s.beta], axis=-1),
            attitude_cmd=np.stack([a_c, b_c], axis=-1),
            actuator_force=np.stack([data.actuator_force[r.act_screw], data.actuator_force[r.act_drive]], axis=-1),
            actuator_force_model=predicted, step_fraction=frac, clipped=clipped,
        )

    def apply(self, data: mujoco.MjData, progress: float) -> None:
        """Write the set-points ``progress`` (0..1] of the way through the control period.

        A PD servo tracking a ramp lags it by ``kv / kp * v``; the set-point is led by that much
        (velocity feed-forward), so the servo's damping acts on the tracking error only.
        """
        r = self.robot
        delta = self._ctrl_to - self._ctrl_from
        c = self._ctrl_from + progress * delta + self._lead * delta
        data.ctrl[r.act_screw] = c[:4]
        data.ctrl[r.act_drive] = c[4:]

    def step(self, data: mujoco.MjData, alpha_target, beta_target, n_substeps: int) -> LegReport:
        """Command, then advance the physics ``n_substeps`` steps with ramped set-points."""
        report = self.command(data, alpha_target, beta_target)
        m = self.robot.model
        for k in range(1, n_substeps + 1):
            self.apply(data, k / n_substeps)
            mujoco.mj_step(m, data)
        return report
