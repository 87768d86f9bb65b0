"""The parameters of one RUPU–RUPR leg, and their record for the compiled functions."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import cached_property

import numpy as np

SINGULAR_DET_RATIO = 1e-9
"""A pose is singular for the dynamics where the determinant of the B1-force equations over l1²
is below this times |OB1| (m): the B1 force is then not determined (docs/mechanism.md §5)."""

RECORD_FIELDS = (
    "h", "r", "R", "l1_min", "l1_max", "e1", "m1", "e2", "m2", "m", "c", "screw_armature", "drive_armature",
    "Ic00", "Ic01", "Ic02", "Ic11", "Ic12", "Ic22", "Ip00", "Ip01", "Ip02", "Ip11", "Ip12", "Ip22",
    "alpha_lo", "alpha_hi", "beta_lo", "beta_hi", "theta_lo", "theta_hi", "phi_lo", "phi_hi",
    "transmission_margin", "wheel_radius", "rim_h", "wheel_z_min", "singular_det",
)
"""Fields of :attr:`LegParams.record`: the :class:`LegParams` fields (limits split into ``_lo``,
``_hi``), the chain inertia ``Ic`` = I1 + I2 and the platform inertia ``Ip`` (upper triangles),
``rim_h`` = h - wheel_width / 2 and the singularity threshold ``singular_det``."""
RECORD_DTYPE = np.dtype([(name, np.float64) for name in RECORD_FIELDS])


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
        """The paper's §5 simulation case (docs/mechanism.md §6).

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
    def record(self) -> np.ndarray:
        """The leg as a (1,) structured array of floats (fields :data:`RECORD_FIELDS`): compiled
        code takes the array (cheaper to pass than a record) and reads ``record[0].<field>``."""
        Ic = np.add(self.I1, self.I2)  # cylinder and piston turn together: their inertias add
        values = dict(
            h=self.h, r=self.r, R=self.R, l1_min=self.l1_min, l1_max=self.l1_max,
            e1=self.e1, m1=self.m1, e2=self.e2, m2=self.m2, m=self.m, c=self.c,
            screw_armature=self.screw_armature, drive_armature=self.drive_armature,
            alpha_lo=self.alpha_limits[0], alpha_hi=self.alpha_limits[1],
            beta_lo=self.beta_limits[0], beta_hi=self.beta_limits[1],
            theta_lo=self.theta_limits[0], theta_hi=self.theta_limits[1],
            phi_lo=self.phi_limits[0], phi_hi=self.phi_limits[1],
            transmission_margin=self.transmission_margin, wheel_radius=self.wheel_radius,
            rim_h=self.h - 0.5 * self.wheel_width, wheel_z_min=self.wheel_z_min,
            singular_det=SINGULAR_DET_RATIO * self.h1,
        )
        for name, I in (("Ic", Ic), ("Ip", np.asarray(self.Ip))):
            for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
                values[f"{name}{i}{j}"] = I[i, j]
        rec = np.zeros(1, RECORD_DTYPE)
        for name in RECORD_FIELDS:
            rec[name] = values.pop(name)
        assert not values, f"LegParams.record: fields without a slot: {sorted(values)}"
        rec.flags.writeable = False
        return rec

