"""Kinematics and Newton–Euler dynamics of the RUPU–RUPR spherical parallel leg.

Reference: Sang, Chen, Gao, *Dynamics Investigation of RUPU-RUPR Spherical Parallel Mechanism for
Wheel-Legged Mobile Robot*, Trans. CSAM 48(8), 2017 ("the paper"), with the conventions and
corrections of docs/mechanism.md.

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

All functions broadcast over numpy arrays of attitudes; scalar inputs give 0-d arrays. They validate
and broadcast their inputs, then run the compiled one-leg equations of
:mod:`~wheelleg.envs.mechanism.kernels` over the batch: every equation is written once, there.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from wheelleg.envs.mechanism import kernels
from wheelleg.envs.mechanism.params import LegParams

__all__ = [
    "LegParams",
    "ChainKinematics",
    "LegWrench",
    "Feasibility",
    "platform_rotation",
    "wheel_centre",
    "b1_position",
    "inverse_kinematics",
    "chain_pose",
    "forward_kinematics",
    "chain_length",
    "chain_kinematics",
    "inverse_dynamics",
    "feasibility",
    "sample_workspace",
]


# ---------------------------------------------------------------------------------------------
# validation and batching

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
    # a scalar (a rate of 0.0) by math.isfinite: numpy's all() of a 0-d array costs 2.5 µs
    if not (math.isfinite(a) if a.ndim == 0 else np.isfinite(a).all()):
        bad = np.argwhere(~np.isfinite(a))
        where = f" at index {tuple(int(j) for j in bad[0])}" if a.ndim else ""
        raise ValueError(f"leg {name} is NaN or infinite{where}")
    return a


def _rows(scalars, vectors=()) -> tuple[tuple[int, ...], np.ndarray]:
    """(broadcast shape, C-contiguous (n, k) float64 rows) of per-leg ``scalars`` (arrays of the
    batch shape) then ``vectors`` (arrays with a last axis of 3, spread over three columns)."""
    shape = np.broadcast_shapes(*(a.shape for a in scalars), *(v.shape[:-1] for v in vectors))
    n = int(np.prod(shape, dtype=np.int64))
    width = len(scalars) + 3 * len(vectors)
    rows = np.empty((n, width))
    batch = rows.reshape(shape + (width,))  # a view: each input broadcasts in its assignment
    for j, a in enumerate(scalars):
        batch[..., j] = a
    for j, v in enumerate(vectors):
        batch[..., len(scalars) + 3 * j:len(scalars) + 3 * j + 3] = v
    return shape, rows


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
    return chain_kinematics(alpha, beta, 0.0, 0.0, params=params, check=False).P


def b1_position(alpha, beta, params: LegParams) -> np.ndarray:
    """RUPR platform joint B1 = T_P [0, -r, h] in {A}, shape (..., 3), m."""
    return chain_kinematics(alpha, beta, 0.0, 0.0, params=params, check=False).B1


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
    f = feasibility(alpha, beta, params)
    if check:
        f.raise_if_infeasible()
    return f.l1, beta.copy()


def chain_length(alpha, beta, params: LegParams) -> np.ndarray:
    """The RUPR chain length l1 of :func:`inverse_kinematics`, m, without the feasibility check."""
    return inverse_kinematics(alpha, beta, params, check=False)[0]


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


def _rates(alpha, beta, dalpha, dbeta, ddalpha, ddbeta):
    """The six inputs as finite float arrays, checked to broadcast together (left unbroadcast:
    :func:`_rows` broadcasts them into its rows, :func:`feasibility` the attitude)."""
    arrays = [_finite(n, v) for n, v in (("alpha", alpha), ("beta", beta), ("alpha rate", dalpha),
                                         ("beta rate", dbeta), ("alpha acceleration", ddalpha),
                                         ("beta acceleration", ddbeta))]
    np.broadcast_shapes(*(a.shape for a in arrays))  # ValueError on shapes that do not broadcast
    return arrays


def chain_kinematics(alpha, beta, dalpha, dbeta, ddalpha=0.0, ddbeta=0.0, *, params: LegParams,
                     check: bool = True) -> ChainKinematics:
    """Velocity and acceleration of the leg (docs/mechanism.md §4, paper eq. 7-15).

    Args:
        alpha, beta: attitude, rad; dalpha, dbeta: rates, rad/s; ddalpha, ddbeta: rad/s².
        params: the leg.
        check: raise ``ValueError`` for attitudes outside the feasible set.
    """
    alpha, beta, da, db, dda, ddb = _rates(alpha, beta, dalpha, dbeta, ddalpha, ddbeta)
    if check:
        feasibility(alpha, beta, params).raise_if_infeasible()
    shape, rows = _rows((alpha, beta, da, db, dda, ddb))
    out = np.empty((rows.shape[0], len(kernels.KINEMATICS_COLUMNS)))
    kernels.kinematics_batch(rows, params.record, out)
    # views of the output's columns (a vector's x, y, z are neighbours): building the 18 fields
    # as copies took most of a call's time (about 0.1 ms of the env's reset)
    k = out.reshape(shape + (out.shape[1],))
    col = _KINEMATICS_COLUMN
    one = lambda name: k[..., col[name]]  # noqa: E731
    vec = lambda name: k[..., col[name + "x"]:col[name + "x"] + 3]  # noqa: E731
    return ChainKinematics(
        l1=one("l1"), l1_dot=one("l1_dot"), l1_ddot=one("l1_ddot"), theta=one("theta"), phi=one("phi"),
        theta_dot=one("theta_dot"), phi_dot=one("phi_dot"), theta_ddot=one("theta_ddot"), phi_ddot=one("phi_ddot"),
        S1=vec("S"), P=vec("P"), B1=vec("B"), V_B1=vec("V"), a_B1=vec("a"), omega=vec("w"),
        omega_dot=vec("dw"), omega_chain=vec("w1"), omega_chain_dot=vec("dw1"),
    )


def chain_pose(alpha, beta, params: LegParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(l1, theta, phi) of the leg at rest at the attitudes ``alpha``, ``beta`` (rad, 1-D, of one
    length): those fields of :func:`chain_kinematics` at zero rates, from the same kernel, and its
    ``ValueError`` for an infeasible attitude. For a pose to put the model in (a reset):
    chain_kinematics' checks of its six inputs, the feasibility's seven masks and its 18 fields
    took 0.2 ms of a 0.7 ms reset."""
    a = np.ascontiguousarray(_finite("alpha", alpha))
    b = np.ascontiguousarray(_finite("beta", beta))
    if a.ndim != 1 or a.shape != b.shape:
        raise ValueError(f"alpha and beta must be 1-D of one length, got shapes {a.shape} and {b.shape}")
    flags, l1 = np.empty(a.shape, np.int64), np.empty(a.shape)
    kernels.limit_flags_batch(a, b, params.record, flags, l1)
    if flags.any():
        feasibility(a, b, params).raise_if_infeasible()
    rows = np.zeros((a.shape[0], 6))  # (alpha, beta, rates, accelerations), as chain_kinematics' rows
    rows[:, 0], rows[:, 1] = a, b
    out = np.empty((a.shape[0], len(kernels.KINEMATICS_COLUMNS)))
    kernels.kinematics_batch(rows, params.record, out)
    col = _KINEMATICS_COLUMN
    return out[:, col["l1"]], out[:, col["theta"]], out[:, col["phi"]]


_KINEMATICS_COLUMN = {name: j for j, name in enumerate(kernels.KINEMATICS_COLUMNS)}
"""Column of each :data:`~wheelleg.envs.mechanism.kernels.KINEMATICS_COLUMNS` entry in the batch's output."""
assert all(_KINEMATICS_COLUMN[v + "y"] == _KINEMATICS_COLUMN[v + "x"] + 1 == _KINEMATICS_COLUMN[v + "z"] - 1
           for v in ("S", "P", "B", "V", "a", "w", "dw", "w1", "dw1")), "a vector's columns must be neighbours"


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
    alpha, beta, da, db, dda, ddb = _rates(alpha, beta, dalpha, dbeta, ddalpha, ddbeta)
    vectors = []
    for name, v in (("gravity", params.gravity if gravity is None else gravity), ("f_ext", f_ext), ("n_ext", n_ext)):
        vectors.append(np.zeros(3) if v is None else np.stack(_split(v, name), axis=-1))
    if check:
        feasibility(alpha, beta, params).raise_if_infeasible()
    shape, rows = _rows((alpha, beta, da, db, dda, ddb), vectors)
    out = np.empty((rows.shape[0], len(kernels.Wrench._fields)))
    kernels.wrench_batch(rows, params.record, out)
    if np.any(np.abs(out[:, -1]) < params.record["singular_det"][0]):
        raise ValueError("leg pose is singular for the dynamics (B1 force not determined)")
    out = out.reshape(shape + (len(kernels.Wrench._fields),))
    return LegWrench(F=out[..., 0], M=out[..., 1], f_B1=out[..., 2:5], n_A1=out[..., 5:8])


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


def feasibility(alpha, beta, params: LegParams) -> Feasibility:
    """Vectorised check of stroke, joint, transmission and clearance limits (docs/mechanism.md §3)."""
    alpha, beta = _broadcast(_finite("alpha", alpha), _finite("beta", beta))
    shape = alpha.shape
    a = np.ascontiguousarray(alpha, dtype=float).reshape(-1)
    b = np.ascontiguousarray(beta, dtype=float).reshape(-1)
    flags, l1 = np.empty(a.shape, np.int64), np.empty(a.shape)
    kernels.limit_flags_batch(a, b, params.record, flags, l1)
    held = (flags[:, None] >> _LIMIT_BITS) & 1 == 0  # (n, limits): every mask in one pass
    masks = {name: held[:, i].reshape(shape) for i, name in enumerate(kernels.LIMITS)}
    return Feasibility(ok=(flags == 0).reshape(shape), l1=l1.reshape(shape), **masks)


_LIMIT_BITS = np.arange(len(kernels.LIMITS))
"""Bit ``i`` of :func:`~wheelleg.envs.mechanism.kernels.limit_flags` is set where ``LIMITS[i]`` is violated."""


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
