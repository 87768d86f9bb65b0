"""Scripted baselines that the learned policies must beat.

``legs_locked_step_climb``: every leg held at the nominal stance by the leg command pipeline, both
differentials driving forward; the robot meets a step and either rolls up it or not. The highest
step it climbs is the baseline of the StepClimb task.

``steering_turn``: four-wheel steering (front wheels swung one way, rear the other) at a constant
wheel speed; the trunk drives a circle whose radius is the baseline of the Turn task.

Run ``python -m wheelleg.policies.scripted step`` or ``... turn`` to print their tables.

The same two as policies of the Gymnasium environments (:data:`SCRIPTED_POLICIES`, classes with
SB3's ``predict``, on raw observations), so that ``training.evaluate`` measures them through the
same loop as the learned ones: ``python -m wheelleg.training.evaluate scripted:stance_drive --task
step_climb`` and ``... scripted:four_wheel_steer --task turn``; ``scripted:command_drive --task
traverse`` (:class:`CommandDrive`) follows Traverse's velocity command with the legs locked;
``scripted:gentle_climb --task step_climb`` (:class:`GentleClimb`) climbs a two-radius step slowly,
the trunk riding the step's corner; ``scripted:k_turn --task turn`` (:class:`KTurn`) turns on the
spot by shuttling.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from wheelleg.envs.control.commander import LegCommander
from wheelleg.envs.robot.model import RobotModel, yaw_of_quat
from wheelleg.envs.robot.params import RobotParams, check_bool, check_range, check_real
from wheelleg.envs.tasks.base import action_filter_gain
from wheelleg.envs.tasks.step_climb import on_top_of_step
from wheelleg.envs.robot.terrain import Terrain


@dataclass(frozen=True)
class ClimbResult:
    step_height_m: float
    climbed: bool
    time_s: float
    """Time to get all four wheels and the trunk past the edge (or the time limit)."""
    max_pitch_rad: float


def standing_robot(params: RobotParams | None = None, terrain: Terrain | None = None):
    """(robot, data, commander): the robot at its stance, the commander reset on it."""
    robot = RobotModel.build(params, terrain)
    data = mujoco.MjData(robot.model)
    robot.set_stance(data, robot.params.stance_alpha)
    cmd = LegCommander(robot, robot.params.sim.control_period)
    cmd.reset(data)
    return robot, data, cmd


def step_edge_x(params: RobotParams, distance: float) -> float:
    """x of the step's edge, m from the trunk centre at the start, for a ``distance`` measured as
    the StepClimb environment's ``step_distance``: the edge sits ``distance`` ahead of the front
    wheels' leading rims, i.e. at ``trunk.hip_x + wheel.radius + distance`` (the front wheel
    centres are at x = hip_x at the stance, beta = 0; see ``StepClimbEnv._sample_task``)."""
    return params.trunk.hip_x + params.wheel.radius + distance


def legs_locked_step_climb(height: float, wheel_speed: float = 8.0, distance: float = 0.18,
                           time_limit: float = 8.0, params: RobotParams | None = None) -> ClimbResult:
    """Drive at ``wheel_speed`` (rad/s, both differentials) into a step of ``height`` m, legs locked.

    ``distance`` (m) means what the StepClimb environment's ``step_distance`` means: the gap from
    the front wheels' leading rims to the step's edge, which sits at ``trunk.hip_x +
    wheel.radius + distance`` from the trunk centre's start (:func:`step_edge_x`). The default
    0.18 m puts the edge 0.5 m ahead of the trunk centre for the default robot.
    """
    P = params or RobotParams()
    edge_x = step_edge_x(P, distance)
    robot, data, cmd = standing_robot(P, Terrain.step_up(distance=edge_x, height=height))
    data.ctrl[robot.act_diff] = wheel_speed
    pitch = 0.0
    while data.time < time_limit:
        cmd.step(data, robot.params.stance_alpha, 0.0, robot.params.sim.frame_skip)
        q = data.qpos[3:7]
        pitch = max(pitch, abs(np.arcsin(np.clip(2 * (q[0] * q[2] - q[3] * q[1]), -1, 1))))
        if on_top_of_step(robot, data, edge_x, height):
            return ClimbResult(height, True, data.time, pitch)
    return ClimbResult(height, False, data.time, pitch)


def highest_step_legs_locked(heights, **kwargs) -> tuple[float, list[ClimbResult]]:
    """Highest height in ``heights`` (ascending) such that it and every lower one is climbed."""
    results = [legs_locked_step_climb(h, **kwargs) for h in heights]
    best = 0.0
    for r in results:
        if not r.climbed:
            break
        best = r.step_height_m
    return best, results


@dataclass(frozen=True)
class TurnResult:
    swing_rad: float
    wheel_speed: float
    turn_radius_m: float
    """Radius of the least-squares circle through the trunk centre's path."""
    yaw_rate_rad_s: float
    """Mean yaw rate over the run."""


def steering_turn(swing: float, wheel_speed: float = 6.0, duration: float = 6.0,
                  params: RobotParams | None = None) -> TurnResult:
    """Four-wheel steering: front wheels swung ``swing`` rad forward-left, rear ones the opposite,
    legs at the stance, both differentials at ``wheel_speed`` rad/s; the trunk drives a circle."""
    from wheelleg.envs.tasks.turn import PathCircle

    robot, data, cmd = standing_robot(params)
    # swinging a wheel turns its axle (the leg axis): the front pair steers left, the rear right
    steer = np.array([swing, swing, -swing, -swing])
    beta = robot.side * np.where(robot.side > 0, steer, -steer)
    data.ctrl[robot.act_diff] = wheel_speed
    circle = None
    yaw0 = None
    while data.time < duration:
        cmd.step(data, robot.params.stance_alpha, beta, robot.params.sim.frame_skip)
        if data.time > 1.0:  # after the start-up transient
            yaw = yaw_of_quat(data.qpos[3:7])
            if circle is None:
                circle, yaw0, t0, last = PathCircle(data.qpos[:2]), yaw, data.time, yaw
                turned = 0.0
            else:
                circle.add(data.qpos[:2])
                turned += (yaw - last + np.pi) % (2 * np.pi) - np.pi
                last = yaw
    return TurnResult(swing, wheel_speed, circle.radius(), abs(turned) / (data.time - t0))


def _swing_action(swing: float, beta_limits: tuple[float, float]) -> float:
    """The env's swing action (-1..1, see ``envs/tasks/base.py``) of a swing of ``swing`` rad."""
    return swing / beta_limits[1] if swing >= 0 else swing / -beta_limits[0]


def _swing_of_action(action: float, beta_limits: tuple[float, float]) -> float:
    """The swing, rad, of the env's swing action ``action`` (-1..1): :func:`_swing_action`'s inverse."""
    return action * beta_limits[1] if action >= 0 else action * -beta_limits[0]


def _through_filter(previous: np.ndarray, target: np.ndarray, rate, gain: float) -> np.ndarray:
    """The action that moves the executed action ``previous`` at most ``rate`` (per entry) towards
    ``target`` through the env's action filter, whose gain ``gain`` (:func:`action_filter_gain`)
    passes that share of the difference a step; clipped to [-1, 1]."""
    return np.clip(previous + np.clip(target - previous, -rate, rate) / gain, -1.0, 1.0)


class FixedActionPolicy:
    """A policy that sends the same action (10,) every step, whatever it observes."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)

    def action_for(self, obs: np.ndarray, index: int, start: bool) -> np.ndarray:
        """The action for one raw observation of env ``index``; ``start``: its episode's first step."""
        return self.action

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        """SB3's ``predict``: ``(actions (n, 10), None)`` for raw observations (n, obs_size), or
        (10,) for one (obs_size,); ``episode_start`` (n,) marks each env's first step (without it,
        only the first call counts as one)."""
        obs = np.asarray(obs)
        batch = np.atleast_2d(obs)
        first = getattr(self, "_called", False) is False
        self._called = True
        start = np.full(len(batch), first) if episode_start is None else np.asarray(episode_start, bool)
        actions = np.stack([self.action_for(o, i, bool(start[i])) for i, o in enumerate(batch)])
        return (actions[0] if obs.ndim == 1 else actions), None


class StanceDrive(FixedActionPolicy):
    """The legs-locked baseline of :func:`legs_locked_step_climb` in the env: every leg at the stance
    (action entries 0..7 = 0), both differentials at ``wheel_speed`` rad/s (action 8, 9 =
    ``wheel_speed / wheel_speed_max``: 0.4 for 8 rad/s of 20)."""

    def __init__(self, wheel_speed: float = 8.0, params: RobotParams | None = None):
        u = wheel_speed / (params or RobotParams()).actuators.wheel_speed_max
        super().__init__([0.0] * 8 + [u, u])


class FourWheelSteer(FixedActionPolicy):
    """The four-wheel steering of :func:`steering_turn` in the Turn env: the front wheels swung
    ``swing`` rad one way, the rear ones the other, legs at the stance, both differentials at
    ``wheel_speed`` rad/s, turning the way the command asks at the episode's first step (the sign
    of the yaw still to go, the first command entry after the base observation; left if >= 0), and
    holding that steer for the whole episode, as :func:`steering_turn` does.

    :func:`steering_turn` sets beta = side · (steer on a left leg, -steer on a right one) with steer =
    (s, s, -s, -s) for fl, fr, rl, rr; the env's beta is side · swing, so its swings are (s, -s, -s,
    s): with the full swing 0.7 rad and ``beta_limits`` ±0.7, action 1, 3, 5, 7 = ±(1, -1, -1, 1);
    the differentials 6 / 20 = 0.3. Driving forward, s > 0 turns the trunk right (clockwise:
    measured, a yaw change of -2.4 rad in the first 2 s), so a left turn takes s = -swing.
    """

    def __init__(self, swing: float = 0.7, wheel_speed: float = 6.0, params: RobotParams | None = None):
        P = params or RobotParams()

        def action(s: float) -> np.ndarray:
            a = np.zeros(10)
            a[[1, 3, 5, 7]] = [_swing_action(v, P.leg.beta_limits) for v in (s, -s, -s, s)]
            a[8:] = wheel_speed / P.actuators.wheel_speed_max
            return a

        super().__init__(action(-swing))
        self.right = action(swing).astype(np.float32)

        self._left: dict[int, bool] = {}

    def action_for(self, obs: np.ndarray, index: int, start: bool) -> np.ndarray:
        from wheelleg.envs.robot.sensing import BASE_OBS_SIZE

        if start or index not in self._left:
            self._left[index] = bool(obs[BASE_OBS_SIZE] >= 0)
        return self.action if self._left[index] else self.right


class CommandDrive(FixedActionPolicy):
    """The Traverse baseline: follow the observed velocity command with the legs locked at the stance.

    Reads the command (forward speed ``v`` m/s, yaw rate ``w`` rad/s) from the observation right
    after the base one (entries ``BASE_OBS_SIZE`` and ``BASE_OBS_SIZE + 1``) every step. Both
    differentials (action 8, 9) run at ``v / wheel.radius / wheel_speed_max``, clipped to [-1, 1];
    the yaw rate comes from :class:`FourWheelSteer`'s four-wheel steering: the front wheels turned
    by ``delta`` one way and the rear ones the other make a turn of radius ``L / (2 tan delta)``
    about a point level with the trunk centre, L the wheelbase (front-to-rear wheel centres at the
    stance, ``2 * trunk.hip_x``), so ``delta = atan(w L / (2 max(|v|, min_speed)))``, its magnitude
    clipped to the swing limits. With FourWheelSteer's sign convention (swings (s, -s, -s, s) on
    entries 1, 3, 5, 7; s > 0 driving forward turns right) a left turn (w > 0) driving forward
    takes s = -delta, and driving backward s = +delta. The zero command is the zero action.
    ``max_swing`` (rad, default the lock) caps the steer below the swing limits.
    """

    def __init__(self, min_speed: float = 0.2, max_swing: float | None = None, params: RobotParams | None = None):
        super().__init__(np.zeros(10))
        P = params or RobotParams()
        self.min_speed = float(min_speed)
        self.wheelbase = 2 * P.trunk.hip_x
        self.beta_limits = P.leg.beta_limits
        lock = min(-self.beta_limits[0], self.beta_limits[1])
        self.max_swing = lock if max_swing is None else min(float(max_swing), lock)
        self.speed_to_action = 1.0 / (P.wheel.radius * P.actuators.wheel_speed_max)

    def action_for(self, obs: np.ndarray, index: int, start: bool) -> np.ndarray:
        from wheelleg.envs.robot.sensing import BASE_OBS_SIZE

        v, w = float(obs[BASE_OBS_SIZE]), float(obs[BASE_OBS_SIZE + 1])
        a = np.zeros(10, dtype=np.float32)
        a[8:] = np.clip(v * self.speed_to_action, -1.0, 1.0)
        delta = np.arctan(w * self.wheelbase / (2 * max(abs(v), self.min_speed)))
        s = float(np.clip(-delta if v >= 0 else delta, -self.max_swing, self.max_swing))
        a[[1, 3, 5, 7]] = [_swing_action(x, self.beta_limits) for x in (s, -s, -s, s)]
        return a


class TerrainDrive(CommandDrive):
    """Traverse's teacher: :class:`CommandDrive` (the wheels and the steering on the command) with
    the legs' stance chosen from the height scan, so that a network can clone it.

    The stance is the legs' lift (action entries 0, 2, 4, 6; the swings stay the steering's):

    * ``high_lift`` (-0.9: every wheel pressed down, the trunk 6 cm higher) while a drop lies ahead:
      driving off a step down of 0.12-0.14 m at the stance, the trunk's underside met the edge in 4
      of 10 episodes (a fall; ``step_down`` levels 4 and 5 at 1 m/s), and none with the trunk raised;
      it also helped stairs down and slopes up (`python -m wheelleg.training.capability
      scripted:terrain_drive --task traverse`);
    * the stance (0) while a rise lies ahead of the rear wheels, or on level ground: raised, the
      centre of mass higher, the robot rolled up fewer steps (stairs up level 3: 4 of 10 against 10).

    Before a rise higher than ``max_rise`` above the ground it stands on (:meth:`blocking_rise`;
    0.16 m: curbs of 0.142 m, level 5, are climbed with the curb climb below; at 0.17 m so were
    those of 0.167 m, but the clone of that teacher drove at curbs of 0.191 m too and fell; 0.14 m
    until session 20) it stops: the forward drive is capped at
    ``stop_gain`` (1/s) times the gap between the rise and ``stop_x`` ahead of the trunk centre
    (0.37 m: the front wheels' rims 5 cm short of it), and a scan row closer than that it backs
    off at ``stop_reverse`` (0.2 m/s): a clone that crept past the stop had been labelled only "no
    faster than 0" there, and then the nose's press below, and climbed at a 0.191 m curb and fell
    (runs/tr_s20e); now the label takes it back, and the press is kept to the rises it climbs.
    Driven into a 0.14 m curb at 1.5 m/s the command drive's wheels slammed at 2.8-3.4 robot
    weights, or the robot fell. While the scan
    holds a rise higher than the trunk's nose (``nose_rise``, below) ahead, climbed or not, the
    drive is capped at ``approach_speed`` (0.3 m/s; a cap of 0.3 m/s plus the stop's 2 /s times the
    gap, as first tried, let the teacher's wheels meet the 0.191 m curbs of level 7 at up to 2.7
    weights in 10 episodes at 1 m/s, the constant one 1.7): the teacher's own crossings changed
    little (curbs of level 5 in 8 of 10 at 1 m/s from seed 9000, 9 without it), but its clone,
    which told the curbs it climbs (0.142 m) from those it stops at (0.167 m up) less sharply,
    drove into a 0.191 m curb at 0.94 m/s and hit it at 2.3 weights (runs/tr_s20d,
    tests/test_policies.py). ``approach_rise`` (default ``nose_rise``) gives the cap a threshold of
    its own: the stairs of level 5 rise 0.129 m, 6 mm under the nose, and a clone that blurred the
    two drove at them at 0.35-0.4 m/s where the teacher drives at the command's 1 m/s, and stalled
    at the first riser (runs/tr_s24_k3, ``docs/clone_labels.py --heading 0``); at 0.15 m the cap
    still holds before every rise it stops at, and the teacher crosses the same stairs and curbs of
    levels 4-8, but its clones ended their bar episodes lower (6.14 and 5.78 against 6.67-6.69) and
    crossed curbs of level 5 in 5 and 7 of 10 (README, *Shipped policies*), so the default stays.

    The scan's profile along the heading is the mean of its columns within ``profile_half_width``
    of the centre line (the scan's noise, 0.02 m a point under randomisation, averaged over five);
    a rise or a drop is a change of more than ``rise_m`` / ``drop_m`` between profile points two
    rows (0.2 m) apart: a slope counts too once steeper than 14° up (a rise) or 17° down (a drop),
    which does no harm (``slope_down`` levels 0-5 all crossed, raised). Each stance's exit lies
    apart from its entry (the previous action's lift says which stance the robot is in): the raised
    stance is entered for a drop within ``drop_enter`` ahead of the trunk centre, and held while one
    lies within ``drop_hold`` (the scan reaches 0.4 m behind: the rear wheels, 0.22 m behind, are
    past it by then). The lift moves at most ``lift_rate`` a step through the env's
    ``action_filter_hz`` filter (``filter_hz``); the front lifts move at ``press_rate`` (default
    ``lift_rate``) while the climb's or the nose's press below is on: under the env's
    ``action_slew`` a rate above the slew steps the labels further than the legs move, and a clone
    taught so kept level 4's stairs with the stance's lifts still at ``lift_rate`` (its raw actions'
    power above 5 Hz within the shipped policy's; README, *Shipped policies*).

    The steer is capped at ``max_swing`` 0.5 rad, not the 0.7 rad lock: past 0.55 rad the right
    legs did not reach their swing against the scrubbing wheels, and from 0.63 rad on the RUPU
    drives sat at their force limit in every step (driving at 0.3 m/s on flat ground, the steer
    held).

    The legs also keep all four wheels loaded (:attr:`WARP`). A rigid trunk on four wheels stands
    on three of them: where the ground is not one plane (a box, a slope's foot, a step met at an
    angle) it rocks on a diagonal, two wheels carrying it and two in the air (standing before an
    angled step down, the trunk raised, two wheels carried half the robot each for 1.5 s). Every
    step the lifts' warp moves by ``warp_gain`` times the warp of the screws' efforts (F / F_max,
    the observation's ``effort``; beyond ``warp_dead``, 0.05: the randomised observation's noise,
    5 % of the peak an entry, is 2.5 % on their warp, and at 0.02 it kept the legs moving, a leg
    motor at its envelope in 11 % of the randomised bar episodes' steps, against 6.5 % at 0.05 and
    4.1 % without the warp), at most ``warp_rate`` a step (0.02; at 0.1 it rang at 25 Hz on the
    stiffer randomised robots, the screws swinging between their force limits every step: a
    randomised bar episode with 56-71 % of its steps at the envelope, none at 0.02): the
    lightly loaded diagonal is pressed down, the other drawn up, and heave, pitch and roll stay
    the stance's. It never presses a wheel down into a hole: not while the ground's own warp at
    the wheels (the scan there, :func:`scan_at`) puts a wheel it would press more than ``hole_m``
    below the others' plane (pressed into a ditch, the wheels fell in: a variant without the
    check crossed ditches of levels 7-8 in 2 of 12 episodes, against 8 of 12). With it, ``python
    -m wheelleg.training.capability scripted:terrain_drive --task traverse --episodes 10 --seed
    9000 --env-kwargs '{"action_filter_hz": 4.0}'`` crosses every slope up of levels 0-9 (9 of 10
    at levels 4 and 5 without it); ``warp_gain`` 0 turns it off.

    The rear wheels climb with the front ones' help (:meth:`rear_climb`). Driving forward, while a
    riser of more than ``climb_rise`` lies within ``climb_window`` (m) ahead of the rear wheels'
    mean x, the front legs swing back by ``climb_swing`` (swing action units, on top of the steer,
    at most ``climb_rate`` a step) and their lifts go to ``climb_lift`` (pressed down: the trunk's
    front raised). A riser is a change of the profile of more than ``climb_rise`` (by default the
    wheel's radius, 0.1 m), and as much over the mean of the changes 0.2 m before and after it,
    which a slope of constant grade cancels (on the change alone a 25° slope's 0.093 m counted, and
    slopes up of level 7 were crossed in 8 of 10 episodes). A rise lower than the wheel's radius
    meets the wheel below its axle and the wheel rolls up it; a higher one is rolled up only by the
    friction on its face, the wheel pushed into it by the other axle, so the rear axle climbs when
    the front carries at least as much as the rear; the swing puts the trunk's centre of mass
    nearer the front wheels. On stairs (a riser more than ``climb_rise`` within ``stairs_window``
    ahead of the front wheels too) the front legs also press down (``climb_lift``), which keeps the
    trunk's nose over the next riser: on stairs whose tread is near the wheelbase (level 4: 0.111 m
    rises on 0.467 m treads, the wheelbase 0.44 m) the front wheels met riser 2 while the rear ones
    sat on riser 1's corner, each axle waiting for the other to push; with the front legs swung
    back but not pressed, the trunk's nose met riser 2 at level 5. On a curb (no riser ahead of the
    front wheels) the front legs keep the stance and the rear legs swing back too (``curb_swing``,
    at ``climb_rate``): the trunk, and its centre of mass, move ahead over the front wheels, and the
    pitch the press would add (moving the centre of mass back) stays out. On 5 curbs of level 5
    (0.142 m, 1 m/s, seeds 9000-9004, the stop at 0.17 m) session 19's rule crossed 2: the
    rear wheels stuck against the face for the rest of two episodes, and the trunk's nose met the
    face in one (a fall). With the nose rule below, the front legs pressed or at the stance, 1 of 5;
    both axles swung back, 5 of 5, and 5 of 5 at level 6 (0.167 m), but stairs up of levels 4-5
    lost every crossing to the rear swing until it was kept to curbs. A rise higher than
    ``nose_rise`` (0.135 m; at the stance the trunk's underside is 0.126 m up, its front face 2 cm
    behind the front wheels' rims) within ``nose_window`` of the front wheels presses the front legs
    down too.

    ``side_columns`` (|y| m, off by default) reads the climb rules on two more profiles, the mean of
    the scan's columns within that band on each side (0.25-0.5 m: the three under each side's
    wheels, 0.385 m out), and climbs if any of the three says so. The stairs are square rings, so a
    random heading meets a riser at up to 45°; at 44° the riser crosses the centre columns over
    0.39 m of the heading, two profile rows 0.2 m apart differ by less than ``climb_rise``, no climb
    starts, and the teacher crossed stairs up of level 5 at that heading in 2 of 6 episodes; with
    the side columns in 6 of 6, and 35 of 48 across 0-44° against 32 (``python docs/approach_angle.py``,
    6 episodes an angle from seed 100: 6, 5, 6, 6, 0, 0, 6, 6 at 0, 10, 20, 30, 34, 36, 40, 44°);
    10 episodes a cell from seed 9000 at 1 m/s (the capability command) it crossed stairs up of levels
    4 and 5 in 9 and 9 of 10 (10 and 7 without), curbs of levels 5 and 6 in 9 and 2 (9 and 0); its
    bar episodes (100 nominal, from seeds 1000 and 2000) ended on levels 6.05 and 6.52 (6.45 and
    6.60 without; the mean level of 100 episodes moves by about half a level between such runs). Its
    clones (session 26, k5's labels with and without the clone's smoothing) crossed level 5's stairs
    in 0 and 1 of 10: they lose the approach (the front legs pressed early, the front wheels stopped
    dead at riser 1), before the obliquity matters (README, *Shipped policies*). At
    34-36° it is the tread that stops it: one side's wheels meet a riser as the other side's meet
    the next (the track's 0.77 m times tan 34° is the 0.433 m tread over cos 34°).

    The capability command above (the stop at 0.17 m) crosses stairs up of levels 4 and 5 in 10 and
    7 of 10 episodes (1 and 0 without the rear climb) and curbs of levels 4-6 in 10 each (session
    19, the stop at 0.14 m and no curb rule: 10, 1, 0). The swing loads the RUPU drives, so it is
    kept for the rises that need it: with ``climb_rise`` 0.06 m it swung on the 0.093 m risers of
    level 3 too, and a leg motor was at its envelope in 18 % of those stairs' steps (7.5 % at 0.1 m,
    and the same crossings; the clone of that teacher, 15 %).

    ``ramp`` (True by default) says who moves the legs at those rates. True: the teacher, each
    label the executed action (the observation's previous action) moved ``climb_rate`` or
    ``lift_rate`` towards its target through the env's filter. Its clone stalled against risers
    (``docs/clone_labels.py``): labelled a step of 0.1 beyond the previous action, it sent the
    previous action again, and the step never came. False: the labels are the targets themselves
    (the warp, an integral of the wheel loads, still a step of its own), for an env whose
    ``action_slew`` moves the executed legs at the rate (0.03 a step, ``climb_rate``); the two
    cross the same tiles (``python docs/slew_teacher.py``: every cell of the ten types' levels
    0-9 within one episode in 10). The clones of the targets climbed the stairs of level 4 that
    the ramp's clones stall at, but sent part of a swing or a press near each threshold of the
    rules above, and lost lower stairs and power above 5 Hz for it (README, *Shipped policies*),
    so the shipped config keeps the ramp. Either way it climbs stairs on momentum: commanded 0.3 or
    0.5 m/s it crosses none of 10 stairs up of levels 3 and 4 (10 of 10 at 1 m/s), with
    ``climb_rise`` at 0.06 m too.
    """

    WARP = np.array([1.0, -1.0, -1.0, 1.0])
    """The lifts' warp mode (fl, fr, rl, rr): the one leg motion that moves no plane through the
    hips, so the trunk's heave, pitch and roll do not fix it and only the wheel loads tell it."""

    def __init__(self, high_lift: float = -0.9, lift_rate: float = 0.04, rise_m: float = 0.05,
                 drop_m: float = 0.06, profile_half_width: float = 0.2,
                 drop_enter: tuple[float, float] = (0.0, 0.8), drop_hold: tuple[float, float] = (-0.4, 1.0),
                 rise_window: tuple[float, float] = (-0.4, 0.8), filter_hz: float | None = 4.0,
                 min_speed: float = 0.2, max_swing: float = 0.5, max_rise: float = 0.16,
                 stop_x: float = 0.37, stop_gain: float = 2.0, warp_gain: float = 0.1, warp_dead: float = 0.05,
                 warp_rate: float = 0.02, hole_m: float = 0.04, climb_window: tuple[float, float] = (-0.05, 0.3),
                 climb_rise: float | None = None, climb_swing: float = 0.6, climb_lift: float = -0.9,
                 climb_rate: float = 0.03, stairs_window: tuple[float, float] = (0.0, 0.5),
                 curb_swing: float = 0.6, nose_rise: float = 0.135, approach_speed: float = 0.3,
                 stop_reverse: float = 0.2,
                 nose_window: tuple[float, float] = (-0.1, 0.4), ramp: bool = True,
                 approach_rise: float | None = None, press_rate: float | None = None,
                 side_columns: tuple[float, float] | None = None, params: RobotParams | None = None):
        super().__init__(min_speed, max_swing, params)
        P = params or RobotParams()
        self.ramp = check_bool("ramp", ramp)
        self.climb_window = check_range("climb_window", climb_window, -1.0, 1.0, unit="m", strict=True)
        self.climb_rise = check_real("climb_rise", P.wheel.radius if climb_rise is None else climb_rise, 0.0,
                                     low_open=True, unit="m")
        self.climb_swing = check_real("climb_swing", climb_swing, 0.0, 1.0, unit="(swing action units)")
        self.climb_lift = check_real("climb_lift", climb_lift, -1.0, 1.0, unit="(lift action units)")
        self.climb_rate = check_real("climb_rate", climb_rate, 0.0, low_open=True)
        self.stairs_window = check_range("stairs_window", stairs_window, -1.0, 1.0, unit="m", strict=True)
        self.curb_swing = check_real("curb_swing", curb_swing, 0.0, 1.0, unit="(swing action units)")
        self.nose_rise = check_real("nose_rise", nose_rise, 0.0, low_open=True, unit="m")
        self.approach_rise = check_real("approach_rise", self.nose_rise if approach_rise is None else approach_rise,
                                        0.0, low_open=True, unit="m")
        self.nose_window = check_range("nose_window", nose_window, -1.0, 1.0, unit="m", strict=True)
        self.approach_speed = check_real("approach_speed", approach_speed, 0.0, unit="m/s")
        self.stop_reverse = check_real("stop_reverse", stop_reverse, 0.0, unit="m/s")
        self.high_lift, self.lift_rate, self.rise_m, self.drop_m = high_lift, lift_rate, rise_m, drop_m
        self.press_rate = check_real("press_rate", lift_rate if press_rate is None else press_rate, 0.0,
                                     low_open=True)
        self.max_rise, self.stop_x, self.stop_gain = max_rise, stop_x, stop_gain
        self.drop_enter, self.drop_hold, self.rise_window = drop_enter, drop_hold, rise_window
        self.warp_gain = check_real("warp_gain", warp_gain, 0.0)
        self.warp_dead = check_real("warp_dead", warp_dead, 0.0)
        self.warp_rate = check_real("warp_rate", warp_rate, 0.0, low_open=True)
        self.hole_m = check_real("hole_m", hole_m, 0.0, unit="m")
        self.gain = action_filter_gain(filter_hz, P.sim.control_period)
        from wheelleg.envs.robot.terrain_map import SCAN_X, SCAN_Y

        self._columns = np.abs(SCAN_Y) <= profile_half_width + 1e-9
        self.side_columns = None if side_columns is None else check_range(
            "side_columns", side_columns, 0.0, float(SCAN_Y[-1]), unit="m (|y| of the scan's columns)")
        self._side_columns = [] if side_columns is None else [
            (np.abs(SCAN_Y) >= self.side_columns[0] - 1e-9) & (np.abs(SCAN_Y) <= self.side_columns[1] + 1e-9)
            & (np.sign(SCAN_Y) == side) for side in (1.0, -1.0)]
        if any(not columns.any() for columns in self._side_columns):
            raise ValueError(f"side_columns must take in at least one of the scan's columns (|y| = "
                             f"{sorted(set(np.abs(SCAN_Y).tolist()))} m) a side, got {side_columns!r}")
        self._row = float(SCAN_X[1] - SCAN_X[0])
        self._params = P
        self._hips = np.array([P.hip_position(n) for n in P.LEG_NAMES])
        self._rotations = np.array([P.leg_rotation(n) for n in P.LEG_NAMES])
        self._sides = np.array([P.leg_side(n) for n in P.LEG_NAMES], dtype=float)

    def features(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x (m, heading frame) of each profile change, its rise (m, > 0 up), the profile) from one
        raw Traverse observation: the change from row i to row i + 2 sits at row i + 1's x."""
        return self._profile_features(obs, self._columns)

    @staticmethod
    def _profile_features(obs: np.ndarray, columns: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`features` of the profile that is the mean of the scan's ``columns`` (a mask of its 11)."""
        from wheelleg.envs.robot.sensing import BASE_OBS_SIZE
        from wheelleg.envs.robot.terrain_map import SCAN_SHAPE, SCAN_X

        scan = np.asarray(obs[BASE_OBS_SIZE + 2:], dtype=np.float64).reshape(SCAN_SHAPE)
        profile = scan[:, columns].mean(axis=1)
        return SCAN_X[1:-1], profile[2:] - profile[:-2], profile

    @staticmethod
    def _lifts(obs: np.ndarray) -> np.ndarray:
        """The executed lift actions (4,) of a raw observation (fl, fr, rl, rr)."""
        from wheelleg.envs.robot.sensing import OBSERVATION_LAYOUT

        return np.asarray(obs[OBSERVATION_LAYOUT["previous_action"]], dtype=np.float64)[[0, 2, 4, 6]]

    def stance(self, obs: np.ndarray) -> str:
        """``"high"`` or ``"stance"`` for one raw observation (see the class docstring)."""
        return self._stance(self.features(obs), self._lifts(obs))

    def _stance(self, features, lifts: np.ndarray) -> str:
        x, change, _ = features
        rise = (change > self.rise_m) & (x >= self.rise_window[0]) & (x <= self.rise_window[1])
        if rise.any():
            return "stance"
        lo, hi = self.drop_hold if lifts.mean() < 0.5 * self.high_lift else self.drop_enter
        drop = (change < -self.drop_m) & (x >= lo) & (x <= hi)
        return "high" if drop.any() else "stance"

    def blocking_rise(self, obs: np.ndarray) -> float | None:
        """x (m, heading frame) of the nearest rise ahead of the trunk centre higher than
        ``max_rise`` above the ground the robot stands on, or None: the mean of the two profile
        rows past the rise less the highest row from the rear wheels (0.2 m behind) to it (a
        ditch's far wall rises from its floor, not from the rim the robot stands on)."""
        return self._rise_ahead(self.features(obs), self.max_rise)

    def _rise_ahead(self, features, height: float) -> float | None:
        x, change, profile = features
        for i in np.nonzero((x > 0.0) & (change > self.rise_m))[0]:
            # the change at x[i] compares profile rows i and i + 2 (rows of the scan; x[i] is row
            # i + 1's): the edge lies between them
            if profile[i + 2:i + 4].mean() - profile[2:i + 1].max() > height:
                return float(x[i])
        return None

    def wheel_xy(self, obs: np.ndarray) -> np.ndarray:
        """(4, 2) the wheel centres' (x, y), m, in the trunk frame, from the observed attitudes (the
        trunk taken level: the scan's heading frame)."""
        from wheelleg.envs import mechanism as mech
        from wheelleg.envs.robot.sensing import OBSERVATION_LAYOUT

        att = np.asarray(obs[OBSERVATION_LAYOUT["attitude"]], dtype=np.float64).reshape(4, 2)
        centre = mech.wheel_centre(att[:, 0], att[:, 1] * self._sides, self._params.leg)  # swing = side * beta
        return (self._hips + np.einsum("kij,kj->ki", self._rotations, centre))[:, :2]

    def rear_climb(self, obs: np.ndarray) -> bool:
        """Whether the rear wheels climb (see the class docstring): driving forward, a riser of more
        than ``climb_rise`` within ``climb_window`` of their mean x (the observed attitudes'), for one
        raw observation."""
        return self._climb(obs, self.features(obs))[0] is not None

    def climb(self, obs: np.ndarray) -> tuple[str | None, bool]:
        """(the rear climb: ``"stairs"``, ``"curb"`` or None; whether the front wheels meet a rise that
        would meet the trunk's nose) for one raw observation (see the class docstring)."""
        return self._climb(obs, self.features(obs))

    def _climb(self, obs: np.ndarray, features) -> tuple[str | None, bool]:
        from wheelleg.envs.robot.sensing import BASE_OBS_SIZE

        if obs[BASE_OBS_SIZE] <= 0.0:
            return None, False
        # a riser met obliquely is smeared over the centre profile's rows; under each side's wheels
        # it stays sharp (side_columns)
        profiles = [features] + [self._profile_features(obs, columns) for columns in self._side_columns]
        profiles = [f for f in profiles if np.any(f[1] > min(self.climb_rise, self.nose_rise))]
        if not profiles:
            return None, False  # most steps: no riser, and no need for the wheels' kinematics
        wheels = self.wheel_xy(obs)[:, 0]
        front, rear = float(wheels[:2].mean()), float(wheels[2:].mean())
        results = [self._climb_on(f, front, rear) for f in profiles]
        climbs = {climb for climb, _ in results}
        climb = "stairs" if "stairs" in climbs else "curb" if "curb" in climbs else None
        return climb, any(nose for _, nose in results)

    def _climb_on(self, features, front: float, rear: float) -> tuple[str | None, bool]:
        """:meth:`climb` on one profile's ``features``, the front and rear wheels' mean x (m) given."""
        x, change, _ = features

        def within(points, start, window):
            ahead = points - start
            return bool(np.any((ahead >= window[0]) & (ahead <= window[1])))

        # a riser, not a slope: the change, and the change less the mean of the changes 0.2 m before
        # and after it (held at the scan's ends), which a slope of constant grade cancels (the
        # second alone is positive beside a drop)
        padded = np.concatenate([change[:1], change[:1], change, change[-1:], change[-1:]])
        excess = change - (padded[:-4] + padded[4:]) / 2
        # not for a rise it stops at: pressed there, a clone that crept up to it climbed and fell
        nose = within(x[(change > self.nose_rise) & (change <= self.max_rise)], front, self.nose_window)
        if not within(x[(change > self.climb_rise) & (excess > self.climb_rise)], rear, self.climb_window):
            return None, nose
        stairs = within(x[change > self.climb_rise], front, self.stairs_window)
        return ("stairs" if stairs else "curb"), nose

    def warp_step(self, obs: np.ndarray) -> float:
        """The change of the lifts' warp this step (see the class docstring), in lift action units."""
        from wheelleg.envs.robot.sensing import BASE_OBS_SIZE, OBSERVATION_LAYOUT
        from wheelleg.envs.robot.terrain_map import SCAN_SHAPE

        force = np.asarray(obs[OBSERVATION_LAYOUT["effort"]], dtype=np.float64)[0::2]  # F / F_max per leg
        error = float(force @ self.WARP) / 4
        error = math.copysign(max(abs(error) - self.warp_dead, 0.0), error)
        step = float(np.clip(self.warp_gain * error, -self.warp_rate, self.warp_rate))
        if step:
            scan = np.asarray(obs[BASE_OBS_SIZE + 2:], dtype=np.float64).reshape(SCAN_SHAPE)
            ground = scan_at(scan, self.wheel_xy(obs))
            # on four corners of a rectangle, the heights off their best plane are +-(their warp)
            off_plane = float(ground @ self.WARP) / 4 * self.WARP
            if np.any((step * self.WARP < 0) & (off_plane < -self.hole_m)):  # a lift down: pressed
                step = 0.0
        return step

    def action_for(self, obs: np.ndarray, index: int, start: bool) -> np.ndarray:
        from wheelleg.envs.robot.sensing import OBSERVATION_LAYOUT

        a = super().action_for(obs, index, start).copy()
        features, lifts = self.features(obs), self._lifts(obs)  # once a step: the stance and the stop read both
        target = np.full(4, self.high_lift if self._stance(features, lifts) == "high" else 0.0)
        climb, nose = self._climb(obs, features)
        pressed = nose or climb == "stairs"
        if pressed:
            target[:2] = self.climb_lift
        # an axle's swing back is the sum of its executed swings (the steer's (s, -s) cancels):
        # moved at climb_rate through the filter, on top of the steer, which keeps its own dynamics
        previous = np.asarray(obs[OBSERVATION_LAYOUT["previous_action"]], dtype=np.float64)
        for legs, swing in (([1, 3], self.climb_swing if climb else 0.0),
                            ([5, 7], self.curb_swing if climb == "curb" else 0.0)):
            back = swing
            if self.ramp:
                back = -float(previous[legs].sum()) / 2
                if swing or back:
                    back = float(_through_filter(np.array([back]), np.array([swing]), self.climb_rate, self.gain)[0])
            a[legs] = np.clip(a[legs] - back, -1.0, 1.0)
        # the stance moves the lifts less their warp (heave, pitch, roll); the warp moves on its own
        # (a step of the executed warp, through the filter)
        warp = float(lifts @ self.WARP) / 4
        step = self.warp_step(obs) if self.warp_gain else 0.0
        if self.ramp:
            rest = lifts - warp * self.WARP
            rate = np.full(4, self.lift_rate)
            if pressed:
                rate[:2] = self.press_rate
            rest += np.clip(target - rest, -rate, rate)
            executed = np.clip(rest + (warp + step) * self.WARP, -1.0, 1.0)
            a[[0, 2, 4, 6]] = np.clip(lifts + (executed - lifts) / self.gain, -1.0, 1.0)
        else:
            a[[0, 2, 4, 6]] = np.clip(target + (warp + step / self.gain) * self.WARP, -1.0, 1.0)
        # no faster than stops the front wheels stop_x short of a rise over max_rise; a scan row
        # inside stop_x it backs off at stop_reverse, so a clone that overshoots the stop is
        # labelled back (within one row it stays: the edge's reading moves a row at a time, and
        # backing off at once shuttled between two rows); and no faster than approach_speed while
        # a rise over the nose lies ahead
        edge = self._rise_ahead(features, self.max_rise)
        if edge is not None:
            inside = edge < self.stop_x - self._row
            cap = -self.stop_reverse if inside else self.stop_gain * max(edge - self.stop_x, 0.0)
            a[8:] = np.minimum(a[8:], cap * self.speed_to_action)
        if self._rise_ahead(features, self.approach_rise) is not None:
            a[8:] = np.minimum(a[8:], self.approach_speed * self.speed_to_action)
        return a


def scan_at(scan: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The height scan ``scan`` (:data:`~wheelleg.envs.robot.terrain_map.SCAN_SHAPE`, m) read at
    the points ``xy`` (n, 2) m of its frame: bilinear between its grid points, held at its edges."""
    from wheelleg.envs.robot.terrain_map import SCAN_SHAPE, SCAN_X, SCAN_Y

    fx = np.clip((xy[:, 0] - SCAN_X[0]) / (SCAN_X[1] - SCAN_X[0]), 0.0, SCAN_SHAPE[0] - 1.0)
    fy = np.clip((xy[:, 1] - SCAN_Y[0]) / (SCAN_Y[1] - SCAN_Y[0]), 0.0, SCAN_SHAPE[1] - 1.0)
    i = np.minimum(fx.astype(int), SCAN_SHAPE[0] - 2)
    j = np.minimum(fy.astype(int), SCAN_SHAPE[1] - 2)
    u, v = fx - i, fy - j
    return ((1 - u) * (1 - v) * scan[i, j] + u * (1 - v) * scan[i + 1, j]
            + (1 - u) * v * scan[i, j + 1] + u * v * scan[i + 1, j + 1])


class KTurn(FixedActionPolicy):
    """A three-point-turn shuffle on Turn-v0: :class:`FourWheelSteer`'s four-wheel steer at
    ``swing`` rad, driving forward at ``wheel_speed`` rad/s until the trunk is ``reach`` m ahead of
    its start (along its heading), then backward with the opposite steer until it is ``reach`` m
    behind, and so on: reversing with the steer reversed turns the trunk the same way, so the
    heading keeps turning while the trunk stays near its start. Within ``done_tol`` rad of the
    commanded yaw it stops (the zero action).

    Why: the open differentials split a carrier's torque equally between its two wheels, so they
    cannot drive the two wheels of an axle opposite ways, and the tightest steady circle at the
    steering lock (0.7 rad) has a trunk-path radius of 0.31 m (:func:`steering_turn`), five times
    the Turn bar's 0.06 m. Shuttling on short arcs keeps the path within a few centimetres: this
    baseline meets Turn's bars with smooth actions (README, "Scripted baselines"), where the
    learned policies flailed their legs to pivot. ``swing`` is 0.8 of the lock: no action entry
    saturates, and the steering flips load the wheels less than nearer the lock.

    It is a function of the observation alone, and of its exact parts (the randomisation's noise
    spares the command and the previous action), so that a network can clone it (Turn's warm
    start): the direction is the sign of the executed wheel action (the observation's previous
    action, after the env's filter), switched at ``±reach``; each action is that previous action
    moved at most ``slew`` towards the target. The yaw still to go and the start point in the
    heading frame are the command entries after the base observation.
    """

    def __init__(self, swing: float = 0.56, wheel_speed: float = 4.0, reach: float = 0.02, slew: float = 0.3,
                 done_tol: float = 0.05, params: RobotParams | None = None):
        super().__init__(np.zeros(10))
        P = params or RobotParams()
        self.swing, self.reach, self.slew, self.done_tol = float(swing), float(reach), float(slew), float(done_tol)
        self.beta_limits = P.leg.beta_limits
        self.wheel_action = wheel_speed / P.actuators.wheel_speed_max

    def _target(self, togo: float, direction: float) -> np.ndarray:
        a = np.zeros(10)
        if abs(togo) < self.done_tol:
            return a
        # FourWheelSteer's convention: driving forward, s > 0 turns right
        s = (-self.swing if togo > 0 else self.swing) * direction
        a[[1, 3, 5, 7]] = [_swing_action(x, self.beta_limits) for x in (s, -s, -s, s)]
        a[8:] = direction * self.wheel_action
        return a

    def action_for(self, obs: np.ndarray, index: int, start: bool) -> np.ndarray:
        from wheelleg.envs.robot.sensing import BASE_OBS_SIZE, OBSERVATION_LAYOUT

        togo, ahead = float(obs[BASE_OBS_SIZE]), -float(obs[BASE_OBS_SIZE + 1])  # the start is -ahead in front
        previous = np.asarray(obs[OBSERVATION_LAYOUT["previous_action"]], dtype=np.float64)
        direction = -1.0 if previous[8] < 0.0 else 1.0
        if ahead > self.reach:
            direction = -1.0
        elif ahead < -self.reach:
            direction = 1.0
        action = previous + np.clip(self._target(togo, direction) - previous, -self.slew, self.slew)
        return action.astype(np.float32)


class GentleClimb(FixedActionPolicy):
    """A slow climb of StepClimb-v0's step, one front wheel at a time, in the phases below, each
    read off the observation:

    0. ``roll``: a step up to ``roll_height`` high is rolled up with every leg at the stance,
       driving at ``roll_drive`` (the legs-locked baseline climbs 0.13 m).
    1. ``approach``: drive up to the step's face with the rear wheels swung forward, under the
       centre of mass, and the front ones ``approach_swing`` back, and stop short of it (the front
       wheels' distance to the edge under ``d_touch``): a front wheel swung from there reaches
       further over the edge than one swung from the face, enough to sit past it even when the
       robot meets the face a little askew (the other wheel a few centimetres behind).
    2. ``lift_fl``, ``swing_fl``, ``lower_fl``: lift the front left wheel clear of the step, swing
       it forward over the edge and set it down on the corner, the robot standing on the other
       three (the rear wheels' forward swing keeps the centre of mass inside their triangle).
    3. ``lift_fr``, ``swing_fr``, ``lower_fr``: the same with the front right wheel.
    4. ``roll_on``: drive the front wheels off the corner onto the top.
    5. ``level``: lift the front wheels towards the hips and press the rear ones down, raising the
       trunk's front over the step, and drive on at ``level_drive`` until the rear wheels' terrain
       reading 0.1 m ahead shows the step (at 0.3 the rear wheels met the face square at 0.4 m/s
       and the robot tipped back from there in 12 of 100 nominal episodes; at 0.15 it ran out of
       time in 3 of 25).
    6. ``swing``: swing the rear legs back, slowly (their motors carry the trunk), and the front
       legs back too, while driving: the trunk moves ahead of the rear wheels, its underside rides
       up onto the step's corner (not a fall: see
       :data:`~wheelleg.envs.tasks.step_climb.EDGE_CONTACT_X`), the centre of mass now ahead of it.
    7. ``lift``: lift the rear wheels clear (to ``rear_lifted``), then drive: the trunk rests on the
       front wheels and the corner and slides over it until the rear hips are ``hip_place`` m past
       the edge (-0.05: short of it; at +0.01 a clone stalled on the corner just before the point,
       its trunk's friction holding it, and never placed). Lifted all the way (0.95), the rear wheels let the trunk down onto the top of a
       step lower than two radii (a fall: 0.13-0.19 m were lost); at 0.7 the trunk stays on the
       corner from 0.13 m to 0.20 m.
    8. ``place``: swing the rear wheels forward, then set them down on the top.

    Why so: a 0.20 m step is two wheel radii. Rolling a wheel up its face takes the wheel pressed
    against it harder than the wheel is loaded, by about 1/μ, and the other axle's traction (μ
    times its load) is all that presses it: on low grip (μ below 0.8 in ``docs/climb_study.py``)
    the front wheels do not roll up, so they are lifted over. The rear ones cannot be: the
    trunk's underside hangs at most 0.18 m above the ground under the rear hips (the rear wheels
    pressed fully down), below the step, so the centre of mass gets ahead of the rear wheels only
    over the corner, and the robot rides it. The learned policies climb fast instead, on their
    momentum.

    Like :class:`KTurn` it is a function of the observation's exact parts (the step's command and
    the executed previous action; the terrain reading, noisy under randomisation, only starts the
    ``swing``), so that a network can clone it: the phase follows from the distance to the edge
    and the executed action, and each action moves the executed one at most ``rate`` a step
    towards the phase's target (``leg_rate`` for a lifted or lowered leg, ``swing_rate`` for the
    loaded legs of ``swing``, ``rear_lift_rate`` in ``lift``), through the env's
    ``action_filter_hz`` filter, which ``filter_hz`` must match (None: no filter). Each phase's
    exit lies apart from its re-entry (see :meth:`_front_leg`), so that a clone's actions, a few
    hundredths off the script's, move it on and not back.
    """

    # action entries: lift 0, 2 (front) 4, 6 (rear); swing 1, 3 (front) 5, 7 (rear); differentials 8, 9
    LIFTED, FORWARD, ON_CORNER = 0.9, 0.95, 0.55
    """Front leg actions: the lift that clears the step, the swing that reaches over the edge, the
    lift that sets a wheel down on the corner (below it: the wheel presses the trunk's front up)."""
    MARGIN = 0.01
    """How near its target an executed action counts as there (the phase rule's thresholds)."""
    OVERSHOOT = 0.03
    """How far past a front leg's threshold its phase's target lies."""
    STARTED = 0.3
    """A front leg's lift or swing action past this counts as its sequence begun: wide, so that a
    clone's small errors on a leg that should rest do not start it."""
    SWUNG, HELD = 0.4, 0.75
    """A front leg's hysteresis: once lowering, its swing counts as done while over ``SWUNG``; once
    lifted, its lift holds the swing on while over ``HELD``."""
    REAR_STANCE, SWUNG_BACK, PRESSED = 0.9, -0.95, -0.95
    """Rear leg actions: the swing that keeps the centre of mass over the rear wheels while the
    front ones climb, the swing back that moves the trunk over the corner, the lift that presses
    the rear wheels fully down (levelling the trunk)."""
    HYSTERESIS = 0.15
    """How far a rear phase's re-entry lies from its exit, wider than a clone's error."""
    REAR_CLEAR = 0.05
    """How far short of ``rear_lifted`` the rear wheels count as lifted clear (drive on, then place)."""

    def __init__(self, filter_hz: float | None = 4.0, rate: float = 0.04, leg_rate: float = 0.06,
                 swing_rate: float = 0.02, rear_lift_rate: float = 0.08, d_slow: float = 0.25,
                 d_touch: float = 0.16, d_level: float = -0.05, d_rear: float = -0.25,
                 hip_place: float = -0.05, approach_swing: float = -0.2, level_drive: float = 0.2,
                 roll_height: float = 0.12, roll_drive: float = 0.4, rear_lifted: float = 0.7, params: RobotParams | None = None):
        super().__init__(np.zeros(10))
        P = params or RobotParams()
        self.gain = action_filter_gain(filter_hz, P.sim.control_period)
        self.rate, self.leg_rate, self.swing_rate, self.rear_lift_rate = rate, leg_rate, swing_rate, rear_lift_rate
        self.d_slow, self.d_touch, self.d_level, self.hip_place = d_slow, d_touch, d_level, hip_place
        self.approach_swing = approach_swing
        self.level_drive = level_drive
        self.roll_height, self.roll_drive = roll_height, roll_drive
        self.rear_lifted = rear_lifted
        self.d_rear = d_rear  # front wheels this far past the edge: the rear's phases, whatever the front legs
        self.leg_h, self.beta_limits, self.wheelbase = P.leg.h, P.leg.beta_limits, 2 * P.trunk.hip_x

    def _front_leg(self, lift: float, swing: float) -> str:
        """One front leg's part, from its executed (lift, swing) actions: ``rest``, ``lift``,
        ``swing``, ``lower`` or ``down``.

        Each part's exit lies apart from its re-entry (hysteresis) by more than a clone's error in
        its actions (about 0.03): a swing that ended at ``FORWARD`` stays ended, the wheel lowering,
        while it is over ``SWUNG``; a lift that ended at ``LIFTED`` holds the swing on while it is
        over ``HELD``. Without that a lowering leg whose swing drifts a little back is sent to lift
        again, and again (a DAgger clone did so, ``runs/sc_gc5``)."""
        if lift <= self.STARTED and swing <= self.STARTED:
            return "rest"
        if swing >= self.FORWARD - self.MARGIN or (lift < self.HELD and swing >= self.SWUNG):
            return "lower" if lift > self.ON_CORNER + self.MARGIN else "down"
        if lift >= self.LIFTED - self.MARGIN or (lift >= self.HELD and swing >= self.SWUNG):
            return "swing"
        return "lift"

    def _front_phase(self, d: float, p: np.ndarray) -> str:
        left, right = self._front_leg(p[0], p[1]), self._front_leg(p[2], p[3])
        if right == "down":
            return "roll_on"
        if right != "rest":
            return right + "_fr"
        if left == "down":
            return "lift_fr"
        if left != "rest":
            return left + "_fl"
        return "approach" if d > self.d_touch else "lift_fl"

    def phase(self, obs: np.ndarray) -> str:
        """The phase (the names of the class docstring) for one raw observation."""
        from wheelleg.envs.robot.sensing import BASE_OBS_SIZE, OBSERVATION_LAYOUT

        height, d = float(obs[BASE_OBS_SIZE]), float(obs[BASE_OBS_SIZE + 1])
        p = np.asarray(obs[OBSERVATION_LAYOUT["previous_action"]], dtype=np.float64)
        if height <= self.roll_height:
            return "roll"
        # `level` presses the rear wheels down (entry 4 to -0.95; the front phases hold -0.5), so a
        # distance wavering at d_level does not send the robot back; and the front phases run on
        # until both front wheels are down (a front left wheel set far over the edge puts d past
        # d_level before the right one has started)
        front_down = p[3] > 0.5 and p[2] <= self.ON_CORNER + self.MARGIN  # p[3] > 0.5: levelling swings it back
        if p[4] > -0.6 and (d > self.d_level or (not front_down and d > self.d_rear)):
            return self._front_phase(d, p)
        # the rear hips' x past the edge: the front wheels are h sin(beta) ahead of the front hips
        rear_hip = -d - self.leg_h * math.sin(_swing_of_action(p[1], self.beta_limits)) - self.wheelbase
        rear_lift, rear_swing = p[4], p[5]
        # as the front legs' parts, each rear phase's exit lies apart from its re-entry: `place` holds
        # while the rear wheels are up and forward of SWUNG_BACK + HYSTERESIS, `lift` while they are
        # back of it and rising, `swing` once the rear swing is HYSTERESIS short of the stance
        back = self.SWUNG_BACK + self.HYSTERESIS
        if (rear_hip > self.hip_place and rear_lift > self.rear_lifted - self.REAR_CLEAR) or (rear_lift > -0.3 and rear_swing > back):
            return "place"  # entered with the rear wheels lifted; on while they come forward and down
        if rear_swing <= self.SWUNG_BACK + self.MARGIN or (rear_swing < back and rear_lift > self.PRESSED + self.HYSTERESIS):
            return "lift"
        terrain = obs[OBSERVATION_LAYOUT["terrain"]]
        # the rear wheels' reading 0.1 m ahead: -radius on the flat, height - radius at the face
        if rear_swing < self.REAR_STANCE - self.HYSTERESIS or max(terrain[6], terrain[9]) > 0.5 * height - 0.1:
            return "swing"
        return "level"

    def _target(self, phase: str, d: float, previous: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(target action (10,), largest change of the executed action a step (10,))."""
        t, rate = previous.copy(), np.full(10, self.rate)
        if phase == "roll":  # the legs at the stance, driving: the wheels roll up a low step
            t[:8], t[8:] = 0.0, self.roll_drive
            return t, rate
        front = phase not in ("level", "swing", "lift", "place")
        if front:
            t[[4, 6]], t[[5, 7]], t[8:] = -0.5, self.REAR_STANCE, 0.0
        if phase == "approach":
            t[[0, 2]], t[[1, 3]] = 0.0, self.approach_swing
            t[8:] = 0.35 if d > self.d_slow else 0.12 if d > self.d_touch else 0.0
        elif phase == "roll_on":
            t[8:] = 0.3
        elif front:  # lifting, swinging or lowering one front leg
            leg = 0 if phase.endswith("fl") else 2
            # each target a little past the threshold that ends its phase (MARGIN short of it), so
            # that an executed action a little off it (a clone's) still crosses
            i, v = {"lift": (leg, self.LIFTED + self.OVERSHOOT), "swing": (leg + 1, self.FORWARD + self.OVERSHOOT),
                    "lower": (leg, self.ON_CORNER - self.OVERSHOOT)}[phase[:-3]]
            t[i] = v
            if phase[:-3] == "lower":
                t[leg + 1] = self.FORWARD + self.OVERSHOOT  # on past FORWARD, away from the lifting's re-entry
            else:
                rate[i] = self.leg_rate
        elif phase == "level":
            t[[0, 2]], t[[4, 6]], t[[1, 3]], t[8:] = 0.2, self.PRESSED, 0.0, self.level_drive
        elif phase == "swing":
            t[[5, 7]], t[[1, 3]], t[8:] = self.SWUNG_BACK, -0.9, 0.3
            rate[:8] = self.swing_rate
        elif phase == "lift":
            t[[4, 6]], t[[5, 7]], t[[1, 3]] = self.rear_lifted, self.SWUNG_BACK, -0.9
            t[8:] = 0.3 if previous[4] >= self.rear_lifted - self.REAR_CLEAR else 0.0  # drive once the rear wheels are clear
            rate[[4, 6]] = self.rear_lift_rate
        else:  # place: forward first, then down
            t[[5, 7]], t[8:] = self.REAR_STANCE, 0.2
            t[[4, 6]] = 0.2 if previous[5] > 0.3 else self.rear_lifted
            # the front legs swing forward only once the rear ones are past the lift's re-entry: the
            # place's entry reads the rear hips off the front swing, which swinging forward lowers
            t[[1, 3]] = 0.0 if previous[5] > self.SWUNG_BACK + self.HYSTERESIS else -0.9
        return t, rate

    def action_for(self, obs: np.ndarray, index: int, start: bool) -> np.ndarray:
        from wheelleg.envs.robot.sensing import BASE_OBS_SIZE, OBSERVATION_LAYOUT

        previous = np.asarray(obs[OBSERVATION_LAYOUT["previous_action"]], dtype=np.float64)
        target, rate = self._target(self.phase(obs), float(obs[BASE_OBS_SIZE + 1]), previous)
        return _through_filter(previous, target, rate, self.gain).astype(np.float32)


def _step_climb_specialist():
    from wheelleg.policies.specialist import StepClimbSpecialist

    return StepClimbSpecialist()


SCRIPTED_POLICIES = {"stance_drive": StanceDrive, "four_wheel_steer": FourWheelSteer, "k_turn": KTurn,
                     "gentle_climb": GentleClimb, "command_drive": CommandDrive, "terrain_drive": TerrainDrive,
                     "step_climb_specialist": _step_climb_specialist}
"""Name (``training.evaluate scripted:<name>``) -> class of the scripted policies."""


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="baseline", required=True)
    step = sub.add_parser("step", help="legs locked, driving into steps")
    step.add_argument("--heights", type=float, nargs="+",
                      default=[round(0.01 * i, 2) for i in range(2, 21)], help="step heights, m")
    step.add_argument("--wheel-speed", type=float, default=8.0, help="differential speed, rad/s")
    step.add_argument("--distance", type=float, default=0.18,
                      help="gap from the front wheels' rims to the step edge, m (the env's step_distance)")
    turn = sub.add_parser("turn", help="four-wheel steering at the swing limits")
    turn.add_argument("--swings", type=float, nargs="+", default=[0.2, 0.3, 0.4, 0.5, 0.6, 0.7], help="rad")
    turn.add_argument("--wheel-speed", type=float, default=6.0, help="differential speed, rad/s")
    args = parser.parse_args(argv)
    P = RobotParams()
    if args.baseline == "step":
        radius = P.wheel.radius
        best, results = highest_step_legs_locked(sorted(args.heights), wheel_speed=args.wheel_speed,
                                                 distance=args.distance)
        print(f"legs locked at the stance, driving at {args.wheel_speed} rad/s (wheel radius {radius} m), "
              f"step edge {args.distance} m ahead of the front wheels")
        print(f"{'step m':>7} {'radii':>6} {'climbed':>8} {'time s':>7} {'max pitch deg':>14}")
        for r in results:
            print(f"{r.step_height_m:7.3f} {r.step_height_m / radius:6.2f} {str(r.climbed):>8} {r.time_s:7.2f} "
                  f"{np.degrees(r.max_pitch_rad):14.1f}")
        print(f"highest step climbed: {best:.3f} m = {best / radius:.2f} wheel radii")
    else:
        print(f"four-wheel steering, both differentials at {args.wheel_speed} rad/s "
              f"(trunk length {P.trunk.length} m)")
        print(f"{'swing rad':>9} {'radius m':>9} {'trunk lengths':>14} {'yaw rate rad/s':>15}")
        best = None
        for sw in args.swings:
            r = steering_turn(sw, args.wheel_speed)
            print(f"{sw:9.2f} {r.turn_radius_m:9.3f} {r.turn_radius_m / P.trunk.length:14.2f} {r.yaw_rate_rad_s:15.2f}")
            if r.yaw_rate_rad_s >= 0.5 and (best is None or r.turn_radius_m < best.turn_radius_m):
                best = r
        if best:
            print(f"smallest radius at >= 0.5 rad/s: {best.turn_radius_m:.3f} m = "
                  f"{best.turn_radius_m / P.trunk.length:.2f} trunk lengths ({best.yaw_rate_rad_s:.2f} rad/s)")


if __name__ == "__main__":
    main()
