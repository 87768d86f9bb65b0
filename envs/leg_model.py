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


def add_leg(spec: mujoco.MjSpec, parent: mujoco.MjsBody, params: LegParams, prefix: str = "",
            pos=(0.0, 0.0, 0.0), quat=(1.0, 0.0, 0.0, 0.0), visual: bool = True) -> LegNames:
    """Add one closed-chain leg under ``parent``; its frame {A} sits at ``pos``/``quat`` in the parent.

    ``spec.compiler.degree`` must be False (angles in radians). Returns the element names.
    """
    if spec.compiler.degree:
        raise ValueError("add_leg needs spec.compiler.degree = False (angles in radians)")
    p, n = params, LegNames.with_prefix(prefix)
    base = parent.add_body(name=f"{prefix}base", pos=list(pos), quat=list(quat))

    platform = base.add_body(name=n.platform)
    _hinge(platform, n.alpha, (1, 0, 0), p.alpha_limits)
    _hinge(platform, n.beta, (0, 1, 0), p.beta_limits)
    _inertial(platform, p.m, (0, 0, p.c), p.Ip)
    platform.add_site(name=n.b1, pos=[0, -p.r, p.h])
    platform.add_site(name=n.p, pos=[0, 0, p.h])

    cylinder = base.add_body(name=n.cylinder, pos=[0, -p.R, 0])
    _hinge(cylinder, n.theta, (1, 0, 0), p.theta_limits)
    _hinge(cylinder, n.phi, (0, 1, 0), p.phi_limits)
    _inertial(cylinder, p.m1, (0, 0, p.e1), p.I1)

    piston = cylinder.add_body(name=n.piston)
    piston.add_joint(name=n.l1, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1],
                     limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[p.l1_min, p.l1_max])
    _inertial(piston, p.m2, (0, 0, -p.e2), p.I2)
    piston.add_site(name=n.tip, pos=[0, 0, 0])

    if visual:
        rad = 0.02 * p.h
        platform.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, p.h], size=[rad, 0, 0],
                          contype=0, conaffinity=0, rgba=[0.6, 0.6, 0.65, 1])
        platform.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, p.h, 0, -p.r, p.h], size=[rad, 0, 0],
                          contype=0, conaffinity=0, rgba=[0.6, 0.6, 0.65, 1])
        cylinder.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, p.l1_min], size=[1.5 * rad, 0, 0],
                          contype=0, conaffinity=0, rgba=[0.2, 0.4, 0.8, 1])
        piston.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, -(p.l1_max - p.l1_min), 0, 0, 0],
                        size=[rad, 0, 0], contype=0, conaffinity=0, rgba=[0.9, 0.5, 0.1, 1])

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
