"""``uavgnc scenario list | show | run``: runs described as files (``io.scenario_yaml``).

``show NAME > my.yaml`` prints a built-in scenario's file (a file: its text, once validated) to copy and edit;
``run NAME|FILE`` flies it: a ``localization`` scenario as ``uavgnc sim localization`` does (run folder with
``metrics.json``, ``log.mcap``, ``map.bt``), an ``ldc2021`` scenario as ``uavgnc mission ldc2021`` does (a run
folder per round with ``report.html``, the contest score).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from uavgnc.cli.errors import fail
from uavgnc.cli.mission import fly_scenario, print_sheet
from uavgnc.cli.output import report

# Scenario files are validated against the harness' types (MuJoCo, numba, SciPy): imported inside the commands,
# so that the command line starts fast (issue 13).


def run_scenario_file(name_or_path: str, out: Path, show_progress: bool) -> tuple[dict[str, Any], list[Any]]:
    """Load and fly a scenario; returns its metrics (a localization flight's, or the rounds' summary) and the
    runs' sessions."""
    from uavgnc.cli.run_session import check_out_folder
    from uavgnc.cli.sim_localization import fly_localization, load_scenario_option

    check_out_folder(out)
    s = load_scenario_option(name_or_path)
    if s.mission.program == "localization":
        metrics, session = fly_localization(s, out, show_progress, name_or_path)
        return metrics, [session]
    return fly_scenario(s, out, show_progress, name_or_path)


def register(app: typer.Typer) -> None:
    """Add the ``scenario`` command group to ``app``."""
    scenario_app = typer.Typer(no_args_is_help=True, help="Scenario files: a run's arena, vehicle, sensors, "
                               "estimator, localization, mission, referee and seeds.")
    app.add_typer(scenario_app, name="scenario")

    @scenario_app.command("list")
    def list_(as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False) -> None:
        """List the built-in scenarios (print one with ``uavgnc scenario show NAME``)."""
        from uavgnc.io.scenario_yaml import list_scenarios, load_scenario

        rows = {}
        for name in list_scenarios():
            s = load_scenario(name)
            rows[name] = {"program": s.mission.program, "arena": s.arena, "vehicle": s.vehicle,
                          "localization": s.localization.method, "description": s.description}
        if as_json:
            report("uavgnc scenario list", {"scenarios": rows}, True)
            return
        table = Table(title="built-in scenarios")
        for col in ("name", "program", "arena", "vehicle", "localization"):
            table.add_column(col, no_wrap=True)
        table.add_column("description")
        for name, r in rows.items():
            table.add_row(name, r["program"], r["arena"], r["vehicle"], r["localization"], r["description"])
        Console().print(table)

    @scenario_app.command("show")
    def show(name: Annotated[str, typer.Argument(help="a built-in scenario name or a scenario file")]) -> None:
        """Print a scenario's YAML (``> my.yaml`` gives an editable copy for ``--scenario my.yaml``)."""
        from uavgnc.io.scenario_yaml import ScenarioFileError, load_scenario, scenario_text

        try:
            load_scenario(name)
            _, text = scenario_text(name)
        except ScenarioFileError as exc:
            raise fail(str(exc)) from None
        sys.stdout.write(text if text.endswith("\n") else text + "\n")

    @scenario_app.command("run")
    def run(
        name: Annotated[str, typer.Argument(help="a built-in scenario name or a scenario file")],
        out: Annotated[Path, typer.Option(help="folder that receives the run folder(s)")] = Path("runs"),
        as_json: Annotated[bool, typer.Option("--json", help="print the result as one JSON object")] = False,
    ) -> None:
        """Fly a scenario and print the referee's figures."""
        from uavgnc.cli.run_session import exit_code

        metrics, sessions = run_scenario_file(name, out, not as_json)
        if "round_results" in metrics and not as_json:  # an ldc2021 scenario: the score sheet
            print_sheet(metrics["round_results"], Console())
            Console().print(f"contest score {metrics['contest_score']}")
        else:
            report(f"uavgnc scenario run {name}", metrics, as_json)
        if code := exit_code(sessions):
            raise typer.Exit(code)
