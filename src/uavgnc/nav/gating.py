"""Kalman correction with the NEES/χ² innovation gate of thesis eq. 4.20–4.25, shared by the ``nav`` filters.

``gated_update`` computes the innovation ``z = y − h`` (4.20) and its covariance ``Z = H P H^T + R`` (4.21),
tests ``z^T Z^{-1} z ≤ χ²_th`` (4.25) and, when it passes, applies the gain (4.22) and the correction
(4.23–4.24, in Joseph form so ``P`` stays symmetric positive definite). ``gate_P`` lets a filter test the
innovation against a different (e.g. bounded) covariance than the one it updates with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
_all_of = np.logical_and.reduce


@lru_cache(maxsize=64)
def chi2_threshold(dof: int, probability: float) -> float:
    """The ``probability`` quantile of the χ² distribution with ``dof`` degrees of freedom (eq. 4.25)."""
    if dof < 1 or not 0.0 < probability < 1.0:
        raise ValueError(f"chi2_threshold needs dof >= 1 and 0 < probability < 1, got {dof}, {probability}")
    # scipy.stats.chi2.ppf is 2 P⁻¹(k/2, p) (the inverse regularised lower incomplete gamma function); called
    # through scipy.special, which imports in half the time of scipy.stats (same numbers:
    # tests/nav/test_gating_threshold.py)
    from scipy.special import gammaincinv

    return float(2.0 * gammaincinv(0.5 * dof, probability))


@dataclass(frozen=True)
class GateResult:
    """Outcome of one gated correction: ``nis`` = ``z^T Z^{-1} z`` with the gating covariance."""

    accepted: bool
    nis: float
    threshold: float
    innovation: Array
    reason: str = ""


def all_finite(*arrays: object) -> bool:
    """True if every argument (scalar or array) is finite."""
    # logical_and.reduce over every axis is ndarray.all() without its Python-level wrapper
    return all(bool(_all_of(np.isfinite(np.asarray(a, dtype=float)), axis=None)) for a in arrays)


@lru_cache(maxsize=16)
def _identity(n: int) -> Array:
    """The read-only n × n identity of the Joseph form (built once per size)."""
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


def gated_update(x: Array, P: Array, innovation: Array, H: Array, R: Array, probability: float,
                 gate_P: Array | None = None) -> tuple[Array, Array, GateResult]:
    """One gated KF/EKF correction; returns ``(x, P, result)`` (the inputs unchanged when rejected).

    ``innovation`` is ``z_k`` of eq. 4.20 (already wrapped for angles), ``H`` the (E)KF Jacobian, ``R`` the
    measurement covariance. With ``gate_P`` the χ² test uses ``H gate_P H^T + R`` instead of ``Z``.
    """
    m = innovation.shape[0]
    thr = chi2_threshold(m, probability)
    if not all_finite(innovation, H, R):
        return x, P, GateResult(False, math.nan, thr, innovation, "non-finite measurement")
    Z = H @ P @ H.T + R
    Zg = Z if gate_P is None else H @ gate_P @ H.T + R
    try:
        nis = float(innovation @ np.linalg.solve(Zg, innovation))
        K = np.linalg.solve(Z, H @ P).T  # K = P H^T Z^{-1} (Z symmetric), eq. 4.22
    except np.linalg.LinAlgError:
        return x, P, GateResult(False, math.nan, thr, innovation, "singular innovation covariance")
    if not (math.isfinite(nis) and nis <= thr):
        return x, P, GateResult(False, nis, thr, innovation, "chi2 gate")
    x_new = x + K @ innovation
    IKH = _identity(P.shape[0]) - K @ H
    P_new = IKH @ P @ IKH.T + K @ R @ K.T
    P_new = 0.5 * (P_new + P_new.T)
    return x_new, P_new, GateResult(True, nis, thr, innovation)

