"""The EKF2 maths (thesis §A.1–A.2): state and covariance prediction, and gated sequential fusion.

Pure: ``Ekf2Core`` holds the 24-state vector ``x`` and covariance ``P`` (NED/FRD, layout in
``ekf2_derivation``) and knows nothing of sensors, time stamps or buffers. The Jacobians come from the
generated ``ekf2_generated`` module. The caller (``ekf2.Ekf2``) decides when to fuse what. The loops of a
prediction and of a fusion run as numba kernels (``ekf2_kernels``) on ``x`` and ``P`` in place.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uavgnc.fcu.estimator import ekf2_generated as gen
from uavgnc.fcu.estimator import ekf2_kernels as kern
from uavgnc.fcu.estimator.ekf2_params import Ekf2Params

Array = NDArray[np.float64]
N = gen.N_STATES
Q_IDX, V_IDX, P_IDX = slice(0, 4), slice(4, 7), slice(7, 10)
DANG_B_IDX, DVEL_B_IDX, MAG_I_IDX, MAG_B_IDX, WIND_IDX = (slice(10, 13), slice(13, 16), slice(16, 19),
                                                          slice(19, 22), slice(22, 24))
Model = Callable[[Array], tuple[Array, Array]]  # x -> (h(x), H(x))
EARTH_RATE_RAD_S = 7.2921150e-5


def earth_rate_ned(lat_deg: float) -> Array:
    """Earth rotation rate in NED at a latitude [rad/s]."""
    lat = math.radians(lat_deg)
    return np.array([EARTH_RATE_RAD_S * math.cos(lat), 0.0, -EARTH_RATE_RAD_S * math.sin(lat)])


def quat_from_rotvec(rv: Array) -> Array:
    """q{ΔΦ} of eq. A.5: the unit quaternion of a rotation vector (exact, with a small-angle series)."""
    x, y, z = rv.tolist()
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-7:
        return np.array([1.0, 0.5 * x, 0.5 * y, 0.5 * z])
    s = math.sin(0.5 * angle) / angle
    return np.array([math.cos(0.5 * angle), s * x, s * y, s * z])


def quat_mul(p: Array, q: Array) -> Array:
    pw, px, py, pz = p.tolist()
    qw, qx, qy, qz = q.tolist()
    return np.array([pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw])


def rotmat(q: Array) -> Array:
    """R_NB of a unit quaternion (eq. 1.17)."""
    w, x, y, z = q.tolist()
    return np.array([[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]])


def quat_rotvec_jacobian(q: Array) -> Array:
    """∂q/∂δθ (4 × 3) of ``q ⊗ [1, δθ/2]`` at δθ = 0: maps rotation-vector variances to quaternion ones."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()
    return 0.5 * np.array([[-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w]])


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class FusionResult:
    """Outcome of one fusion: innovations ν, their variances S, test ratios ν²/(gate² S), fused or rejected."""

    innovation: Array
    innovation_variance: Array
    test_ratio: Array
    fused: bool


class Ekf2Core:
    """State and covariance of EKF2 with the prediction (A.3–A.9) and the correction (§A.2)."""

    def __init__(self, params: Ekf2Params) -> None:
        kern.warm_up()  # compile or load the kernels now, not in the middle of a filter step
        self.params = params
        self.x = np.zeros(N)
        self.x[0] = 1.0
        self.P = np.zeros((N, N))
        # states not learnt get no covariance and no correction (ECL's state inhibition)
        self.inhibit = np.zeros(N, dtype=bool)
        self.inhibit[MAG_I_IDX] = self.inhibit[MAG_B_IDX] = self.inhibit[WIND_IDX] = True
        self._bounds_cache: dict[tuple[float, bytes], tuple[Array, Array]] = {}
        self._inhibited_idx = np.flatnonzero(self.inhibit)
        self.earth_rate_ned: Array | None = None  # set from the latitude once known [rad/s]
        self._noise_cache: dict[float, tuple[Array, Array]] = {}
        self._no_earth_rate = np.zeros(3)

    # --- initialisation ------------------------------------------------------------------------------------
    def initialise(self, q: Array, dt: float, pos_var: Array, vel_var: Array, yaw_var: float) -> None:
        """Set the attitude, zero motion and biases, and the initial covariance (ECL ``initialiseCovariance``)."""
        p = self.params
        self.x[:] = 0.0
        self.x[Q_IDX] = q / np.linalg.norm(q)
        self.P[:] = 0.0
        self.set_quat_covariance(np.array([p.initial_tilt_err**2, p.initial_tilt_err**2, yaw_var]))
        self.P[V_IDX, V_IDX] = np.diag(vel_var)
        self.P[P_IDX, P_IDX] = np.diag(pos_var)
        self.P[DANG_B_IDX, DANG_B_IDX] = np.eye(3) * (p.switch_on_gyro_bias * dt) ** 2
        self.P[DVEL_B_IDX, DVEL_B_IDX] = np.eye(3) * (p.switch_on_accel_bias * dt) ** 2
        self.P[MAG_I_IDX, MAG_I_IDX] = np.eye(3) * p.mag_noise**2
        self.P[MAG_B_IDX, MAG_B_IDX] = np.eye(3) * p.mag_noise**2
        self._apply_inhibit()

    def set_quat_covariance(self, rot_var: Array) -> None:
        """Quaternion covariance from rotation-vector variances (roll, pitch, yaw) [rad²] in the earth frame."""
        q = self.x[Q_IDX]
        R = rotmat(q)
        J = quat_rotvec_jacobian(q) @ R.T  # earth-frame rotation vector → body → quaternion
        self.P[Q_IDX, :] = 0.0
        self.P[:, Q_IDX] = 0.0
        self.P[Q_IDX, Q_IDX] = J @ np.diag(rot_var) @ J.T

    def set_inhibited(self, idx: slice, inhibited: bool, variance: float) -> None:
        """Start (``inhibited=False``, with ``variance``) or stop learning a group of states."""
        was = bool(self.inhibit[idx].all())
        if was == inhibited and bool(self.inhibit[idx].any()) == inhibited:
            return
        self.inhibit[idx] = inhibited
        if was and not inhibited:
            self.P[idx, idx] = np.eye(idx.stop - idx.start) * variance
        self._apply_inhibit()

    def _apply_inhibit(self) -> None:
        self._inhibited_idx = np.flatnonzero(self.inhibit)
        self.P[self.inhibit, :] = 0.0
        self.P[:, self.inhibit] = 0.0

    # --- prediction ----------------------------------------------------------------------------------------
    def predict(self, d_ang: Array, d_vel: Array, dt: float) -> None:
        """INS prediction of the state (A.3–A.9) and the covariance ``P ← F P Fᵀ + Q``.

        ``F = ∂f/∂x`` and ``G = ∂f/∂u`` (generated) at the prior state; ``Q = G diag(σ_ΔΦ², σ_Δv²) Gᵀ`` plus the
        random walks of the other states (``_noise``). The state: ``dA = ΔΦ − ΔΦ_b`` (A.4) less the earth rate,
        ``q ← q ⊗ q{dA}`` (A.5), ``v ← v + R(q_mid) (Δv − Δv_b) + [0, 0, g Δt]`` with the mid-step attitude
        (A.6–A.8), ``p ← p + (v_old + v) Δt / 2`` (A.9); then ``_condition``. One ``ekf2_kernels.predict`` call.
        """
        p, x = self.params, self.x
        d_ang, d_vel = np.asarray(d_ang, dtype=np.float64), np.asarray(d_vel, dtype=np.float64)
        F, G = kern.predict_jacobians(x, d_ang, d_vel, dt, p.gravity)
        var_u, diag = self._noise(dt)
        lo, hi = self._bounds(dt)
        earth = self.earth_rate_ned
        kern.predict(x, self.P, F, G, d_ang, d_vel, dt, p.gravity,
                     self._no_earth_rate if earth is None else earth, earth is not None, var_u, diag,
                     self._inhibited_idx, lo, hi)

    def _noise(self, dt: float) -> tuple[Array, Array]:
        """IMU input noise variances (ΔΦ, Δv) and the random-walk process noise of the other states."""
        cached = self._noise_cache.get(dt)
        if cached is None:
            p = self.params
            var_u = np.array([(dt * p.gyro_noise) ** 2] * 3 + [(dt * p.accel_noise) ** 2] * 3)
            diag = np.zeros(N)
            diag[DANG_B_IDX] = (dt * dt * p.gyro_bias_p_noise) ** 2
            diag[DVEL_B_IDX] = (dt * dt * p.accel_bias_p_noise) ** 2
            diag[MAG_I_IDX] = (dt * p.mage_p_noise) ** 2
            diag[MAG_B_IDX] = (dt * p.magb_p_noise) ** 2
            diag[WIND_IDX] = (dt * p.wind_vel_p_noise) ** 2
            if len(self._noise_cache) > 64:
                self._noise_cache.clear()
            cached = self._noise_cache[dt] = (var_u, diag)
        return cached

    def _bounds(self, dt: float) -> tuple[Array, Array]:
        key = (dt, self.inhibit.tobytes())
        cached = self._bounds_cache.get(key)
        if cached is None:
            lo = np.full(N, 1e-12)
            hi = np.full(N, 1.0e6)
            lo[V_IDX] = lo[P_IDX] = 1e-6
            hi[Q_IDX] = 1.0
            hi[DANG_B_IDX] = (0.175 * dt) ** 2
            hi[DVEL_B_IDX] = (10.0 * dt) ** 2
            hi[MAG_I_IDX] = hi[MAG_B_IDX] = 1.0
            lo[self.inhibit] = hi[self.inhibit] = 0.0
            if len(self._bounds_cache) > 64:
                self._bounds_cache.clear()
            cached = self._bounds_cache[key] = (lo, hi)
        return cached

    def _condition(self, dt: float, symmetrise: bool = True) -> None:
        """Keep P symmetric and its variances within physical bounds (ECL ``fixCovarianceErrors``)."""
        lo, hi = self._bounds(dt)
        kern.condition(self.P, self._inhibited_idx, lo, hi, symmetrise)

    # --- correction ----------------------------------------------------------------------------------------
    def fuse(self, model: Model, z: Array, variance: Array, gate: float, angular: bool = False,
             dt: float = 0.008) -> FusionResult:
        """Fuse measurement ``z`` with ``model`` (x → h, H), noise ``variance`` (per element) and ``gate`` [σ].

        All elements are tested first with the innovation covariance ``S = H P Hᵀ + R``; if any test ratio
        exceeds one the whole measurement is rejected. Otherwise the elements are fused one after the other
        (sequential scalar updates, each innovation linearised about the prior state), the quaternion
        re-normalised and P conditioned.
        ``angular``: innovations are wrapped to ±π.
        """
        h, H = model(self.x)
        z, variance, h = _vector(z), _vector(variance), _vector(h)
        H = np.ascontiguousarray(H, dtype=np.float64)
        m = z.shape[0]
        if variance.shape[0] != m:
            variance = np.full(m, variance[0]) if variance.shape[0] == 1 else variance
        if h.shape[0] != m or variance.shape[0] != m or H.shape != (m, N):  # the kernel does not check bounds
            raise ValueError(f"fuse: z has {m} elements but h {h.shape}, H {H.shape}, variance {variance.shape}")
        innov, S, test = np.empty(m), np.empty(m), np.empty(m)
        lo, hi = self._bounds(dt)
        fused = kern.fuse(self.x, self.P, h, H, z, variance, float(gate), bool(angular), ~self.inhibit, lo, hi,
                          innov, S, test)
        return FusionResult(innov, S, test, fused)


def _vector(a: Array | float) -> Array:
    """``a`` as a 1-D float64 array (no copy when it is one)."""
    a = np.asarray(a, dtype=np.float64)
    return a if a.ndim == 1 else a.reshape(-1)
