"""``uavgnc sim trajectory``: fly a flat-feasible minimum-snap trajectory through given waypoints (issue 6).

``--waypoints "x,y,z[,yaw];x,y,z[,yaw];..."`` [m, rad] in ``map`` (or a CSV file with one waypoint a row);
``--tilt-max DEG`` and ``--speed M_S`` set the flatness limit and the nominal timing (§5.1.4, Appendix D). The
flight controller tracks it on the ground-truth estimator; the metrics give the tracking error over the
trajectory, the time scaling the feasibility check applied and the peaks of the flown tilt and planned thrust.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from rich.console import Console

from uavgnc.cli.errors import InputError
from uavgnc.cli.progress import run_with_progress
from uavgnc.cli.vehicle import resolve_vehicle
from uavgnc.guidance.flatness import InputLimits, RigidBody
from uavgnc.guidance.trajectory import TrapezoidLimits
from uavgnc.harness.loop import ClosedLoop, LoopParams
from uavgnc.harness.metrics import tilt_deg
from uavgnc.io.arena_yaml import ArenaFileError, load_arena
from uavgnc.io.mcap_log import McapLogger
from uavgnc.io.run_folder import RunFolder
from uavgnc.mission.trajectory_flight import TrajectoryFlight, TrajectoryFlightParams
from uavgnc.sim.engine import SimEngine, SimParams


def parse_waypoints(text: str) -> np.ndarray:
    """Waypoints ``(n, 3|4)`` from ``"x,y,z[,yaw];..."`` or from a CSV file of that many columns."""
    path = Path(text)
    rows = [r for r in (path.read_text().splitlines() if path.is_file() else text.split(";")) if r.strip()]
    source = str(path) if path.is_file() else "--waypoints"
    out = []
    for i, row in enumerate(rows, start=1):
        try:
            values = [float(v) for v in row.replace(" ", "").split(",")]
        except ValueError:
            raise InputError(f"{source}: waypoint {i} {row.strip()!r} is not numbers") from None
        if len(values) not in (3, 4) or not all(math.isfinite(v) for v in values):
            raise InputError(f"{source}: waypoint {i} {row.strip()!r} needs 3 or 4 finite values "
                                       "(x, y, z [m], optional yaw [rad])")
        out.append(values)
    if not out or len({len(v) for v in out}) != 1:
        raise InputError(f"{source}: give at least one waypoint, all with the same number of values")
    return np.array(out)


def run_trajectory(waypoints: str, vehicle: str | None, arena: str, duration_s: float, out: Path,
                   tilt_max_deg: float = 15.0, speed_m_s: float = 1.5, show_progress: bool = True) -> dict[str, object]:
    """Fly the trajectory and return the metrics (also written to the run folder with the log)."""
    w = parse_waypoints(waypoints)
    if not (0 < tilt_max_deg < 60 and speed_m_s > 0):
        raise InputError(f"--tilt-max must be in (0, 60) degrees and --speed > 0, got {tilt_max_deg}, "
                                   f"{speed_m_s}")
    try:
        arena_spec = load_arena(arena)
    except (ArenaFileError, ValueError, KeyError) as exc:
        raise InputError(str(exc).strip("'\"")) from None
    spec = resolve_vehicle(vehicle)  # a built-in name or a vehicle file (default rog2)
    probe = SimEngine(arena_spec, spec, SimParams())  # the nominal mass and inertia the FCU is given too
    body = RigidBody(probe.mass_kg, tuple(float(j) for j in probe.inertia_diag_kg_m2))
    hover_n = body.mass_kg * body.gravity
    limits = InputLimits(thrust_max=0.6 * spec.geometry.max_total_thrust_n, thrust_min=0.3 * hover_n,
                         torque_max=InputLimits.from_airframe(spec.geometry).torque_max,
                         tilt_max_rad=math.radians(tilt_max_deg), rate_max_rad_s=2.0)
    flight = TrajectoryFlight(w, body, TrajectoryFlightParams(
        nominal=TrapezoidLimits(speed_m_s, speed_m_s, speed_m_s), limits=limits, hold_after_s=1.0))
    run_dir = RunFolder.create(out, f"trajectory-{spec.name}")
    with McapLogger(run_dir.log_mcap) as logger:
        loop = ClosedLoop(arena_spec, spec, flight, LoopParams(duration_s=duration_s), recorders=(logger.record,))
        result = run_with_progress(loop.run, f"trajectory · {spec.name}", duration_s, Console(stderr=True),
                                   show_progress)
    metrics: dict[str, object] = {"scenario": "trajectory", "vehicle": spec.name, "arena": arena_spec.name,
                                  "duration_s": result.simulated_s, "crashed": result.crashed,
                                  "crash_with": result.crash_with, "planning_error": flight.error}
    plan = flight.plan
    if plan is not None and flight.start_us is not None:
        a = result.trace.arrays()
        end = flight.end_us if flight.end_us is not None else math.inf
        on = (a["t_s"] >= flight.start_us / 1e6) & (a["t_s"] <= end / 1e6)
        err = np.linalg.norm(a["position"][on] - a["reference"][on], axis=1)
        metrics.update(completed=flight.end_us is not None, time_scale=plan.time_scale,
                       trajectory_s=float(np.sum(plan.trajectory.durations)),
                       tracking_rmse_m=float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
                       tracking_max_m=float(err.max()) if err.size else math.nan,
                       flown_tilt_max_deg=float(tilt_deg(a["orientation"][on]).max()) if err.size else math.nan,
                       planned_tilt_max_deg=math.degrees(plan.feasibility.tilt_max_rad),
                       planned_thrust_max_n=plan.feasibility.thrust_max)
    metrics["run_dir"] = str(run_dir.path)
    run_dir.write_metrics(metrics)
    return metrics
