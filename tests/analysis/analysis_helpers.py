"""Shared fixtures of the analysis tests: the reference-data folder and an exact error-series generator."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lfilter

from uavgnc.core.vo_model import AxisErrorModel

ROOT = Path(__file__).resolve().parents[2]
REFDATA = Path(os.environ.get("UAVGNC_REFDATA", ROOT.parent / "shared" / "data"))

#: Synthetic truth used by the recovery studies (15 Hz, §3.5.1). The thesis' own x-axis values (§3.5.3) are not
#: identifiable: with K² = 8.59e-5 m²/s the random walk is ≥ 100× the GM term at every τ, so its Q_B and T_B
#: cannot be recovered by any method. These values keep each term dominant over a τ band (ARW below ≈ 0.35 s,
#: GM from ≈ 0.35 s to ≈ 17 s, RRW above) while staying VO-like (sub-mm white noise, mm-level drift per minute):
#: N² = 4e-8 m²s, K² = 4e-8 m²/s, Q_B = 1e-6 m²/s, T_B = 2 s.
TRUTH = AxisErrorModel(n_m_sqrt_s=2.0e-4, k_m_per_sqrt_s=2.0e-4, q_b_m2_per_s=1.0e-6, t_b_s=2.0)
RATE_HZ = 15.0


def refdata(*parts: str) -> Path:
    """Path inside the reference data; skips the test when it is absent."""
    path = REFDATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"reference data {path} not found (set UAVGNC_REFDATA to the shared data folder)")
    return path


def simulate(params: AxisErrorModel, n: int, rate_hz: float, rng: np.random.Generator) -> np.ndarray:
    """Exact samples of the model of eq. 3.45–3.47 (GM from its stationary law, RRW from 0), stepped with the
    closed forms written out here (no code of the package under test)."""
    dt = 1.0 / rate_hz
    q_b, t_b = params.q_b_m2_per_s, params.t_b_s
    phi = math.exp(-dt / t_b)
    var_b = 0.5 * q_b * t_b * (1.0 - phi * phi)
    w = rng.standard_normal((3, n))
    z0 = math.sqrt(0.5 * q_b * t_b) * rng.standard_normal()
    zb = lfilter([1.0], [1.0, -phi], math.sqrt(var_b) * w[0], zi=[phi * z0])[0]
    zk = np.cumsum(params.k_m_per_sqrt_s * math.sqrt(dt) * w[1])
    return zb + zk + params.n_m_sqrt_s / math.sqrt(dt) * w[2]
