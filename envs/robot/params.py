"""One parameter set for the wheel-legged robot: geometry, masses, limits, motors, simulation.

Everything the robot model, the leg command pipeline and the environments need comes from
:class:`RobotParams`. The mechanism module's :class:`~wheelleg.envs.mechanism.LegParams` is
*derived* from it (:attr:`RobotParams.leg`): the platform-plus-wheel mass properties are the
composite of the platform bracket and the wheel, so no number is typed twice.

Units: metres, kilograms, seconds, radians, newtons, newton-metres. The reasons behind the
values are in the README's robot table.

Every field is checked when its dataclass is made (``__post_init__``, so also by
:meth:`RobotParams.replace` and ``dataclasses.replace``): a value of the wrong type raises
``TypeError``, one out of its range ``ValueError``, each naming ``Class.field``, the value and the
range. The ranges are in the field docstrings: lengths, masses, gains and times > 0 (clearances,
dampings and inertias >= 0), angles inside their quarter turn, gravity > 0 (its magnitude: it
points down, world -z), friction > 0.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from wheelleg.envs.mechanism import LegParams


# ---------------------------------------------------------------------------- argument checks
# Shared by the parameter sets here and by the environments (wheelleg.envs.tasks): every value is
# checked where it enters, so a wrong one fails there, naming itself, instead of deep in MuJoCo.

INF = math.inf

POSITIVE = (0.0, INF, True)
"""Rule of :func:`check_fields`: (low, high, low end open): ``> 0``."""
NON_NEGATIVE = (0.0, INF, False)
"""``>= 0``."""


def _interval(low: float, high: float, low_open: bool, unit: str) -> str:
    text = f"{'(' if low_open else '['}{low:.6g}, {high:.6g}{')' if high == INF else ']'}"
    return f"{text} {unit}" if unit else text


def check_real(name: str, value, low: float = -INF, high: float = INF, *, low_open: bool = False,
               unit: str = "") -> float:
    """``value`` as a float: a real number (a bool is not one), finite, in ``low..high`` (the low end
    open if ``low_open``, the high end closed). Raises ``TypeError`` for a non-number and
    ``ValueError`` for a value out of range, both naming ``name``, the value and the range."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    x = float(value)
    if not (math.isfinite(x) and (low < x if low_open else low <= x) and x <= high):
        raise ValueError(f"{name} must be a finite number in {_interval(low, high, low_open, unit)}, got {value!r}")
    return x


def check_int(name: str, value, low: int = 1, high: float = INF) -> int:
    """``value`` as an int in ``[low, high]``; a float with a whole value (5.0) is taken, 2.7 is not."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    if not isinstance(value, numbers.Integral) and not float(value).is_integer():
        raise ValueError(f"{name} must be a whole number in {_interval(low, high, False, '')}, got {value!r}")
    n = int(value)
    if not low <= n <= high:
        raise ValueError(f"{name} must be a whole number in {_interval(low, high, False, '')}, got {value!r}")
    return n


def check_bool(name: str, value) -> bool:
    """``value`` if it is a bool (numpy's too); 0, 1 or "yes" raise ``TypeError``."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r} ({type(value).__name__})")
    return bool(value)


def check_type(name: str, value, kind: type):
    """``value`` if it is a ``kind``, else ``TypeError``."""
    if not isinstance(value, kind):
        raise TypeError(f"{name} must be a {kind.__name__}, got {value!r} ({type(value).__name__})")
    return value


def check_vector(name: str, value, n: int) -> tuple:
    """``value`` as a tuple of ``n`` entries: a sequence (or 1-D array) of that length, not a string."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or np.ndim(value) != 1 or len(value) != n:
        raise TypeError(f"{name} must be a sequence of {n} numbers, got {value!r} ({type(value).__name__})")
    return tuple(value)


def check_range(name: str, value, low: float, high: float, *, low_open: bool = False, unit: str = "",
                strict: bool = False) -> tuple[float, float]:
    """``value`` as a ``(lo, hi)`` pair of floats with both ends in ``low..high`` (as :func:`check_real`)
    and ``lo <= hi`` (``lo < hi`` if ``strict``)."""
    lo, hi = (check_real(f"{name}[{i}]", v, low, high, low_open=low_open, unit=unit)
              for i, v in enumerate(check_vector(name, value, 2)))
    if hi < lo or (strict and hi == lo):
        raise ValueError(f"{name} must be (low, high) with low {'<' if strict else '<='} high, both in "
                         f"{_interval(low, high, low_open, unit)}, got {value!r}")
    return lo, hi


def check_choice(name: str, value, choices) -> str:
    """``value`` if it is one of ``choices``, else ``ValueError`` listing them."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {list(choices)}, got {value!r}")
    return value


def check_fields(obj, **rules: tuple[float, float, bool]) -> None:
    """:func:`check_real` on the named fields of a dataclass, each with a rule (low, high, low end
    open) such as :data:`POSITIVE`; the messages say ``Class.field``."""
    cls = type(obj).__name__
    for name, (low, high, low_open) in rules.items():
        check_real(f"{cls}.{name}", getattr(obj, name), low, high, low_open=low_open)


def _rod_inertia(mass: float, length: float, radius: float) -> tuple[float, float, float]:
    """Principal inertias (x, y, z) of a solid rod along z about its centre, kg·m²."""
    transverse = mass * (3 * radius ** 2 + length ** 2) / 12
    return (transverse, transverse, 0.5 * mass * radius ** 2)


def _disc_inertia(mass: float, radius: float, width: float) -> tuple[float, float, float]:
    """Principal inertias (x, y, z) of a solid disc with its axle along z, kg·m²."""
    transverse = mass * (3 * radius ** 2 + width ** 2) / 12
    return (transverse, transverse, 0.5 * mass * radius ** 2)


@dataclass(frozen=True)
class TrunkParams:
    """The trunk box; every length and the mass > 0."""

    length: float = 0.60
    """Trunk box length along x, m."""
    width: float = 0.30
    """Trunk box width along y, m (the hips O sit on its side faces)."""
    height: float = 0.12
    """Trunk box height along z, m."""
    mass: float = 11.0
    """Trunk mass with battery, the 6 leg motors and the 2 drive motors, kg."""
    hip_x: float = 0.22
    """Hips O at x = ±hip_x from the trunk centre, m (0 < hip_x <= length / 2: on the trunk's sides)."""

    def __post_init__(self):
        check_fields(self, length=POSITIVE, width=POSITIVE, height=POSITIVE, mass=POSITIVE)
        check_real("TrunkParams.hip_x", self.hip_x, 0.0, self.length / 2, low_open=True, unit="m (length / 2)")


@dataclass(frozen=True)
class WheelParams:
    """One wheel; every field > 0."""

    radius: float = 0.10
    """Wheel radius, m."""
    width: float = 0.05
    """Wheel width, m."""
    mass: float = 0.6
    """Wheel mass (tyre and rim), kg."""
    friction: float = 1.0
    """Tyre–ground sliding friction coefficient (rubber on concrete), > 0."""

    def __post_init__(self):
        check_fields(self, radius=POSITIVE, width=POSITIVE, mass=POSITIVE, friction=POSITIVE)


@dataclass(frozen=True)
class LegGeometry:
    """The RUPU–RUPR mechanism's dimensions and limits (names as in the paper).

    Ranges: ``R``, ``r``, ``h``, ``l1_min`` > 0 m, ``l1_max`` > ``l1_min``; ``alpha_limits`` and
    ``beta_limits`` (low, high) with low < high inside (-π/2, π/2) rad (``beta_limits`` around 0,
    the straight swing the action's 0 maps onto); ``chain_joint_limit`` in (0, π/2] rad;
    ``transmission_margin`` in [0, π/2) rad; ``trunk_clearance`` >= 0 m.
    """

    R: float = 0.10
    """|OA1|, m: the RUPR screw's base joint sits R above the hip."""
    r: float = 0.13
    """|PB1|, m: the screw meets the platform's bracket r from the axle, outside the tyre
    (r > wheel radius), so the screw passes over the wheel."""
    h: float = 0.25
    """|OP|, m: hip to wheel centre (2.5 wheel radii)."""
    l1_min: float = 0.18
    """Screw fully retracted (A1 to B1), m."""
    l1_max: float = 0.32
    """Screw fully extended, m (stroke l1_max - l1_min = 0.14 m)."""
    alpha_limits: tuple[float, float] = (-0.7, 0.95)
    """U8 hinge range about X, rad: -0.7 presses the wheel down, +0.95 lifts it."""
    beta_limits: tuple[float, float] = (-0.7, 0.7)
    """U8 hinge range about the rotated Y (the RUPU motor angle gamma), rad."""
    chain_joint_limit: float = 1.2
    """Symmetric range of both hinges of the A1 universal joint, rad."""
    transmission_margin: float = 0.15
    """Least angle from the RUPR singular poses, rad."""
    trunk_clearance: float = 0.01
    """Least gap between the wheel's inner rim and the trunk's side, m."""

    def __post_init__(self):
        check_fields(self, R=POSITIVE, r=POSITIVE, h=POSITIVE, l1_min=POSITIVE, trunk_clearance=NON_NEGATIVE,
                     chain_joint_limit=(0.0, math.pi / 2, True))
        check_real("LegGeometry.l1_max", self.l1_max, self.l1_min, low_open=True, unit="m (above l1_min)")
        # a quarter turn is where the hinges fold flat: the mechanism's equations are singular there
        quarter = math.pi / 2 - 1e-9
        check_range("LegGeometry.alpha_limits", self.alpha_limits, -quarter, quarter, unit="rad", strict=True)
        lo, hi = check_range("LegGeometry.beta_limits", self.beta_limits, -quarter, quarter, unit="rad", strict=True)
        if not lo <= 0.0 <= hi:
            raise ValueError(f"LegGeometry.beta_limits must contain 0 (the straight swing), got {self.beta_limits!r}")
        check_real("LegGeometry.transmission_margin", self.transmission_margin, 0.0, quarter, unit="rad")


@dataclass(frozen=True)
class LegMasses:
    """The leg's moving parts: masses, radii and centre distances > 0, ``platform_com`` in [0, 1]."""

    platform_mass: float = 0.4
    """Moving platform (the bracket from U8 to the wheel axle), kg; a rod along OP."""
    platform_com: float = 0.5
    """Platform bracket's centre of mass as a fraction of h from O."""
    cylinder_mass: float = 0.35
    """Screw housing (cylinder), kg."""
    cylinder_com: float = 0.09
    """Cylinder centre of mass from A1, m (e1)."""
    piston_mass: float = 0.15
    """Screw spindle and nut (piston), kg."""
    piston_com: float = 0.08
    """Piston centre of mass back from B1, m (e2)."""
    rod_radius: float = 0.015
    """Radius used for the rod inertias of cylinder, piston and bracket, m."""

    def __post_init__(self):
        check_fields(self, platform_mass=POSITIVE, platform_com=(0.0, 1.0, False), cylinder_mass=POSITIVE,
                     cylinder_com=POSITIVE, piston_mass=POSITIVE, piston_com=POSITIVE, rod_radius=POSITIVE)


@dataclass(frozen=True)
class MotorParams:
    """One motor kind: a brushless DC motor (BLDC) on the 48 V bus, behind a gear or a ball screw.

    The motor is a DC machine (the driver's field-oriented control makes a BLDC behave as one):
    torque ``Kt I``, winding voltage ``R I + Kt ω``, with ``|winding voltage| <= bus_voltage`` and
    ``|I| <= current limit``. At the joint (through ``ratio`` and ``efficiency``) this gives the
    available force at joint speed v, in both directions, as ``wheelleg.envs.robot.motors``
    computes it; braking (force against the motion) obeys the same current limit. Joint units:
    m and N for the screw, rad and N·m for the gears.

    Ranges: ``kind`` a non-empty string; ``torque_constant``, ``resistance``, ``peak_current``,
    ``ratio``, ``thermal_time_constant``, ``bus_voltage`` > 0; ``rated_current`` in
    (0, ``peak_current``]; ``efficiency`` in (0, 1]; ``rotor_inertia`` >= 0;
    ``ambient_temperature`` above absolute zero (-273.15 °C), ``max_temperature`` above it and
    ``derate_start`` in [``ambient_temperature``, ``max_temperature``).
    """

    kind: str
    """The real motor class the numbers are taken from."""
    torque_constant: float
    """Kt, N·m/A (in SI units also the back-EMF constant, V·s/rad)."""
    resistance: float
    """Winding resistance the driver sees (phase to phase), Ω."""
    peak_current: float
    """Current limit of the driver, A (peak torque = Kt × this)."""
    rated_current: float
    """Continuous current, A: held at ambient temperature it brings the winding to ``max_temperature``."""
    ratio: float
    """Motor rad per joint unit: the gear ratio, or 2π / lead (rad/m) for a ball screw."""
    efficiency: float
    """Gear or screw efficiency, applied to the joint force in both directions."""
    rotor_inertia: float
    """Rotor inertia, kg·m² (reflected onto the joint as rotor × ratio²)."""
    thermal_time_constant: float
    """Time constant of the first-order winding temperature model, s."""
    max_temperature: float = 120.0
    """Winding temperature limit, °C (class B insulation, 130 °C, with 10 K margin)."""
    derate_start: float = 100.0
    """Winding temperature, °C, above which the current limit falls linearly from the peak to the
    rated current, reached at ``max_temperature``: at the rated current the winding settles at the
    limit, so the derated motor cannot overheat."""
    bus_voltage: float = 48.0
    """Battery bus voltage, V."""
    ambient_temperature: float = 25.0
    """Ambient (and starting winding) temperature, °C."""

    def __post_init__(self):
        if not check_type("MotorParams.kind", self.kind, str):
            raise ValueError(f"MotorParams.kind must be a non-empty string, got {self.kind!r}")
        check_fields(self, torque_constant=POSITIVE, resistance=POSITIVE, peak_current=POSITIVE, ratio=POSITIVE,
                     efficiency=(0.0, 1.0, True), rotor_inertia=NON_NEGATIVE, thermal_time_constant=POSITIVE,
                     bus_voltage=POSITIVE, ambient_temperature=(-273.15, INF, True))
        check_real("MotorParams.rated_current", self.rated_current, 0.0, self.peak_current, low_open=True,
                   unit="A (up to peak_current)")
        check_real("MotorParams.max_temperature", self.max_temperature, self.ambient_temperature, low_open=True,
                   unit="°C (above ambient_temperature)")
        # the derating line runs from derate_start to max_temperature: it needs a length
        check_real("MotorParams.derate_start", self.derate_start, self.ambient_temperature,
                   math.nextafter(self.max_temperature, -INF), unit="°C (ambient_temperature to below max_temperature)")

    @property
    def thermal_resistance(self) -> float:
        """Winding-to-ambient thermal resistance, K/W: the one that puts the rated current's copper
        loss ``rated_current² R`` at ``max_temperature`` in steady state (what "rated" means)."""
        return (self.max_temperature - self.ambient_temperature) / (self.rated_current ** 2 * self.resistance)

    @property
    def peak_force(self) -> float:
        """Joint force (N) or torque (N·m) at the peak current, at stall."""
        return self.torque_constant * self.peak_current * self.ratio * self.efficiency

    @property
    def rated_force(self) -> float:
        """Joint force (N) or torque (N·m) at the rated current."""
        return self.torque_constant * self.rated_current * self.ratio * self.efficiency

    @property
    def no_load_speed(self) -> float:
        """Joint speed (m/s or rad/s) at which the back-EMF reaches the bus voltage."""
        return self.bus_voltage / (self.torque_constant * self.ratio)

    @property
    def armature(self) -> float:
        """Rotor inertia reflected onto the joint, kg (screw) or kg·m² (gears)."""
        return self.rotor_inertia * self.ratio ** 2


def _leg_motor(ratio: float, efficiency: float) -> MotorParams:
    # 57 mm-frame 100 W, 48 V BLDC (57BLF class): rated 0.32 N·m at 3000 rpm, no-load 5000 rpm
    # (Kt = 48 V / 523.6 rad/s), 2.5 Ω (30 W of copper loss at the rated point: 77 % efficient);
    # the driver allows twice the rated current for peaks
    return MotorParams(kind="57 mm 100 W 48 V BLDC (57BLF class)", torque_constant=48.0 / 523.6, resistance=2.5,
                       peak_current=2 * 0.32 / (48.0 / 523.6), rated_current=0.32 / (48.0 / 523.6), ratio=ratio,
                       efficiency=efficiency, rotor_inertia=1.2e-5, thermal_time_constant=60.0)


@dataclass(frozen=True)
class ActuatorParams:
    """The motors (one :class:`MotorParams` per kind) and the servo gains; see the README's robot table.

    Ranges: the three motors are :class:`MotorParams`; the speed limits in (0, the motor's
    no-load speed] (a planned speed above it cannot be reached); stiffnesses, gains and
    ``attitude_time_constant`` > 0; dampings (``*_kv`` of the position servos, ``wheel_damping``) >= 0.
    """

    screw_motor: MotorParams = field(default_factory=lambda: _leg_motor(2 * math.pi / 0.006, 0.9))
    """RUPR ball screw: the leg motor on a 6 mm-lead ball screw, η = 0.9 (peak 603 N)."""
    drive_motor: MotorParams = field(default_factory=lambda: _leg_motor(50.0, 0.65))
    """RUPU drive: the leg motor on a 50:1 strain-wave gear (a size-17 cup type: 34 N·m repeated
    peak), η = 0.65 (strain-wave gears: 60-80 %, the low end at low speed; peak 20.8 N·m, no-load
    10.5 rad/s). The 30:1 gear of 0.5 (12.5 N·m) was too weak for the 0.25 m leg: a wheel's
    longitudinal force of 50 N saturated it, and legs held at the stance driving into a 0.20 m step
    had a drive at its envelope in 57 % of the steps (0.7 % on 50:1), the shipped StepClimb policy in
    20 % (``python docs/drive_sizing.py``)."""
    wheel_motor: MotorParams = field(default_factory=lambda: MotorParams(
        kind="60 mm 200 W 48 V flat outrunner BLDC", torque_constant=0.08, resistance=0.8, peak_current=10.0,
        rated_current=6.25, ratio=15.0, efficiency=0.9, rotor_inertia=1.2e-4, thermal_time_constant=90.0))
    """Differential carrier drive: a flat outrunner (rated 0.5 N·m, peak 0.8 N·m, no-load 5700 rpm,
    0.8 Ω: 31 W of copper loss at the rated point) on a 15:1 gear, η = 0.9 (peak 10.8 N·m on the
    carrier, each wheel half)."""
    screw_speed_max: float = 0.4
    """RUPR screw speed the command pipeline plans up to, m/s: 80 % of the motor's no-load speed
    (0.5 m/s), where the voltage line still leaves 55 % of the peak force (at the no-load speed the
    motor has none left to accelerate or hold the leg)."""
    screw_kp: float = 1.2e5
    """Screw position servo stiffness, N/m (the peak force at 5 mm error)."""
    screw_kv: float = 4.0e3
    """Screw position servo damping, N·s/m."""
    drive_speed_max: float = 6.0
    """RUPU drive speed the command pipeline plans up to, rad/s (below its corner speed, 11 rad/s)."""
    drive_kp: float = 150.0
    """RUPU position servo stiffness, N·m/rad."""
    drive_kv: float = 6.0
    """RUPU position servo damping, N·m·s/rad."""
    attitude_time_constant: float = 0.06
    """Time constant, s, with which the command pipeline approaches an attitude target (before
    its speed and dynamics limits): shorter overshoots on the servos' lag, longer is sluggish."""
    wheel_speed_max: float = 20.0
    """Differential carrier (mean wheel) speed limit, rad/s (2 m/s at 0.1 m radius)."""
    wheel_kv: float = 4.0
    """Wheel speed servo gain, N·m per rad/s of carrier speed error."""
    wheel_accel_max: float = 20.0
    """Acceleration limit of the wheel drives' speed loop, rad/s² of carrier speed (2 m/s² at the
    0.1 m wheel, 0.2 g): the speed set-point ramps towards a new command at this rate, as a motor
    driver's speed mode does. Without it a speed step saturates the carrier motor, and its wheel
    force (5.4 N·m per wheel over 0.1 m, 54 N) puts 13.5 N·m on the RUPU drive through the 0.25 m
    leg, more than the 30:1 drive of 0.5 could hold (12.5 N·m): the legs buckled at every start."""
    wheel_damping: float = 0.02
    """Viscous friction of each wheel bearing and gear train, N·m·s/rad."""

    def __post_init__(self):
        for name in ("screw_motor", "drive_motor", "wheel_motor"):
            check_type(f"ActuatorParams.{name}", getattr(self, name), MotorParams)
        check_fields(self, screw_kp=POSITIVE, screw_kv=NON_NEGATIVE, drive_kp=POSITIVE, drive_kv=NON_NEGATIVE,
                     attitude_time_constant=POSITIVE, wheel_kv=POSITIVE, wheel_damping=NON_NEGATIVE,
                     wheel_accel_max=POSITIVE)
        for speed, motor in (("screw_speed_max", self.screw_motor), ("drive_speed_max", self.drive_motor),
                             ("wheel_speed_max", self.wheel_motor)):
            check_real(f"ActuatorParams.{speed}", getattr(self, speed), 0.0, motor.no_load_speed, low_open=True,
                       unit="(up to the motor's no-load speed)")

    @property
    def screw_force_max(self) -> float:
        """Peak screw force F_max, N (at stall; the motor model gives less at speed or hot)."""
        return self.screw_motor.peak_force

    @property
    def drive_torque_max(self) -> float:
        """Peak RUPU torque M_max, N·m."""
        return self.drive_motor.peak_force

    @property
    def wheel_torque_max(self) -> float:
        """Peak differential carrier torque, N·m (each wheel gets half)."""
        return self.wheel_motor.peak_force


INTEGRATORS = ("euler", "implicit", "implicitfast", "rk4")
"""MuJoCo's integrators (``mjtIntegrator``), by the names :attr:`SimParams.integrator` takes."""


@dataclass(frozen=True)
class SimParams:
    """The simulation. Ranges: ``timestep`` in (0, ``control_period``] s; ``control_period`` > 0 s;
    ``integrator`` one of :data:`INTEGRATORS`; ``iterations`` a whole number >= 1; ``loop_solref``
    (time constant > 0 s, damping ratio > 0); ``loop_solimp`` (dmin, dmax, width) with
    0 < dmin <= dmax < 1 and width > 0 m."""

    timestep: float = 0.004
    """Physics step, s: its climb stays within 2 mm of a 0.5 ms reference and its loops closed
    within 0.63 mm, 63 % of the 5 mm and 1 mm bars; 5 ms passes at 98 % of a bar, too close to
    the edge (tests/benchmarks/timestep_study.py, in the README)."""
    control_period: float = 0.02
    """Control period of the environments and scripted runs, s (50 Hz, about 3 times the screw
    servo's natural frequency √(kp / armature) = 15 Hz); ``frame_skip`` = control_period / timestep."""
    integrator: str = "euler"
    """MuJoCo integrator. Measured (tests/benchmarks/timestep_study.py): Euler keeps the loops
    closed tighter than implicitfast, whose implicit servo damping is integrated apart from the
    constraint forces, and RK4 costs four forward passes a step."""
    iterations: int = 50
    loop_solref: tuple[float, float] = (0.008, 1.0)
    """solref of the B1 loop closure: time constant 8 ms (2 timesteps, the least MuJoCo accepts;
    it raises smaller ones to 2 timesteps), critical damping. MuJoCo's default 0.02 s opens the
    loop further (timestep_study.py)."""
    loop_solimp: tuple[float, float, float] = (0.99, 0.999, 0.001)
    """solimp of the B1 loop closure (near-rigid)."""

    def __post_init__(self):
        check_fields(self, control_period=POSITIVE)
        check_real("SimParams.timestep", self.timestep, 0.0, self.control_period, low_open=True,
                   unit="s (up to control_period)")
        check_choice("SimParams.integrator", self.integrator, INTEGRATORS)
        check_int("SimParams.iterations", self.iterations, 1)
        for i, v in enumerate(check_vector("SimParams.loop_solref", self.loop_solref, 2)):
            check_real(f"SimParams.loop_solref[{i}]", v, 0.0, low_open=True)
        dmin, dmax, width = check_vector("SimParams.loop_solimp", self.loop_solimp, 3)
        check_real("SimParams.loop_solimp[0]", dmin, 0.0, 1.0, low_open=True)
        check_real("SimParams.loop_solimp[1]", dmax, dmin, math.nextafter(1.0, 0.0), unit="(dmin to below 1)")
        check_real("SimParams.loop_solimp[2]", width, 0.0, low_open=True, unit="m")

    @property
    def frame_skip(self) -> int:
        """Physics steps per control step."""
        n = round(self.control_period / self.timestep)
        if n < 1 or abs(n * self.timestep - self.control_period) > 1e-9:
            raise ValueError(f"control_period {self.control_period} s is not a whole number of "
                             f"timesteps of {self.timestep} s")
        return n


@dataclass(frozen=True)
class RobotParams:
    """The whole robot. ``RobotParams()`` is the default robot; use :meth:`replace` to vary it."""

    trunk: TrunkParams = field(default_factory=TrunkParams)
    wheel: WheelParams = field(default_factory=WheelParams)
    geometry: LegGeometry = field(default_factory=LegGeometry)
    masses: LegMasses = field(default_factory=LegMasses)
    actuators: ActuatorParams = field(default_factory=ActuatorParams)
    sim: SimParams = field(default_factory=SimParams)
    gravity: float = 9.81
    """Magnitude of gravity, m/s², > 0: it points down, world -z (a negative value would point it up)."""
    stance_alpha: float = -0.35
    """Nominal stance: alpha of every leg, rad (wheel pressed down, trunk raised h·sin 0.35); inside
    ``geometry.alpha_limits`` (the action's 0 maps onto it)."""

    def __post_init__(self):
        for name, kind in (("trunk", TrunkParams), ("wheel", WheelParams), ("geometry", LegGeometry),
                           ("masses", LegMasses), ("actuators", ActuatorParams), ("sim", SimParams)):
            check_type(f"RobotParams.{name}", getattr(self, name), kind)
        check_fields(self, gravity=POSITIVE)
        lo, hi = self.geometry.alpha_limits
        check_real("RobotParams.stance_alpha", self.stance_alpha, lo, hi, unit="rad (geometry.alpha_limits)")

    LEG_NAMES = ("fl", "fr", "rl", "rr")
    """Legs in the order used everywhere (actions, observations, info): front-left, front-right,
    rear-left, rear-right."""

    def replace(self, **changes) -> "RobotParams":
        return replace(self, **changes)

    # ------------------------------------------------------------------ derived leg parameters
    @cached_property
    def platform_inertia(self) -> tuple[float, float, float]:
        g, ms = self.geometry, self.masses
        return _rod_inertia(ms.platform_mass, g.h, ms.rod_radius)

    @cached_property
    def wheel_inertia(self) -> tuple[float, float, float]:
        w = self.wheel
        return _disc_inertia(w.mass, w.radius, w.width)

    @cached_property
    def leg(self) -> LegParams:
        """The mechanism parameters of one leg; platform with wheel as one rigid body.

        Gravity is left at the leg frame of a level trunk; callers pass the current gravity.
        """
        g, ms, w = self.geometry, self.masses, self.wheel
        mp, mw = ms.platform_mass, w.mass
        zp, zw = ms.platform_com * g.h, g.h
        m = mp + mw
        c = (mp * zp + mw * zw) / m
        Ip = np.diag(self.platform_inertia) + np.diag(self.wheel_inertia)
        # parallel axis along z: both centres lie on the platform z axis
        shift = mp * (zp - c) ** 2 + mw * (zw - c) ** 2
        Ip = Ip + np.diag([shift, shift, 0.0])
        lim = (-g.chain_joint_limit, g.chain_joint_limit)
        return LegParams(
            R=g.R, r=g.r, h=g.h, l1_min=g.l1_min, l1_max=g.l1_max,
            m1=ms.cylinder_mass, m2=ms.piston_mass, e1=ms.cylinder_com, e2=ms.piston_com,
            I1=_rod_inertia(ms.cylinder_mass, 2 * ms.cylinder_com, ms.rod_radius),
            I2=_rod_inertia(ms.piston_mass, 2 * ms.piston_com, ms.rod_radius),
            m=m, Ip=Ip, c=c,
            screw_armature=self.actuators.screw_motor.armature,
            drive_armature=self.actuators.drive_motor.armature,
            gravity=tuple(self.leg_rotation("fl").T @ np.array([0.0, 0.0, -self.gravity])),
            alpha_limits=g.alpha_limits, beta_limits=g.beta_limits, theta_limits=lim, phi_limits=lim,
            transmission_margin=g.transmission_margin, wheel_z_min=g.trunk_clearance,
            wheel_radius=w.radius, wheel_width=w.width,
        )

    @property
    def wheel_armature(self) -> float:
        """The differential drive motor's inertia on each wheel joint, kg·m²: rotor × gear² / 2.

        An open differential's motor spins with the carrier, the mean of the two wheel speeds, so
        driving straight (both wheels at w) it stores ½ J w² with J = rotor × gear²; half of J on
        each wheel stores the same. The one thing this gets wrong is turning in place (wheels
        opposite, carrier still), where the wheels carry J/2 each that a real carrier would not:
        MuJoCo keeps the mass matrix tree-sparse, so the coupling term a carrier needs between
        the two wheels' branches cannot be stored (a tendon ``armature`` on the carrier tendon
        lands on the two diagonals only, measured). Without it the wheels are light for their
        speed servo: at 4 ms it rang (tests/benchmarks/timestep_study.py).
        """
        return 0.5 * self.actuators.wheel_motor.armature

    # ------------------------------------------------------------------ leg placement
    def leg_side(self, name: str) -> int:
        """+1 for a left leg, -1 for a right leg."""
        return 1 if name[1] == "l" else -1

    def hip_position(self, name: str) -> np.ndarray:
        """O of a leg in the trunk frame, m."""
        front = 1 if name[0] == "f" else -1
        return np.array([front * self.trunk.hip_x, self.leg_side(name) * self.trunk.width / 2, 0.0])

    def leg_rotation(self, name: str) -> np.ndarray:
        """Rotation from the leg frame {A} to the trunk frame (columns: X_A, Y_A, Z_A).

        Z_A points sideways out of the trunk and Y_A down, so +alpha lifts the wheel on every leg
        and A1 sits R above the hip. All four legs are the same part: the right legs are the left
        ones turned half a turn about the vertical, so X_A points forward on the left and backward
        on the right, and +beta swings a left wheel forward and a right wheel backward. The
        command layer's "swing" is ``side * beta`` so that it is forward on every leg.
        """
        s = self.leg_side(name)
        return np.array([[s, 0.0, 0.0], [0.0, 0.0, s], [0.0, -1.0, 0.0]], dtype=float)

    @property
    def total_mass(self) -> float:
        """kg."""
        ms = self.masses
        per_leg = ms.platform_mass + self.wheel.mass + ms.cylinder_mass + ms.piston_mass
        return self.trunk.mass + 4 * per_leg

    @property
    def nominal_ride_height(self) -> float:
        """Height of the hips above flat ground at the stance attitude, m (wheel rim touching)."""
        a = self.stance_alpha
        # lowest rim point of a wheel whose axle is tilted by |alpha| from horizontal
        w = self.wheel
        return -self.geometry.h * math.sin(a) + w.radius * math.cos(a) + 0.5 * w.width * abs(math.sin(a))
