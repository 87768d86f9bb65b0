"""The leg command pipeline of one control step, compiled (numba): sensing, feasible-set clamp,
rate and Newton–Euler limits, feed-forward and inverse kinematics for the four legs in one call.

:class:`~wheelleg.envs.control.commander.LegCommander` runs either this kernel (the default) or its
numpy methods (``compiled=False``), which state the same algorithm one step at a time and are the
reference the kernel is tested against (``tests/test_robot.py``). Here the four legs are plain
float loops: for four legs numpy's per-call overhead, not arithmetic, was the cost (about 0.8 ms
of a 1.1 ms environment step; ``tests/benchmarks/bench_env.py``).

The Newton–Euler rows are :func:`wheelleg.envs.mechanism._leg_float` itself, compiled.
The kernel is compiled on first use and cached on disk (``__pycache__``); later processes load it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from wheelleg.envs import mechanism as mech

_leg_float = numba.njit(cache=True)(mech._leg_float)

# layout of the float constants vector (see :func:`constants`)
(_H, _R_SMALL, _R_BIG, _L1_MIN, _L1_MAX, _A_LO, _A_HI, _B_LO, _B_HI, _TH_LO, _TH_HI, _PH_LO, _PH_HI,
 _MARGIN, _RIM_H, _WHEEL_R, _RIM_Z_MIN, _TAU, _SCREW_V, _DRIVE_V, _F_MAX, _M_MAX, _T, _LAG,
 _SCREW_KP, _DRIVE_KP, _LIMIT_ON, _GX, _GY, _GZ, _SINGULAR, _N_CONST) = range(32)

# layout of the index matrix, one row of four per quantity (see :func:`indices`)
(_I_BASE, _I_PLATFORM, _I_WHEEL, _I_ROOT, _I_SITE_P, _I_DOF_WHEEL, _I_QPOS_A, _I_QPOS_B,
 _I_DOF_A, _I_DOF_B, _I_ACT_SCREW, _I_ACT_DRIVE) = range(12)

# layout of the output matrix, one row per leg
(OUT_ALPHA, OUT_BETA, OUT_ALPHA_CMD, OUT_BETA_CMD, OUT_F_SIM, OUT_M_SIM, OUT_F_MODEL, OUT_M_MODEL,
 OUT_FRACTION, OUT_CLIPPED, OUT_CTRL_SCREW, OUT_CTRL_DRIVE, N_OUT) = range(13)


def constants(leg: mech.LegParams, act, control_dt: float, max_lag: float, dynamics_limit: bool,
              gravity) -> np.ndarray:
    """The kernel's float constants: leg geometry and limits, actuator limits, period, gravity."""
    c = np.zeros(_N_CONST)
    c[_H], c[_R_SMALL], c[_R_BIG] = leg.h, leg.r, leg.R
    c[_L1_MIN], c[_L1_MAX] = leg.l1_min, leg.l1_max
    c[_A_LO], c[_A_HI] = leg.alpha_limits
    c[_B_LO], c[_B_HI] = leg.beta_limits
    c[_TH_LO], c[_TH_HI] = leg.theta_limits
    c[_PH_LO], c[_PH_HI] = leg.phi_limits
    c[_MARGIN] = leg.transmission_margin
    c[_RIM_H] = leg.h - 0.5 * leg.wheel_width
    c[_WHEEL_R], c[_RIM_Z_MIN] = leg.wheel_radius, leg.wheel_z_min
    c[_TAU] = max(act.attitude_time_constant, control_dt)
    c[_SCREW_V], c[_DRIVE_V] = act.screw_speed_max, act.drive_speed_max
    c[_F_MAX], c[_M_MAX] = act.screw_force_max, act.drive_torque_max
    c[_T], c[_LAG] = control_dt, max_lag
    c[_SCREW_KP], c[_DRIVE_KP] = act.screw_kp, act.drive_kp
    c[_LIMIT_ON] = 1.0 if dynamics_limit else 0.0
    c[_GX:_GZ + 1] = gravity
    c[_SINGULAR] = 1e-9 * leg.h1  # as mechanism.inverse_dynamics: |det| / l1² below this is singular
    return c


def indices(robot) -> np.ndarray:
    """The kernel's index matrix (int64, rows of four) into the MjData arrays, from a RobotModel."""
    m = robot.model
    rows = [robot.base_bodies, robot.platform_bodies, robot.wheel_bodies, m.body_rootid[robot.wheel_bodies],
            robot.site_p, robot.dof_wheel, robot.qpos_alpha, robot.qpos_beta, robot.dof_alpha, robot.dof_beta,
            robot.act_screw, robot.act_drive]
    return np.ascontiguousarray(np.array([np.asarray(r, dtype=np.int64).reshape(4) for r in rows]))


@numba.njit(cache=True)
def _chain_length(a, b, c):
    h, r, R = c[_H], c[_R_SMALL], c[_R_BIG]
    return math.sqrt(h * h + r * r + R * R - 2.0 * R * (r * math.cos(a) + h * math.sin(a) * math.cos(b)))


@numba.njit(cache=True)
def _feasible(a, b, c):
    """mechanism.feasibility(...).ok for one attitude."""
    h, r, R = c[_H], c[_R_SMALL], c[_R_BIG]
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    l1 = math.sqrt(h * h + r * r + R * R - 2.0 * R * (r * ca + h * sa * cb))
    if not (c[_L1_MIN] <= l1 <= c[_L1_MAX]) or not (c[_A_LO] <= a <= c[_A_HI]) or not (c[_B_LO] <= b <= c[_B_HI]):
        return False
    dy = R - r * ca - h * sa * cb
    dz = h * ca * cb - r * sa
    theta = math.atan2(-dy, dz)
    phi = math.asin(min(max(h * sb / l1, -1.0), 1.0))
    if not (c[_TH_LO] <= theta <= c[_TH_HI]) or not (c[_PH_LO] <= phi <= c[_PH_HI]):
        return False
    gap = math.atan2(h * cb, r) - a
    if not (c[_MARGIN] <= gap <= math.pi - c[_MARGIN]):
        return False
    cos_tilt = ca * cb
    sin_tilt = math.sqrt(max(1.0 - cos_tilt * cos_tilt, 0.0))
    return c[_RIM_H] * cos_tilt - c[_WHEEL_R] * sin_tilt >= c[_RIM_Z_MIN]


@numba.njit(cache=True)
def _admissible_fraction(c0, c1, limit):
    """leg_command._admissible_fraction for one leg."""
    d = c1 - c0
    if abs(c0) <= limit:
        if d > 0.0:
            s = (limit - c0) / d
        elif d < 0.0:
            s = (-limit - c0) / d
        else:
            s = 1.0
    else:
        s = -c0 / d if d != 0.0 else 0.0
    return min(max(s, 0.0), 1.0)


@numba.njit(cache=True)
def command_kernel(c, lc, ix, xmat, cfrc_ext, site_xpos, subtree_com, qfrc_actuator, qfrc_passive,
                   qpos, qvel, qacc, actuator_force, alpha_target, beta_target, ref, out, iterations):
    """One control step for four legs; updates ``ref`` (rows alpha, beta, their rates; a column per leg) in place
    and writes ``out`` (4 x N_OUT). ``c``: :func:`constants`; ``lc``: ``LegParams._float_constants``;
    ``ix``: :func:`indices`; then the MjData arrays (after ``mj_rnePostConstraint``) and the
    targets, rad. Returns False if a leg's pose is singular for the dynamics."""
    T = c[_T]
    tau = c[_TAU]
    ok_all = True
    for i in range(4):
        # ---- sensing: leg-frame gravity and the ground's wrench on the wheel about P
        base, plat = ix[_I_BASE, i], ix[_I_PLATFORM, i]
        wb, root, sp = ix[_I_WHEEL, i], ix[_I_ROOT, i], ix[_I_SITE_P, i]
        Rm = xmat[base]  # row-major 3x3, leg frame -> world
        gx = Rm[0] * c[_GX] + Rm[3] * c[_GY] + Rm[6] * c[_GZ]
        gy = Rm[1] * c[_GX] + Rm[4] * c[_GY] + Rm[7] * c[_GZ]
        gz = Rm[2] * c[_GX] + Rm[5] * c[_GY] + Rm[8] * c[_GZ]
        fwx, fwy, fwz = cfrc_ext[wb, 3], cfrc_ext[wb, 4], cfrc_ext[wb, 5]
        rx = subtree_com[root, 0] - site_xpos[sp, 0]
        ry = subtree_com[root, 1] - site_xpos[sp, 1]
        rz = subtree_com[root, 2] - site_xpos[sp, 2]
        dof_w = ix[_I_DOF_WHEEL, i]
        tw = qfrc_actuator[dof_w] + qfrc_passive[dof_w]
        Pm = xmat[plat]
        nwx = cfrc_ext[wb, 0] + ry * fwz - rz * fwy - tw * Pm[2]
        nwy = cfrc_ext[wb, 1] + rz * fwx - rx * fwz - tw * Pm[5]
        nwz = cfrc_ext[wb, 2] + rx * fwy - ry * fwx - tw * Pm[8]
        fx = Rm[0] * fwx + Rm[3] * fwy + Rm[6] * fwz
        fy = Rm[1] * fwx + Rm[4] * fwy + Rm[7] * fwz
        fz = Rm[2] * fwx + Rm[5] * fwy + Rm[8] * fwz
        nx = Rm[0] * nwx + Rm[3] * nwy + Rm[6] * nwz
        ny = Rm[1] * nwx + Rm[4] * nwy + Rm[7] * nwz
        nz = Rm[2] * nwx + Rm[5] * nwy + Rm[8] * nwz
        s_a, s_b = qpos[ix[_I_QPOS_A, i]], qpos[ix[_I_QPOS_B, i]]
        s_da, s_db = qvel[ix[_I_DOF_A, i]], qvel[ix[_I_DOF_B, i]]
        s_dda, s_ddb = qacc[ix[_I_DOF_A, i]], qacc[ix[_I_DOF_B, i]]
        q_a, q_b, v_a, v_b = ref[0, i], ref[1, i], ref[2, i], ref[3, i]

        # ---- feasible set: clip to the ranges, then pull back towards the reference
        at, bt = alpha_target[i], beta_target[i]
        a = min(max(at, c[_A_LO]), c[_A_HI])
        b = min(max(bt, c[_B_LO]), c[_B_HI])
        ok = _feasible(a, b, c)
        clipped = (not ok) or a != at or b != bt
        if not ok:
            if _feasible(q_a, q_b, c):
                lo, hi = 0.0, 1.0
                for _ in range(iterations):
                    mid = 0.5 * (lo + hi)
                    if _feasible(q_a + mid * (a - q_a), q_b + mid * (b - q_b), c):
                        lo = mid
                    else:
                        hi = mid
                a, b = q_a + lo * (a - q_a), q_b + lo * (b - q_b)
            else:
                a, b = q_a, q_b

        # ---- rate limit, then the Newton–Euler effort limit on the acceleration
        da, db = a - q_a, b - q_b
        dl = abs(_chain_length(a, b, c) - _chain_length(q_a, q_b, c))
        rate = 1.0
        if dl > 0.0:
            rate = min(rate, c[_SCREW_V] * tau / dl)
        if db != 0.0:
            rate = min(rate, c[_DRIVE_V] * tau / abs(db))
        acc_a = (rate * da / tau - v_a) / T
        acc_b = (rate * db / tau - v_b) / T
        w0 = _leg_float(s_a, s_b, v_a, v_b, 0.0, 0.0, gx, gy, gz, fx, fy, fz, nx, ny, nz, lc)
        w1 = _leg_float(s_a, s_b, v_a, v_b, acc_a, acc_b, gx, gy, gz, fx, fy, fz, nx, ny, nz, lc)
        wm = _leg_float(s_a, s_b, s_da, s_db, s_dda, s_ddb, gx, gy, gz, fx, fy, fz, nx, ny, nz, lc)
        wn = _leg_float(s_a, s_b, v_a, v_b, 0.0, 0.0, gx, gy, gz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, lc)
        for w in (w0, w1, wm, wn):
            if abs(w[8]) < c[_SINGULAR]:
                ok_all = False
        frac = 1.0
        if c[_LIMIT_ON] != 0.0:
            frac = min(_admissible_fraction(w0[0], w1[0], c[_F_MAX]), _admissible_fraction(w0[1], w1[1], c[_M_MAX]))
        acc_a *= frac
        acc_b *= frac
        F_ff = wn[0] + frac * (w1[0] - w0[0])
        M_ff = wn[1] + frac * (w1[1] - w0[1])
        q_a = q_a + v_a * T + 0.5 * acc_a * T * T
        q_b = q_b + v_b * T + 0.5 * acc_b * T * T
        v_a, v_b = v_a + acc_a * T, v_b + acc_b * T
        # anti-windup: the reference stays within max_lag of the measured attitude
        lag = c[_LAG]
        q_a_c = min(max(q_a, s_a - lag), s_a + lag)
        q_b_c = min(max(q_b, s_b - lag), s_b + lag)
        if q_a_c != q_a:
            v_a = 0.0
        if q_b_c != q_b:
            v_b = 0.0
        ref[0, i], ref[1, i], ref[2, i], ref[3, i] = q_a_c, q_b_c, v_a, v_b

        # ---- inverse kinematics and the servo set-points with their effort feed-forward
        o = out[i]
        o[OUT_ALPHA], o[OUT_BETA] = s_a, s_b
        o[OUT_ALPHA_CMD], o[OUT_BETA_CMD] = q_a_c, q_b_c
        o[OUT_F_SIM] = actuator_force[ix[_I_ACT_SCREW, i]]
        o[OUT_M_SIM] = actuator_force[ix[_I_ACT_DRIVE, i]]
        o[OUT_F_MODEL], o[OUT_M_MODEL] = wm[0], wm[1]
        o[OUT_FRACTION] = frac
        o[OUT_CLIPPED] = 1.0 if clipped else 0.0
        o[OUT_CTRL_SCREW] = _chain_length(q_a_c, q_b_c, c) + F_ff / c[_SCREW_KP]
        o[OUT_CTRL_DRIVE] = q_b_c + M_ff / c[_DRIVE_KP]
    return ok_all


@numba.njit(cache=True)
def ramp_setpoints(act, ctrl, setpoint_adr, rate_adr, ctrl_from, ctrl_to, lead, period):
    """Start each servo's set-point ramp (``LegCommander.start_period``): set-point
    ``act[setpoint_adr] = from + lead (to - from)`` (the velocity feed-forward), rate
    ``ctrl[rate_adr] = (to - from) / period`` (``period`` in s)."""
    for i in range(setpoint_adr.shape[0]):
        delta = ctrl_to[i] - ctrl_from[i]
        act[setpoint_adr[i]] = ctrl_from[i] + lead[i] * delta
        ctrl[rate_adr[i]] = delta / period
