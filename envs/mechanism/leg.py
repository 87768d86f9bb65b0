"""Kinematics and Newton–Euler dynamics of the RUPU–RUPR spherical parallel leg.

Reference: Sang, Chen, Gao, *Dynamics Investigation of RUPU-RUPR Spherical Parallel Mechanism for
Wheel-Legged Mobile Robot*, Trans. CSAM 48(8), 2017 ("the paper"), with the conventions and
corrections of ``shared/design/MECHANISM.md``.

Frames (all vectors in the leg frame {A}, metres, unless a docstring says otherwise):

* {A}: origin O at the centre of the spherical motion (universal joint U8); Y along A1A2;
  X perpendicular to A1A2; Z = X × Y is the leg axis at rest (points away from the trunk).
  A1 = [0, -R, 0] is the RUPR chain's base joint.
* Platform attitude ``T_P = Rx(alpha) @ Ry(beta)``; wheel centre ``P = T_P @ [0, 0, h]``;
  RUPR platform joint ``B1 = T_P @ [0, -r, h]``.
* RUPR chain A1 -> B1 of length ``l1`` (the screw), direction ``S1``; its universal joint at A1
  turns ``theta`` about X, then ``phi`` about the new Y: ``S1 = [sin phi, -sin theta cos phi,
  cos theta cos phi]``.
* RUPU chain: its motor angle is ``gamma = beta`` and it acts on the platform as a torque ``M``
  about the beta axis ``Rx(alpha) @ y``.

Where the paper and the mechanics disagree this module follows the mechanics:

* eq. 4-5 print the *relative* extension ``(l1 - l10) / l10`` and the sign of the ``cos alpha``
  term is wrong (as printed it is not zero at alpha = beta = 0); :func:`inverse_kinematics` uses
  the vector form ``l1 = |B1 - A1|``.
* ``phi = alpha / 2`` (§3.1) holds only when ``R = |OB1|`` and ``beta = 0``; ``theta`` and ``phi``
  here come from ``S1``.
* eq. 14 (``l1_ddot = a_B1z + l1 * omega1**2``) uses the whole chain angular velocity; only its
  part normal to S1 contributes, i.e. ``l1_ddot = a_B1 . S1 + |V_B1 - l1_dot S1|**2 / l1``.
* eq. 17-18 route the RUPU torque into the RUPR chain and drop the x component of the chain
  force; eq. 21 writes the platform's Euler equation about O as if O were its centre of mass.
  :func:`inverse_dynamics` instead solves the Newton–Euler equations of the three bodies
  (cylinder, piston, platform with wheel) with the B1 joint transmitting a force and no moment,
  for any platform centre-of-mass offset ``c``, any gravity direction and an external wrench.

All functions broadcast over numpy arrays of attitudes; scalar inputs give 0-d arrays.
"""

from __future__ import annotations

import math
from math import cos, sin, sqrt
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np

__all__ = [
    "LegParams",
    "ChainKinematics",
    "LegWrench",
    "Feasibility",
    "platform_rotation",
    "wheel_centre",
    "b1_position",
    "inverse_kinematics",
    "forward_kinematics",
    "chain_length",
    "chain_kinematics",
    "inverse_dynamics",
    "feasibility",
    "sample_workspace",
]

Inertia = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def _as_inertia(value) -> Inertia:
    """A 3x3 inertia from a scalar (isotropic), a 3-vector (diagonal) or a 3x3 matrix."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = a * np.eye(3)
    elif a.shape == (3,):
        a = np.diag(a)
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise ValueError(f"inertia must be a scalar, a 3-vector or a finite 3x3 matrix, got {value!r}")
    if not np.allclose(a, a.T):
        raise ValueError(f"inertia must be symmetric, got {a.tolist()}")
    principal = np.linalg.eigvalsh(a)
    if np.any(principal < -1e-12):
        raise ValueError(f"inertia must be positive semi-definite, got {a.tolist()}")
    if principal[0] + principal[1] < principal[2] * (1 - 1e-9):
        raise ValueError(f"inertia violates the triangle inequality of a rigid body, got {a.tolist()}")
    return tuple(tuple(float(x) for x in row) for row in a)  # type: ignore[return-value]


@dataclass(frozen=True)
class LegParams:
    """Geometry, stroke and joint limits, and mass properties of one RUPU–RUPR leg.

    Lengths in metres, masses in kg, inertias in kg·m² about each body's own centre of mass
    (cylinder and piston in the chain frame {A1}, platform in the platform frame {P}), angles in
    radians, gravity in m/s² expressed in the leg frame {A}.
    """

    R: float
    """|OA1|: distance of the RUPR base joint A1 from O along -Y, m."""
    r: float
    """|PB1|: offset of the RUPR platform joint B1 from the wheel centre P along the platform's -y, m."""
    h: float
    """|OP|: leg length, O to the wheel centre, m."""
    l1_min: float
    """Shortest RUPR chain (screw fully retracted), m."""
    l1_max: float
    """Longest RUPR chain (screw fully extended), m."""
    m1: float = 0.0
    """Cylinder mass, kg."""
    m2: float = 0.0
    """Piston (screw) mass, kg."""
    e1: float = 0.0
    """Cylinder centre of mass: distance from A1 along S1, m."""
    e2: float = 0.0
    """Piston centre of mass: distance back from B1 along S1 (it sits at l1 - e2 from A1), m."""
    I1: Inertia = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    """Cylinder inertia about its centre of mass, chain frame {A1}, kg·m²."""
    I2: Inertia = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    """Piston inertia about its centre of mass, chain frame {A1}, kg·m²."""
    m: float = 0.0
    """Moving platform plus wheel mass, kg."""
    Ip: Inertia = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    """Platform-plus-wheel inertia about its centre of mass, platform frame {P}, kg·m²."""
    c: float = 0.0
    """Platform-plus-wheel centre of mass: distance from O along the platform z axis, m."""
    screw_armature: float = 0.0
    """Reflected rotor inertia of the screw motor on the chain length l1, kg (J·(2π/lead)²)."""
    drive_armature: float = 0.0
    """Reflected rotor inertia of the RUPU motor on gamma = beta, kg·m² (J·ratio²)."""
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    """Gravitational acceleration in the leg frame {A}, m/s²."""
    alpha_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    """Range of the U8 hinge about X (alpha), rad."""
    beta_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    """Range of the U8 hinge about the rotated Y (beta = gamma), rad."""
    theta_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    """Range of the A1 universal joint about X (theta), rad."""
    phi_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    """Range of the A1 universal joint about the rotated Y (phi), rad."""
    transmission_margin: float = 0.05
    """Least angle, rad, between the RUPR chain's two singular poses and the attitude: at the
    singular poses B1 moves normal to the chain (dl1/dalpha = 0), the screw loses control of
    alpha and the forward kinematics changes branch."""
    wheel_z_min: float = -math.inf
    """Least Z coordinate in {A} of the wheel's inner rim, m (keeps the wheel clear of the trunk,
    whose side is the plane Z = 0)."""
    wheel_radius: float = 0.0
    """Wheel radius, m (only the clearance check uses it; 0: the wheel is the point P)."""
    wheel_width: float = 0.0
    """Wheel width along its axle OP, m (only the clearance check uses it)."""

    def __post_init__(self) -> None:
        for name in ("I1", "I2", "Ip"):
            object.__setattr__(self, name, _as_inertia(getattr(self, name)))
        object.__setattr__(self, "gravity", tuple(float(g) for g in self.gravity))
        for f in fields(self):
            v = getattr(self, f.name)
            flat = np.ravel(np.asarray(v, dtype=float))
            if np.any(np.isnan(flat)):
                raise ValueError(f"LegParams.{f.name} is NaN")
        positive = {"R": self.R, "h": self.h, "l1_min": self.l1_min, "l1_max": self.l1_max}
        for name, v in positive.items():
            if not v > 0:
                raise ValueError(f"LegParams.{name} must be > 0, got {v}")
        if self.r < 0:
            raise ValueError(f"LegParams.r must be >= 0, got {self.r}")
        if not self.l1_min < self.l1_max:
            raise ValueError(f"LegParams needs l1_min < l1_max, got {self.l1_min} >= {self.l1_max}")
        for name in ("m1", "m2", "m", "screw_armature", "drive_armature"):
            if getattr(self, name) < 0:
                raise ValueError(f"LegParams.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("alpha_limits", "beta_limits", "theta_limits", "phi_limits"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"LegParams.{name} must be (low, high) with low < high, got {(lo, hi)}")
        if len(self.gravity) != 3:
            raise ValueError(f"LegParams.gravity must be a 3-vector, got {self.gravity}")

    @classmethod
    def paper(cls) -> "LegParams":
        """The paper's §5 simulation case (MECHANISM.md §6).

        r = 2 m, R = sqrt(104) m, h = 10 m (so |OB1| = sqrt(104) m), cylinder and piston both
        E1 = E2 = 10 m long with their centres of mass at e1 = e2 = 5 m, m1 = m2 = m = 1 kg,
        I1 = I2 = 0.5 I, Ip = 0.8 I kg·m², platform centre of mass at O, g = [0, 0, -10] m/s².
        The stroke follows from the lengths: the piston fully inside the cylinder gives
        l1 = E1 = 10 m, fully out l1 = E1 + E2 = 20 m. The paper gives no joint limits; the
        hinges here are open to ±90°.
        """
        E1 = E2 = 10.0
        return cls(
            R=math.sqrt(104.0), r=2.0, h=10.0, l1_min=max(E1, E2), l1_max=E1 + E2,
            m1=1.0, m2=1.0, e1=E1 / 2, e2=E2 / 2, I1=0.5, I2=0.5, m=1.0, Ip=0.8, c=0.0,
            gravity=(0.0, 0.0, -10.0),
        )

    def replace(self, **changes) -> "LegParams":
        """A copy with some fields changed (``dataclasses.replace``)."""
        return replace(self, **changes)

    @property
    def h1(self) -> float:
        """|OB1| = sqrt(h² + r²), m."""
        return math.hypot(self.h, self.r)

    @property
    def l1_rest(self) -> float:
        """Chain length at alpha = beta = 0: sqrt(h² + (R - r)²), m (the paper's l10)."""
        return math.hypot(self.h, self.R - self.r)

    @cached_property
    def _chain_inertia(self) -> Inertia:
        # cylinder and piston turn together, so their rotational inertias about their own centres add
        return tuple(tuple(a + b for a, b in zip(r1, r2)) for r1, r2 in zip(self.I1, self.I2))

    @cached_property
    def _platform_inertia(self) -> Inertia:
        return self.Ip

    @cached_property
    def _float_constants(self) -> tuple[float, ...]:
        """Everything :func:`_leg_float` needs, as one flat tuple of floats."""
        Ic, Ip = self._chain_inertia, self.Ip
        return (self.h, self.r, self.R, self.e1, self.m1, self.e2, self.m2, self.m, self.c,
                self.screw_armature, self.drive_armature,
                Ic[0][0], Ic[0][1], Ic[0][2], Ic[1][1], Ic[1][2], Ic[2][2],
                Ip[0][0], Ip[0][1], Ip[0][2], Ip[1][1], Ip[1][2], Ip[2][2])

    @cached_property
    def _has_chain_inertia(self) -> bool:
        return bool(np.any(self._chain_inertia))

    @cached_property
    def _has_platform_inertia(self) -> bool:
        return bool(np.any(self._platform_inertia))


# ---------------------------------------------------------------------------------------------
# small vector helpers on component tuples: 4-leg batches are dominated by numpy call overhead,
# so vectors travel as (x, y, z) tuples of equally shaped arrays, without stacking.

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


def _stack(v) -> np.ndarray:
    x, y, z = v
    if (type(x) is np.ndarray and type(y) is np.ndarray and type(z) is np.ndarray
            and x.shape == y.shape == z.shape and x.dtype == y.dtype == z.dtype):
        out = np.empty(x.shape + (3,), dtype=x.dtype)
        out[..., 0], out[..., 1], out[..., 2] = x, y, z
        return out
    return np.stack(np.broadcast_arrays(*v), axis=-1)


def _split(v, name: str):
    a = np.asarray(v, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name} must have a last axis of length 3, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} has NaN or inf entries")
    return a[..., 0], a[..., 1], a[..., 2]


def _broadcast(*arrays):
    """``np.broadcast_arrays`` without its cost when the shapes already agree (it returns the
    inputs themselves then)."""
    shape = arrays[0].shape
    for a in arrays:
        if a.shape != shape:
            return np.broadcast_arrays(*arrays)
    return arrays


def _finite(name: str, value) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))
        where = f" at index {tuple(int(j) for j in bad[0])}" if a.ndim else ""
        raise ValueError(f"leg {name} is NaN or infinite{where}")
    return a


# ---------------------------------------------------------------------------------------------
# positions

def _platform_axes(ca, sa, cb, sb):
    """Columns of T_P = Rx(alpha) Ry(beta): the platform's x, y, z axes in {A}."""
    return (cb, sa * sb, -ca * sb), (0.0 * ca, ca, sa), (sb, -sa * cb, ca * cb)


def platform_rotation(alpha, beta) -> np.ndarray:
    """T_P = Rx(alpha) @ Ry(beta), shape (..., 3, 3) (paper eq. 1)."""
    alpha, beta = _broadcast(_finite("alpha", alpha), _finite("beta", beta))
    ex, ey, ez = _platform_axes(np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta))
    return np.stack([_stack(ex), _stack(ey), _stack(ez)], axis=-1)


def wheel_centre(alpha, beta, params: LegParams) -> np.ndarray:
    """Wheel centre P = h [sin b, -sin a cos b, cos a cos b] in {A}, shape (..., 3), m (eq. 2)."""
    return params.h * platform_rotation(alpha, beta)[..., :, 2]


def b1_position(alpha, beta, params: LegParams) -> np.ndarray:
    """RUPR platform joint B1 = T_P [0, -r, h] in {A}, shape (..., 3), m."""
    T = platform_rotation(alpha, beta)
    return params.h * T[..., :, 2] - params.r * T[..., :, 1]


def _l1_squared(ca, sa, cb, p: LegParams):
    return p.h * p.h + p.r * p.r + p.R * p.R - 2.0 * p.R * (p.r * ca + p.h * sa * cb)


def inverse_kinematics(alpha, beta, params: LegParams, *, check: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Actuator coordinates of a platform attitude.

    Args:
        alpha, beta: platform attitude, rad, broadcastable arrays.
        params: the leg.
        check: if True, raise ``ValueError`` for attitudes outside the feasible set
            (:func:`feasibility`), naming the violated leg quantity; if False, return the
            geometric values for any attitude (use :func:`feasibility` for the mask).

    Returns:
        ``(l1, gamma)``: RUPR chain length |A1B1|, m, and RUPU motor angle gamma = beta, rad.
    """
    alpha, beta = _broadcast(_finite("alpha", alpha), _finite("beta", beta))
    if check:
        feasibility(alpha, beta, params).raise_if_infeasible()
    l1 = np.sqrt(_l1_squared(np.cos(alpha), np.sin(alpha), np.cos(beta), params))
    return l1, beta.copy()


def chain_length(alpha, beta, params: LegParams) -> np.ndarray:
    """The RUPR chain length l1 of :func:`inverse_kinematics`, m, without any validation.

    For hot loops whose attitudes are already known to be finite (the leg command pipeline).
    """
    return np.sqrt(_l1_squared(np.cos(alpha), np.sin(alpha), np.cos(beta), params))


def forward_kinematics(l1, gamma, params: LegParams, *, check: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Platform attitude from the actuator coordinates (the inverse of :func:`inverse_kinematics`).

    With beta = gamma, ``r cos a + h cos b sin a = (h² + r² + R² - l1²) / (2R)`` has two roots in
    alpha; the feasible set (transmission margin) keeps the attitude on the branch
    ``alpha = psi - acos(K / rho)``, ``psi = atan2(h cos b, r)``, on which l1 falls as alpha rises.

    Raises:
        ValueError: NaN input, or (with ``check``) an ``l1`` no attitude reaches or a result
            outside the feasible set.
    """
    l1, gamma = _broadcast(_finite("l1", l1), _finite("gamma", gamma))
    p = params
    beta = gamma.copy()
    k = (p.h * p.h + p.r * p.r + p.R * p.R - l1 * l1) / (2.0 * p.R)
    hc = p.h * np.cos(beta)
    rho = np.hypot(p.r, hc)
    ratio = k / rho
    if check and np.any(np.abs(ratio) > 1.0 + 1e-12):
        i = np.unravel_index(np.argmax(np.abs(ratio)), ratio.shape)
        raise ValueError(f"leg l1 = {l1[i]:.6g} m is not reachable at gamma = {gamma[i]:.6g} rad")
    alpha = np.arctan2(hc, p.r) - np.arccos(np.clip(ratio, -1.0, 1.0))
    if check:
        feasibility(alpha, beta, p).raise_if_infeasible()
    return alpha, beta


# ---------------------------------------------------------------------------------------------
# velocity and acceleration

class ChainKinematics(NamedTuple):
    """Kinematic state of the leg for a platform attitude, its rates and accelerations.

    Vectors are arrays of shape (..., 3) in {A}; scalars have the broadcast input shape.
    """

    l1: np.ndarray
    """RUPR chain length, m."""
    l1_dot: np.ndarray
    """Chain extension rate, m/s."""
    l1_ddot: np.ndarray
    """Chain extension acceleration, m/s²."""
    theta: np.ndarray
    """A1 universal joint angle about X, rad."""
    phi: np.ndarray
    """A1 universal joint angle about the rotated Y, rad."""
    theta_dot: np.ndarray
    phi_dot: np.ndarray
    theta_ddot: np.ndarray
    phi_ddot: np.ndarray
    S1: np.ndarray
    """Unit chain direction A1 -> B1."""
    P: np.ndarray
    """Wheel centre, m."""
    B1: np.ndarray
    """RUPR platform joint, m."""
    V_B1: np.ndarray
    """Velocity of B1, m/s."""
    a_B1: np.ndarray
    """Acceleration of B1, m/s²."""
    omega: np.ndarray
    """Platform angular velocity, rad/s."""
    omega_dot: np.ndarray
    """Platform angular acceleration, rad/s²."""
    omega_chain: np.ndarray
    """RUPR chain (cylinder and piston) angular velocity, rad/s."""
    omega_chain_dot: np.ndarray
    """RUPR chain angular acceleration, rad/s²."""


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


def _rates(alpha, beta, dalpha, dbeta, ddalpha, ddbeta):
    arrays = [_finite(n, v) for n, v in (("alpha", alpha), ("beta", beta), ("alpha rate", dalpha),
                                         ("beta rate", dbeta), ("alpha acceleration", ddalpha),
                                         ("beta acceleration", ddbeta))]
    return _broadcast(*arrays)


def chain_kinematics(alpha, beta, dalpha, dbeta, ddalpha=0.0, ddbeta=0.0, *, params: LegParams,
                     check: bool = True) -> ChainKinematics:
    """Velocity and acceleration of the leg (MECHANISM.md §4, paper eq. 7-15).

    Args:
        alpha, beta: attitude, rad; dalpha, dbeta: rates, rad/s; ddalpha, ddbeta: rad/s².
        params: the leg.
        check: raise ``ValueError`` for attitudes outside the feasible set.
    """
    alpha, beta, da, db, dda, ddb = _rates(alpha, beta, dalpha, dbeta, ddalpha, ddbeta)
    if check:
        feasibility(alpha, beta, params).raise_if_infeasible()
    k = _kinematics(alpha, beta, da, db, dda, ddb, params)
    return ChainKinematics(
        l1=k["l1"], l1_dot=k["l1d"], l1_ddot=k["l1dd"],
        theta=np.arctan2(k["sth"], k["cth"]), phi=np.arcsin(np.clip(k["sph"], -1, 1)),
        theta_dot=k["thd"], phi_dot=k["phid"], theta_ddot=k["thdd"], phi_ddot=k["phidd"],
        S1=_stack(k["S"]), P=_stack(k["P"]), B1=_stack(k["B1"]), V_B1=_stack(k["V"]),
        a_B1=_stack(k["a"]), omega=_stack(k["w"]), omega_dot=_stack(k["dw"]),
        omega_chain=_stack(k["w1"]), omega_chain_dot=_stack(k["dw1"]),
    )


# ---------------------------------------------------------------------------------------------
# dynamics

class LegWrench(NamedTuple):
    """Actuator efforts and joint reactions of the leg (shapes as the broadcast attitude)."""

    F: np.ndarray
    """RUPR screw axial force, N; > 0 pushes B1 away from A1 (extends the chain)."""
    M: np.ndarray
    """RUPU torque about the beta axis Rx(alpha) y, N·m; > 0 drives +beta."""
    f_B1: np.ndarray
    """Force of the RUPR chain on the platform at B1, (..., 3) in {A}, N."""
    n_A1: np.ndarray
    """Constraint moment of the A1 universal joint on the chain, (..., 3) in {A}, N·m (the
    paper's "RUPR chain constraint torque", Fig. 9c); it is normal to both joint axes."""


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
    Ic = p._chain_inertia
    if p._has_chain_inertia:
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
    Ip = p._platform_inertia
    if p._has_platform_inertia:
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


def inverse_dynamics(alpha, beta, dalpha, dbeta, ddalpha, ddbeta, params: LegParams,
                     f_ext=None, n_ext=None, *, gravity=None, check: bool = True) -> LegWrench:
    """Screw force F and RUPU torque M that produce a platform motion, by Newton–Euler.

    Three rigid bodies: the cylinder (on the A1 universal joint), the piston (sliding in it; the
    screw force F acts between them), and the platform with its wheel (on U8 at O, wheel spin not
    modelled). B1 is a ball: it passes a force and no moment (the platform's spin is held by U8).
    The RUPU chain is massless and passes the torque M about the beta axis. The motors' reflected
    rotor inertias (``screw_armature``, ``drive_armature``) add to F and M.

    Args:
        alpha, beta: attitude, rad; dalpha, dbeta: rad/s; ddalpha, ddbeta: rad/s² (broadcast).
        params: the leg (masses, inertias, c, default gravity).
        f_ext: external force on the platform acting at the wheel centre P, (..., 3) in {A}, N
            (in the robot: the wheel's ground contact force). Default zero.
        n_ext: external moment on the platform, (..., 3) in {A}, N·m (the contact force's moment
            about P plus any other couple). Default zero.
        gravity: gravitational acceleration in {A}, (..., 3), m/s²; default ``params.gravity``.
            Inside a moving robot this is the trunk-frame gravity rotated into the leg frame.
        check: raise ``ValueError`` for attitudes outside the feasible set.

    Returns:
        :class:`LegWrench` with F (N), M (N·m), f_B1 (N) and n_A1 (N·m).

    Raises:
        ValueError: NaN/inf input, an infeasible attitude (with ``check``), or a singular pose.
    """
    gravity = params.gravity if gravity is None else gravity
    fast = _small_batch(alpha, beta, dalpha, dbeta, ddalpha, ddbeta, gravity, f_ext, n_ext)
    if fast is not None:  # finite, well-shaped: only the attitude is left to check
        shape, rows, alpha_b, beta_b = fast
        if check:
            feasibility(alpha_b, beta_b, params).raise_if_infeasible()
        return _inverse_dynamics_loop(shape, rows, params)
    alpha, beta, da, db, dda, ddb = _rates(alpha, beta, dalpha, dbeta, ddalpha, ddbeta)
    if check:
        feasibility(alpha, beta, params).raise_if_infeasible()
    zero3 = (0.0, 0.0, 0.0)
    g = _split(gravity, "gravity")
    f = zero3 if f_ext is None else _split(f_ext, "f_ext")
    n = zero3 if n_ext is None else _split(n_ext, "n_ext")
    shape = np.broadcast_shapes(alpha.shape, *(np.shape(x) for x in (*g, *f, *n)))
    k = _kinematics(alpha, beta, da, db, dda, ddb, params)
    F, M, lam, n_A1, det = _inverse_dynamics(k, params, g, f, n)
    if np.any(np.abs(det) < 1e-9 * k["l1"] * k["l1"] * params.h1):
        raise ValueError("leg pose is singular for the dynamics (B1 force not determined)")
    lam, n_A1 = _stack(lam), _stack(n_A1)
    return LegWrench(F=np.broadcast_to(F, shape).copy(), M=np.broadcast_to(M, shape).copy(),
                     f_B1=np.broadcast_to(lam, shape + (3,)).copy(), n_A1=np.broadcast_to(n_A1, shape + (3,)).copy())


SCALAR_BATCH_MAX = 16
"""Batches up to this many legs run leg by leg on Python floats: for a few legs numpy's per-call
overhead costs more than the arithmetic (see tests/benchmarks/bench_mechanism.py)."""


def _small_batch(alpha, beta, da, db, dda, ddb, g, f, n):
    """(shape, rows) of float lists for a finite batch of at most SCALAR_BATCH_MAX legs, else None.

    One array holds all 15 inputs per leg, so validation is one isfinite call; anything unusual
    (a big batch, NaN, odd shapes) returns None and takes the checked array path, which also
    produces the error messages.
    """
    rates = (alpha, beta, da, db, dda, ddb)
    if type(alpha) is np.ndarray and alpha.ndim == 1 and alpha.size <= SCALAR_BATCH_MAX:
        # the common case (a batch of legs, one array per quantity): one column_stack
        size = alpha.size
        vec, mat = (size,), (size, 3)
        if (all(type(x) is np.ndarray and x.shape == vec for x in rates)
                and all(type(v) is np.ndarray and v.shape == mat for v in (g, f, n))):
            rows = np.column_stack((*rates, g, f, n))
            if np.isfinite(rows).all():
                return vec, rows.tolist(), alpha, beta
            return None
    try:
        shape = np.broadcast_shapes(*(np.shape(x) for x in rates), np.shape(g)[:-1],
                                    () if f is None else np.shape(f)[:-1], () if n is None else np.shape(n)[:-1])
    except ValueError:
        return None
    size = math.prod(shape)
    if size > SCALAR_BATCH_MAX or any(v is not None and np.shape(v)[-1:] != (3,) for v in (g, f, n)):
        return None
    rows = np.zeros(shape + (15,))
    for i, x in enumerate(rates):
        rows[..., i] = x
    rows[..., 6:9] = g
    if f is not None:
        rows[..., 9:12] = f
    if n is not None:
        rows[..., 12:15] = n
    if not np.isfinite(rows).all():
        return None
    return shape, rows.reshape(size, 15).tolist(), rows[..., 0], rows[..., 1]


def _inverse_dynamics_loop(shape, rows, p: LegParams) -> LegWrench:
    """The same equations as the array path, one leg at a time on Python floats (:func:`_leg_float`)."""
    c = p._float_constants
    out = [_leg_float(*row, c) for row in rows]
    if out and min(abs(o[8]) for o in out) < 1e-9 * p.h1:
        raise ValueError("leg pose is singular for the dynamics (B1 force not determined)")
    out = np.array(out).reshape(shape + (9,))
    return LegWrench(F=out[..., 0], M=out[..., 1], f_B1=out[..., 2:5], n_A1=out[..., 5:8])


def _leg_float(alpha, beta, da, db, dda, ddb, gx, gy, gz, fx, fy, fz, nx, ny, nz, c):
    """One leg of :func:`_kinematics` + :func:`_inverse_dynamics`, written out on Python floats.

    The same equations, unrolled: about 3x faster than the component-tuple code on floats, and
    the hot path of the environment (4-12 legs per control step). ``c`` is
    ``LegParams._float_constants``. Returns (F, M, lam x, y, z, n_A1 x, y, z, det / l1²).
    """
    (h, r, R, e1, m1, e2, m2, mp, cp, arm_s, arm_d,
     I00, I01, I02, I11, I12, I22, J00, J01, J02, J11, J12, J22) = c
    ca, sa, cb, sb = cos(alpha), sin(alpha), cos(beta), sin(beta)
    # platform axes (columns of Rx(a) Ry(b))
    exx, exy, exz = cb, sa * sb, -ca * sb
    eyy, eyz = ca, sa
    ezx, ezy, ezz = sb, -sa * cb, ca * cb
    Px, Py, Pz = h * ezx, h * ezy, h * ezz
    Bx, By, Bz = Px, Py - r * eyy, Pz - r * eyz
    wx, wy, wz = da, db * ca, db * sa
    dwx, dwy, dwz = dda, ddb * ca - da * db * sa, ddb * sa + da * db * ca
    dx, dy, dz = Bx, By + R, Bz
    l1 = sqrt(dx * dx + dy * dy + dz * dz)
    il = 1.0 / l1
    Sx, Sy, Sz = dx * il, dy * il, dz * il
    Vx, Vy, Vz = wy * Bz - wz * By, wz * Bx - wx * Bz, wx * By - wy * Bx
    ax = dwy * Bz - dwz * By + wy * Vz - wz * Vy
    ay = dwz * Bx - dwx * Bz + wz * Vx - wx * Vz
    az = dwx * By - dwy * Bx + wx * Vy - wy * Vx
    l1d = Vx * Sx + Vy * Sy + Vz * Sz
    Sdx, Sdy, Sdz = (Vx - l1d * Sx) * il, (Vy - l1d * Sy) * il, (Vz - l1d * Sz) * il
    l1dd = ax * Sx + ay * Sy + az * Sz + l1 * (Sdx * Sdx + Sdy * Sdy + Sdz * Sdz)
    Sddx = (ax - l1dd * Sx - 2.0 * l1d * Sdx) * il
    Sddy = (ay - l1dd * Sy - 2.0 * l1d * Sdy) * il
    Sddz = (az - l1dd * Sz - 2.0 * l1d * Sdz) * il
    cph2 = Sy * Sy + Sz * Sz
    cph = sqrt(cph2)
    sph = Sx
    cth, sth = Sz / cph, -Sy / cph
    phid = Sdx / cph
    phidd = (Sddx + sph * phid * phid) / cph
    q = -Sdy * Sz + Sy * Sdz
    thd = q / cph2
    qd = -Sddy * Sz + Sy * Sddz
    n2d = 2.0 * (Sy * Sdy + Sz * Sdz)
    thdd = (qd - thd * n2d) / cph2
    # chain: cylinder e1 S, piston (l1 - e2) S
    s2 = l1 - e2
    a2x = l1dd * Sx + 2.0 * l1d * Sdx + s2 * Sddx
    a2y = l1dd * Sy + 2.0 * l1d * Sdy + s2 * Sddy
    a2z = l1dd * Sz + 2.0 * l1d * Sdz + s2 * Sddz
    k1, k2 = e1 * m1, s2 * m2
    ux = k1 * (e1 * Sddx - gx) + k2 * (a2x - gx)
    uy = k1 * (e1 * Sddy - gy) + k2 * (a2y - gy)
    uz = k1 * (e1 * Sddz - gz) + k2 * (a2z - gz)
    Lx, Ly, Lz = Sy * uz - Sz * uy, Sz * ux - Sx * uz, Sx * uy - Sy * ux
    if I00 or I11 or I22:
        # body frame of the chain: columns cx, kx, S
        cxx, cxy, cxz = cph, sth * sph, -cth * sph
        w1x, w1y, w1z = thd, phid * cth, phid * sth
        dw1x, dw1y, dw1z = thdd, phidd * cth - thd * phid * sth, phidd * sth + thd * phid * cth
        W0 = cxx * w1x + cxy * w1y + cxz * w1z
        W1 = cth * w1y + sth * w1z
        W2 = Sx * w1x + Sy * w1y + Sz * w1z
        D0 = cxx * dw1x + cxy * dw1y + cxz * dw1z
        D1 = cth * dw1y + sth * dw1z
        D2 = Sx * dw1x + Sy * dw1y + Sz * dw1z
        IW0 = I00 * W0 + I01 * W1 + I02 * W2
        IW1 = I01 * W0 + I11 * W1 + I12 * W2
        IW2 = I02 * W0 + I12 * W1 + I22 * W2
        b0 = I00 * D0 + I01 * D1 + I02 * D2 + W1 * IW2 - W2 * IW1
        b1 = I01 * D0 + I11 * D1 + I12 * D2 + W2 * IW0 - W0 * IW2
        b2 = I02 * D0 + I12 * D1 + I22 * D2 + W0 * IW1 - W1 * IW0
        Lx += b0 * cxx + b2 * Sx
        Ly += b0 * cxy + b1 * cth + b2 * Sy
        Lz += b0 * cxz + b1 * sth + b2 * Sz
    # platform
    Qx = -(Py * fz - Pz * fy) - nx
    Qy = -(Pz * fx - Px * fz) - ny
    Qz = -(Px * fy - Py * fx) - nz
    if mp:
        # a_c = c (dw x ez + w x (w x ez)), moment c m ez x (a_c - g)
        t1x, t1y, t1z = wy * ezz - wz * ezy, wz * ezx - wx * ezz, wx * ezy - wy * ezx
        acx = cp * (dwy * ezz - dwz * ezy + wy * t1z - wz * t1y) - gx
        acy = cp * (dwz * ezx - dwx * ezz + wz * t1x - wx * t1z) - gy
        acz = cp * (dwx * ezy - dwy * ezx + wx * t1y - wy * t1x) - gz
        km = cp * mp
        Qx += km * (ezy * acz - ezz * acy)
        Qy += km * (ezz * acx - ezx * acz)
        Qz += km * (ezx * acy - ezy * acx)
    if J00 or J11 or J22:
        W0 = exx * wx + exy * wy + exz * wz
        W1 = eyy * wy + eyz * wz
        W2 = ezx * wx + ezy * wy + ezz * wz
        D0 = exx * dwx + exy * dwy + exz * dwz
        D1 = eyy * dwy + eyz * dwz
        D2 = ezx * dwx + ezy * dwy + ezz * dwz
        IW0 = J00 * W0 + J01 * W1 + J02 * W2
        IW1 = J01 * W0 + J11 * W1 + J12 * W2
        IW2 = J02 * W0 + J12 * W1 + J22 * W2
        b0 = J00 * D0 + J01 * D1 + J02 * D2 + W1 * IW2 - W2 * IW1
        b1 = J01 * D0 + J11 * D1 + J12 * D2 + W2 * IW0 - W0 * IW2
        b2 = J02 * D0 + J12 * D1 + J22 * D2 + W0 * IW1 - W1 * IW0
        Qx += b0 * exx + b2 * ezx
        Qy += b0 * exy + b1 * eyy + b2 * ezy
        Qz += b0 * exz + b1 * eyz + b2 * ezz
    # lam from rows r1 = x × d, r2 = kx × d, r3 = x × B1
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
    bxB_x = eyy * Bz - eyz * By
    bxB_y = eyz * Bx
    bxB_z = -eyy * Bx
    M = Qy * eyy + Qz * eyz - (lx * bxB_x + ly * bxB_y + lz * bxB_z) + arm_d * ddb
    F = m2 * ((a2x - gx) * Sx + (a2y - gy) * Sy + (a2z - gz) * Sz) + lx * Sx + ly * Sy + lz * Sz + arm_s * l1dd
    return (F, M, lx, ly, lz, Lx + dy * lz - dz * ly, Ly + dz * lx - dx * lz, Lz + dx * ly - dy * lx,
            det / (l1 * l1))


# ---------------------------------------------------------------------------------------------
# feasible set

class Feasibility(NamedTuple):
    """Which attitudes satisfy each limit (boolean arrays of the broadcast input shape).

    ``ok`` is the feasible set: all of the named limits hold.
    """

    ok: np.ndarray
    stroke: np.ndarray
    """l1_min <= l1 <= l1_max."""
    alpha: np.ndarray
    """alpha inside alpha_limits."""
    beta: np.ndarray
    """beta inside beta_limits."""
    theta: np.ndarray
    """A1 joint angle theta inside theta_limits."""
    phi: np.ndarray
    """A1 joint angle phi inside phi_limits."""
    transmission: np.ndarray
    """At least transmission_margin away from the RUPR chain's singular poses."""
    wheel_clearance: np.ndarray
    """The wheel's inner rim stays at Z >= wheel_z_min (clear of the trunk)."""
    l1: np.ndarray
    """The chain length at each attitude, m (for messages and clamping)."""

    def raise_if_infeasible(self) -> None:
        """Raise ``ValueError`` naming the first violated leg quantity, if any attitude is infeasible."""
        if np.asarray(self.ok).all():
            return
        for name in ("stroke", "alpha", "beta", "theta", "phi", "transmission", "wheel_clearance"):
            mask = np.asarray(getattr(self, name))
            if not np.all(mask):
                i = tuple(int(j) for j in np.argwhere(~mask)[0]) if mask.ndim else ()
                detail = f" (l1 = {np.asarray(self.l1)[i]:.6g} m)" if name == "stroke" else ""
                where = f" at index {i}" if i else ""
                raise ValueError(f"leg attitude infeasible{where}: {_LIMIT_TEXT[name]} violated{detail}")


_LIMIT_TEXT = {
    "stroke": "RUPR chain length l1 outside [l1_min, l1_max]",
    "alpha": "alpha outside alpha_limits",
    "beta": "beta (= gamma) outside beta_limits",
    "theta": "A1 joint angle theta outside theta_limits",
    "phi": "A1 joint angle phi outside phi_limits",
    "transmission": "transmission margin to the RUPR singular pose",
    "wheel_clearance": "wheel rim Z below wheel_z_min (wheel hits the trunk)",
}


def _wheel_inner_rim_z(cos_tilt, p: LegParams):
    """Lowest Z in {A} of the wheel's inner rim; the axle OP makes the angle ``tilt`` with Z."""
    sin_tilt = np.sqrt(np.maximum(1.0 - cos_tilt * cos_tilt, 0.0))
    return (p.h - 0.5 * p.wheel_width) * cos_tilt - p.wheel_radius * sin_tilt


def feasibility(alpha, beta, params: LegParams) -> Feasibility:
    """Vectorised check of stroke, joint, transmission and clearance limits (MECHANISM.md §3)."""
    p = params
    alpha, beta = _broadcast(_finite("alpha", alpha), _finite("beta", beta))
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    l1 = np.sqrt(_l1_squared(ca, sa, cb, p))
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
    return Feasibility(ok=ok, l1=l1, **masks)


def sample_workspace(params: LegParams, n: int = 201) -> dict[str, np.ndarray]:
    """The reachable set of the wheel centre P on a grid of attitudes (the paper's Fig. 8).

    Args:
        params: the leg.
        n: grid points per attitude angle over ``alpha_limits`` × ``beta_limits``.

    Returns:
        dict with ``alpha``, ``beta`` (n×n grids, rad), ``feasible`` (n×n bool) and ``P``
        (the feasible wheel centres, (k, 3), m).
    """
    a = np.linspace(*params.alpha_limits, n)
    b = np.linspace(*params.beta_limits, n)
    alpha, beta = np.meshgrid(a, b, indexing="ij")
    ok = feasibility(alpha, beta, params).ok
    P = wheel_centre(alpha[ok], beta[ok], params)
    return {"alpha": alpha, "beta": beta, "feasible": ok, "P": P}
