"""An independent NumPy reference for the leg's kinematics, dynamics and feasible set, for the tests.

The package computes all of these in one place, the compiled scalar functions of
``wheelleg.envs.mechanism.kernels``. This module states the same equations a second way, as
3-vector algebra on component tuples of arrays (cross and dot products, no unrolling), so that a
test comparing the two catches a slip in either; MuJoCo (``leg_reference.MujocoLeg``) and finite
differences are the references that share no equations with either (docs/mechanism.md §4-5).
"""

from __future__ import annotations

import math

import numpy as np

from wheelleg.envs.mechanism import LegParams

Inertia = tuple


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _lin(*terms):
    """Sum of scalar-times-vector terms: _lin((s1, v1), (s2, v2), ...).

    A literal coefficient 1.0 or -1.0 costs no multiply (x + 1.0 * y == x + y and
    x + -1.0 * y == x - y exactly). With :func:`_matvec` skipping the zero inertia entries,
    the array dynamics makes 532 numpy calls instead of 643.
    """
    out = None
    for s, v in terms:
        if type(s) is float and (s == 1.0 or s == -1.0):
            if out is None:
                out = v if s == 1.0 else (-v[0], -v[1], -v[2])
            elif s == 1.0:
                out = (out[0] + v[0], out[1] + v[1], out[2] + v[2])
            else:
                out = (out[0] - v[0], out[1] - v[1], out[2] - v[2])
        elif out is None:
            out = (s * v[0], s * v[1], s * v[2])
        else:
            out = (out[0] + s * v[0], out[1] + s * v[1], out[2] + s * v[2])
    return out


def _matvec(I: Inertia, v):
    """I @ v, skipping the zero entries of I (exact: they add 0 * v)."""
    out = []
    for row in I:
        acc = None
        for c, x in zip(row, v):
            if c != 0.0:
                acc = c * x if acc is None else acc + c * x
        out.append(0.0 * v[0] if acc is None else acc)
    return tuple(out)




def _platform_axes(ca, sa, cb, sb):
    """Columns of T_P = Rx(alpha) Ry(beta): the platform's x, y, z axes in {A}."""
    return (cb, sa * sb, -ca * sb), (0.0 * ca, ca, sa), (sb, -sa * cb, ca * cb)



def _kinematics(alpha, beta, da, db, dda, ddb, p: LegParams, xp=np):
    """Everything the dynamics needs, as component tuples (no validation, no stacking).

    Works on equally shaped arrays with ``xp=np`` and on Python floats with ``xp=math``.
    """
    ca, sa, cb, sb = xp.cos(alpha), xp.sin(alpha), xp.cos(beta), xp.sin(beta)
    ex, ey, ez = _platform_axes(ca, sa, cb, sb)
    P = (p.h * ez[0], p.h * ez[1], p.h * ez[2])
    B1 = (P[0], P[1] - p.r * ey[1], P[2] - p.r * ey[2])
    w = (da, db * ca, db * sa)
    dw = (dda, ddb * ca - da * db * sa, ddb * sa + da * db * ca)
    d = (B1[0], B1[1] + p.R, B1[2])  # B1 - A1
    l1 = xp.sqrt(_dot(d, d))
    S = (d[0] / l1, d[1] / l1, d[2] / l1)
    V = _cross(w, B1)
    a = _lin((1.0, _cross(dw, B1)), (1.0, _cross(w, V)))
    l1d = _dot(V, S)
    Sd = _lin((1.0 / l1, V), (-l1d / l1, S))
    l1dd = _dot(a, S) + l1 * _dot(Sd, Sd)
    Sdd = _lin((1.0 / l1, a), (-l1dd / l1, S), (-2.0 * l1d / l1, Sd))
    # A1 joint: phi = asin(Sx), theta = atan2(-Sy, Sz); cos(phi) = |(Sy, Sz)| > 0 on the feasible set
    cph2 = S[1] * S[1] + S[2] * S[2]
    cph = xp.sqrt(cph2)
    sph = S[0]
    cth, sth = S[2] / cph, -S[1] / cph
    phid = Sd[0] / cph
    phidd = (Sdd[0] + sph * phid * phid) / cph
    u, ud, udd = -S[1], -Sd[1], -Sdd[1]
    q = ud * S[2] - u * Sd[2]
    thd = q / cph2
    qd = udd * S[2] - u * Sdd[2]
    n2d = 2.0 * (u * ud + S[2] * Sd[2])
    thdd = (qd - thd * n2d) / cph2
    zero = 0.0 * cth
    kx = (zero, cth, sth)  # phi axis Rx(theta) y
    w1 = (thd, phid * cth, phid * sth)
    dw1 = (thdd, phidd * cth - thd * phid * sth, phidd * sth + thd * phid * cth)
    return dict(ddb=ddb, ca=ca, sa=sa, cb=cb, sb=sb, ex=ex, ey=ey, ez=ez, P=P, B1=B1, w=w, dw=dw, d=d,
                l1=l1, S=S, V=V, a=a, l1d=l1d, l1dd=l1dd, Sd=Sd, Sdd=Sdd, cph=cph, sph=sph,
                cth=cth, sth=sth, thd=thd, phid=phid, thdd=thdd, phidd=phidd, kx=kx, w1=w1, dw1=dw1)



def _inverse_dynamics(k, p: LegParams, g, f_ext, n_ext):
    """Newton–Euler of cylinder, piston and platform for the kinematics ``k`` (component tuples).

    Unknowns: F, M and the B1 force lam (chain on platform). Equations:
      chain about A1, along its two free joint axes x and Rx(theta) y:  lam . (axis × d) = -L . axis
      platform about O, along the alpha axis x:                         lam . (x × B1)    =  Q . x
      platform about O, along the beta axis b:                          M = Q . b - lam . (b × B1)
      piston along S1:                                                  F = m2 (a2 - g) . S1 + lam . S1
    L is the chain's rate of angular momentum about A1 minus the gravity moment; Q the platform's
    rate of angular momentum about O minus the gravity and external moments.
    """
    S, Sd, Sdd, d, B1 = k["S"], k["Sd"], k["Sdd"], k["d"], k["B1"]
    l1, l1d, l1dd = k["l1"], k["l1d"], k["l1dd"]

    # chain: cylinder at e1 S, piston at (l1 - e2) S from A1
    a1 = _lin((p.e1, Sdd),)
    s2 = l1 - p.e2
    a2 = _lin((l1dd, S), (2.0 * l1d, Sd), (s2, Sdd))
    a2g = _lin((1.0, a2), (-1.0, g))
    L = _lin((p.e1 * p.m1, _cross(S, _lin((1.0, a1), (-1.0, g)))),
             (s2 * p.m2, _cross(S, a2g)))
    Ic = _chain_inertia(p)
    if bool(np.any(_chain_inertia(p))):
        cx = (k["cph"], k["sth"] * k["sph"], -k["cth"] * k["sph"])
        axes = (cx, k["kx"], S)  # columns of T_A1
        W = tuple(_dot(ax, k["w1"]) for ax in axes)
        dW = tuple(_dot(ax, k["dw1"]) for ax in axes)
        body = _lin((1.0, _matvec(Ic, dW)), (1.0, _cross(W, _matvec(Ic, W))))
        L = _lin((1.0, L), (body[0], axes[0]), (body[1], axes[1]), (body[2], axes[2]))

    # platform with wheel: centre of mass at c along the platform z axis
    ez, w, dw = k["ez"], k["w"], k["dw"]
    Q = _lin((-1.0, _cross(k["P"], f_ext)), (-1.0, n_ext))
    if p.m:
        ac = _lin((p.c, _cross(dw, ez)), (p.c, _cross(w, _cross(w, ez))))
        Q = _lin((1.0, Q), (p.c * p.m, _cross(ez, _lin((1.0, ac), (-1.0, g)))))
    Ip = p.Ip
    if bool(np.any(p.Ip)):
        axes = (k["ex"], k["ey"], ez)
        W = tuple(_dot(ax, w) for ax in axes)
        dW = tuple(_dot(ax, dw) for ax in axes)
        body = _lin((1.0, _matvec(Ip, dW)), (1.0, _cross(W, _matvec(Ip, W))))
        Q = _lin((1.0, Q), (body[0], axes[0]), (body[1], axes[1]), (body[2], axes[2]))

    # three equations for lam: rows x × d, kx × d, x × B1 (Cramer's rule)
    zero = 0.0 * l1
    r1 = (zero, -d[2], d[1])
    r2 = _cross(k["kx"], d)
    r3 = (zero, -B1[2], B1[1])
    rhs = (-L[0], -_dot(L, k["kx"]), Q[0])
    c23, c31, c12 = _cross(r2, r3), _cross(r3, r1), _cross(r1, r2)
    det = _dot(r1, c23)
    lam = _lin((rhs[0] / det, c23), (rhs[1] / det, c31), (rhs[2] / det, c12))
    b = k["ey"]
    M = _dot(Q, b) - _dot(lam, _cross(b, B1)) + p.drive_armature * k["ddb"]
    F = p.m2 * _dot(a2g, S) + _dot(lam, S) + p.screw_armature * l1dd
    n_A1 = _lin((1.0, L), (1.0, _cross(d, lam)))
    return F, M, lam, n_A1, det



def _chain_inertia(p: LegParams):
    # cylinder and piston turn together, so their rotational inertias about their own centres add
    return tuple(tuple(a + b for a, b in zip(r1, r2)) for r1, r2 in zip(p.I1, p.I2))


def inverse_dynamics(alpha, beta, da, db, dda, ddb, p: LegParams, f_ext=(0.0, 0.0, 0.0), n_ext=(0.0, 0.0, 0.0),
                     gravity=None):
    """(F, M, f_B1 (..., 3), n_A1 (..., 3), det) by the vector-form Newton–Euler equations."""
    arrays = np.broadcast_arrays(*(np.asarray(x, float) for x in (alpha, beta, da, db, dda, ddb)))
    g = np.asarray(p.gravity if gravity is None else gravity, float)
    split = lambda v: tuple(np.asarray(v, float)[..., i] for i in range(3))  # noqa: E731
    k = _kinematics(*arrays, p)
    F, M, lam, n_A1, det = _inverse_dynamics(k, p, split(g), split(f_ext), split(n_ext))
    return F, M, np.stack(np.broadcast_arrays(*lam), -1), np.stack(np.broadcast_arrays(*n_A1), -1), det


def kinematics(alpha, beta, da, db, dda, ddb, p: LegParams) -> dict:
    """The kinematic quantities of :func:`_kinematics`, vectors stacked on a last axis of 3."""
    arrays = np.broadcast_arrays(*(np.asarray(x, float) for x in (alpha, beta, da, db, dda, ddb)))
    k = _kinematics(*arrays, p)
    return {key: (np.stack(np.broadcast_arrays(*v), -1) if isinstance(v, tuple) else v) for key, v in k.items()}


def _wheel_inner_rim_z(cos_tilt, p: LegParams):
    """Lowest Z in {A} of the wheel's inner rim; the axle OP makes the angle ``tilt`` with Z."""
    sin_tilt = np.sqrt(np.maximum(1.0 - cos_tilt * cos_tilt, 0.0))
    return (p.h - 0.5 * p.wheel_width) * cos_tilt - p.wheel_radius * sin_tilt


def feasibility(alpha, beta, params: LegParams) -> dict:
    """Vectorised check of stroke, joint, transmission and clearance limits (docs/mechanism.md §3)."""
    p = params
    alpha, beta = np.broadcast_arrays(np.asarray(alpha, float), np.asarray(beta, float))
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    l1 = np.sqrt(p.h * p.h + p.r * p.r + p.R * p.R - 2.0 * p.R * (p.r * ca + p.h * sa * cb))
    # chain direction components (B1 - A1) / l1 and the A1 joint angles
    dy = p.R - p.r * ca - p.h * sa * cb
    dz = p.h * ca * cb - p.r * sa
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.arcsin(np.minimum(np.maximum(p.h * sb / l1, -1.0), 1.0))
    theta = np.arctan2(-dy, dz)
    # singular poses at psi - alpha = 0 or pi, with psi = atan2(h cos b, r): dl1/dalpha = 0 there
    gap = np.arctan2(p.h * cb, p.r) - alpha
    m = p.transmission_margin
    inside = lambda x, lim: (x >= lim[0]) & (x <= lim[1])  # noqa: E731
    masks = dict(
        stroke=(l1 >= p.l1_min) & (l1 <= p.l1_max),
        alpha=inside(alpha, p.alpha_limits),
        beta=inside(beta, p.beta_limits),
        theta=inside(theta, p.theta_limits),
        phi=inside(phi, p.phi_limits),
        transmission=(gap >= m) & (gap <= math.pi - m),
        wheel_clearance=_wheel_inner_rim_z(ca * cb, p) >= p.wheel_z_min,
    )
    ok = np.logical_and.reduce(list(masks.values()))
    return dict(ok=ok, l1=l1, **masks)


