"""The flight controller: estimator → commander → cascaded P-PID (eq. 1.50–1.55) → mixer → motor commands.

Plumbing only (the maths lives in ``control/``): ``update(t_us)`` is called at the rate-loop rate
(``rate_loop_hz``, 250 Hz by default, as PX4's attitude and rate controllers). The estimator, the
commander (so failsafe timers resolve to one rate period), the attitude and the rate loops and the land
detector run at every call; the position loop runs inside it every ``rate_loop_hz / position_loop_hz``
calls on the integer µs clock (50 Hz by default, the usual PX4 position-control rate with an external
vision estimate).

Ground handling (PX4): disarmed → all motors 0; armed on the ground (ARMED) → every motor at
``idle_command``; in flight the mixer never commands below idle. When the land detector reports ground
contact in flight while a descent is demanded (or in LAND), the position controller is asked for a large
downward acceleration (thrust at its minimum) and its integrators are reset, so that maybe-landed and
landed can follow. Without a healthy estimate the last motor command is repeated in flight (idle on
the ground) and ``status.reason`` says so.

Speed: the 250 Hz path works on plain floats (the controllers' ``rate_setpoint``/``step``/
``allocate_normalized`` forms; numpy's per-call overhead dwarfs 3-vector arithmetic), the commander's
set-point is built only when the position loop runs, and the rate set-point and allocation result are
built when first read (``rate_setpoint``, ``allocation``). The arithmetic is that of the array forms.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from uavgnc.core.airframe import GRAVITY_M_S2, AirframeGeometry, airframe_geometry
from uavgnc.core.clock import hz_to_period_us
from uavgnc.core.messages import (
    AttitudeSetpoint,
    BatteryState,
    FlightMode,
    Message,
    MotorCommands,
    Odometry,
    RateSetpoint,
    TrajectorySetpoint,
    VehicleCommand,
    VehicleStatus,
)
from uavgnc.core.params import check_positive, unit
from uavgnc.core.rotations import quat_rotate_floats, yaw_of_quat
from uavgnc.fcu.commander import Commander, CommanderParams
from uavgnc.fcu.control.allocation import AllocationParams, AllocationResult, ControlAllocator
from uavgnc.fcu.control.attitude import AttitudeController, AttitudeControlParams
from uavgnc.fcu.control.position import PositionController, PositionControlParams
from uavgnc.fcu.control.rate import RateController, RateControlParams
from uavgnc.fcu.estimator.ground_truth import GroundTruthEstimator
from uavgnc.fcu.estimator.interface import Estimator
from uavgnc.fcu.land_detector import LandDetector, LandDetectorParams

_GROUND_PUSH_M_S2 = 100.0  # downward acceleration that drives the thrust to its minimum on ground contact


@dataclass(frozen=True)
class FlightControllerParams:
    """Vehicle model the controller assumes, loop rates and the sub-components' parameters.

    ``mass_kg`` and ``inertia_diag_kg_m2`` are the nominal values (a mismatch is absorbed by the integrators).
    """

    mass_kg: float
    inertia_diag_kg_m2: tuple[float, float, float]
    geometry: AirframeGeometry
    position: PositionControlParams = field(default_factory=PositionControlParams)
    attitude: AttitudeControlParams = field(default_factory=AttitudeControlParams)
    rate: RateControlParams = field(default_factory=RateControlParams)
    allocation: AllocationParams = field(default_factory=AllocationParams)
    land_detector: LandDetectorParams = field(default_factory=LandDetectorParams)
    commander: CommanderParams = field(default_factory=CommanderParams)
    rate_loop_hz: float = unit("Hz", 250.0, "attitude + rate loop (the update() rate)")
    position_loop_hz: float = unit("Hz", 50.0, "commander + position loop")
    idle_command: float = unit("-", 0.05, "normalised motor command when armed (ground idle, floor in flight)")

    def __post_init__(self) -> None:
        name = type(self).__name__
        check_positive(
            name, mass_kg=self.mass_kg, rate_loop_hz=self.rate_loop_hz, position_loop_hz=self.position_loop_hz
        )
        if len(self.inertia_diag_kg_m2) != 3:
            raise ValueError(f"{name}.inertia_diag_kg_m2 needs 3 values")
        j = self.inertia_diag_kg_m2
        check_positive(name, inertia_xx=j[0], inertia_yy=j[1], inertia_zz=j[2])
        if not 0.0 <= self.idle_command < self.position.min_thrust_fraction:
            raise ValueError(f"{name}.idle_command must be in [0, position.min_thrust_fraction)")
        rate_us, pos_us = hz_to_period_us(self.rate_loop_hz), hz_to_period_us(self.position_loop_hz)
        if pos_us % rate_us:
            raise ValueError(f"{name}: the position period ({pos_us} µs) must be a multiple of the rate period")
        hover = self.mass_kg * GRAVITY_M_S2
        if self.position.max_thrust_fraction * self.geometry.max_total_thrust_n < 1.1 * hover:
            raise ValueError(f"{name}: {self.geometry.name} cannot lift {self.mass_kg} kg with a 10 % margin")

    @classmethod
    def for_airframe(
        cls, name: str, mass_kg: float, inertia_diag_kg_m2: Sequence[float], **kwargs
    ) -> FlightControllerParams:
        """Parameters for a built-in airframe of ``core.airframe`` (keyword arguments override fields)."""
        j = tuple(float(v) for v in inertia_diag_kg_m2)
        return cls(mass_kg=mass_kg, inertia_diag_kg_m2=j, geometry=airframe_geometry(name), **kwargs)  # type: ignore[arg-type]

    @property
    def hover_thrust_n(self) -> float:
        return self.mass_kg * GRAVITY_M_S2


class FlightController:
    """PX4-like flight controller around an ``Estimator``.

    Args:
        params: vehicle, rates and sub-parameters.
        estimator: state estimator; a ``GroundTruthEstimator`` if omitted.
    """

    def __init__(self, params: FlightControllerParams, estimator: Estimator | None = None) -> None:
        self.params = p = params
        self._est: Estimator = estimator if estimator is not None else GroundTruthEstimator()
        g = p.geometry
        self.commander = Commander(p.commander)
        self.position_control = PositionController(p.position, p.mass_kg, g.max_total_thrust_n)
        self.attitude_control = AttitudeController(p.attitude)
        self.rate_control = RateController(p.rate, p.inertia_diag_kg_m2)
        self.allocator = ControlAllocator(g, p.allocation)
        self.land_detector = LandDetector(p.land_detector, landed=True)
        self._rate_period_us = hz_to_period_us(p.rate_loop_hz)
        self._pos_period_us = hz_to_period_us(p.position_loop_hz)
        self._min_thrust_n = p.position.min_thrust_fraction * g.max_total_thrust_n
        self._hover_thrust_n = p.hover_thrust_n
        self._idle_command = float(p.idle_command)
        self._zero = np.zeros(g.n_rotors)
        self._idle = np.full(g.n_rotors, p.idle_command)
        self._last_us: int | None = None
        self._next_pos_us: int | None = None
        self._last_pos_us: int | None = None
        self._flying = False
        self._estimate: Odometry | None = None
        self._traj_sp: TrajectorySetpoint | None = None
        self._att_sp: AttitudeSetpoint | None = None
        # _att_sp as floats: q_0, body-rate feed-forward, thrust [N]
        self._att_q: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)
        self._att_ff: tuple[float, ...] = (0.0, 0.0, 0.0)
        self._att_thrust_n = 0.0
        # Built on first read from the *_args of the latest step (None: nothing to build).
        self._rate_sp: RateSetpoint | None = None
        self._rate_args: tuple | None = None
        self._alloc: AllocationResult | None = None
        self._alloc_args: tuple | None = None
        self._sat_pos: tuple[bool, ...] | None = None  # roll, pitch, yaw flags of the last allocation
        self._sat_neg: tuple[bool, ...] | None = None
        self._motors = MotorCommands(0, self._zero)
        self._descent = False

    # --- inputs -------------------------------------------------------------------------------------
    def handle_command(self, cmd: VehicleCommand) -> bool:
        """Pass a command to the commander; returns whether it was accepted (see ``status.reason``)."""
        est = self._est.state() if self._est.healthy else None
        return self.commander.handle_command(cmd, est, self.land_detector.landed)

    def handle_setpoint(self, setpoint: TrajectorySetpoint) -> bool:
        """An offboard set-point from the companion; returns whether it was valid."""
        return self.commander.handle_setpoint(setpoint)

    def handle_battery(self, battery: BatteryState) -> None:
        """The battery state (PX4 battery_status): below ``commander.low_battery_fraction`` the commander lands."""
        self.commander.handle_battery(battery)

    def handle_estimator_input(self, message: Message) -> None:
        """A sensor (or ground-truth) message for the estimator."""
        self._est.handle(message)

    # --- outputs ------------------------------------------------------------------------------------
    @property
    def status(self) -> VehicleStatus:
        return self.commander.status

    @property
    def estimate(self) -> Odometry | None:
        return self._estimate

    @property
    def trajectory_setpoint(self) -> TrajectorySetpoint | None:
        return self._traj_sp

    @property
    def attitude_setpoint(self) -> AttitudeSetpoint | None:
        return self._att_sp

    @property
    def rate_setpoint(self) -> RateSetpoint | None:
        if self._rate_sp is None and self._rate_args is not None:
            self._rate_sp = RateSetpoint(*self._rate_args)
        return self._rate_sp

    @property
    def allocation(self) -> AllocationResult | None:
        if self._alloc is None and self._alloc_args is not None:
            self._alloc = self.allocator.result(*self._alloc_args)
        return self._alloc

    @property
    def motor_commands(self) -> MotorCommands:
        return self._motors

    # --- loop ---------------------------------------------------------------------------------------
    def _on_ground(self, t_us: int, controls: np.ndarray, est: Odometry | None) -> MotorCommands:
        self._flying = False
        self._next_pos_us = None
        self._att_sp = self._rate_sp = self._alloc = None
        self._rate_args = self._alloc_args = self._sat_pos = self._sat_neg = None
        self.rate_control.reset()
        if est is not None:
            self.position_control.reset(est.velocity_world, yaw_of_quat(est.orientation))
        self._motors = MotorCommands(t_us, controls)
        return self._motors

    def _position_step(self, t_us: int, est: Odometry, vel: Sequence[float], sp: TrajectorySetpoint | None) -> None:
        dt = (t_us - self._last_pos_us) * 1e-6 if self._last_pos_us is not None else self._pos_period_us * 1e-6
        self._last_pos_us = t_us
        self._next_pos_us = t_us + self._pos_period_us
        pc = self.position_control
        pos, yaw = est.position, yaw_of_quat(est.orientation)
        if sp is None:
            sp = TrajectorySetpoint(t_us, position=pos.copy())
        vz = pc.velocity_demand(sp, pos)[2]
        speed = self.params.land_detector.hit_ground_speed_m_s
        self._descent = self.commander.mode is FlightMode.LAND or bool(math.isfinite(vz) and vz < -speed)
        if self.commander.has_taken_off and self.land_detector.ground_contact and self._descent:
            pc.reset_integrators()
            sp = TrajectorySetpoint(t_us, acceleration=(0.0, 0.0, -_GROUND_PUSH_M_S2), yaw=sp.yaw)
        self._traj_sp = sp
        self._att_sp = att = pc.update(dt, pos, vel, yaw, sp, t_us)
        self._att_q = tuple(att.orientation.tolist())
        self._att_ff = tuple(att.body_rate.tolist())
        self._att_thrust_n = att.thrust_n

    def update(self, t_us: int) -> MotorCommands:
        """Run one rate-loop step at ``t_us`` [µs] (the position loop when due); returns the motor commands."""
        dt = (t_us - self._last_us) * 1e-6 if self._last_us is not None else self._rate_period_us * 1e-6
        if dt <= 0.0:
            dt = self._rate_period_us * 1e-6
        self._last_us = t_us
        estimator = self._est
        estimator.update(t_us)
        est = estimator.state() if estimator.healthy else None
        self._estimate = est
        ld = self.land_detector
        commander = self.commander
        wants_setpoint = commander.advance(t_us, est, ld.landed)
        mode = commander.mode
        if mode is FlightMode.DISARMED:
            ld.reset(landed=True)
            self._traj_sp = None
            return self._on_ground(t_us, self._zero, est)
        if est is None:
            if self._flying:
                commander.reason = "no healthy state estimate: repeating the last motor command"
                self._motors = MotorCommands(t_us, self._motors.control)
                return self._motors
            return self._on_ground(t_us, self._idle, None)
        q = tuple(est.orientation.tolist())
        w = tuple(est.angular_velocity_body.tolist())
        vel = quat_rotate_floats(q, est.linear_velocity_body.tolist())  # Odometry.velocity_world
        if mode is FlightMode.ARMED:
            self._traj_sp = None
            p = self.params
            ld.update(
                dt,
                vel,
                w,
                self._idle_command * p.geometry.max_total_thrust_n,
                self._hover_thrust_n,
                self._min_thrust_n,
            )
            return self._on_ground(t_us, self._idle, est)
        if not self._flying:
            self._flying = True
            self._last_pos_us = None
            self.position_control.reset(est.velocity_world, yaw_of_quat(est.orientation))
            self.rate_control.reset(est.angular_velocity_body)
        if self._next_pos_us is None or t_us >= self._next_pos_us or self._att_sp is None:
            self._position_step(t_us, est, vel, commander.setpoint(t_us) if wants_setpoint else None)
        thrust = self._att_thrust_n
        rate_sp = self.attitude_control.rate_setpoint(q, self._att_q, self._att_ff)
        torque = self.rate_control.step(rate_sp, w, dt, self._sat_pos, self._sat_neg)
        u, sat_pos, sat_neg = self.allocator.allocate_normalized(thrust, *torque, self._idle_command)
        self._sat_pos, self._sat_neg = sat_pos[1:], sat_neg[1:]
        self._alloc_args, self._alloc = (u, sat_pos, sat_neg), None
        self._rate_args, self._rate_sp = (t_us, rate_sp, torque, thrust), None
        ld.update(dt, vel, w, thrust, self._hover_thrust_n, self._min_thrust_n, self._descent)
        self._motors = MotorCommands(t_us, u)
        return self._motors
