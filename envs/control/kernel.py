"""The leg command pipeline of one control step, compiled (numba): sensing, feasible-set clamp,
rate and Newton–Euler limits, feed-forward and inverse kinematics for the four legs in one call.

:class:`~wheelleg.envs.control.commander.LegCommander` calls it; the algorithm is described there
and in docs/mechanism.md §7. The leg's equations (chain length, feasible set, dynamics) are the
functions of :mod:`wheelleg.envs.mechanism.kernels`, called here, not copied. The four legs are
plain float loops: for four legs numpy's per-call overhead, not arithmetic, was the cost.

Every contract with the caller is named: the constants are one record (:data:`CONSTANT_FIELDS`),
the MjData addresses one record per leg (``RobotModel.leg_indices``), the MjData arrays one
:class:`MjViews` tuple, and the results one row per leg, its columns named by :data:`OUT`.
The kernel is compiled on first use and cached on disk (``__pycache__``); later processes load it.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from wheelleg.envs import compiled
from wheelleg.envs.compiled import kernel
from wheelleg.envs.mechanism import kernels as _mechanism_kernels
from wheelleg.envs.mechanism.kernels import chain_length, is_feasible, wrench
from wheelleg.envs.robot import motors as _motors
from wheelleg.envs.robot.motors import STATE, force_bounds, joint_speed

compiled.drop_stale_cache(__file__, _mechanism_kernels.__file__, _motors.__file__)

CONSTANT_FIELDS = ("tau", "screw_speed_max", "drive_speed_max", "period",
                   "max_lag", "screw_kp", "drive_kp", "dynamics_limit", "gx", "gy", "gz")
"""The pipeline's constants (see :func:`constants`)."""
CONSTANT_DTYPE = np.dtype([(name, np.float64) for name in CONSTANT_FIELDS])

OUTPUT_FIELDS = ("alpha", "beta", "alpha_cmd", "beta_cmd", "F_sim", "M_sim", "F_model", "M_model", "fraction",
                 "clipped", "ctrl_screw", "ctrl_drive")
"""Per leg: measured and commanded attitude (rad), simulated and model (F, M) (N, N·m), the
fraction of the requested acceleration passed (1 if unlimited), whether the target was clipped
(0/1), and the new screw (m) and RUPU (rad) servo set-points."""
OUT = namedtuple("OutputColumn", OUTPUT_FIELDS)(*range(len(OUTPUT_FIELDS)))
"""Column of each output field in the kernel's (4, len(OUTPUT_FIELDS)) float output, by name
(``OUT.alpha``; a compile-time constant inside the kernel)."""

MjViews = namedtuple("MjViews", ["xmat", "cfrc_ext", "site_xpos", "subtree_com", "qfrc_actuator", "qfrc_passive",
                                 "qpos", "qvel", "qacc", "actuator_force"])
"""The MjData arrays the kernel reads (after ``mj_rnePostConstraint``), by their MjData names."""

for _names in (CONSTANT_FIELDS, OUTPUT_FIELDS, MjViews._fields):
    assert len(set(_names)) == len(_names), f"duplicate field name in {_names}"


def constants(act, control_dt: float, max_lag: float, dynamics_limit: bool, gravity) -> np.ndarray:
    """The kernel's constants: speed limits and servo gains (``act``: ``RobotParams.actuators``),
    control period (s), the reference's allowed lag (rad), the dynamics-limit switch, world gravity
    (m/s²); a (1,) array of :data:`CONSTANT_DTYPE` (an array is cheaper to pass than a record)."""
    values = dict(tau=max(act.attitude_time_constant, control_dt), screw_speed_max=act.screw_speed_max,
                  drive_speed_max=act.drive_speed_max, period=control_dt, max_lag=max_lag,
                  screw_kp=act.screw_kp, drive_kp=act.drive_kp, dynamics_limit=1.0 if dynamics_limit else 0.0,
                  gx=gravity[0], gy=gravity[1], gz=gravity[2])
    rec = np.zeros(1, CONSTANT_DTYPE)
    for name in CONSTANT_FIELDS:
        rec[name] = values.pop(name)
    assert not values, f"constants without a field: {sorted(values)}"
    return rec


@kernel
def admissible_fraction(c0, c1, lo, hi):
    """Largest s in [0, 1] with lo <= c0 + s (c1 - c0) <= hi. Where even s = 0 is outside, the
    s in [0, 1] that comes closest to zero effort (or to the nearer bound, if zero is outside)."""
    d = c1 - c0
    if lo <= c0 <= hi:
        if d > 0.0:
            s = (hi - c0) / d
        elif d < 0.0:
            s = (lo - c0) / d
        else:
            s = 1.0
    else:
        target = min(max(0.0, lo), hi)
        s = (target - c0) / d if d != 0.0 else 0.0
    return min(max(s, 0.0), 1.0)


@kernel
def planned_bounds(motor, temperature, v_now, v_planned):
    """The force bounds (lo, hi) that hold at both the current and the planned joint speed: the
    motor's envelope over the control period."""
    lo0, hi0 = force_bounds(motor, v_now, temperature)
    lo1, hi1 = force_bounds(motor, v_planned, temperature)
    return max(lo0, lo1), min(hi0, hi1)


@kernel
def command_kernel(constants, leg_record, ix, mj, motors, motor_state, alpha_target, beta_target, ref, out,
                   iterations):
    """One control step for four legs. ``constants``: :func:`constants`; ``leg_record``: ``LegParams.record``;
    ``ix``: ``RobotModel.leg_indices``; ``mj``: :class:`MjViews`; ``motors``, ``motor_state``: the
    :class:`~wheelleg.envs.robot.motors.MotorBank`'s table and state (screw i, RUPU drive 4 + i);
    targets (4,) rad. Updates ``ref`` (rows
    alpha, beta, their rates; a column per leg) in place and fills ``out`` ((4, len(OUTPUT_FIELDS)),
    columns :data:`OUT`). Returns False if a leg's pose is singular for the dynamics."""
    c, lp = constants[0], leg_record[0]
    T = c.period
    tau = c.tau
    ok_all = True
    for i in range(4):
        x = ix[i]
        # ---- sensing: leg-frame gravity and the ground's wrench on the wheel about P
        Rm = mj.xmat[x.base_bodies]  # row-major 3x3, leg frame -> world
        gx = Rm[0] * c.gx + Rm[3] * c.gy + Rm[6] * c.gz
        gy = Rm[1] * c.gx + Rm[4] * c.gy + Rm[7] * c.gz
        gz = Rm[2] * c.gx + Rm[5] * c.gy + Rm[8] * c.gz
        # MuJoCo gives the contact wrench at the subtree centre of mass of the wheel's tree
        cf = mj.cfrc_ext[x.wheel_bodies]
        fwx, fwy, fwz = cf[3], cf[4], cf[5]
        rx = mj.subtree_com[x.wheel_roots, 0] - mj.site_xpos[x.site_p, 0]
        ry = mj.subtree_com[x.wheel_roots, 1] - mj.site_xpos[x.site_p, 1]
        rz = mj.subtree_com[x.wheel_roots, 2] - mj.site_xpos[x.site_p, 2]
        # the wheel drive's torque on the wheel reacts on the platform about the platform z axis
        tw = mj.qfrc_actuator[x.dof_wheel] + mj.qfrc_passive[x.dof_wheel]
        Pm = mj.xmat[x.platform_bodies]
        nwx = cf[0] + ry * fwz - rz * fwy - tw * Pm[2]
        nwy = cf[1] + rz * fwx - rx * fwz - tw * Pm[5]
        nwz = cf[2] + rx * fwy - ry * fwx - tw * Pm[8]
        fx = Rm[0] * fwx + Rm[3] * fwy + Rm[6] * fwz
        fy = Rm[1] * fwx + Rm[4] * fwy + Rm[7] * fwz
        fz = Rm[2] * fwx + Rm[5] * fwy + Rm[8] * fwz
        nx = Rm[0] * nwx + Rm[3] * nwy + Rm[6] * nwz
        ny = Rm[1] * nwx + Rm[4] * nwy + Rm[7] * nwz
        nz = Rm[2] * nwx + Rm[5] * nwy + Rm[8] * nwz
        s_a, s_b = mj.qpos[x.qpos_alpha], mj.qpos[x.qpos_beta]
        s_da, s_db = mj.qvel[x.dof_alpha], mj.qvel[x.dof_beta]
        s_dda, s_ddb = mj.qacc[x.dof_alpha], mj.qacc[x.dof_beta]
        q_a, q_b, v_a, v_b = ref[0, i], ref[1, i], ref[2, i], ref[3, i]

        # ---- feasible set: clip to the ranges, then pull back towards the reference
        at, bt = alpha_target[i], beta_target[i]
        a = min(max(at, lp.alpha_lo), lp.alpha_hi)
        b = min(max(bt, lp.beta_lo), lp.beta_hi)
        ok = is_feasible(a, b, lp)
        clipped = (not ok) or a != at or b != bt
        if not ok:
            if is_feasible(q_a, q_b, lp):
                lo, hi = 0.0, 1.0
                for _ in range(iterations):
                    mid = 0.5 * (lo + hi)
                    if is_feasible(q_a + mid * (a - q_a), q_b + mid * (b - q_b), lp):
                        lo = mid
                    else:
                        hi = mid
                a, b = q_a + lo * (a - q_a), q_b + lo * (b - q_b)
            else:
                a, b = q_a, q_b

        # ---- rate limit, then the Newton–Euler effort limit on the acceleration
        da, db = a - q_a, b - q_b
        dl_signed = chain_length(a, b, lp) - chain_length(q_a, q_b, lp)
        dl = abs(dl_signed)
        rate = 1.0
        if dl > 0.0:
            rate = min(rate, c.screw_speed_max * tau / dl)
        if db != 0.0:
            rate = min(rate, c.drive_speed_max * tau / abs(db))
        acc_a = (rate * da / tau - v_a) / T
        acc_b = (rate * db / tau - v_b) / T
        # F and M are affine in acceleration and load: coasting, full acceleration, the measured
        # motion, and coasting without the wheel load span all the pipeline needs
        w0 = wrench(s_a, s_b, v_a, v_b, 0.0, 0.0, gx, gy, gz, fx, fy, fz, nx, ny, nz, lp)
        w1 = wrench(s_a, s_b, v_a, v_b, acc_a, acc_b, gx, gy, gz, fx, fy, fz, nx, ny, nz, lp)
        wm = wrench(s_a, s_b, s_da, s_db, s_dda, s_ddb, gx, gy, gz, fx, fy, fz, nx, ny, nz, lp)
        wn = wrench(s_a, s_b, v_a, v_b, 0.0, 0.0, gx, gy, gz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, lp)
        for w in (w0, w1, wm, wn):
            if abs(w.det_ratio) < lp.singular_det:
                ok_all = False
        frac = 1.0
        if c.dynamics_limit != 0.0:
            # the motors' envelope at their temperature, over the speeds from now to the planned one
            ms, md = motors[i], motors[4 + i]
            F_lo, F_hi = planned_bounds(ms, motor_state[i, STATE.temperature], joint_speed(ms, mj.qvel),
                                        rate * dl_signed / tau)
            M_lo, M_hi = planned_bounds(md, motor_state[4 + i, STATE.temperature], joint_speed(md, mj.qvel),
                                        rate * db / tau)
            frac = min(admissible_fraction(w0.F, w1.F, F_lo, F_hi), admissible_fraction(w0.M, w1.M, M_lo, M_hi))
        acc_a *= frac
        acc_b *= frac
        # the servos' feed-forward: the model's efforts for the reference motion, without the wheel
        # load (feeding the measured load forward would close a loop with no restoring force)
        F_ff = wn.F + frac * (w1.F - w0.F)
        M_ff = wn.M + frac * (w1.M - w0.M)
        q_a = q_a + v_a * T + 0.5 * acc_a * T * T
        q_b = q_b + v_b * T + 0.5 * acc_b * T * T
        v_a, v_b = v_a + acc_a * T, v_b + acc_b * T
        # anti-windup: a leg held back (wheel against an obstacle) drags its reference along
        lag = c.max_lag
        q_a_c = min(max(q_a, s_a - lag), s_a + lag)
        q_b_c = min(max(q_b, s_b - lag), s_b + lag)
        if q_a_c != q_a:
            v_a = 0.0
        if q_b_c != q_b:
            v_b = 0.0
        ref[0, i], ref[1, i], ref[2, i], ref[3, i] = q_a_c, q_b_c, v_a, v_b

        # ---- inverse kinematics and the servo set-points with their effort feed-forward
        o = out[i]
        o[OUT.alpha], o[OUT.beta] = s_a, s_b
        o[OUT.alpha_cmd], o[OUT.beta_cmd] = q_a_c, q_b_c
        o[OUT.F_sim] = mj.actuator_force[x.act_screw]
        o[OUT.M_sim] = mj.actuator_force[x.act_drive]
        o[OUT.F_model], o[OUT.M_model] = wm.F, wm.M
        o[OUT.fraction] = frac
        o[OUT.clipped] = 1.0 if clipped else 0.0
        o[OUT.ctrl_screw] = chain_length(q_a_c, q_b_c, lp) + F_ff / c.screw_kp
        o[OUT.ctrl_drive] = q_b_c + M_ff / c.drive_kp
    return ok_all


@kernel
def ramp_setpoints(act, ctrl, setpoint_adr, rate_adr, ctrl_from, ctrl_to, lead, period):
    """Start each servo's set-point ramp (``LegCommander.start_period``): set-point
    ``act[setpoint_adr] = from + lead (to - from)`` (the velocity feed-forward), rate
    ``ctrl[rate_adr] = (to - from) / period`` (``period`` in s)."""
    for i in range(setpoint_adr.shape[0]):
        delta = ctrl_to[i] - ctrl_from[i]
        act[setpoint_adr[i]] = ctrl_from[i] + lead[i] * delta
        ctrl[rate_adr[i]] = delta / period
