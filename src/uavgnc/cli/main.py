"""The ``uavgnc`` command line.

Errors in the input (an unknown vehicle, arena or scenario, a malformed arena file, a negative duration)
print one line ``uavgnc: error: ...`` on stderr and exit with code 2; ``cli.errors`` lists every exit code.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from uavgnc.cli.analysis_commands import register as register_analysis
from uavgnc.cli.detect import register as register_detect
from uavgnc.cli.ekf import register as register_ekf
from uavgnc.cli.errors import InputError, OneLineErrors, fail
from uavgnc.cli.mission import register as register_mission
from uavgnc.cli.options import explicit_options
from uavgnc.cli.output import report
from uavgnc.cli.plan import register as register_plan
from uavgnc.cli.scenario import register as register_scenario
from uavgnc.cli.vehicle import register as register_vehicle

# Every command imports what it runs inside its function (the closed loop pulls in MuJoCo, numba and SciPy:
# ~1.5 s), so that ``uavgnc --help`` and the light commands start fast (issue 13).

app = typer.Typer(cls=OneLineErrors, add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,  # plain help: rich would read the units [s], [m], [deg] as markup
                  help="uavgnc: guidance, navigation and control for indoor multirotors, in simulation.")


def _print_version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"uavgnc {version('uavgnc')}")
        raise typer.Exit()


@app.callback()
def _root(
    _version: Annotated[bool, typer.Option("--version", callback=_print_version, is_eager=True,
                                           help="print the version and exit")] = False,
) -> None:
    """uavgnc: guidance, navigation and control for indoor multirotors, in simulation."""


@app.command()
def sim(
    ctx: typer.Context,
    scenario: Annotated[str, typer.Argument(
        help="hover | step | circle | figure8 | yaw-follow | takeoff-land | localization | trajectory")],
    vehicle: Annotated[str | None, typer.Option(
        help="rog1 | rog2 | rog3 | antx | carrier1 or a vehicle YAML file (uavgnc vehicle show) "
             "[default: rog2; localization: the edition's drone]")] = None,
    arena: Annotated[str, typer.Option(help="built-in arena name or a YAML arena file")] = "ldc",
    duration: Annotated[float, typer.Option(help="simulated time [s]")] = 30.0,
    seed: Annotated[int, typer.Option(help="scenario seed (sensor noise and moving actors)")] = 0,
    out: Annotated[Path, typer.Option(help="folder that receives the run folder")] = Path("runs"),
    altitude: Annotated[float, typer.Option(help="flight altitude [m] (Table 3.1: 1 or 2)")] = 1.0,
    angular_rate: Annotated[float, typer.Option(help="circle angular speed [rad/s] (Table 3.1: 0.2, 0.6)")] = 0.6,
    sensors: Annotated[bool, typer.Option("--sensors", help="simulate and log every sensor and camera")] = False,
    estimator: Annotated[str, typer.Option(help="ground-truth | ekf2 (on the simulated sensors)")] = "ground-truth",
    waypoints: Annotated[str | None, typer.Option(
        help="trajectory: 'x,y,z[,yaw];...' [m, rad] in map, or a CSV file of such rows")] = None,
    tilt_max: Annotated[float, typer.Option(help="trajectory: tilt limit of the feasibility scaling [deg]")] = 15.0,
    speed: Annotated[float, typer.Option(help="trajectory: nominal speed and acceleration of the timing")] = 1.5,
    as_json: Annotated[bool, typer.Option("--json", help="print the metrics as one JSON object")] = False,
    scenario_file: Annotated[str | None, typer.Option("--scenario", help="localization: a scenario NAME|FILE "
                             "whose values the options given here override [default: the arena's]")] = None,
    vo_model: Annotated[Path | None, typer.Option(help="the VO error model (vo_model.yaml of uavgnc vo-model "
                        "--out) of the simulated ZED and the filters [default: thesis 3.5.3]")] = None,
) -> None:
    """Fly a scripted scenario in the closed loop and write runs/<name>-<UTC>/ (metrics.json, log.mcap).

    ``localization``: a pad tour over an LDC arena (``--arena ldc2021``) on EKF2 + drifting VO with the
    edition's localization in the companion; prints the localization and VO-drift figures.
    ``trajectory``: a minimum-snap trajectory through ``--waypoints``, slowed to ``--tilt-max`` (Appendix D).

    ``circle`` (Table 3.1: r = 1 m, ω = ``--angular-rate``) flies every airframe, 0.3 to 3.75 kg, with the same
    error and tilt, because the loop is the same: gains in acceleration units, drag per unit mass (0.1 s⁻¹ in
    every vehicle file), a rate loop scaled by the inertia, motors far faster and no limit reached. The steady
    radial error is r |E/R(jω)| of the position loop (2.157 cm from the gains at 0.6 rad/s; 2.00–2.08 cm flown)
    and the steady tilt tan θ = ω r √(ω² + c'²) / g (2.16°); ``max_tilt_deg`` (3.13°) is the ramp's peak. What
    is not per unit mass differs: a 0.5 N gust moves ANT-X 30.7 cm and ROG-1 2.5 cm (derivation and runs:
    ``tests/harness/test_circle_airframes.py``).
    """
    if scenario == "trajectory":
        if waypoints is None:
            raise fail("the trajectory scenario needs --waypoints 'x,y,z[,yaw];...' (or a CSV file)")
        from uavgnc.cli.run_session import exit_code
        from uavgnc.cli.sim_trajectory import run_trajectory

        refuse_unused(ctx, scenario, used={"waypoints", "vehicle", "arena", "duration", "seed", "out", "sensors",
                                           "estimator", "as_json", "tilt_max", "speed", "vo_model"})
        metrics, session = run_trajectory(waypoints, vehicle, arena, duration, out, tilt_max, speed, not as_json,
                                          seed, sensors, estimator, vo_model)
        report("uavgnc sim trajectory", metrics, as_json)
        if code := exit_code([session]):
            raise typer.Exit(code)
        return
    if scenario == "localization":
        from uavgnc.cli.run_session import exit_code
        from uavgnc.cli.sim_localization import run_localization

        refuse_unused(ctx, scenario, used={"vehicle", "arena", "duration", "seed", "out", "altitude", "as_json",
                                           "scenario_file", "vo_model"})
        given = explicit_options(ctx)
        metrics, session = run_localization(arena, vehicle, duration, seed, out,
                                            altitude if "altitude" in given else None, not as_json, scenario_file,
                                            given, vo_model)
        report("uavgnc sim localization", metrics, as_json)
        if code := exit_code([session]):
            raise typer.Exit(code)
        return
    from uavgnc.cli.run_session import exit_code
    from uavgnc.cli.sim_scripted import run_scripted

    refuse_unused(ctx, scenario, used={"vehicle", "arena", "duration", "seed", "out", "sensors",
                                                          "estimator", "as_json", "altitude", "vo_model"}
                  | ({"angular_rate"} if scenario in ("circle", "figure8", "yaw-follow") else set()))
    metrics, session = run_scripted(scenario, vehicle, arena, duration, seed, out, altitude, angular_rate, sensors,
                                    estimator, not as_json, vo_model)
    report(f"uavgnc sim {metrics['scenario']}", metrics, as_json)
    if code := exit_code([session]):
        raise typer.Exit(code)


def refuse_unused(ctx: typer.Context, scenario: str, used: set[str]) -> None:
    """``InputError`` for an option given on the command line that ``scenario`` does not use (never ignored)."""
    unused = [p for p in ctx.command.params
              if p.name in explicit_options(ctx) and p.name not in used | {"scenario"} and p.opts]
    if unused:
        raise InputError(f"sim {scenario} does not use {', '.join(p.opts[0] for p in unused)}")


register_analysis(app)
register_detect(app)
register_ekf(app)
register_plan(app)
register_mission(app)
register_scenario(app)
register_vehicle(app)


def main() -> None:
    """Entry point of the ``uavgnc`` script."""
    app()


if __name__ == "__main__":
    main()
