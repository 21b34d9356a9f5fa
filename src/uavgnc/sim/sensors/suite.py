"""A vehicle's sensor suite: which sensors, their rates, latencies and mounts, and the messages due at a time.

``SensorSuite.step(t_us)`` samples every sensor whose next sample time is ≤ ``t_us`` (using the engine state
*now*, stamped ``t_us``) and returns the messages whose delivery time (sample time + latency) is ≤ ``t_us``.
Call it at the engine's current time, ideally at ``next_event_us()`` (e.g. from a scheduler task at the
IMU rate, or every control step): a sensor never samples twice per call, missed sample times are skipped,
and the schedule keeps the nominal rate without drift (period = round(1e6 / rate) µs).

Ground truth comes from ``SimEngine.ground_truth``; ranges from MuJoCo ray casts excluding the vehicle body.
**IMU acceleration**: the finite difference of MuJoCo's free-joint world velocity between two IMU samples.
MuJoCo's integrators update the velocity by ``qacc · Δt`` every physics step, so this difference is exactly
the mean of ``qacc`` over the IMU interval (what a real IMU's delta-velocity output averages, thesis eq. A.1),
needs no ``mj_rnePostConstraint``, and includes contact forces (at rest it gives f = (0, 0, +g)); ``data.qacc``
itself is one physics step old after ``mj_step``. The first sample after construction/reset uses ``qacc``.
The rotation used for f = R_WBᵀ(a − g) is the one at the sample time; the IMU sits at the CoM (no lever arm).
The flow sensor's translation is the CoM displacement (the few-cm lever arm of its mount is neglected).

RNG streams: one generator per sensor from ``core.rng.spawn_rngs(seed, SENSOR_NAMES)``.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from uavgnc.core.messages import Message, Odometry, TransformStamped
from uavgnc.core.rng import spawn_rngs
from uavgnc.core.rotations import quat_to_rotmat
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.mjcf import VEHICLE_PREFIX
from uavgnc.sim.sensors.flow import OpticalFlowParams, OpticalFlowSensor
from uavgnc.sim.sensors.imu import (
    Barometer,
    BarometerParams,
    ImuParams,
    ImuSensor,
    Magnetometer,
    MagnetometerParams,
)
from uavgnc.sim.sensors.rangefinder import (
    Rangefinder,
    RangefinderParams,
    RangeTower,
    RangeTowerParams,
    RayCaster,
)
from uavgnc.sim.sensors.vo import BoxZone, VisualOdometry, VoParams, WallZone
from uavgnc.sim.vehicles import VehicleSpec

Array = NDArray[np.float64]

#: Order of the RNG streams (append new sensors at the end to keep existing streams).
SENSOR_NAMES = ("imu", "baro", "mag", "vo", "altimeter", "tower", "flow")
_DOWN = np.array([[0.0, 0.0, -1.0]])
_TOWER_ABOVE_BODY_M = 0.03  # tower base on the body top


class SensorTopics:
    """Topic names of the simulated sensors."""

    IMU = "/sensors/imu"
    BARO = "/sensors/baro"
    MAG = "/sensors/mag"
    VO = "/zed/odom"
    ALTIMETER = "/sensors/lidar_down"
    FLOW = "/sensors/optical_flow"

    @staticmethod
    def tower(i: int) -> str:
        return f"/sensors/teraranger/range_{i}"


@dataclass(frozen=True)
class SensorConfig:
    """Which sensors a vehicle carries (None = absent) and where range/flow sensors sit in ``base_link`` [m].

    Mount ``None``: altimeter and flow sensor at the centre of the body box bottom, the tower 3 cm above
    the body box top (``VehicleSpec.layout``).
    """

    imu: ImuParams | None = field(default_factory=ImuParams)
    baro: BarometerParams | None = None
    mag: MagnetometerParams | None = None
    vo: VoParams | None = None
    altimeter: RangefinderParams | None = None
    tower: RangeTowerParams | None = None
    flow: OpticalFlowParams | None = None
    altimeter_mount_m: tuple[float, float, float] | None = None
    tower_mount_m: tuple[float, float, float] | None = None
    flow_mount_m: tuple[float, float, float] | None = None


def vehicle_sensor_config(name: str, vo_zones: tuple[BoxZone | WallZone, ...] = ()) -> SensorConfig:
    """The sensors of a built-in vehicle (thesis §2.2.3): ROG-1 ZED VO + TeraRanger Tower Evo + IMU; ROG-2 ZED
    VO + Lidar-Lite v3 + IMU; ROG-3 ZED2i VO + Lidar-Lite v3 + PMW3901 + IMU; ANT-X, CARRIER-1 IMU + baro + mag.
    ``vo_zones``: VO degradation zones of the arena (e.g. ``(LDC_BLACK_WALL,)``). KeyError for other names."""
    vo = VoParams(zones=tuple(vo_zones))
    if name == "rog1":
        return SensorConfig(vo=vo, tower=RangeTowerParams())
    if name == "rog2":
        return SensorConfig(vo=vo, altimeter=RangefinderParams())
    if name == "rog3":  # ZED2i: same VO error model (the thesis characterised only the ZED)
        return SensorConfig(vo=vo, altimeter=RangefinderParams(), flow=OpticalFlowParams())
    if name in ("antx", "carrier1"):
        return SensorConfig(baro=BarometerParams(), mag=MagnetometerParams())
    raise KeyError(f"no sensor configuration for vehicle {name!r}; choose rog1, rog2, rog3, antx or carrier1")


def sensor_mounts(vehicle: VehicleSpec, config: SensorConfig) -> tuple[Array, Array, Array]:
    """Positions [m] in ``base_link`` of the altimeter, the flow sensor and the range-finder tower: the
    config's, or by default the centre of the body box bottom (altimeter, flow) and 3 cm above its top (tower).
    The companion knows them as the vehicle's geometry (e.g. for the altimeter's lever arm)."""
    lay, size = vehicle.layout(), vehicle.body_size_m
    bottom = (float(lay.body_center[0]), float(lay.body_center[1]), float(lay.body_center[2] - size[2] / 2))
    top = (bottom[0], bottom[1], float(lay.body_center[2] + size[2] / 2 + _TOWER_ABOVE_BODY_M))
    return (np.asarray(config.altimeter_mount_m or bottom, dtype=float),
            np.asarray(config.flow_mount_m or bottom, dtype=float),
            np.asarray(config.tower_mount_m or top, dtype=float))


@dataclass
class _Channel:
    name: str
    period_us: int
    latency_us: int
    sample: Callable[[int], list[tuple[str, Message]]]
    next_due_us: int = 0


@dataclass
class _Prev:
    """The previous sample of a sensor that needs one (IMU velocity, flow pose and distance)."""

    t_us: int
    v_w: Array | None = None
    q: Array | None = None
    p: Array | None = None
    distance_m: float = np.nan


class SensorSuite:
    """The sensors of one vehicle in one ``SimEngine``.

    Args:
        engine: the world (read only: ground truth, model and data for ray casts).
        config: which sensors (``vehicle_sensor_config``).
        seed: scenario seed; each sensor gets its own stream (``SENSOR_NAMES``).

    Attributes:
        imu, baro, mag, vo, altimeter, tower, flow: the sensor objects (None when absent).
    """

    def __init__(self, engine: SimEngine, config: SensorConfig, seed: int) -> None:
        self.engine, self.config, self.seed = engine, config, int(seed)
        m = engine.model
        self._body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, VEHICLE_PREFIX)
        self._dof = int(m.jnt_dofadr[m.body_jntadr[self._body]])
        self.caster = RayCaster(m, engine.data, self._body)
        self.altimeter_mount, self.flow_mount, self.tower_mount = sensor_mounts(engine.vehicle, config)
        self.reset()

    # --- set-up -----------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start again from the seed (after ``SimEngine.reset``): fresh noise states and schedules."""
        c, rngs = self.config, spawn_rngs(self.seed, SENSOR_NAMES)
        self.imu = ImuSensor(c.imu, rngs["imu"]) if c.imu else None
        self.baro = Barometer(c.baro, rngs["baro"]) if c.baro else None
        self.mag = Magnetometer(c.mag, rngs["mag"]) if c.mag else None
        self.vo = VisualOdometry(c.vo, rngs["vo"]) if c.vo else None
        self.altimeter = Rangefinder(c.altimeter, rngs["altimeter"]) if c.altimeter else None
        self.tower = RangeTower(c.tower, rngs["tower"]) if c.tower else None
        self.flow = OpticalFlowSensor(c.flow, rngs["flow"]) if c.flow else None
        self._prev: dict[str, _Prev] = {}
        self._queue: list[tuple[int, int, str, Message]] = []
        self._seq = itertools.count()
        self._last_t_us: int | None = None
        self._truth_now: tuple[Odometry, Array] | None = None
        t0 = self.engine.time_us
        self._channels: list[_Channel] = []
        for name, params, fn in (("imu", c.imu, self._imu), ("baro", c.baro, self._baro), ("mag", c.mag, self._mag),
                                 ("vo", c.vo, self._vo), ("altimeter", c.altimeter, self._altimeter),
                                 ("tower", c.tower.sensor if c.tower else None, self._tower),
                                 ("flow", c.flow, self._flow)):
            if params is not None:
                self._channels.append(_Channel(name, max(1, round(1e6 / params.rate_hz)),
                                               round(params.latency_s * 1e6), fn, t0))

    @property
    def rates_hz(self) -> dict[str, float]:
        """Nominal rate of each present sensor [Hz] (from its integer period)."""
        return {ch.name: 1e6 / ch.period_us for ch in self._channels}

    # --- stepping ---------------------------------------------------------------------------------------
    def next_event_us(self) -> int:
        """Earliest next sample or delivery time [µs]."""
        due = min((ch.next_due_us for ch in self._channels), default=2**62)
        return min(due, self._queue[0][0]) if self._queue else due

    def step(self, t_us: int) -> list[tuple[str, Message]]:
        """Sample the sensors due at ``t_us`` (the engine's current time) and return the ``(topic, message)``
        pairs delivered by ``t_us``, in delivery order."""
        t_us = int(t_us)
        if self._last_t_us is not None and t_us < self._last_t_us:
            raise ValueError(f"SensorSuite.step at {t_us} us after {self._last_t_us} us: call reset() first")
        self._last_t_us = t_us
        self._truth_now = None  # the engine has moved since the last step
        for ch in self._channels:
            if ch.next_due_us <= t_us:
                for topic, msg in ch.sample(t_us):
                    heapq.heappush(self._queue, (t_us + ch.latency_us, next(self._seq), topic, msg))
                ch.next_due_us += ch.period_us * ((t_us - ch.next_due_us) // ch.period_us + 1)
        out = []
        while self._queue and self._queue[0][0] <= t_us:
            _, _, topic, msg = heapq.heappop(self._queue)
            out.append((topic, msg))
        return out

    def map_to_odom(self, t_us: int) -> TransformStamped | None:
        """True ``map → odom`` of the VO (ground truth, for metrics only); None without VO."""
        return self.vo.map_to_odom(t_us) if self.vo else None

    # --- samplers ---------------------------------------------------------------------------------------
    def _truth(self, t_us: int) -> tuple[Odometry, Array]:
        """Ground truth and R_WB at ``t_us``, computed once per ``step`` (every sensor due then shares it)."""
        if self._truth_now is None or self._truth_now[0].t_us != t_us:
            gt = self.engine.ground_truth(t_us)
            self._truth_now = (gt, quat_to_rotmat(gt.orientation))
        return self._truth_now

    def _imu(self, t_us: int) -> list[tuple[str, Message]]:
        assert self.imu is not None
        gt, R = self._truth(t_us)
        v_w = R @ gt.linear_velocity_body
        prev = self._prev.get("imu")
        if prev is None or prev.v_w is None:
            dt = 1.0 / self.config.imu.rate_hz  # type: ignore[union-attr]
            a_w = np.array(self.engine.data.qacc[self._dof:self._dof + 3])
        else:
            dt = (t_us - prev.t_us) * 1e-6
            a_w = (v_w - prev.v_w) / dt
        self._prev["imu"] = _Prev(t_us, v_w=v_w)
        g = np.array(self.engine.model.opt.gravity)
        return [(SensorTopics.IMU, self.imu.measure(t_us, dt, R, a_w, gt.angular_velocity_body, g))]

    def _dt(self, name: str, t_us: int, rate_hz: float) -> float:
        prev = self._prev.get(name)
        self._prev[name] = _Prev(t_us)
        return 1.0 / rate_hz if prev is None else (t_us - prev.t_us) * 1e-6

    def _baro(self, t_us: int) -> list[tuple[str, Message]]:
        assert self.baro is not None
        dt = self._dt("baro", t_us, self.baro.params.rate_hz)
        return [(SensorTopics.BARO, self.baro.measure(t_us, dt, float(self._truth(t_us)[0].position[2])))]

    def _mag(self, t_us: int) -> list[tuple[str, Message]]:
        assert self.mag is not None
        return [(SensorTopics.MAG, self.mag.measure(t_us, self._truth(t_us)[1]))]

    def _vo(self, t_us: int) -> list[tuple[str, Message]]:
        assert self.vo is not None
        msg = self.vo.measure(self._truth(t_us)[0])
        return [] if msg is None else [(SensorTopics.VO, msg)]

    def _down_distance(self, t_us: int, mount: Array) -> tuple[Odometry, float]:
        gt, R = self._truth(t_us)
        return gt, float(self.caster.cast_body(gt.position, R, mount, _DOWN)[0])

    def _altimeter(self, t_us: int) -> list[tuple[str, Message]]:
        assert self.altimeter is not None
        _, d = self._down_distance(t_us, self.altimeter_mount)
        return [(SensorTopics.ALTIMETER, self.altimeter.measure(t_us, d))]

    def _tower(self, t_us: int) -> list[tuple[str, Message]]:
        assert self.tower is not None
        gt, R = self._truth(t_us)
        p = self.tower.params
        d = self.caster.cast_body(gt.position, R, self.tower_mount, p.directions_b(), p.sensor.max_range_m + 1.0)
        return [(SensorTopics.tower(i), r) for i, r in enumerate(self.tower.measure(t_us, d))]

    def _flow(self, t_us: int) -> list[tuple[str, Message]]:
        assert self.flow is not None
        gt, d = self._down_distance(t_us, self.flow_mount)
        prev = self._prev.get("flow")
        self._prev["flow"] = _Prev(t_us, q=np.array(gt.orientation), p=np.array(gt.position), distance_m=d)
        if prev is None or prev.q is None or prev.p is None:
            return []  # the first sample only starts the integration
        mean_d = 0.5 * (d + prev.distance_m) if np.isfinite(prev.distance_m) else d
        return [(SensorTopics.FLOW, self.flow.measure(t_us, t_us - prev.t_us, prev.q, gt.orientation, prev.p,
                                                      gt.position, mean_d))]
