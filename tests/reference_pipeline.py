"""An independent NumPy reference for the leg command pipeline, for the tests.

The package runs the pipeline as one compiled call (``wheelleg.envs.control.kernel``). This is the
same algorithm (docs/mechanism.md §7) written step by step on arrays, with the feasible set and
the Newton–Euler dynamics of ``reference_mechanism`` (vector-form equations that share no code
with the compiled ones), so that a test comparing the two catches a change to any one stage.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

import reference_mechanism as ref_mech
from wheelleg.envs.control.commander import LegCommander, LegReport


class _Wrench(NamedTuple):
    F: np.ndarray
    M: np.ndarray


def _inverse_dynamics(alpha, beta, da, db, dda, ddb, p, f_ext, n_ext, gravity, check=False):
    F, M, *_ = ref_mech.inverse_dynamics(alpha, beta, da, db, dda, ddb, p, f_ext=f_ext, n_ext=n_ext, gravity=gravity)
    return _Wrench(np.asarray(F), np.asarray(M))


def _chain_length(alpha, beta, p):
    return ref_mech.feasibility(alpha, beta, p)["l1"]


class _Feasible(NamedTuple):
    ok: np.ndarray


class _Mech:
    """The few mechanism calls the pipeline makes, answered by the reference equations."""

    inverse_dynamics = staticmethod(_inverse_dynamics)
    chain_length = staticmethod(_chain_length)

    @staticmethod
    def feasibility(alpha, beta, p):
        return _Feasible(ref_mech.feasibility(alpha, beta, p)["ok"])


mech = _Mech()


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


def _admissible_fraction(c0: np.ndarray, c1: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Largest s in [0, 1] with lo <= c0 + s (c1 - c0) <= hi; where even s = 0 is outside, the s
    that takes the effort towards zero (or the nearer bound, if zero is outside)."""
    d = c1 - c0
    inside = (c0 >= lo) & (c0 <= hi)
    target = np.clip(0.0, lo, hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_in = np.where(d > 0, (hi - c0) / d, np.where(d < 0, (lo - c0) / d, np.inf))
        s_out = np.where(d != 0, (target - c0) / d, 0.0)
    return np.clip(np.where(inside, s_in, s_out), 0.0, 1.0)


def envelope(motor, v, temperature):
    """(lo, hi) joint force of a DC motor at joint speed v and winding temperature, from its
    datasheet quantities: |I| <= the (derated) current limit and |R I + Kt ratio v| <= the bus voltage."""
    s = np.clip((temperature - motor.derate_start) / (motor.max_temperature - motor.derate_start), 0.0, 1.0)
    i_lim = motor.peak_current - s * (motor.peak_current - motor.rated_current)
    back_emf = motor.torque_constant * motor.ratio * np.asarray(v, float)
    i_hi = np.minimum(i_lim, (motor.bus_voltage - back_emf) / motor.resistance)
    i_lo = np.maximum(-i_lim, (-motor.bus_voltage - back_emf) / motor.resistance)
    k = motor.torque_constant * motor.ratio * motor.efficiency
    return k * i_lo, k * i_hi


def _over_period(motor, temperature, v_now, v_planned):
    lo0, hi0 = envelope(motor, v_now, temperature)
    lo1, hi1 = envelope(motor, v_planned, temperature)
    return np.maximum(lo0, lo1), np.minimum(hi0, hi1)


class ReferenceCommander:
    """The pipeline of :class:`LegCommander` on numpy arrays; shares the commander's reference
    state (``_ref``, ``_ctrl_to``) so both can run the same control step from the same state."""

    CLAMP_ITERATIONS = LegCommander.CLAMP_ITERATIONS

    def __init__(self, commander: LegCommander):
        self.commander = commander  # its motors' temperatures
        self.robot, self.params, self.act = commander.robot, commander.params, commander.act
        m = self.robot.model
        self._dof_l1 = np.array([m.jnt_dofadr[m.joint(f"{n}_l1").id] for n in self.robot.params.LEG_NAMES])
        self.dt, self.dynamics_limit, self.max_lag = commander.dt, commander.dynamics_limit, commander.max_lag
        self._wheel_root = self.robot.model.body_rootid[self.robot.wheel_bodies]
        self._g_world = np.asarray(self.robot.model.opt.gravity, dtype=float)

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
            # the motors' envelope over the speeds from now to the planned one, at their temperatures
            temperature = self.commander.motors.temperature
            F_lo, F_hi = _over_period(act.screw_motor, temperature[:4], self._qvel[self._dof_l1],
                                      rate * (l1_t - l1_now) / tau)
            M_lo, M_hi = _over_period(act.drive_motor, temperature[4:8], self._qvel[self.robot.dof_beta],
                                      rate * db / tau)
            frac = np.minimum(_admissible_fraction(w.F[:4], w.F[4:8], F_lo, F_hi),
                              _admissible_fraction(w.M[:4], w.M[4:8], M_lo, M_hi))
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

    def command(self, data: mujoco.MjData, alpha_target, beta_target) -> LegReport:
        alpha_target = np.broadcast_to(np.asarray(alpha_target, float), (4,))
        beta_target = np.broadcast_to(np.asarray(beta_target, float), (4,))
        s = self.measure(data)
        self._qvel = data.qvel.copy()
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

