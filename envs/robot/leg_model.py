"""MuJoCo bodies of one RUPU–RUPR leg, built with ``mujoco.MjSpec`` from a :class:`LegParams`.

The leg is simulated as the closed chain it is:

* ``{prefix}platform``: the moving platform (with the wheel's mass unless a wheel body is added)
  on two hinges at O, ``{prefix}alpha`` about X then ``{prefix}beta`` about the rotated Y, so its
  orientation is Rx(alpha) Ry(beta) as in :mod:`wheelleg.envs.mechanism`.
* ``{prefix}cylinder``: on two hinges at A1, ``{prefix}theta`` about X then ``{prefix}phi`` about
  the rotated Y; its z axis is the chain direction S1.
* ``{prefix}piston``: slides along the cylinder's z axis; the slide coordinate ``{prefix}l1`` is
  the chain length |A1B1| (the piston body's origin is its tip).
* an equality ``connect`` between the sites ``{prefix}tip`` (piston) and ``{prefix}b1`` (platform)
  closes the loop at B1: a ball joint, force and no moment.

MuJoCo refuses moving bodies without mass; a leg whose chain is massless in ``LegParams`` gets
``MIN_MASS`` kg on its chain bodies (their contribution is far below any tolerance used here).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from wheelleg.envs.mechanism import LegParams

MIN_MASS = 1e-12
"""kg and kg·m²: stand-in for zero mass and inertia on moving bodies (MuJoCo needs > 0)."""


@dataclass(frozen=True)
class LegNames:
    """Names of the MuJoCo elements of one leg."""

    platform: str
    cylinder: str
    piston: str
    alpha: str
    beta: str
    theta: str
    phi: str
    l1: str
    tip: str
    b1: str
    p: str
    loop: str

    @classmethod
    def with_prefix(cls, prefix: str) -> "LegNames":
        return cls(**{f: f"{prefix}{f}" for f in cls.__dataclass_fields__})


def _inertial(body: mujoco.MjsBody, mass: float, com, inertia) -> None:
    inertia = np.asarray(inertia, dtype=float)
    if mass <= 0 or not np.any(inertia):
        mass, inertia = max(mass, MIN_MASS), inertia + MIN_MASS * np.eye(3)
    body.explicitinertial = True
    body.mass = mass
    body.ipos = list(com)
    # MuJoCo's fullinertia order: Ixx, Iyy, Izz, Ixy, Ixz, Iyz
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]


def _hinge(body: mujoco.MjsBody, name: str, axis, limits) -> None:
    body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(axis), pos=[0, 0, 0],
                   limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=list(limits))


@dataclass(frozen=True)
class WheelSpec:
    """A wheel spinning on R2 about the platform z axis at P (its own body and hinge)."""

    radius: float
    width: float
    mass: float
    inertia: tuple[float, float, float]
    friction: float = 1.0
    damping: float = 0.0
    """Bearing and gear viscous friction, N·m·s/rad."""
    armature: float = 0.0
    """Drive inertia reflected onto the wheel joint, kg·m²."""


def add_leg(spec: mujoco.MjSpec, parent: mujoco.MjsBody, params: LegParams, prefix: str = "",
            pos=(0.0, 0.0, 0.0), quat=(1.0, 0.0, 0.0, 0.0), visual: bool = True,
            platform_inertial: tuple[float, float, tuple[float, float, float]] | None = None,
            wheel: WheelSpec | None = None) -> LegNames:
    """Add one closed-chain leg under ``parent``; its frame {A} sits at ``pos``/``quat`` in the parent.

    By default the platform body carries the composite platform-plus-wheel mass of ``params``
    (m, c, Ip). With ``wheel``, the wheel is its own body on the hinge ``{prefix}wheel`` and the
    platform carries ``platform_inertial = (mass, com_z, principal inertia)`` of the bracket alone.
    ``spec.compiler.degree`` must be False (angles in radians). Returns the element names.
    """
    if spec.compiler.degree:
        raise ValueError("add_leg needs spec.compiler.degree = False (angles in radians)")
    if (wheel is None) != (platform_inertial is None):
        raise ValueError("give both wheel and platform_inertial, or neither")
    p, n = params, LegNames.with_prefix(prefix)
    base = parent.add_body(name=f"{prefix}base", pos=list(pos), quat=list(quat))

    platform = base.add_body(name=n.platform)
    _hinge(platform, n.alpha, (1, 0, 0), p.alpha_limits)
    _hinge(platform, n.beta, (0, 1, 0), p.beta_limits)
    platform.joints[-1].armature = p.drive_armature
    if wheel is None:
        _inertial(platform, p.m, (0, 0, p.c), p.Ip)
    else:
        mass, com_z, inertia = platform_inertial
        _inertial(platform, mass, (0, 0, com_z), np.diag(inertia))
    platform.add_site(name=n.b1, pos=[0, -p.r, p.h])
    platform.add_site(name=n.p, pos=[0, 0, p.h])

    cylinder = base.add_body(name=n.cylinder, pos=[0, -p.R, 0])
    _hinge(cylinder, n.theta, (1, 0, 0), p.theta_limits)
    _hinge(cylinder, n.phi, (0, 1, 0), p.phi_limits)
    _inertial(cylinder, p.m1, (0, 0, p.e1), p.I1)

    piston = cylinder.add_body(name=n.piston)
    piston.add_joint(name=n.l1, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1], armature=p.screw_armature,
                     limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[p.l1_min, p.l1_max])
    _inertial(piston, p.m2, (0, 0, -p.e2), p.I2)
    piston.add_site(name=n.tip, pos=[0, 0, 0])

    if wheel is not None:
        body = platform.add_body(name=f"{prefix}wheel", pos=[0, 0, p.h])
        body.add_joint(name=f"{prefix}wheel", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                       damping=wheel.damping, armature=wheel.armature)
        _inertial(body, wheel.mass, (0, 0, 0), np.diag(wheel.inertia))
        body.add_geom(name=f"{prefix}wheel", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                      size=[wheel.radius, wheel.width / 2, 0], friction=[wheel.friction, 0.005, 0.0001],
                      rgba=[0.12, 0.12, 0.12, 1], condim=3)
        if visual:  # spokes make the spin visible
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.9 * wheel.radius, 0.1 * wheel.radius, wheel.width / 2 + 1e-3],
                          contype=0, conaffinity=0, rgba=[0.8, 0.8, 0.2, 1])

    if visual:
        rad = 0.04 * p.h
        grey, blue, orange = [0.6, 0.6, 0.65, 1], [0.2, 0.4, 0.8, 1], [0.9, 0.5, 0.1, 1]
        platform.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, p.h], size=[rad, 0, 0],
                          contype=0, conaffinity=0, rgba=grey)
        platform.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, p.h, 0, -p.r, p.h], size=[rad, 0, 0],
                          contype=0, conaffinity=0, rgba=grey)
        base.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, -p.R, 0], size=[rad, 0, 0],
                      contype=0, conaffinity=0, rgba=grey, mass=0)  # the static platform's post, O to A1
        cylinder.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, p.l1_min],
                          size=[1.5 * rad, 0, 0], contype=0, conaffinity=0, rgba=blue)
        piston.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, -(p.l1_max - p.l1_min), 0, 0, 0],
                        size=[rad, 0, 0], contype=0, conaffinity=0, rgba=orange)

    spec.add_equality(name=n.loop, type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_SITE,
                      name1=n.tip, name2=n.b1)
    return n


def single_leg_spec(params: LegParams, visual: bool = False) -> tuple[mujoco.MjSpec, LegNames]:
    """A spec holding one leg fixed to the world, its frame {A} the world frame, gravity from params."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.gravity = list(params.gravity)
    names = add_leg(spec, spec.worldbody, params, visual=visual)
    return spec, names
