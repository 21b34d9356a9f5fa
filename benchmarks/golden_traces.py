"""Fingerprints of three closed-loop runs, for checking that a speed change leaves runs bit-identical (issue 13).

Run it before and after a change on the same machine and compare the lines: each prints a SHA-256 prefix of
the run's ground-truth trace (positions, velocities, attitudes, set-points, estimates, battery), the final
position and the message count of every topic. The runs are short and seeded:

* ``bare``: the Table 3.1 circle (R = 1 m, 0.6 rad/s) in ``flyart`` on the ground-truth estimator, 12 s;
* ``ekf2``: the circle in ``ldc`` with the sensor suite and EKF2 (seed 3), 12 s;
* ``round``: 25 s of LDC 2021 round 0 with everything in the loop (fast perception).

Different machines may differ in the last bits (BLAS kernels), so the fingerprints are compared on one machine,
never stored in a test. Usage: ``python benchmarks/golden_traces.py [bare] [ekf2] [round]``.
"""

from __future__ import annotations

import hashlib
import logging
import sys

import numpy as np

from uavgnc.harness.ldc2021_run import Ldc2021RunParams, build_ldc2021_round
from uavgnc.harness.loop import ClosedLoop, LoopParams, RunResult
from uavgnc.harness.sensing import SensingParams
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.flights import FlightParams, ScriptedFlight, Shape
from uavgnc.sim.vehicles import vehicle_spec


def fingerprint(result: RunResult) -> str:
    """``<sha256 prefix of the trace> <final position> <topic counts>`` of a run."""
    arrays = result.trace.arrays()
    digest = hashlib.sha256()
    for key in sorted(arrays):
        digest.update(np.ascontiguousarray(arrays[key]).tobytes())
    return f"{digest.hexdigest()[:16]} {arrays['position'][-1].tolist()} {sorted(result.topic_counts.items())}"


def run(name: str) -> RunResult:
    """One of the three runs of the module docstring."""
    if name == "bare":
        flight = ScriptedFlight(Shape.CIRCLE, FlightParams(angular_rate_rad_s=0.6))
        return ClosedLoop(load_arena("flyart"), vehicle_spec("rog2"), flight, LoopParams(duration_s=12)).run()
    if name == "ekf2":
        return ClosedLoop(load_arena("ldc"), vehicle_spec("rog2"), ScriptedFlight(Shape.CIRCLE),
                          LoopParams(duration_s=12), sensing=SensingParams(cameras=False), seed=3,
                          estimator="ekf2").run()
    if name == "round":
        return build_ldc2021_round(load_arena("ldc2021"), 0, Ldc2021RunParams(duration_s=25)).fly()[0]
    raise SystemExit(f"golden_traces: unknown run {name!r}; choose bare, ekf2 or round")


def main() -> None:
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    for name in sys.argv[1:] or ["bare", "ekf2", "round"]:
        print(name, fingerprint(run(name)), flush=True)


if __name__ == "__main__":
    main()
