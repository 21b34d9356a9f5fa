"""Lockstep closed loop: MuJoCo world ↔ flight controller ↔ companion computer (thesis Fig. 2.2 / 2.6).

One integer-µs ``Scheduler`` drives every part at its own rate: the physics advances between events; the
flight controller's rate loop (which runs its position loop on a divided rate) reads the estimator and
writes motor commands; the companion gets the estimate and status and sends commands and set-points;
ground truth is sampled for logs and metrics. Every exchanged message goes through the ``TopicBus``, so a
recorder (the MCAP logger of ``uavgnc.io``) sees all of it. The companion never sees ground truth.

The vehicle's battery (``sim.battery``) is drained at the control rate by the delivered rotor thrusts; its
``BatteryState`` goes on ``Topics.BATTERY`` and to the flight controller (low-battery land failsafe) at
``battery_rate_hz``. An empty pack cuts the motors (zero commands to the simulator, whatever the flight
controller asks); the run goes on.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from uavgnc.core.bus import Recorder, TopicBus
from uavgnc.core.clock import Scheduler, hz_to_period_us, seconds_to_us, us_to_seconds
from uavgnc.core.messages import (
    AttitudeSetpoint,
    ContactEvent,
    Odometry,
    TFMessage,
    TrajectorySetpoint,
    TransformStamped,
    VehicleStatus,
)
from uavgnc.core.params import check_positive, unit
from uavgnc.core.rng import component_rng, component_seed
from uavgnc.core.rotations import IDENTITY_QUAT, wrap_angle, yaw_of_quat
from uavgnc.core.transforms import Transform
from uavgnc.fcu.estimator.ground_truth import GroundTruthEstimator
from uavgnc.fcu.estimator.interface import Estimator
from uavgnc.fcu.flight_controller import FlightController, FlightControllerParams
from uavgnc.harness.estimation import ESTIMATORS, FCU_SENSOR_TOPICS, ekf2_for
from uavgnc.harness.sensing import SensingParams, SensorRig
from uavgnc.mission.companion import Companion, CompanionInputs
from uavgnc.sim.actors import WorldActors
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.battery import Battery, BatteryParams, BatterySummary
from uavgnc.sim.engine import SimEngine, SimParams
from uavgnc.sim.sensors.suite import SensorTopics
from uavgnc.sim.vehicles import VehicleSpec

Array = NDArray[np.float64]
_IDENTITY = Transform(np.zeros(3), IDENTITY_QUAT)


class Topics:
    """Topic names of the closed loop (PX4 uXRCE-DDS style for the FCU, REP-105 TF)."""

    GROUND_TRUTH = "/sim/ground_truth/odom"
    CONTACTS = "/sim/contacts"
    ESTIMATE = "/fmu/out/vehicle_odometry"
    STATUS = "/fmu/out/vehicle_status"
    ATTITUDE_SETPOINT = "/fmu/out/vehicle_attitude_setpoint"
    RATE_SETPOINT = "/fmu/out/vehicle_rates_setpoint"
    MOTORS = "/fmu/out/actuator_motors"
    TRAJECTORY_SETPOINT = "/fmu/in/trajectory_setpoint"
    VISUAL_ODOMETRY = "/fmu/in/vehicle_visual_odometry"
    COMMAND = "/fmu/in/vehicle_command"
    BATTERY = "/fmu/out/battery_status"  # sensor_msgs/BatteryState
    TF = "/tf"


@dataclass(frozen=True)
class LoopParams:
    """Rates and length of a closed-loop run.

    The physics time step is ``SimParams.timestep_s``; every rate here must divide one second into whole
    microseconds and be a multiple of nothing in particular (the scheduler interleaves them exactly).
    """

    duration_s: float = unit("s", 30.0, "simulated time")
    control_rate_hz: float = unit("Hz", 250.0, "flight-controller attitude/rate loop (position loop inside)")
    companion_rate_hz: float = unit("Hz", 50.0, "companion-computer step")
    truth_rate_hz: float = unit("Hz", 50.0, "ground-truth sampling for logs and metrics")
    stop_after_finish_s: float = unit("s", 1.0, "keep simulating this long after the companion finishes")
    battery_rate_hz: float = unit("Hz", 10.0, "BatteryState publication to the bus and the flight controller")

    def __post_init__(self) -> None:
        check_positive("LoopParams", duration_s=self.duration_s, control_rate_hz=self.control_rate_hz,
                       companion_rate_hz=self.companion_rate_hz, truth_rate_hz=self.truth_rate_hz,
                       battery_rate_hz=self.battery_rate_hz)


@dataclass
class Trace:
    """Ground truth and commanded reference sampled at the truth rate (arrays grow during the run)."""

    t_s: list[float] = field(default_factory=list)
    position: list[Array] = field(default_factory=list)
    velocity: list[Array] = field(default_factory=list)
    orientation: list[Array] = field(default_factory=list)
    reference: list[Array] = field(default_factory=list)  # NaN where no position set-point is active
    reference_yaw: list[float] = field(default_factory=list)
    mode: list[str] = field(default_factory=list)
    estimate: list[Array] = field(default_factory=list)  # the stack's position estimate in map (NaN: none)
    battery_percentage: list[float] = field(default_factory=list)  # remaining charge 0…1
    battery_voltage_v: list[float] = field(default_factory=list)  # loaded pack voltage [V]

    def arrays(self) -> dict[str, Array]:
        """The trace as numpy arrays (``t_s`` (n,), ``position`` (n, 3), ...)."""
        return {
            "t_s": np.asarray(self.t_s),
            "position": np.asarray(self.position).reshape(-1, 3),
            "velocity": np.asarray(self.velocity).reshape(-1, 3),
            "orientation": np.asarray(self.orientation).reshape(-1, 4),
            "reference": np.asarray(self.reference).reshape(-1, 3),
            "reference_yaw": np.asarray(self.reference_yaw),
            "estimate": np.asarray(self.estimate).reshape(-1, 3),
            "battery_percentage": np.asarray(self.battery_percentage, dtype=float),
            "battery_voltage_v": np.asarray(self.battery_voltage_v, dtype=float),
        }


@dataclass
class RunResult:
    """What a closed-loop run produced (for metrics and reports)."""

    trace: Trace
    simulated_s: float
    wall_s: float
    crashed: bool
    crash_time_s: float | None
    crash_with: str | None
    final_status: VehicleStatus | None
    resting_on_gear: bool
    manoeuvre_start_s: float | None
    topic_counts: dict[str, int]
    battery: BatterySummary | None = None  # what the run did to the pack (energy, final charge, empty time)

    @property
    def real_time_factor(self) -> float:
        return self.simulated_s / self.wall_s if self.wall_s > 0 else math.inf


class ClosedLoop:
    """Wire a ``SimEngine``, a ``FlightController`` (ground-truth estimator until EKF2 lands) and a
    ``Companion`` on one bus and one clock.

    Args:
        arena: the world.
        vehicle: the simulated airframe; the flight controller gets its geometry, mass and inertia as its
            nominal model (as an airframe file would give them).
        companion: the mission program.
        loop: rates and duration.
        sim_params / fcu_params: optional overrides.
        start_xy / start_yaw: take-off pose in ``map`` [m, rad]; default: the arena's start.
        recorders: bus recorders (e.g. ``McapLogger.record``) that see every message.
        sensing: simulate the vehicle's sensors and cameras (``harness.sensing``) and publish them on the
            bus; None (default) flies on the ground-truth estimator alone, fastest.
        estimator: ``"ground-truth"`` (default) or ``"ekf2"`` (needs ``sensing``): what the flight
            controller estimates its state with (``harness.estimation``).
        seed: scenario seed of the sensors' and actors' noise (streams keyed ``"sensors"`` and ``"actors"``,
            ``core.rng.component_seed``).
        ekf2_height_source: EKF2's height source (``"range"``, ``"ev"``, ``"baro"``); None: the vehicle's default.
        vo_via_companion: the VO goes to the companion only, and EKF2 fuses what the companion sends back in
            ``CompanionOutputs.vision`` (published on ``Topics.VISUAL_ODOMETRY``), as on the LDC 2022 drone where
            the companion compensates the VO height before EKF2 (§4.4.2). The companion must subscribe to the VO.
        battery: the pack (``sim.battery.BatteryParams``, e.g. ``battery_params_for(name, initial_soc=0.2)``);
            None: the vehicle's pack of the thesis tables, full.
    """

    def __init__(
        self,
        arena: ArenaSpec,
        vehicle: VehicleSpec,
        companion: Companion,
        loop: LoopParams | None = None,
        sim_params: SimParams | None = None,
        fcu_params: FlightControllerParams | None = None,
        start_xy: tuple[float, float] | None = None,
        start_yaw: float = 0.0,
        recorders: tuple[Recorder, ...] = (),
        sensing: SensingParams | None = None,
        seed: int = 0,
        estimator: str = "ground-truth",
        ekf2_height_source: str | None = None,
        vo_via_companion: bool = False,
        battery: BatteryParams | None = None,
    ) -> None:
        if estimator not in ESTIMATORS:
            raise ValueError(f"unknown estimator {estimator!r}; choose one of {', '.join(ESTIMATORS)}")
        if estimator == "ekf2" and sensing is None:
            raise ValueError("estimator 'ekf2' needs simulated sensors (sensing=SensingParams(...))")
        self.loop = loop or LoopParams()
        self.sim = SimEngine(arena, vehicle, sim_params or SimParams())
        xy = start_xy if start_xy is not None else tuple(arena.start_position[:2])
        self.sim.reset(xy, yaw_rad=start_yaw)
        # streams keyed by component name (core.rng.component_seed), not by position
        has_actors = bool(arena.robots) or arena.carrier is not None
        self.actors = WorldActors(self.sim.model, self.sim.data, arena, component_rng(seed, "actors")) \
            if has_actors else None
        sensors_seed = int(component_seed(seed, "sensors").generate_state(1)[0])
        self.sensors = SensorRig(self.sim, vehicle.sensor_suite, sensors_seed, sensing) \
            if sensing is not None else None
        params = fcu_params or FlightControllerParams(
            mass_kg=self.sim.mass_kg, inertia_diag_kg_m2=tuple(self.sim.inertia_diag_kg_m2), geometry=vehicle.geometry
        )
        use_ekf2 = self.sensors is not None and estimator == "ekf2"
        # vision routed through the companion waits up to one companion step more before EKF2 sees it
        companion_wait_s = 1.0 / self.loop.companion_rate_hz if vo_via_companion else 0.0
        self.estimator: Estimator = ekf2_for(self.sensors, ekf2_height_source, range_fallback=not vo_via_companion,
                                             vision_extra_latency_s=companion_wait_s) \
            if use_ekf2 and self.sensors \
            else GroundTruthEstimator()
        self._feed_truth = isinstance(self.estimator, GroundTruthEstimator)
        self.fcu = FlightController(params, self.estimator)
        self.battery = Battery.for_vehicle(vehicle, battery)
        self._fcu_dt_s = us_to_seconds(hz_to_period_us(self.loop.control_rate_hz))
        self._motors_off = np.zeros(vehicle.n_rotors)
        self._battery_empty_us: int | None = None
        self.companion = companion
        self.bus = TopicBus()
        for r in recorders:
            self.bus.add_recorder(r)
        # sensor topics the companion asked for (``Companion.subscriptions``), delivered at its next step
        self._inbox: list[tuple[str, object]] = []
        for topic in tuple(getattr(companion, "subscriptions", ()) or ()):
            self.bus.subscribe(topic, lambda message, topic=topic: self._inbox.append((topic, message)))
        if not self._feed_truth:
            for topic in FCU_SENSOR_TOPICS:
                if not (vo_via_companion and topic == SensorTopics.VO):
                    self.bus.subscribe(topic, self.fcu.handle_estimator_input)
        self.trace = Trace()
        self._last_setpoint: TrajectorySetpoint | None = None
        self._last_attitude_sp: AttitudeSetpoint | None = None
        self._odom_alignment: Transform | None = None  # estimator frame → map, fixed at the manoeuvre start
        self._map_odom: Transform | None = None  # the companion's latest map → odom estimate (localization)
        self._manoeuvre_start_us: int | None = None
        self._finished_at_us: int | None = None
        self._stop = False
        step_us = seconds_to_us(self.sim.params.timestep_s)
        for name in ("control_rate_hz", "companion_rate_hz", "truth_rate_hz", "battery_rate_hz"):
            period_us = hz_to_period_us(getattr(self.loop, name))
            if period_us % step_us:
                raise ValueError(f"LoopParams.{name}: a period of {period_us} µs is not a whole number of "
                                 f"{step_us} µs physics steps")
        self.scheduler = Scheduler(advance=self._advance_physics)
        self.scheduler.add("fcu", self.loop.control_rate_hz, self._fcu_step)
        self.scheduler.add("companion", self.loop.companion_rate_hz, self._companion_step)
        self.scheduler.add("truth", self.loop.truth_rate_hz, self._truth_step)
        self.scheduler.add("battery", self.loop.battery_rate_hz, self._battery_step)
        if self.actors is not None:
            self.scheduler.add("actors", self.loop.control_rate_hz, self.actors.update)
        if self.sensors is not None:
            self.scheduler.add_event_driven("sensors", self._sensor_step, 0, quantum_us=step_us)

    # --- tasks -------------------------------------------------------------------------------------
    def _advance_physics(self, t_from_us: int, t_to_us: int) -> None:
        self.sim.advance(t_from_us, t_to_us)
        for event in self.sim.pop_contact_events():
            self.bus.publish(Topics.CONTACTS, event)
            if event.crash:
                self._stop = True

    def _fcu_step(self, t_us: int) -> None:
        if self._feed_truth:
            self.fcu.handle_estimator_input(self.sim.ground_truth(t_us))
        motors = self.fcu.update(t_us)
        battery = self.battery
        battery.update(self._fcu_dt_s, self.sim.rotor_thrusts_n())  # the thrusts delivered over the period
        if battery.empty:
            if self._battery_empty_us is None:
                self._battery_empty_us = t_us
            self.sim.set_motor_commands(self._motors_off)  # the ESCs cut the motors
        else:
            self.sim.set_motor_commands(motors.control)
        bus = self.bus
        bus.publish(Topics.MOTORS, motors)
        # The attitude set-point changes at the position-loop rate: publish each one once.
        attitude_sp = self.fcu.attitude_setpoint
        if attitude_sp is not None and attitude_sp is not self._last_attitude_sp:
            self._last_attitude_sp = attitude_sp
            bus.publish(Topics.ATTITUDE_SETPOINT, attitude_sp)
        if bus.wants(Topics.RATE_SETPOINT) and (rate_sp := self.fcu.rate_setpoint) is not None:
            bus.publish(Topics.RATE_SETPOINT, rate_sp)

    def _companion_step(self, t_us: int) -> None:
        estimate = self.fcu.estimate
        status = self.fcu.status
        if estimate is not None:
            self.bus.publish(Topics.ESTIMATE, estimate)
            self.bus.publish(Topics.TF, self._tf(t_us, estimate))
        self.bus.publish(Topics.STATUS, status)
        messages, self._inbox = tuple(self._inbox), []
        out = self.companion.step(CompanionInputs(t_us, estimate, status, messages))
        # The set-point goes first: like PX4, the commander enters offboard only with a live set-point stream.
        if out.setpoint is not None:
            self.bus.publish(Topics.TRAJECTORY_SETPOINT, out.setpoint)
            self.fcu.handle_setpoint(out.setpoint)
            if self._manoeuvre_start_us is None:
                self._manoeuvre_start_us = t_us
        for command in out.commands:
            self.bus.publish(Topics.COMMAND, command)
            self.fcu.handle_command(command)
        for topic, message in out.messages:
            self.bus.publish(topic, message)
        for vision in out.vision:
            self.bus.publish(Topics.VISUAL_ODOMETRY, vision)
            self.fcu.handle_estimator_input(vision)
        if out.transforms:
            self.bus.publish(Topics.TF, TFMessage(t_us, out.transforms))
            for edge in out.transforms:
                if edge.frame_id == "map" and edge.child_frame_id == "odom":
                    self._map_odom = Transform(edge.translation, edge.rotation)
        self._last_setpoint = out.setpoint
        if self.companion.finished and self._finished_at_us is None:
            self._finished_at_us = t_us

    def _battery_step(self, t_us: int) -> None:
        state = self.battery.state(t_us)
        self.bus.publish(Topics.BATTERY, state)
        self.fcu.handle_battery(state)

    def _sensor_step(self, t_us: int) -> int:
        assert self.sensors is not None
        for topic, message in self.sensors.step(t_us):
            self.bus.publish(topic, message)
        return self.sensors.next_event_us()

    def _truth_step(self, t_us: int) -> None:
        truth = self.sim.ground_truth(t_us)
        self.bus.publish(Topics.GROUND_TRUTH, truth)
        sp = self._last_setpoint
        tr = self.trace
        tr.t_s.append(us_to_seconds(t_us))
        tr.position.append(np.array(truth.position))
        tr.velocity.append(truth.velocity_world)
        tr.orientation.append(np.array(truth.orientation))
        to_map = self._estimator_to_map(truth, sp)
        tr.reference.append(to_map.apply(sp.position) if sp is not None else np.full(3, np.nan))
        tr.reference_yaw.append(wrap_angle(sp.yaw + yaw_of_quat(to_map.rotation)) if sp is not None else math.nan)
        tr.mode.append(self.fcu.commander.mode.value)  # the mode alone: no VehicleStatus message built
        tr.battery_percentage.append(self.battery.percentage)
        tr.battery_voltage_v.append(self.battery.voltage_v)
        estimate = self.fcu.estimate
        tr.estimate.append(to_map.apply(estimate.position) if estimate is not None else np.full(3, np.nan))

    def _estimator_to_map(self, truth: Odometry, sp: TrajectorySetpoint | None) -> Transform:
        """How the referee puts set-points and estimates (in the estimator's frame) into ``map``.

        With a companion that localizes itself (it publishes ``map → odom``), its own latest estimate of that
        edge: tracking error then includes the localization error. Otherwise the estimator frame (``odom`` for
        EKF2 on visual odometry, whose origin is the take-off pose, thesis §1.1.1, with a height that depends
        on the height source) is aligned once, like a companion that knows where it took off (Assumption 1),
        at the first set-point of the manoeuvre: the translation and yaw that map the estimate onto the truth.
        Drift after that counts as tracking error. Identity before either exists (ground-truth estimator)."""
        if self._map_odom is not None:
            return self._map_odom
        estimate = self.fcu.estimate
        if self._odom_alignment is None and estimate is not None and sp is not None:
            dpsi = yaw_of_quat(truth.orientation) - yaw_of_quat(estimate.orientation)
            q = np.array([math.cos(dpsi / 2), 0.0, 0.0, math.sin(dpsi / 2)])
            rotated = Transform(np.zeros(3), q).apply(estimate.position)
            self._odom_alignment = Transform(np.asarray(truth.position) - rotated, q)
        return self._odom_alignment if self._odom_alignment is not None else _IDENTITY

    def _tf(self, t_us: int, estimate: Odometry) -> TFMessage:
        # odom → base_link is the flight controller's estimate (REP-105); map → odom is the identity here
        # until the companion's localization publishes it (then the companion's edge is on /tf instead).
        edges = (TransformStamped(t_us, "odom", "base_link", estimate.position, estimate.orientation),)
        if self._map_odom is None:
            edges = (TransformStamped(t_us, "map", "odom", np.zeros(3), IDENTITY_QUAT), *edges)
        return TFMessage(t_us, edges)

    # --- run ---------------------------------------------------------------------------------------
    def request_stop(self) -> None:
        """End :meth:`run` after the chunk it is in (safe from a signal handler: it only sets a flag)."""
        self._stop = True

    def run(self, progress: Callable[[float, float], None] | None = None, chunk_s: float = 1.0) -> RunResult:
        """Simulate ``loop.duration_s`` (or until a crash, or until shortly after the companion finishes).

        ``progress(simulated_s, duration_s)`` is called after each ``chunk_s`` of simulated time.
        """
        step_us = seconds_to_us(self.sim.params.timestep_s)
        end_us = round(seconds_to_us(self.loop.duration_s) / step_us) * step_us  # whole physics steps
        chunk_us = max(1, seconds_to_us(chunk_s))
        wall0 = time.perf_counter()
        t_us = self.scheduler.now_us
        while t_us < end_us and not self._stop:
            t_us = min(end_us, t_us + chunk_us)
            self.scheduler.run_until(t_us)
            if self._finished_at_us is not None and t_us - self._finished_at_us >= seconds_to_us(
                self.loop.stop_after_finish_s
            ):
                break
            if progress is not None:
                progress(us_to_seconds(t_us), self.loop.duration_s)
        wall = time.perf_counter() - wall0
        if self.sensors is not None:
            self.sensors.close()
        crash: ContactEvent | None = self.sim.first_crash
        return RunResult(
            trace=self.trace,
            simulated_s=us_to_seconds(self.scheduler.now_us),
            wall_s=wall,
            crashed=crash is not None,
            crash_time_s=us_to_seconds(crash.t_us) if crash is not None else None,
            crash_with=crash.other if crash is not None else None,
            final_status=self.fcu.status,
            resting_on_gear=self.sim.resting_on_gear(),
            manoeuvre_start_s=us_to_seconds(self._manoeuvre_start_us) if self._manoeuvre_start_us else None,
            topic_counts=dict(self.bus.counts),
            battery=self._battery_summary(),
        )

    def _battery_summary(self) -> BatterySummary:
        """The pack's summary with the empty time on the run clock (first control step that saw it empty)."""
        empty_s = us_to_seconds(self._battery_empty_us) if self._battery_empty_us is not None else None
        return replace(self.battery.summary(), empty_time_s=empty_s)
