"""Render the wheel-legged robot climbing a step, and a close-up of one front leg, as PNG files.

Run from the repository root::

    MUJOCO_GL=egl python docs/render_robot.py --out docs/figures/robot_on_step.png

It builds :class:`~wheelleg.envs.robot.model.RobotModel` with a 0.15 m step whose edge is just
ahead of the front wheels, puts the robot in a step-climbing posture (front legs lifted and swung
forward so that the front wheels come down on the step, rear legs at the stance attitude), lets
the physics settle with the servos holding that posture, and writes two images: the whole robot
on the step (``--out``) and a close-up of one front leg's closed chain (``--closeup``, default
``robot_leg_closeup.png`` next to ``--out``). It prints the settled state (trunk pose, wheel
contacts, loop-closure gaps).

Only the rendering is tuned here (camera, light, scene scale); the model's dynamics are as built.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from wheelleg.envs.robot.model import RobotModel  # noqa: E402
from wheelleg.envs.robot.terrain import Terrain  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO_ROOT / "docs" / "figures" / "robot_on_step.png"

STEP_HEIGHT = 0.15
"""Step height, m."""
STEP_GAP = 0.02
"""Gap between the front wheels' leading rim at the stance attitude and the step edge, m."""
FRONT_ALPHA = 0.6
"""Lift of the front legs, rad."""
FRONT_SWING = 0.6
"""Forward swing of the front legs, rad (beta = side * swing: positive on the left, negative on
the right)."""
DROP = 0.02
"""The trunk starts this much above the nominal ride height so no wheel starts in the ground, m."""
SETTLE_TIME = 0.3
"""Physics time before the picture, s."""
WIDTH, HEIGHT = 960, 720


def build_scene(settle_time: float = SETTLE_TIME) -> tuple[RobotModel, mujoco.MjData, Terrain]:
    """The robot before a step, posed for climbing and settled for ``settle_time`` s."""
    probe = RobotModel.build()
    P = probe.params
    # front wheels' leading rim at the stance attitude (wheel centre x + radius)
    d0 = mujoco.MjData(probe.model)
    probe.set_stance(d0, P.stance_alpha)
    front_rim = max(d0.xpos[probe.wheel_bodies[i], 0] for i in (0, 1)) + P.wheel.radius
    terrain = Terrain.step_up(front_rim + STEP_GAP, STEP_HEIGHT, friction=P.wheel.friction)

    robot = RobotModel.build(P, terrain)
    data = mujoco.MjData(robot.model)
    alpha = np.array([FRONT_ALPHA, FRONT_ALPHA, P.stance_alpha, P.stance_alpha])
    beta = robot.side * np.array([FRONT_SWING, FRONT_SWING, 0.0, 0.0])
    robot.set_stance(data, alpha, beta, trunk_xyz=(0.0, 0.0, P.nominal_ride_height + DROP))
    ctrl = data.ctrl.copy()
    for _ in range(int(round(settle_time / robot.model.opt.timestep))):
        data.ctrl[:] = ctrl
        mujoco.mj_step(robot.model, data)
    return robot, data, terrain


def tune_visuals(model: mujoco.MjModel, centre) -> None:
    """Scene scale and lights for a close look (rendering only).

    The compiled model's extent is ~16 m because the parked terrain blocks sit 10-15 m under the
    floor; znear, zfar and the shadow map scale with it, which blurs shadows and z-fights at the
    horizon. Scale the scene to the robot instead and light it from above, front right.
    """
    model.stat.extent = 1.5
    model.stat.center[:] = centre
    model.vis.map.znear = 0.01
    model.vis.map.zfar = 30.0
    model.vis.map.shadowclip = 1.0
    model.vis.quality.shadowsize = 8192
    model.vis.quality.offsamples = 8
    model.vis.headlight.ambient[:] = 0.25
    model.vis.headlight.diffuse[:] = 0.35
    model.vis.headlight.specular[:] = 0.1
    d = np.array([-0.4, 0.5, -1.0])
    model.light_dir[0] = d / np.linalg.norm(d)
    model.light_diffuse[0] = 0.6
    model.light_specular[0] = 0.2


def see_through_wheels(robot: RobotModel, opacity: float = 0.35, site_radius: float = 0.008) -> None:
    """Make the wheels translucent and the loop sites (B1, piston tip, P) visible (rendering only).

    B1 lies in the wheel's mid-plane, r from the axle, so the screw's end is inside the tyre.
    """
    m = robot.model
    for g in range(m.ngeom):
        if m.geom_bodyid[g] in robot.wheel_bodies:
            m.geom_rgba[g, 3] = opacity
    colours = {"b1": [0.9, 0.1, 0.1, 1], "tip": [0.1, 0.8, 0.2, 1], "p": [1, 1, 1, 1]}
    for n in robot.params.LEG_NAMES:
        for kind, rgba in colours.items():
            s = m.site(f"{n}_{kind}").id
            m.site_size[s, 0] = site_radius * (1.4 if kind == "b1" else 1.0)
            m.site_rgba[s] = rgba


def render(model: mujoco.MjModel, data: mujoco.MjData, lookat, distance: float, azimuth: float,
           elevation: float) -> np.ndarray:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance = distance
    cam.azimuth = azimuth
    cam.elevation = elevation
    with mujoco.Renderer(model, height=HEIGHT, width=WIDTH) as renderer:
        renderer.update_scene(data, camera=cam)
        return renderer.render().copy()


VIEW = dict(distance=1.6, azimuth=55.0, elevation=-24.0)
"""Whole robot, from behind on the right: the step and its riser beyond, front wheels on top.
(From the front, azimuth ~135, the step's top hides the lower half of the robot.)"""
CLOSEUP = dict(distance=0.6, azimuth=45.0, elevation=-35.0)
"""One front leg from behind and above: trunk, screw A1-B1, platform rod and the (translucent) wheel."""


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="whole-robot image (PNG)")
    ap.add_argument("--closeup", type=Path, default=None,
                    help="front-leg close-up (PNG); default robot_leg_closeup.png next to --out")
    ap.add_argument("--settle", type=float, default=SETTLE_TIME, help="settling time, s")
    ap.add_argument("--azimuth", type=float, default=VIEW["azimuth"])
    ap.add_argument("--elevation", type=float, default=VIEW["elevation"])
    ap.add_argument("--distance", type=float, default=VIEW["distance"])
    ap.add_argument("--leg", default="fr", choices=("fl", "fr"), help="front leg of the close-up")
    ap.add_argument("--closeup-azimuth", type=float, default=CLOSEUP["azimuth"])
    ap.add_argument("--closeup-elevation", type=float, default=CLOSEUP["elevation"])
    ap.add_argument("--closeup-distance", type=float, default=CLOSEUP["distance"])
    args = ap.parse_args(argv)
    closeup = args.closeup or args.out.with_name("robot_leg_closeup.png")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    closeup.parent.mkdir(parents=True, exist_ok=True)

    robot, data, terrain = build_scene(args.settle)
    m = robot.model
    trunk = data.xpos[robot.trunk_body].copy()
    q = data.qpos[3:7]
    pitch = np.degrees(np.arcsin(np.clip(2 * (q[0] * q[2] - q[3] * q[1]), -1, 1)))
    contacts = sorted({(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in data.contact[:data.ncon]})
    print(f"step edge x = {terrain.blocks[0].x_start:.3f} m, height {STEP_HEIGHT} m")
    print(f"trunk at {np.round(trunk, 3)} m, pitch {pitch:+.1f} deg (+ = nose down)")
    print("wheel centres (m):", {n: np.round(data.xpos[b], 3).tolist()
                                 for n, b in zip(robot.params.LEG_NAMES, robot.wheel_bodies)})
    print("contacts:", contacts)
    print(f"loop gaps |tip - B1| (mm): {np.round(robot.loop_gap(data) * 1e3, 3).tolist()}")

    tune_visuals(m, trunk)
    img = render(m, data, lookat=trunk + np.array([0.1, 0.0, -0.02]), distance=args.distance,
                 azimuth=args.azimuth, elevation=args.elevation)
    Image.fromarray(img).save(args.out)
    print(f"wrote {args.out}")

    see_through_wheels(robot)
    i = robot.params.LEG_NAMES.index(args.leg)
    target = 0.4 * data.xpos[robot.base_bodies[i]] + 0.6 * data.xpos[robot.wheel_bodies[i]]
    img = render(m, data, lookat=target, distance=args.closeup_distance,
                 azimuth=args.closeup_azimuth, elevation=args.closeup_elevation)
    Image.fromarray(img).save(closeup)
    print(f"wrote {closeup}")


if __name__ == "__main__":
    main()
