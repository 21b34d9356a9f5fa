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

from uavgnc.cli.errors import InputError, message_of
from uavgnc.cli.output import finite_metrics
from uavgnc.cli.progress import run_with_progress
from uavgnc.cli.run_session import RunSession, check_duration, check_seed
from uavgnc.cli.vehicle import resolve_vehicle
from uavgnc.cli.vo_model_option import load_vo_model_option, vo_model_input
from uavgnc.core.text_files import TextFileError, read_text
from uavgnc.fcu.control.position import PositionControlParams
from uavgnc.guidance.flatness import InputLimits, RigidBody
from uavgnc.guidance.trajectory import TrapezoidLimits
from uavgnc.harness.estimation import ESTIMATORS
from uavgnc.harness.loop import ClosedLoop, LoopParams
from uavgnc.harness.metrics import tilt_deg
from uavgnc.harness.request_checks import path_problem
from uavgnc.harness.sensing import SensingParams
from uavgnc.io.arena_yaml import ArenaFileError, load_arena
from uavgnc.mission.trajectory_flight import TrajectoryFlight, TrajectoryFlightParams
from uavgnc.sim.engine import SimEngine, SimParams


def _waypoint_rows(text: str) -> tuple[str, list[tuple[int, str]]]:
    """(source, [(line or index, row)]) of ``--waypoints``: inline ``"x,y,z;..."`` or a CSV file's lines."""
    path = Path(text)
    if "," not in text and ";" not in text:  # no inline numbers: a file
        try:
            lines = read_text(path, "waypoint file").splitlines()
        except TextFileError as exc:
            raise InputError(f"--waypoints: {exc}") from None
        rows = [(i, r) for i, r in enumerate(lines, start=1) if r.strip() and not r.lstrip().startswith("#")]
        return f"--waypoints {text}: line", rows
    return "--waypoints: waypoint", [(i, r) for i, r in enumerate(text.split(";"), start=1) if r.strip()]


def parse_waypoints(text: str) -> np.ndarray:
    """Waypoints ``(n, 3|4)`` from ``"x,y,z[,yaw];..."`` or from a CSV file of that many columns (``#``
    comments and blank lines skipped); ``InputError`` naming the file, line and value."""
    source, rows = _waypoint_rows(text)
    out = []
    for i, row in rows:
        try:
            values = [float(v) for v in row.replace(" ", "").split(",")]
        except ValueError:
            raise InputError(f"{source} {i} {row.strip()!r} is not numbers") from None
        if len(values) not in (3, 4) or not all(math.isfinite(v) for v in values):
            raise InputError(f"{source} {i} {row.strip()!r} needs 3 or 4 finite values "
                             "(x, y, z [m], optional yaw [rad])")
        out.append(values)
    if not out or len({len(v) for v in out}) != 1:
        raise InputError(f"--waypoints {text if len(text) < 60 else text[:57] + '...'}: give at least one waypoint, "
                         "all with the same number of values")
    return np.array(out)


def run_trajectory(waypoints: str, vehicle: str | None, arena: str, duration_s: float, out: Path,
                   tilt_max_deg: float = 15.0, speed_m_s: float = 1.5, show_progress: bool = True, seed: int = 0,
                   sensors: bool = False, estimator: str = "ground-truth",
                   vo_model_file: Path | None = None) -> tuple[dict[str, object], RunSession]:
    """Fly the trajectory; returns the metrics (also written to the run folder with the log) and the session.
    ``InputError`` for waypoints outside the arena's free space (walls, floor, ceiling, known boxes, with
    ``request_checks.CLEARANCE_M``), a speed above the vehicle's limit, or a bad option. EKF2 flies on the
    simulated sensors (``sensors`` is then implied)."""
    check_duration(duration_s)
    check_seed(seed)
    if estimator not in ESTIMATORS:
        raise InputError(f"unknown estimator {estimator!r}; choose one of {', '.join(ESTIMATORS)}")
    sensors = sensors or estimator == "ekf2"
    vo_model = load_vo_model_option(vo_model_file, sensors)
    w = parse_waypoints(waypoints)
    speed_limit = PositionControlParams().max_speed_xy_m_s
    if not (math.isfinite(tilt_max_deg) and 0 < tilt_max_deg < 60):
        raise InputError(f"--tilt-max must be in (0, 60) degrees, got {tilt_max_deg}")
    if not (math.isfinite(speed_m_s) and 0 < speed_m_s <= speed_limit):
        raise InputError(f"--speed must be in (0, {speed_limit:g}] m/s (the vehicle's horizontal speed limit), "
                         f"got {speed_m_s}")
    try:
        arena_spec = load_arena(arena)
    except (ArenaFileError, ValueError, KeyError) as exc:
        raise InputError(message_of(exc)) from None
    if (why := path_problem(arena_spec, w[:, :3])) is not None:
        raise InputError(f"--waypoints: {why}")
    spec = resolve_vehicle(vehicle)  # a built-in name or a vehicle file (default rog2)
    probe = SimEngine(arena_spec, spec, SimParams())  # the nominal mass and inertia the FCU is given too
    body = RigidBody(probe.mass_kg, tuple(float(j) for j in probe.inertia_diag_kg_m2))
    hover_n = body.mass_kg * body.gravity
    limits = InputLimits(thrust_max=0.6 * spec.geometry.max_total_thrust_n, thrust_min=0.3 * hover_n,
                         torque_max=InputLimits.from_airframe(spec.geometry).torque_max,
                         tilt_max_rad=math.radians(tilt_max_deg), rate_max_rad_s=2.0)
    flight = TrajectoryFlight(w, body, TrajectoryFlightParams(
        nominal=TrapezoidLimits(speed_m_s, speed_m_s, speed_m_s), limits=limits, hold_after_s=1.0))
    session = RunSession(out, f"trajectory-{spec.name}", seed,
                         {"arena": ("arenas", arena), "vehicle": ("vehicles", vehicle or spec.name),
                          **vo_model_input(vo_model_file)})
    with session.flying() as run_dir:
        loop = ClosedLoop(arena_spec, spec, flight, LoopParams(duration_s=duration_s), recorders=(session.record,),
                          sensing=SensingParams(vo_model=vo_model) if sensors else None,
                          seed=seed,
                          estimator=estimator)
        session.stop_with(loop.request_stop)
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
    metrics.update(seed=seed, estimator=estimator, run_dir=str(run_dir.path))
    return finite_metrics(session.write_metrics(metrics)), session
