"""The leg's equations, once: compiled (numba) scalar functions for one leg on floats.

Everything the package computes about a leg comes from here: the chain length, the feasible set,
the chain kinematics and the Newton–Euler inverse dynamics (docs/mechanism.md §3-5). The numpy
API of :mod:`wheelleg.envs.mechanism` validates and broadcasts its arrays, then runs the batch
loops at the end of this module; the leg command pipeline (:mod:`wheelleg.envs.control.kernel`)
calls the scalar functions directly inside its own compiled step. ``p`` is always
``LegParams.record[0]`` (:attr:`~wheelleg.envs.mechanism.params.LegParams.record`), read by field
name; the batch loops take the (1,) array itself.

The tests hold these functions to references that share no code with them: MuJoCo's own
kinematics and ``mj_inverse`` on the closed-chain leg, finite differences, and the vector-form
NumPy equations of ``tests/reference_mechanism.py``.
"""

from __future__ import annotations

import math
from collections import namedtuple

from wheelleg.envs.compiled import kernel

LIMITS = ("stroke", "alpha", "beta", "theta", "phi", "transmission", "wheel_clearance")
"""The limits of the feasible set; bit ``i`` of :func:`limit_flags` is set where ``LIMITS[i]`` is violated."""
_STROKE, _ALPHA, _BETA, _THETA, _PHI, _TRANSMISSION, _CLEARANCE = (1 << i for i in range(len(LIMITS)))

Kinematics = namedtuple("Kinematics", [
    "l1", "l1_dot", "l1_ddot", "theta_dot", "phi_dot", "theta_ddot", "phi_ddot",
    "Sx", "Sy", "Sz", "Px", "Py", "Pz", "Bx", "By", "Bz", "Vx", "Vy", "Vz", "ax", "ay", "az",
    "wx", "wy", "wz", "dwx", "dwy", "dwz", "w1x", "w1y", "w1z", "dw1x", "dw1y", "dw1z",
    # what the dynamics reuses: derivatives of the chain direction, the joint-angle trigonometry
    # (theta = atan2(sth, cth), phi = asin(sph)) and the attitude's
    "Sdx", "Sdy", "Sdz", "Sddx", "Sddy", "Sddz", "cth", "sth", "cph", "sph", "ca", "sa", "cb", "sb",
])
"""One leg's kinematic state (see :class:`~wheelleg.envs.mechanism.leg.ChainKinematics` for the
meaning and units; vectors as x, y, z fields, in the leg frame {A}). The joint angles themselves
are left to :data:`KINEMATICS_COLUMNS` of the batch: the hot path needs only their sines and cosines."""
KINEMATICS_COLUMNS = Kinematics._fields + ("theta", "phi")
"""The columns :func:`kinematics_batch` writes: the :data:`Kinematics` fields, then theta and phi (rad)."""

Wrench = namedtuple("Wrench", ["F", "M", "f_B1x", "f_B1y", "f_B1z", "n_A1x", "n_A1y", "n_A1z", "det_ratio"])
"""One leg's efforts: screw force F (N), RUPU torque M (N·m), the B1 force (N), the A1 constraint
moment (N·m), and the determinant of the B1-force equations over l1² (m; near 0: singular)."""


@kernel
def chain_length(alpha, beta, p):
    """l1 = |B1 - A1| = sqrt(h² + r² + R² - 2R (r cos a + h sin a cos b)), m."""
    h, r, R = p.h, p.r, p.R
    return math.sqrt(h * h + r * r + R * R - 2.0 * R * (r * math.cos(alpha) + h * math.sin(alpha) * math.cos(beta)))


@kernel
def limit_flags(alpha, beta, p, first_only=False):
    """(bit mask of the violated :data:`LIMITS`, chain length l1 in m) for one attitude (rad);
    ``first_only`` returns at the first violated limit (all a yes/no test needs)."""
    h, r, R = p.h, p.r, p.R
    l1 = chain_length(alpha, beta, p)
    flags = 0
    if not (p.l1_min <= l1 <= p.l1_max):
        flags |= _STROKE
    if not (p.alpha_lo <= alpha <= p.alpha_hi):
        flags |= _ALPHA
    if not (p.beta_lo <= beta <= p.beta_hi):
        flags |= _BETA
    if first_only and flags:
        return flags, l1
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    # the A1 joint angles of the chain direction (B1 - A1) / l1
    dy = R - r * ca - h * sa * cb
    dz = h * ca * cb - r * sa
    if not (p.theta_lo <= math.atan2(-dy, dz) <= p.theta_hi):
        flags |= _THETA
    if not (p.phi_lo <= math.asin(min(max(h * sb / l1, -1.0), 1.0)) <= p.phi_hi):
        flags |= _PHI
    if first_only and flags:
        return flags, l1
    # the chain's singular poses are at psi - alpha = 0 or pi, psi = atan2(h cos b, r): dl1/dalpha = 0
    gap = math.atan2(h * cb, r) - alpha
    if not (p.transmission_margin <= gap <= math.pi - p.transmission_margin):
        flags |= _TRANSMISSION
    # lowest Z of the wheel's inner rim, the axle OP tilted from Z by acos(ca cb)
    cos_tilt = ca * cb
    sin_tilt = math.sqrt(max(1.0 - cos_tilt * cos_tilt, 0.0))
    if not (p.rim_h * cos_tilt - p.wheel_radius * sin_tilt >= p.wheel_z_min):
        flags |= _CLEARANCE
    return flags, l1


@kernel
def is_feasible(alpha, beta, p):
    """Whether one attitude (rad) is inside the feasible set."""
    return limit_flags(alpha, beta, p, True)[0] == 0


@kernel
def kinematics(alpha, beta, da, db, dda, ddb, p):
    """:data:`Kinematics` of one leg at attitude (rad), rates (rad/s) and accelerations (rad/s²)."""
    h, r, R = p.h, p.r, p.R
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    # platform axes: columns of T_P = Rx(a) Ry(b); ey has no x component
    eyy, eyz = ca, sa
    ezx, ezy, ezz = sb, -sa * cb, ca * cb
    Px, Py, Pz = h * ezx, h * ezy, h * ezz
    Bx, By, Bz = Px, Py - r * eyy, Pz - r * eyz
    wx, wy, wz = da, db * ca, db * sa
    dwx, dwy, dwz = dda, ddb * ca - da * db * sa, ddb * sa + da * db * ca
    dx, dy, dz = Bx, By + R, Bz  # B1 - A1
    l1 = math.sqrt(dx * dx + dy * dy + dz * dz)
    il = 1.0 / l1
    Sx, Sy, Sz = dx * il, dy * il, dz * il
    Vx, Vy, Vz = wy * Bz - wz * By, wz * Bx - wx * Bz, wx * By - wy * Bx
    ax = dwy * Bz - dwz * By + wy * Vz - wz * Vy
    ay = dwz * Bx - dwx * Bz + wz * Vx - wx * Vz
    az = dwx * By - dwy * Bx + wx * Vy - wy * Vx
    l1d = Vx * Sx + Vy * Sy + Vz * Sz
    Sdx, Sdy, Sdz = (Vx - l1d * Sx) * il, (Vy - l1d * Sy) * il, (Vz - l1d * Sz) * il
    # only the part of the chain's rotation normal to S1 changes l1 (the paper's eq. 14 misses this)
    l1dd = ax * Sx + ay * Sy + az * Sz + l1 * (Sdx * Sdx + Sdy * Sdy + Sdz * Sdz)
    Sddx = (ax - l1dd * Sx - 2.0 * l1d * Sdx) * il
    Sddy = (ay - l1dd * Sy - 2.0 * l1d * Sdy) * il
    Sddz = (az - l1dd * Sz - 2.0 * l1d * Sdz) * il
    # A1 joint: phi = asin(Sx), theta = atan2(-Sy, Sz); cos(phi) = |(Sy, Sz)| > 0 on the feasible set
    cph2 = Sy * Sy + Sz * Sz
    cph = math.sqrt(cph2)
    sph = Sx
    cth, sth = Sz / cph, -Sy / cph
    phid = Sdx / cph
    phidd = (Sddx + sph * phid * phid) / cph
    q = -Sdy * Sz + Sy * Sdz
    thd = q / cph2
    qd = -Sddy * Sz + Sy * Sddz
    n2d = 2.0 * (Sy * Sdy + Sz * Sdz)
    thdd = (qd - thd * n2d) / cph2
    return Kinematics(l1, l1d, l1dd, thd, phid, thdd, phidd, Sx, Sy, Sz, Px, Py, Pz, Bx, By, Bz, Vx, Vy, Vz,
                      ax, ay, az, wx, wy, wz, dwx, dwy, dwz, thd, phid * cth, phid * sth, thdd,
                      phidd * cth - thd * phid * sth, phidd * sth + thd * phid * cth, Sdx, Sdy, Sdz, Sddx, Sddy,
                      Sddz, cth, sth, cph, sph, ca, sa, cb, sb)


@kernel
def _body_moment(I00, I01, I02, I11, I12, I22, W0, W1, W2, D0, D1, D2):
    """I dW + W x (I W) in body coordinates (Euler's equation), for a symmetric inertia I."""
    IW0 = I00 * W0 + I01 * W1 + I02 * W2
    IW1 = I01 * W0 + I11 * W1 + I12 * W2
    IW2 = I02 * W0 + I12 * W1 + I22 * W2
    return (I00 * D0 + I01 * D1 + I02 * D2 + W1 * IW2 - W2 * IW1,
            I01 * D0 + I11 * D1 + I12 * D2 + W2 * IW0 - W0 * IW2,
            I02 * D0 + I12 * D1 + I22 * D2 + W0 * IW1 - W1 * IW0)


@kernel
def wrench(alpha, beta, da, db, dda, ddb, gx, gy, gz, fx, fy, fz, nx, ny, nz, p):
    """:data:`Wrench` of one leg at attitude (rad), rates (rad/s) and accelerations (rad/s²), with
    gravity ``g`` (m/s²), the external force ``f`` (N, acting at the wheel centre P) and moment
    ``n`` (N·m) on the platform, all in the leg frame {A}.

    Newton–Euler of cylinder, piston and platform-with-wheel, B1 a ball joint (docs/mechanism.md §5):
      chain about A1, along its two free joint axes x and Rx(theta) y:  lam . (axis x d) = -L . axis
      platform about O, along the alpha axis x:                         lam . (x x B1)    =  Q . x
      platform about O, along the beta axis b:                          M = Q . b - lam . (b x B1)
      piston along S1:                                                  F = m2 (a2 - g) . S1 + lam . S1
    L is the chain's rate of angular momentum about A1 minus the gravity moment; Q the platform's
    rate of angular momentum about O minus the gravity and external moments; the motors' reflected
    rotor inertias add to F and M.
    """
    k = kinematics(alpha, beta, da, db, dda, ddb, p)
    ca, sa, cb, sb = k.ca, k.sa, k.cb, k.sb
    exx, exy, exz = cb, sa * sb, -ca * sb
    eyy, eyz = ca, sa
    ezx, ezy, ezz = sb, -sa * cb, ca * cb
    Sx, Sy, Sz, Sdx, Sdy, Sdz = k.Sx, k.Sy, k.Sz, k.Sdx, k.Sdy, k.Sdz
    l1, l1d, l1dd = k.l1, k.l1_dot, k.l1_ddot
    cth, sth, sph = k.cth, k.sth, k.sph
    Px, Py, Pz, Bx, By, Bz = k.Px, k.Py, k.Pz, k.Bx, k.By, k.Bz
    dx, dy, dz = Bx, By + p.R, Bz
    wx, wy, wz, dwx, dwy, dwz = k.wx, k.wy, k.wz, k.dwx, k.dwy, k.dwz
    # chain: cylinder centre of mass at e1 S1, piston at (l1 - e2) S1 from A1
    s2 = l1 - p.e2
    a2x = l1dd * Sx + 2.0 * l1d * Sdx + s2 * k.Sddx
    a2y = l1dd * Sy + 2.0 * l1d * Sdy + s2 * k.Sddy
    a2z = l1dd * Sz + 2.0 * l1d * Sdz + s2 * k.Sddz
    k1, k2 = p.e1 * p.m1, s2 * p.m2
    ux = k1 * (p.e1 * k.Sddx - gx) + k2 * (a2x - gx)
    uy = k1 * (p.e1 * k.Sddy - gy) + k2 * (a2y - gy)
    uz = k1 * (p.e1 * k.Sddz - gz) + k2 * (a2z - gz)
    Lx, Ly, Lz = Sy * uz - Sz * uy, Sz * ux - Sx * uz, Sx * uy - Sy * ux
    if p.Ic00 or p.Ic11 or p.Ic22:
        # the chain's body frame {A1}: columns cx, kx = Rx(theta) y, S1
        cxx, cxy, cxz = k.cph, sth * sph, -cth * sph
        b0, b1, b2 = _body_moment(
            p.Ic00, p.Ic01, p.Ic02, p.Ic11, p.Ic12, p.Ic22,
            cxx * k.w1x + cxy * k.w1y + cxz * k.w1z, cth * k.w1y + sth * k.w1z, Sx * k.w1x + Sy * k.w1y + Sz * k.w1z,
            cxx * k.dw1x + cxy * k.dw1y + cxz * k.dw1z, cth * k.dw1y + sth * k.dw1z,
            Sx * k.dw1x + Sy * k.dw1y + Sz * k.dw1z)
        Lx += b0 * cxx + b2 * Sx
        Ly += b0 * cxy + b1 * cth + b2 * Sy
        Lz += b0 * cxz + b1 * sth + b2 * Sz
    # platform with wheel, about O
    Qx = -(Py * fz - Pz * fy) - nx
    Qy = -(Pz * fx - Px * fz) - ny
    Qz = -(Px * fy - Py * fx) - nz
    if p.m:
        # centre of mass at c ez: a_c = c (dw x ez + w x (w x ez)), moment c m ez x (a_c - g)
        t1x, t1y, t1z = wy * ezz - wz * ezy, wz * ezx - wx * ezz, wx * ezy - wy * ezx
        acx = p.c * (dwy * ezz - dwz * ezy + wy * t1z - wz * t1y) - gx
        acy = p.c * (dwz * ezx - dwx * ezz + wz * t1x - wx * t1z) - gy
        acz = p.c * (dwx * ezy - dwy * ezx + wx * t1y - wy * t1x) - gz
        km = p.c * p.m
        Qx += km * (ezy * acz - ezz * acy)
        Qy += km * (ezz * acx - ezx * acz)
        Qz += km * (ezx * acy - ezy * acx)
    if p.Ip00 or p.Ip11 or p.Ip22:
        b0, b1, b2 = _body_moment(
            p.Ip00, p.Ip01, p.Ip02, p.Ip11, p.Ip12, p.Ip22,
            exx * wx + exy * wy + exz * wz, eyy * wy + eyz * wz, ezx * wx + ezy * wy + ezz * wz,
            exx * dwx + exy * dwy + exz * dwz, eyy * dwy + eyz * dwz, ezx * dwx + ezy * dwy + ezz * dwz)
        Qx += b0 * exx + b2 * ezx
        Qy += b0 * exy + b1 * eyy + b2 * ezy
        Qz += b0 * exz + b1 * eyz + b2 * ezz
    # the B1 force lam from rows r1 = x × d, r2 = kx × d, r3 = x × B1 (Cramer's rule)
    r1y, r1z = -dz, dy
    r2x, r2y, r2z = cth * dz - sth * dy, sth * dx, -cth * dx
    r3y, r3z = -Bz, By
    c23x = r2y * r3z - r2z * r3y
    c23y = -r2x * r3z
    c23z = r2x * r3y
    c31x = r3y * r1z - r3z * r1y  # r3 × r1 has only an x component: both rows have zero x
    c12x = r1y * r2z - r1z * r2y
    c12y = r1z * r2x
    c12z = -r1y * r2x
    det = r1y * c23y + r1z * c23z
    h0 = -Lx / det
    h1 = -(cth * Ly + sth * Lz) / det
    h2 = Qx / det
    lx = h0 * c23x + h1 * c31x + h2 * c12x
    ly = h0 * c23y + h2 * c12y
    lz = h0 * c23z + h2 * c12z
    # M = Q . b - lam . (b x B1), b = ey
    bxB_x, bxB_y, bxB_z = eyy * Bz - eyz * By, eyz * Bx, -eyy * Bx
    M = Qy * eyy + Qz * eyz - (lx * bxB_x + ly * bxB_y + lz * bxB_z) + p.drive_armature * ddb
    F = (p.m2 * ((a2x - gx) * Sx + (a2y - gy) * Sy + (a2z - gz) * Sz) + lx * Sx + ly * Sy + lz * Sz
         + p.screw_armature * l1dd)
    return Wrench(F, M, lx, ly, lz, Lx + dy * lz - dz * ly, Ly + dz * lx - dx * lz, Lz + dx * ly - dy * lx,
                  det / (l1 * l1))


# ---------------------------------------------------------------------------------------------
# batch loops behind the numpy API (inputs: contiguous 1-D float64 arrays of one length)

@kernel
def limit_flags_batch(alpha, beta, record, flags, l1):
    """Fill ``flags`` (int64) and ``l1`` (m) of :func:`limit_flags` for each attitude."""
    p = record[0]
    for i in range(alpha.shape[0]):
        flags[i], l1[i] = limit_flags(alpha[i], beta[i], p, False)


@kernel
def kinematics_batch(rows, record, out):
    """``out[i]`` = the :data:`KINEMATICS_COLUMNS` of ``rows[i]`` = (alpha, beta, rates, accelerations)."""
    p = record[0]
    for i in range(rows.shape[0]):
        r = rows[i]
        k = kinematics(r[0], r[1], r[2], r[3], r[4], r[5], p)
        for j in range(len(k)):
            out[i, j] = k[j]
        out[i, len(k)] = math.atan2(k.sth, k.cth)
        out[i, len(k) + 1] = math.asin(min(max(k.sph, -1.0), 1.0))


@kernel
def wrench_batch(rows, record, out):
    """``out[i]`` = the :data:`Wrench` fields of ``rows[i]`` = (alpha, beta, rates, accelerations,
    gravity xyz, force xyz, moment xyz), the 15 arguments of :func:`wrench`."""
    p = record[0]
    for i in range(rows.shape[0]):
        r = rows[i]
        w = wrench(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], r[10], r[11], r[12], r[13], r[14], p)
        for j in range(len(w)):
            out[i, j] = w[j]
