"""``uavgnc sim hover | step | circle | figure8 | yaw-follow | takeoff-land``: the scripted flights of Table 3.1.

Imported by ``uavgnc sim`` only when it flies one (the closed loop pulls in MuJoCo, numba and SciPy), so that
the command line starts fast for every other command.
"""

from __future__ import annotations

import math
from pathlib import Path

from rich.console import Console

from uavgnc.cli.errors import InputError
from uavgnc.cli.output import finite_metrics
from uavgnc.cli.progress import run_with_progress
from uavgnc.cli.vehicle import resolve_vehicle
from uavgnc.harness.estimation import ESTIMATORS
from uavgnc.harness.loop import ClosedLoop, LoopParams
from uavgnc.harness.metrics import flight_metrics, step_response, yaw_follow_error_deg
from uavgnc.harness.sensing import SensingParams
from uavgnc.io.arena_yaml import ArenaFileError, load_arena
from uavgnc.io.mcap_log import McapLogger
from uavgnc.io.run_folder import RunFolder
from uavgnc.mission.flights import FlightParams, ScriptedFlight, Shape


def run_scripted(scenario: str, vehicle: str | None, arena: str, duration_s: float, seed: int, out: Path,
                 altitude_m: float, angular_rate_rad_s: float, sensors: bool, estimator: str,
                 show_progress: bool) -> dict[str, object]:
    """Fly the scripted ``scenario`` (a ``Shape`` value) and return its metrics (also written to the run folder
    with the log); ``InputError`` naming the option for a bad scenario, vehicle, estimator, duration or arena.
    EKF2 flies on the simulated sensors (``sensors`` is then implied)."""
    try:
        shape = Shape(scenario)
    except ValueError:
        choices = ", ".join([*(s.value for s in Shape), "localization", "trajectory"])
        raise InputError(f"unknown scenario {scenario!r}; choose one of {choices}") from None
    spec = resolve_vehicle(vehicle)
    if estimator not in ESTIMATORS:
        raise InputError(f"unknown estimator {estimator!r}; choose one of {', '.join(ESTIMATORS)}")
    sensors = sensors or estimator == "ekf2"
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise InputError(f"--duration must be a positive number of seconds, got {duration_s}")
    try:
        arena_spec = load_arena(arena)
        flight_params = FlightParams(altitude_m=altitude_m, angular_rate_rad_s=angular_rate_rad_s)
    except (ArenaFileError, ValueError, KeyError) as exc:
        raise InputError(str(exc).strip("'\"")) from None

    flight = ScriptedFlight(shape, flight_params)
    run_dir = RunFolder.create(out, f"{shape.value}-{spec.name}")
    console = Console(stderr=True)
    with McapLogger(run_dir.log_mcap) as logger:
        sensing = SensingParams() if sensors else None  # the black wall's VO zone comes with the arena
        loop = ClosedLoop(arena_spec, spec, flight, LoopParams(duration_s=duration_s),
                          recorders=(logger.record,), sensing=sensing, seed=seed, estimator=estimator)
        result = run_with_progress(loop.run, f"{shape.value} · {spec.name}", duration_s, console, show_progress)

    metrics: dict[str, object] = {"scenario": shape.value, "vehicle": spec.name, "arena": arena_spec.name,
                                  "seed": seed, "estimator": estimator, **flight_metrics(result)}
    if shape is Shape.STEP and (sr := step_response(result)) is not None:
        metrics.update(step_settling_time_s=sr.settling_time_s, step_overshoot_pct=sr.overshoot_pct)
    if shape is Shape.YAW_FOLLOW:
        metrics["yaw_follow_error_deg"] = yaw_follow_error_deg(result)
    metrics["run_dir"] = str(run_dir.path)
    metrics = finite_metrics(metrics)
    run_dir.write_metrics(metrics)
    return metrics
