"""MuJoCo model of the four-leg wheel-legged robot, built with ``mujoco.MjSpec``.

A free-floating trunk with four closed-chain RUPU–RUPR legs (:mod:`wheelleg.envs.robot.leg_model`),
one wheel on each leg's platform, and per left/right pair an open differential: a velocity
servo on a fixed tendon ``0.5 (q_left - q_right)`` (the carrier), which passes the same torque to
both wheels. Every number comes from :class:`~wheelleg.envs.robot.params.RobotParams`.

Actuators, in this order: ``{leg}_screw`` (position servo on the slide l1, force ±F_max),
``{leg}_drive`` (position servo on the beta hinge, the RUPU motor gamma = beta, torque ±M_max)
for fl, fr, rl, rr; then ``front_diff`` and ``rear_diff`` (carrier speed servos, rad/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from wheelleg.envs.robot.leg_model import LegNames, WheelSpec, add_leg
from wheelleg.envs.robot.params import RobotParams
from wheelleg.envs.robot.terrain import Terrain, add_terrain_geoms, apply_terrain
from wheelleg.envs.robot.terrain_map import TerrainMapParams, generate


ROBOT_GEOM_GROUP = 1
"""Geom group of every robot geom; the floor and the terrain blocks are in group 0 (so a ray cast
with ``geomgroup`` 0 only sees the ground)."""

STAND_HEIGHT = 1.0
"""Trunk height, m, of the fixed-trunk ("on a stand") model."""


def yaw_of_quat(q) -> float:
    """Heading of a unit quaternion (w, x, y, z): the rotation about world z, rad in (-π, π]."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else (float(v) for v in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _quat_from_matrix(R: np.ndarray) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, dtype=float).ravel())
    return q.tolist()


def build_robot_spec(params: RobotParams | None = None, *, fixed_trunk: bool = False,
                     visual: bool = True, terrain_map: TerrainMapParams | None = None) -> mujoco.MjSpec:
    """The robot on a floor with parked terrain blocks.

    Args:
        params: the robot; default ``RobotParams()``.
        fixed_trunk: weld the trunk to the world ("on a stand") instead of a free joint.
        visual: add the legs' visual geoms (no effect on the dynamics).
        terrain_map: a heightfield floor for maps of these parameters instead of the plane
            (:func:`~wheelleg.envs.robot.terrain.add_terrain_geoms`).
    """
    P = params or RobotParams()
    spec = mujoco.MjSpec()
    spec.modelname = "wheelleg"
    spec.compiler.degree = False
    opt = spec.option
    opt.timestep = P.sim.timestep
    opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{P.sim.integrator.upper()}")
    opt.iterations = P.sim.iterations
    opt.gravity = [0.0, 0.0, -P.gravity]
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960

    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.2, 0.3, 0.4], rgb2=[0.1, 0.2, 0.3], width=512, height=512)
    spec.add_material(name="grid", texrepeat=[8, 8], reflectance=0.1, textures=["", "grid"])
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.4, 0.6, 0.8], rgb2=[0, 0, 0], width=256, height=256)
    spec.worldbody.add_light(pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.7, 0.7, 0.7])
    add_terrain_geoms(spec, terrain_map=terrain_map)

    t = P.trunk
    # on the stand the trunk is held high enough that no wheel reaches the floor
    z0 = STAND_HEIGHT if fixed_trunk else P.nominal_ride_height + 0.01
    trunk = spec.worldbody.add_body(name="trunk", pos=[0, 0, z0])
    if not fixed_trunk:
        trunk.add_freejoint(name="root")
    trunk.add_geom(name="trunk", type=mujoco.mjtGeom.mjGEOM_BOX, size=[t.length / 2, t.width / 2, t.height / 2],
                   mass=t.mass, rgba=[0.75, 0.75, 0.78, 1])
    trunk.add_site(name="imu", pos=[0, 0, 0])
    trunk.add_camera(name="track", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM, pos=[-0.6, -1.6, 0.7],
                     xyaxes=[0.94, -0.34, 0, 0.15, 0.42, 0.9])

    leg = P.leg
    w, ms = P.wheel, P.masses
    wheel = WheelSpec(radius=w.radius, width=w.width, mass=w.mass, inertia=P.wheel_inertia,
                      friction=w.friction, damping=P.actuators.wheel_damping, armature=P.wheel_armature)
    bracket = (ms.platform_mass, ms.platform_com * leg.h, P.platform_inertia)
    a = P.actuators
    for name in P.LEG_NAMES:
        n = add_leg(spec, trunk, leg, prefix=f"{name}_", pos=P.hip_position(name),
                    quat=_quat_from_matrix(P.leg_rotation(name)), visual=visual,
                    platform_inertial=bracket, wheel=wheel)
        eq = spec.equalities[-1]
        eq.solref = list(P.sim.loop_solref)
        eq.solimp = [*P.sim.loop_solimp, 0.5, 2.0]  # width, midpoint, power: MuJoCo defaults
        # the ground's normal force on the wheel in every substep (MuJoCo's touch sensor: the
        # contacts of the wheel's body whose normal ray meets the site); the site is larger than
        # the wheel so that a contact on its rim or on an edge is inside it, and the wheel is
        # the only geom of its body that collides
        spec.body(f"{name}_wheel").add_site(name=f"{name}_wheel_touch", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                                            size=[1.2 * w.radius, w.width, 0], group=5)
        spec.add_sensor(name=f"{name}_wheel_force", type=mujoco.mjtSensor.mjSENS_TOUCH,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{name}_wheel_touch")
    for name in P.LEG_NAMES:
        n = LegNames.with_prefix(f"{name}_")
        screw = spec.add_actuator(name=f"{name}_screw", target=n.l1, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        # position servos whose set-point is an activation that integrates ctrl (a set-point
        # rate): the pipeline ramps it across a control period without a Python call per
        # substep; actearly applies each substep's ramped value, as a set-point written
        # before the substep would be
        screw.set_to_intvelocity(kp=a.screw_kp, kv=a.screw_kv)
        screw.actearly = True
        # the set-point carries the effort feed-forward F / kp beyond the stroke (leg_command)
        screw.actrange = [leg.l1_min - a.screw_force_max / a.screw_kp, leg.l1_max + a.screw_force_max / a.screw_kp]
        screw.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
        screw.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        screw.forcerange = [-a.screw_force_max, a.screw_force_max]
        screw.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        drive = spec.add_actuator(name=f"{name}_drive", target=n.beta, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        drive.set_to_intvelocity(kp=a.drive_kp, kv=a.drive_kv)
        drive.actearly = True
        lead = a.drive_torque_max / a.drive_kp
        drive.actrange = [leg.beta_limits[0] - lead, leg.beta_limits[1] + lead]
        drive.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
        drive.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        drive.forcerange = [-a.drive_torque_max, a.drive_torque_max]
        drive.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for geom in trunk.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        geom.group = ROBOT_GEOM_GROUP
    for pair in ("front", "rear"):
        tendon = spec.add_tendon(name=f"{pair}_diff")
        for side in ("l", "r"):
            # a right wheel's axle points the other way: forward rolling is negative spin
            tendon.wrap_joint(f"{pair[0]}{side}_wheel", 0.5 * P.leg_side(f"{pair[0]}{side}"))
        act = spec.add_actuator(name=f"{pair}_diff", target=f"{pair}_diff", trntype=mujoco.mjtTrn.mjTRN_TENDON)
        act.set_to_velocity(kv=a.wheel_kv)
        act.ctrlrange = [-a.wheel_speed_max, a.wheel_speed_max]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-a.wheel_torque_max, a.wheel_torque_max]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec


LEG_INDEX_FIELDS = ("base_bodies", "platform_bodies", "wheel_bodies", "wheel_roots", "site_p", "dof_wheel",
                    "qpos_alpha", "qpos_beta", "dof_alpha", "dof_beta", "act_screw", "act_drive")
"""The per-leg addresses of :attr:`RobotModel.leg_indices`, named as the RobotModel attributes they copy."""
LEG_INDEX_DTYPE = np.dtype([(name, np.int64) for name in LEG_INDEX_FIELDS])


@dataclass
class RobotModel:
    """A compiled robot with the addresses that the command pipeline and the tasks use.

    Index arrays have one entry per leg in ``RobotParams.LEG_NAMES`` order.
    """

    params: RobotParams
    model: mujoco.MjModel
    fixed_trunk: bool

    @classmethod
    def build(cls, params: RobotParams | None = None, terrain: Terrain | None = None, *,
              fixed_trunk: bool = False, visual: bool = True,
              terrain_map: TerrainMapParams | None = None) -> "RobotModel":
        """Compile the robot (:func:`build_robot_spec`) and apply ``terrain``; by default the flat
        floor, or with ``terrain_map`` the map of those parameters drawn with seed 0."""
        params = params or RobotParams()
        model = build_robot_spec(params, fixed_trunk=fixed_trunk, visual=visual, terrain_map=terrain_map).compile()
        if terrain is None:
            surface = None if terrain_map is None else generate(terrain_map, np.random.default_rng(0))
            terrain = Terrain(friction=params.wheel.friction, surface=surface)
        apply_terrain(model, terrain)
        return cls(params, model, fixed_trunk)

    def __post_init__(self):
        m, legs = self.model, self.params.LEG_NAMES
        jq = lambda j: m.jnt_qposadr[m.joint(j).id]  # noqa: E731
        jv = lambda j: m.jnt_dofadr[m.joint(j).id]  # noqa: E731
        self.qpos_alpha = np.array([jq(f"{n}_alpha") for n in legs])
        self.qpos_beta = np.array([jq(f"{n}_beta") for n in legs])
        self.qpos_theta = np.array([jq(f"{n}_theta") for n in legs])
        self.qpos_phi = np.array([jq(f"{n}_phi") for n in legs])
        self.qpos_l1 = np.array([jq(f"{n}_l1") for n in legs])
        self.dof_alpha = np.array([jv(f"{n}_alpha") for n in legs])
        self.dof_beta = np.array([jv(f"{n}_beta") for n in legs])
        self.dof_wheel = np.array([jv(f"{n}_wheel") for n in legs])
        self.act_screw = np.array([m.actuator(f"{n}_screw").id for n in legs])
        self.act_drive = np.array([m.actuator(f"{n}_drive").id for n in legs])
        self.act_diff = np.array([m.actuator("front_diff").id, m.actuator("rear_diff").id])
        self.setpoint_screw = m.actuator_actadr[self.act_screw]
        """Index into ``data.act`` of each screw servo's set-point (l1, m); its ctrl is the set-point rate."""
        self.setpoint_drive = m.actuator_actadr[self.act_drive]
        """Index into ``data.act`` of each RUPU servo's set-point (gamma, rad); its ctrl is the rate."""
        self.trunk_body = m.body("trunk").id
        self.wheel_geoms = np.array([m.geom(f"{n}_wheel").id for n in legs])
        self.wheel_bodies = np.array([m.body(f"{n}_wheel").id for n in legs])
        self.wheel_force_sensors = np.array([m.sensor_adr[m.sensor(f"{n}_wheel_force").id] for n in legs])
        """Index into ``data.sensordata`` of each wheel's normal force (a touch sensor), N."""
        self.platform_bodies = np.array([m.body(f"{n}_platform").id for n in legs])
        self.base_bodies = np.array([m.body(f"{n}_base").id for n in legs])
        self.site_b1 = np.array([m.site(f"{n}_b1").id for n in legs])
        self.site_tip = np.array([m.site(f"{n}_tip").id for n in legs])
        self.site_p = np.array([m.site(f"{n}_p").id for n in legs])
        self.wheel_roots = m.body_rootid[self.wheel_bodies]
        """The root body of each wheel's kinematic tree (MuJoCo gives contact wrenches at its subtree centre of mass)."""
        self.trunk_geom = m.geom("trunk").id
        self.leg_indices = np.zeros(4, LEG_INDEX_DTYPE)
        """(4,) records of :data:`LEG_INDEX_DTYPE`: each leg's addresses, by name, for compiled code."""
        for name in LEG_INDEX_FIELDS:
            self.leg_indices[name] = getattr(self, name)
        self.side = np.array([self.params.leg_side(n) for n in legs], dtype=float)
        # leg frames in the trunk frame: rotation {A} -> trunk, and hip positions
        self.leg_rotations = np.stack([self.params.leg_rotation(n) for n in legs])
        self.hips = np.stack([self.params.hip_position(n) for n in legs])

    def set_stance(self, data: mujoco.MjData, alpha, beta=0.0, trunk_xyz=None, trunk_quat=(1, 0, 0, 0)) -> None:
        """Put every leg at an attitude with its loop closed (chain coordinates from the IK).

        ``alpha``, ``beta``: scalars or 4 values, rad. Sets the servo set-points (``data.act``) to
        the pose and their rates and the differentials' speeds (``data.ctrl``) to zero.
        """
        from wheelleg.envs import mechanism as mech

        p = self.params.leg
        alpha = np.broadcast_to(np.asarray(alpha, float), (4,))
        beta = np.broadcast_to(np.asarray(beta, float), (4,))
        l1, theta, phi = mech.chain_pose(alpha, beta, p)
        qpos, act, ctrl = data.qpos, data.act, data.ctrl  # MjData hands out a new view per read
        qpos[self.qpos_alpha] = alpha
        qpos[self.qpos_beta] = beta
        qpos[self.qpos_theta] = theta
        qpos[self.qpos_phi] = phi
        qpos[self.qpos_l1] = l1
        if not self.fixed_trunk:
            z = self.params.nominal_ride_height if trunk_xyz is None else trunk_xyz[2]
            xyz = (0.0, 0.0, z) if trunk_xyz is None else trunk_xyz
            qpos[0:3] = xyz
            qpos[3:7] = trunk_quat
        data.qvel[:] = 0.0
        act[self.setpoint_screw] = l1
        act[self.setpoint_drive] = beta
        ctrl[self.act_screw] = 0.0
        ctrl[self.act_drive] = 0.0
        ctrl[self.act_diff] = 0.0
        mujoco.mj_forward(self.model, data)

    def loop_gap(self, data: mujoco.MjData) -> np.ndarray:
        """Distance between each piston tip and its platform's B1, m (4,)."""
        return np.linalg.norm(data.site_xpos[self.site_tip] - data.site_xpos[self.site_b1], axis=1)
