"""``uavgnc sim hover | step | circle | figure8 | yaw-follow | takeoff-land``: the scripted flights of Table 3.1.

Imported by ``uavgnc sim`` only when it flies one (the closed loop pulls in MuJoCo, numba and SciPy), so that
the command line starts fast for every other command.
"""

from __future__ import annotations

import math
from pathlib import Path

from rich.console import Console

from uavgnc.cli.errors import InputError, message_of
from uavgnc.cli.output import finite_metrics
from uavgnc.cli.progress import run_with_progress
from uavgnc.cli.run_session import RunSession, check_duration, check_seed
from uavgnc.cli.vehicle import resolve_vehicle
from uavgnc.cli.vo_model_option import load_vo_model_option, vo_model_input
from uavgnc.harness.estimation import ESTIMATORS
from uavgnc.harness.loop import ClosedLoop, LoopParams
from uavgnc.harness.metrics import flight_metrics, step_response, yaw_follow_error_deg
from uavgnc.harness.request_checks import shape_problem
from uavgnc.harness.sensing import SensingParams
from uavgnc.io.arena_yaml import ArenaFileError, load_arena
from uavgnc.mission.flights import FlightParams, ScriptedFlight, Shape


def run_scripted(scenario: str, vehicle: str | None, arena: str, duration_s: float, seed: int, out: Path,
                 altitude_m: float, angular_rate_rad_s: float, sensors: bool, estimator: str,
                 show_progress: bool, vo_model_file: Path | None = None) -> tuple[dict[str, object], RunSession]:
    """Fly the scripted ``scenario`` (a ``Shape`` value); returns its metrics (also written to the run folder
    with the log) and the run's session. ``InputError`` naming the option for a bad scenario, vehicle,
    estimator, duration, seed or arena, and for a flight the arena or the vehicle cannot hold (outside the
    walls, into a box, above the ceiling, beyond the speed and tilt limits). EKF2 flies on the simulated
    sensors (``sensors`` is then implied)."""
    try:
        shape = Shape(scenario)
    except ValueError:
        choices = ", ".join([*(s.value for s in Shape), "localization", "trajectory"])
        raise InputError(f"unknown scenario {scenario!r}; choose one of {choices}") from None
    spec = resolve_vehicle(vehicle)
    if estimator not in ESTIMATORS:
        raise InputError(f"unknown estimator {estimator!r}; choose one of {', '.join(ESTIMATORS)}")
    sensors = sensors or estimator == "ekf2"
    vo_model = load_vo_model_option(vo_model_file, sensors)
    check_duration(duration_s)
    check_seed(seed)
    for option, value in (("--altitude", altitude_m), ("--angular-rate", angular_rate_rad_s)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{option} must be a positive number, got {value}")
    try:
        arena_spec = load_arena(arena)
        flight_params = FlightParams(altitude_m=altitude_m, angular_rate_rad_s=angular_rate_rad_s)
    except (ArenaFileError, ValueError, KeyError) as exc:
        raise InputError(message_of(exc)) from None
    if (why := shape_problem(shape, flight_params, arena_spec)) is not None:
        raise InputError(f"cannot fly {shape.value} in arena {arena_spec.name!r}: {why}")

    flight = ScriptedFlight(shape, flight_params)
    session = RunSession(out, f"{shape.value}-{spec.name}", seed,
                         {"arena": ("arenas", arena), "vehicle": ("vehicles", vehicle or spec.name),
                          **vo_model_input(vo_model_file)})
    console = Console(stderr=True)
    with session.flying() as run_dir:
        sensing = SensingParams(vo_model=vo_model) if sensors else None  # the black wall's VO zone: the arena's
        loop = ClosedLoop(arena_spec, spec, flight, LoopParams(duration_s=duration_s),
                          recorders=(session.record,), sensing=sensing, seed=seed, estimator=estimator)
        session.stop_with(loop.request_stop)
        result = run_with_progress(loop.run, f"{shape.value} · {spec.name}", duration_s, console, show_progress)

    metrics: dict[str, object] = {"scenario": shape.value, "vehicle": spec.name, "arena": arena_spec.name,
                                  "seed": seed, "estimator": estimator, **flight_metrics(result)}
    if shape is Shape.STEP and (sr := step_response(result)) is not None:
        metrics.update(step_settling_time_s=sr.settling_time_s, step_overshoot_pct=sr.overshoot_pct)
    if shape is Shape.YAW_FOLLOW:
        metrics["yaw_follow_error_deg"] = yaw_follow_error_deg(result)
    metrics["run_dir"] = str(run_dir.path)
    return finite_metrics(session.write_metrics(metrics)), session
