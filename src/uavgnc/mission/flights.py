"""Scripted flights of the companion computer: hover, step, circle, figure-8, yaw-following, take-off-land.

Each flight arms, takes off to ``altitude_m`` with the commander, switches to offboard and streams a
reference trajectory with velocity and acceleration feed-forward (the differential-flatness inputs of
Appendix D), then optionally lands. The circle is the one of the VO factorial campaign (thesis Table 3.1:
R = 1 m, 0.2 or 0.6 rad/s, altitude 1 or 2 m); yaw-following keeps the first body axis along the velocity
(§3.5.1).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uavgnc.core.clock import us_to_seconds
from uavgnc.core.messages import TrajectorySetpoint
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.rotations import yaw_of_quat
from uavgnc.mission.companion import CompanionOutputs
from uavgnc.mission.launch import LaunchedMission, LaunchParams, ProgramInputs

Vec3 = NDArray[np.float64]


@dataclass(frozen=True)
class Reference:
    """Flat outputs at one instant: position [m], velocity [m/s], acceleration [m/s²] (ENU), yaw [rad],
    yaw rate [rad/s]."""

    position: Vec3
    velocity: Vec3
    acceleration: Vec3
    yaw: float
    yaw_rate: float


class Shape(enum.Enum):
    HOVER = "hover"
    STEP = "step"
    CIRCLE = "circle"
    FIGURE8 = "figure8"
    YAW_FOLLOW = "yaw-follow"
    TAKEOFF_LAND = "takeoff-land"


@dataclass(frozen=True)
class FlightParams:
    """Parameters of a scripted flight (defaults: thesis Table 3.1 circle).

    The reference starts at the hover point reached after take-off; ``start_yaw_rad`` is kept by the
    shapes that do not steer the heading.
    """

    altitude_m: float = unit("m", 1.0, "take-off and flight altitude above the floor")
    radius_m: float = unit("m", 1.0, "circle radius / figure-8 half width (Table 3.1)")
    angular_rate_rad_s: float = unit("rad/s", 0.6, "circle angular speed (Table 3.1: 0.2 or 0.6)")
    step_m: float = unit("m", 1.0, "step size along map x")
    step_delay_s: float = unit("s", 2.0, "hover time in offboard before the step")
    hold_s: float = unit("s", 5.0, "hover time before landing (take-off-land)")
    ramp_s: float = unit("s", 2.0, "time to ramp the angular speed up from zero (smooth start)")
    land_at_end: bool = unit("", False, "land and disarm when the flight time is over")
    settled_speed_m_s: float = unit("m/s", 0.05, "speed below which the take-off hover counts as settled")

    def __post_init__(self) -> None:
        check_positive("FlightParams", altitude_m=self.altitude_m, radius_m=self.radius_m,
                       angular_rate_rad_s=self.angular_rate_rad_s)
        check_non_negative("FlightParams", step_delay_s=self.step_delay_s, hold_s=self.hold_s, ramp_s=self.ramp_s)


def _phase(tau: float, rate: float, ramp_s: float) -> tuple[float, float, float]:
    """Angle θ(τ), θ̇ and θ̈ for an angular speed ramped from 0 to ``rate`` over ``ramp_s`` with a smooth
    cubic (C¹ speed profile), then constant."""
    if ramp_s <= 0.0 or tau >= ramp_s:
        t0 = 0.5 * ramp_s if ramp_s > 0.0 else 0.0  # angle covered during the ramp is rate * ramp_s / 2
        return rate * (tau - ramp_s) + rate * t0, rate, 0.0
    s = tau / ramp_s
    speed = rate * (3 * s**2 - 2 * s**3)
    accel = rate * (6 * s - 6 * s**2) / ramp_s
    angle = rate * ramp_s * (s**3 - 0.5 * s**4)
    return angle, speed, accel


def reference(shape: Shape, params: FlightParams, start: Vec3, start_yaw: float, tau: float) -> Reference:
    """Reference of ``shape`` at ``tau`` [s] after the start of the manoeuvre at ``start`` (ENU)."""
    zero = np.zeros(3)
    p = params
    if shape in (Shape.HOVER, Shape.TAKEOFF_LAND):
        return Reference(start.copy(), zero, zero, start_yaw, 0.0)
    if shape is Shape.STEP:
        offset = np.array([p.step_m, 0.0, 0.0]) if tau >= p.step_delay_s else zero
        return Reference(start + offset, zero, zero, start_yaw, 0.0)
    theta, dtheta, ddtheta = _phase(tau, p.angular_rate_rad_s, p.ramp_s)
    if shape in (Shape.CIRCLE, Shape.YAW_FOLLOW):
        # counter-clockwise seen from above, centre one radius east of the start point (the shapes extend
        # east of the take-off point, away from the west net of the LDC arena)
        c, s = math.cos(theta), math.sin(theta)
        r = p.radius_m
        pos = start + r * np.array([1.0 - c, -s, 0.0])
        vel = r * dtheta * np.array([s, -c, 0.0])
        acc = r * ddtheta * np.array([s, -c, 0.0]) + r * dtheta**2 * np.array([c, s, 0.0])
        if shape is Shape.CIRCLE:
            return Reference(pos, vel, acc, start_yaw, 0.0)
        # yaw along the velocity: ψ = θ − π/2, ψ̇ = θ̇ (§3.5.1)
        return Reference(pos, vel, acc, math.remainder(theta - 0.5 * math.pi, 2 * math.pi), dtheta)
    if shape is Shape.FIGURE8:
        # lemniscate of Gerono started at its west end: x = r (1 − cos θ), y = r sin θ cos θ = r/2 sin 2θ
        r = p.radius_m
        s1, c1 = math.sin(theta), math.cos(theta)
        s2, c2 = math.sin(2 * theta), math.cos(2 * theta)
        pos = start + np.array([r * (1.0 - c1), 0.5 * r * s2, 0.0])
        dp = np.array([r * s1, r * c2, 0.0])  # d/dθ
        ddp = np.array([r * c1, -2 * r * s2, 0.0])  # d²/dθ²
        return Reference(pos, dp * dtheta, ddp * dtheta**2 + dp * ddtheta, start_yaw, 0.0)
    raise ValueError(f"unknown shape {shape!r}")


class ScriptedFlight(LaunchedMission):
    """Companion program flying one ``Shape`` (see module docstring), launched by ``mission.launch.Launcher``;
    implements ``Companion``.

    ``flight_time_s`` is the length of the manoeuvre (default: until the run ends; take-off-land uses
    ``params.hold_s``); ``manoeuvre_start_us`` is when the first set-point was sent.
    """

    def __init__(self, shape: Shape, params: FlightParams | None = None, flight_time_s: float = math.inf) -> None:
        self.shape = shape
        self.params = p = params or FlightParams()
        self.flight_time_s = flight_time_s
        super().__init__(LaunchParams(p.altitude_m, p.settled_speed_m_s,
                                      land_at_end=shape is Shape.TAKEOFF_LAND or p.land_at_end))
        self._start = np.zeros(3)
        self._start_yaw = 0.0
        self.manoeuvre_start_us: int | None = None
        self._over = False

    @property
    def done(self) -> bool:
        return self._over

    @property
    def phase(self) -> str:
        return "done" if self._over else "manoeuvre"

    def _manoeuvre_length_s(self) -> float:
        return self.params.hold_s if self.shape is Shape.TAKEOFF_LAND else self.flight_time_s

    def begin(self, inputs: ProgramInputs) -> TrajectorySetpoint:
        odom = inputs.odometry
        self._start = np.array(odom.position, dtype=float)
        self._start_yaw = yaw_of_quat(odom.orientation)
        self.manoeuvre_start_us = inputs.t_us
        return self._setpoint(inputs.t_us, reference(self.shape, self.params, self._start, self._start_yaw, 0.0))

    def fly(self, inputs: ProgramInputs) -> CompanionOutputs:
        assert self.manoeuvre_start_us is not None
        tau = us_to_seconds(inputs.t_us - self.manoeuvre_start_us)
        if self._over or tau > self._manoeuvre_length_s():
            self._over = True
            return CompanionOutputs()
        ref = reference(self.shape, self.params, self._start, self._start_yaw, tau)
        return CompanionOutputs(setpoint=self._setpoint(inputs.t_us, ref))

    @staticmethod
    def _setpoint(t_us: int, ref: Reference) -> TrajectorySetpoint:
        return TrajectorySetpoint(t_us, ref.position, ref.velocity, ref.acceleration, ref.yaw, ref.yaw_rate)
