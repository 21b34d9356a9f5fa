"""Inertial and air-data sensors: IMU (accelerometer + gyroscope), barometer, magnetometer.

IMU noise is the Kalibr model: white noise of density ``n`` and a bias that is a random walk of density
``w`` (the "rate random walk" of thesis eq. 3.7–3.10), per axis. Sampled every ``Δt`` the white noise has
standard deviation ``n/√Δt`` and the bias increment ``w √Δt``, so the Allan variance of the output at rest
is ``n²/τ + w²τ/3`` (eq. 3.5, 3.8). The accelerometer measures the specific force
``f_B = R_WBᵀ (a_W − g_W)`` (FLU; at rest ``(0, 0, +g)``), the gyroscope ``ω_B``.

The barometer gives the ISA static pressure of the altitude (troposphere, ICAO Doc 7488) plus white noise
and a slow Gauss–Markov drift; the magnetometer the Earth field (declination/inclination, ENU) rotated to
the body (thesis eq. A.10), plus a constant hard-iron bias and white noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.messages import FluidPressure, Imu, MagneticField
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.sim.sensors.noise import GaussMarkov

Array = NDArray[np.float64]

# ISA troposphere (ICAO Doc 7488/3): sea-level pressure/temperature, lapse rate, exponent g M/(R L).
ISA_P0_PA = 101_325.0
ISA_T0_K = 288.15
ISA_LAPSE_K_M = 0.0065
ISA_EXPONENT = 5.255_877


@dataclass(frozen=True)
class ImuParams:
    """Accelerometer and gyroscope (Kalibr continuous-time densities), rate, latency and ranges.

    Noise defaults: the EuRoC MAV ADIS16448 values (EuRoC ``imu0/sensor.yaml``, as in
    ``../shared/data/imu/euroc_adis16448_kalibr_imu_chain.yaml``): accelerometer noise density 2.0e-3 m/s²/√Hz,
    random walk 3.0e-3 m/s³/√Hz, gyroscope noise density 1.6968e-4 rad/s/√Hz, random walk 1.9393e-5
    rad/s²/√Hz, 200 Hz. Ranges: ADIS16448 datasheet (±18 g, ±1000 °/s). Mounted at the CoM, axes = body FLU.
    """

    acc_n: float = unit("m/s^2/sqrt(Hz)", 2.0e-3, "accelerometer white-noise density (EuRoC)")
    acc_w: float = unit("m/s^3/sqrt(Hz)", 3.0e-3, "accelerometer bias random walk (EuRoC)")
    gyr_n: float = unit("rad/s/sqrt(Hz)", 1.6968e-4, "gyroscope white-noise density (EuRoC)")
    gyr_w: float = unit("rad/s^2/sqrt(Hz)", 1.9393e-5, "gyroscope bias random walk (EuRoC)")
    rate_hz: float = unit("Hz", 200.0, "output rate (EuRoC: 200 Hz)")
    latency_s: float = unit("s", 0.0, "delivery delay after sampling")
    acc_bias_init_m_s2: float = unit("m/s^2", 0.0, "std of the turn-on accelerometer bias")
    gyr_bias_init_rad_s: float = unit("rad/s", 0.0, "std of the turn-on gyroscope bias")
    acc_range_m_s2: float = unit("m/s^2", 18 * 9.80665, "accelerometer saturation (ADIS16448: ±18 g)")
    gyr_range_rad_s: float = unit("rad/s", math.radians(1000.0), "gyroscope saturation (ADIS16448: ±1000 °/s)")
    frame_id: str = unit("", "imu_link", "frame of the readings")

    def __post_init__(self) -> None:
        check_non_negative("ImuParams", acc_n=self.acc_n, acc_w=self.acc_w, gyr_n=self.gyr_n, gyr_w=self.gyr_w,
                           latency_s=self.latency_s, acc_bias_init_m_s2=self.acc_bias_init_m_s2,
                           gyr_bias_init_rad_s=self.gyr_bias_init_rad_s)
        check_positive("ImuParams", rate_hz=self.rate_hz, acc_range_m_s2=self.acc_range_m_s2,
                       gyr_range_rad_s=self.gyr_range_rad_s)

    @property
    def white_densities(self) -> Array:
        """(acc ×3, gyr ×3) white-noise densities."""
        return np.repeat([self.acc_n, self.gyr_n], 3)

    @property
    def walk_densities(self) -> Array:
        """(acc ×3, gyr ×3) bias random-walk densities."""
        return np.repeat([self.acc_w, self.gyr_w], 3)


def specific_force(R_WB: ArrayLike, accel_w: ArrayLike, gravity_w: ArrayLike) -> Array:
    """What an accelerometer measures: ``f_B = R_WBᵀ (a_W − g_W)`` [m/s²] (FLU body, ENU world)."""
    return np.asarray(R_WB, dtype=float).T @ (np.asarray(accel_w, dtype=float) - np.asarray(gravity_w, dtype=float))


class ImuNoise:
    """Bias random walk + white noise of the six IMU channels (acc x, y, z, gyr x, y, z).

    Each step draws a (2, 6) block of normals: bias increments, then white noise.
    """

    def __init__(self, params: ImuParams, rng: np.random.Generator) -> None:
        self.params = params
        init = np.repeat([params.acc_bias_init_m_s2, params.gyr_bias_init_rad_s], 3)
        self.bias = init * rng.standard_normal(6)
        self._walk, self._white = params.walk_densities, params.white_densities  # (6,) each, built once

    def step(self, dt: float, rng: np.random.Generator) -> Array:
        """Advance the bias over ``dt`` [s] and return bias + white noise (6,)."""
        w = rng.standard_normal((2, 6))
        self.bias = self.bias + self._walk * math.sqrt(dt) * w[0]
        return self.bias + self._white / math.sqrt(dt) * w[1]

    def sample_path(self, n_steps: int, dt: float, rng: np.random.Generator) -> Array:
        """``(n_steps, 6)`` noise of ``n_steps`` steps of ``dt`` (same draws as ``step``)."""
        w = rng.standard_normal((n_steps, 2, 6))
        bias = self.bias + np.cumsum(w[:, 0] * (self.params.walk_densities * math.sqrt(dt)), axis=0)
        self.bias = bias[-1].copy()
        return bias + w[:, 1] * (self.params.white_densities / math.sqrt(dt))


class ImuSensor:
    """IMU at the CoM: specific force and rate plus ``ImuNoise``, clipped at the ranges."""

    def __init__(self, params: ImuParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self.noise = ImuNoise(params, rng)

    def measure(self, t_us: int, dt: float, R_WB: ArrayLike, accel_w: ArrayLike, omega_b: ArrayLike,
                gravity_w: ArrayLike) -> Imu:
        """One reading at ``t_us`` after ``dt`` [s] since the previous one (true kinematics in, noisy out)."""
        n = self.noise.step(dt, self.rng)
        p = self.params
        # clipped at the ranges (np.minimum/np.maximum: np.clip's numbers without its wrapper's cost)
        f = np.minimum(np.maximum(specific_force(R_WB, accel_w, gravity_w) + n[:3], -p.acc_range_m_s2),
                       p.acc_range_m_s2)
        w = np.minimum(np.maximum(np.asarray(omega_b, dtype=float) + n[3:], -p.gyr_range_rad_s), p.gyr_range_rad_s)
        return Imu(t_us, w, f, p.frame_id)


# --- barometer -----------------------------------------------------------------------------------------
def isa_pressure(altitude_m: float) -> float:
    """ISA static pressure [Pa] at geopotential altitude [m] (troposphere, < 11 km)."""
    return ISA_P0_PA * (1.0 - ISA_LAPSE_K_M * altitude_m / ISA_T0_K) ** ISA_EXPONENT


def isa_altitude(pressure_pa: float) -> float:
    """Inverse of ``isa_pressure`` [m]."""
    return ISA_T0_K / ISA_LAPSE_K_M * (1.0 - (pressure_pa / ISA_P0_PA) ** (1.0 / ISA_EXPONENT))


@dataclass(frozen=True)
class BarometerParams:
    """Barometer (MS5611 class, as on the Pixhawk 4 / Pixhawk Mini of the thesis' drones, §2.2.3).

    noise: MS5611 RMS resolution at OSR 4096, 0.012 mbar = 1.2 Pa (≈ 10 cm); drift: assumed Gauss–Markov
    of 6 Pa (≈ 0.5 m) std and 300 s correlation (indoor thermal drift; the thesis gives no number).
    """

    rate_hz: float = unit("Hz", 50.0, "output rate")
    latency_s: float = unit("s", 0.0, "delivery delay")
    noise_pa: float = unit("Pa", 1.2, "white noise std (MS5611, OSR 4096)")
    drift_pa: float = unit("Pa", 6.0, "stationary std of the Gauss-Markov drift (assumed)")
    drift_time_s: float = unit("s", 300.0, "drift correlation time (assumed)")
    floor_altitude_m: float = unit("m", 0.0, "altitude of the map floor (z = 0) above sea level")
    frame_id: str = unit("", "baro_link", "frame id")

    def __post_init__(self) -> None:
        check_positive("BarometerParams", rate_hz=self.rate_hz, drift_time_s=self.drift_time_s)
        check_non_negative("BarometerParams", latency_s=self.latency_s, noise_pa=self.noise_pa,
                           drift_pa=self.drift_pa)


class Barometer:
    """``FluidPressure`` of the ISA pressure at ``floor_altitude + z`` plus drift and white noise."""

    def __init__(self, params: BarometerParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self.drift = GaussMarkov([2.0 * params.drift_pa**2 / params.drift_time_s], params.drift_time_s, rng)

    def measure(self, t_us: int, dt: float, z_m: float) -> FluidPressure:
        p = self.params
        drift = float(self.drift.step(dt, self.rng)[0])
        noise = p.noise_pa * float(self.rng.standard_normal())
        return FluidPressure(t_us, isa_pressure(p.floor_altitude_m + z_m) + drift + noise, p.noise_pa**2, p.frame_id)


# --- magnetometer --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MagnetometerParams:
    """Magnetometer: Earth field from total intensity, declination (east of north) and inclination (down).

    Defaults: approximately the WMM-2020 field at Milan (FlyART, §2.2.1) in 2022: 47.1 µT, declination
    +3.2°, inclination +61.0°. Noise 0.3 µT (IST8310-class). The map frame's x axis is taken as true east.
    """

    rate_hz: float = unit("Hz", 50.0, "output rate")
    latency_s: float = unit("s", 0.0, "delivery delay")
    field_strength_t: float = unit("T", 47.1e-6, "total intensity")
    declination_rad: float = unit("rad", math.radians(3.2), "declination, positive east")
    inclination_rad: float = unit("rad", math.radians(61.0), "inclination, positive down")
    noise_t: float = unit("T", 0.3e-6, "white noise std per axis")
    hard_iron_t: tuple[float, float, float] = unit("T", (0.0, 0.0, 0.0), "constant body-frame bias")
    frame_id: str = unit("", "mag_link", "frame id")

    def __post_init__(self) -> None:
        check_positive("MagnetometerParams", rate_hz=self.rate_hz, field_strength_t=self.field_strength_t)
        check_non_negative("MagnetometerParams", latency_s=self.latency_s, noise_t=self.noise_t)


def earth_field_enu(strength_t: float, declination_rad: float, inclination_rad: float) -> Array:
    """Earth magnetic field in ENU [T]: horizontal ``B cos I`` toward magnetic north, ``−B sin I`` up."""
    h = strength_t * math.cos(inclination_rad)
    return np.array([h * math.sin(declination_rad), h * math.cos(declination_rad),
                     -strength_t * math.sin(inclination_rad)])


class Magnetometer:
    """``MagneticField`` = ``R_WBᵀ m_W + b`` (eq. A.10) + white noise."""

    def __init__(self, params: MagnetometerParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self.field_w = earth_field_enu(params.field_strength_t, params.declination_rad, params.inclination_rad)

    def measure(self, t_us: int, R_WB: ArrayLike) -> MagneticField:
        p = self.params
        b = np.asarray(R_WB, dtype=float).T @ self.field_w + np.asarray(p.hard_iron_t)
        return MagneticField(t_us, b + p.noise_t * self.rng.standard_normal(3), p.frame_id)
