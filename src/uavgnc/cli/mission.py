"""``uavgnc mission ldc2021``: LDC 2021 rounds (thesis §4.3) flown in the closed loop and scored by the referee.

Each round (seeds S … S+N−1) draws its take-off pad, robot ids, collaborative ids, reward string and robot
regions (``harness.ldc2021_round``; ``--takeoff-pad``, ``--reward`` and ``--collaborative`` give them
instead), flies the mission of ``mission.ldc2021`` and writes a run folder (``metrics.json``, ``log.mcap``,
``report.html``). Several rounds give the contest score (the best three).

``--scenario NAME|FILE`` flies an ``ldc2021`` scenario (``io.scenario_yaml``; the built-in ``ldc2021``: four
rounds), its values the defaults that the options given on the command line override; without it the
built-in ``ldc2021`` scenario flies with the command's options (one round by default).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from uavgnc.cli.errors import InputError, fail, message_of
from uavgnc.cli.options import explicit_options
from uavgnc.cli.output import report
from uavgnc.cli.progress import run_with_progress

if TYPE_CHECKING:
    from uavgnc.cli.run_session import RunSession
    from uavgnc.harness.ldc2021_run import Ldc2021RoundRun, Ldc2021RunParams
    from uavgnc.harness.scenario_run import Scenario

# The harness (MuJoCo, numba, SciPy) is imported inside the functions that fly, so that the command line starts
# fast (issue 13).

SHEET_KEYS = ("score", "max_achievable", "landings_attempted", "landings_valid", "crashed", "picture_readable",
              "picture_time_s", "reward_true", "reward_read", "sequence", "battery_used", "duration_s",
              "loc_rmse_horizontal_m", "real_time_factor")


def _world(built: Ldc2021RoundRun) -> dict[str, Any]:
    a = built.arena
    return {"size_m": a.size_m, "boxes": [(b.center_xy, b.footprint, b.height) for b in a.boxes],
            "pads": [(p.name, p.center_xy, p.size) for p in a.pads], "regions": list(built.round.regions)}


def fly_round(arena: str, seed: int, params: Ldc2021RunParams, out: Path, show_progress: bool,
              scenario_input: str | None = None,
              extra_inputs: dict[str, tuple[str, str]] | None = None) -> tuple[dict[str, Any], RunSession]:
    """Fly one round, write its run folder; returns its metrics and the round's session."""
    import numpy as np

    from uavgnc.cli.run_session import RunSession
    from uavgnc.harness.ldc2021_round import RoundError
    from uavgnc.harness.ldc2021_run import build_ldc2021_round
    from uavgnc.io.arena_yaml import ArenaFileError, load_arena

    try:
        spec = load_arena(arena)
        built = build_ldc2021_round(spec, seed, params)
    except (ArenaFileError, RoundError, ValueError, KeyError) as exc:
        raise InputError(message_of(exc)) from None
    inputs = {"arena": ("arenas", arena), "vehicle": ("vehicles", params.vehicle)}
    if scenario_input is not None:
        inputs["scenario"] = ("scenarios", scenario_input)
    inputs.update(extra_inputs or {})
    session = RunSession(out, f"ldc2021-{spec.name}-seed{seed}", seed, inputs)
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    loop = built.run.loop
    with session.flying() as run_dir:
        loop.bus.add_recorder(session.record)
        session.stop_with(loop.request_stop)
        result, _, metrics = run_with_progress(built.fly, f"LDC 2021 · seed {seed}", params.duration_s,
                                               Console(stderr=True), show_progress)
    m = built.mission
    grid = m.search.grid
    lo = np.asarray(grid.origin_m[:2], float)
    hi = lo + np.asarray(grid.shape[:2]) * grid.resolution_m
    ext = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
    maps = [("P_map at the start", m.P_initial, ext)]
    if m.P_found is not None:
        maps.append(("P_map when the intruder was found", m.P_found, ext))
    from uavgnc.io.mission_report import write_round_report  # matplotlib: 0.45 s, only when a report is written

    write_round_report(run_dir.path / "report.html", metrics, result.trace.arrays(),
                       [(0.0, "takeoff"), *((t.t_us * 1e-6, t.state) for t in m.transitions)], _world(built),
                       maps, m.robot_sightings, m.intruder_track)
    metrics = {"arena": spec.name, "seed": seed, **metrics, "run_dir": str(run_dir.path)}
    return session.write_metrics(metrics), session


def fly_scenario(s: Scenario, out: Path, show_progress: bool, scenario_input: str | None = None,
                 extra_inputs: dict[str, tuple[str, str]] | None = None) -> tuple[dict[str, Any], list[RunSession]]:
    """Fly the rounds of an ``ldc2021`` scenario (seeds base … base + rounds − 1); returns the summary and the
    rounds' sessions. A round stopped by a signal is the last one flown (the summary says so)."""
    from uavgnc.harness.ldc2021_referee import contest_score
    from uavgnc.harness.scenario_run import ldc2021_run_params, round_seeds

    params = ldc2021_run_params(s)
    results, sessions = [], []
    for seed in round_seeds(s):
        metrics, session = fly_round(s.arena, seed, params, out, show_progress, scenario_input, extra_inputs)
        results.append(metrics)
        sessions.append(session)
        if session.stopped_early:
            break
    total = contest_score([r["score"] for r in results]) if len(results) > 1 else results[0]["score"]
    best_max = sum(sorted((r["max_achievable"] for r in results), reverse=True)[:3])
    summary = {"scenario_name": s.name, "rounds": len(results), "contest_score": total,
               "contest_max_achievable": best_max, "stopped_early": sessions[-1].stopped_early,
               **({k: results[0][k] for k in SHEET_KEYS} if len(results) == 1 else {}),
               "round_results": [{k: r[k] for k in ("seed", *SHEET_KEYS, "run_dir")} for r in results]}
    return summary, sessions


def ldc2021_scenario(scenario: str | None, explicit: frozenset[str], options: dict[str, Any]) -> Scenario:
    """The scenario an ``ldc2021`` command flies: ``scenario`` (default: the built-in ``ldc2021``, then with every
    option applied) with the ``explicit`` options of ``options`` applied."""
    from uavgnc.harness.scenario_run import Ldc2021Rounds
    from uavgnc.io.scenario_yaml import ScenarioFileError, load_scenario

    try:
        base = load_scenario(scenario or "ldc2021")
    except ScenarioFileError as exc:
        raise InputError(str(exc)) from None
    if not isinstance(base.mission.params, Ldc2021Rounds):
        raise InputError(f"scenario {base.name!r}: mission.program is {base.mission.program!r}; mission ldc2021 "
                         "flies the ldc2021 program (uavgnc scenario run flies any)")
    given = set(options) if scenario is None else set(explicit) & set(options)
    mission_keys = {"duration": "duration_s", "rounds": "rounds", "takeoff_pad": "takeoff_pad", "reward": "reward",
                    "collaborative": "collaborative_ids"}
    params = dataclasses.replace(base.mission.params,
                                 **{mission_keys[k]: options[k] for k in given & set(mission_keys)})
    changes: dict[str, Any] = {"mission": dataclasses.replace(base.mission, params=params)}
    if "arena" in given:
        changes["arena"] = options["arena"]
    if "seed" in given:
        changes["seeds"] = dataclasses.replace(base.seeds, base=options["seed"])
    if "perception" in given:
        changes["sensors"] = dataclasses.replace(base.sensors, perception=options["perception"])
    try:
        return dataclasses.replace(base, **changes)
    except ValueError as exc:
        raise InputError(f"scenario {base.name!r}: {exc}") from None


def print_sheet(rounds: list[dict[str, Any]], console: Console) -> None:
    """Print the LDC 2021 score sheet, one row per round."""
    table = Table(title="LDC 2021 score sheet", box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)
    for col in ("seed", "score", "max", "landed", "pic s", "reward read", "crash", "batt", "loc cm", "RTF"):
        table.add_column(col, justify="right", no_wrap=True)
    for r in rounds:
        pic = r.get("picture_time_s")
        table.add_row(str(r["seed"]), str(r["score"]), str(r["max_achievable"]),
                      f"{r['landings_valid']}/{r['landings_attempted']}", "-" if pic is None else f"{pic:.0f}",
                      str(r.get("reward_read") or "-"), "yes" if r["crashed"] else "no",
                      f"{100 * r['battery_used']:.0f}%",
                      f"{100 * (r.get('loc_rmse_horizontal_m') or math.nan):.1f}", f"{r['real_time_factor']:.1f}")
    console.print(table)


def register(app: typer.Typer) -> None:
    """Add ``uavgnc mission ...`` to the command line."""
    mission_app = typer.Typer(no_args_is_help=True, help="Contest missions flown in the closed loop.")
    app.add_typer(mission_app, name="mission")

    @mission_app.command("ldc2021")
    def ldc2021(
        ctx: typer.Context,
        arena: Annotated[str, typer.Option(help="built-in arena name or a YAML arena file")] = "ldc2021",
        rounds: Annotated[int, typer.Option(help="rounds to fly (seeds S ... S+N-1); the best three count")] = 1,
        seed: Annotated[int, typer.Option(help="seed of the first round")] = 0,
        perception: Annotated[str, typer.Option(help="fast | rendered")] = "fast",
        duration: Annotated[float, typer.Option(help="longest simulated round [s] (rules: 1800)")] = 1800.0,
        takeoff_pad: Annotated[str | None, typer.Option(help="take-off pad name [default: drawn]")] = None,
        reward: Annotated[str | None, typer.Option(help="the reward string, one digit per pad [drawn]")] = None,
        collaborative: Annotated[str | None, typer.Option(help="the two collaborative ids, e.g. 21,24 [drawn]")]
        = None,
        out: Annotated[Path, typer.Option(help="folder that receives the run folders")] = Path("runs"),
        as_json: Annotated[bool, typer.Option("--json", help="print the result as one JSON object")] = False,
        scenario: Annotated[str | None, typer.Option(help="an ldc2021 scenario NAME|FILE whose values the options "
                                                          "given here override [default: ldc2021]")] = None,
        vo_model: Annotated[Path | None, typer.Option(help="the VO error model (vo_model.yaml of uavgnc vo-model "
                            "--out) of the simulated ZED and the marker KF [default: the scenario's]")] = None,
    ) -> None:
        """Fly LDC 2021 rounds: exploration, tracking, reward reading, sequence and vision landings."""
        if rounds < 1:
            raise fail(f"--rounds must be at least 1, got {rounds}")
        if perception not in ("fast", "rendered"):
            raise fail(f"--perception must be 'fast' or 'rendered', got {perception!r}")
        collab = None
        if collaborative is not None:
            try:
                collab = tuple(int(v) for v in collaborative.split(","))
            except ValueError:
                raise fail(f"--collaborative must be two integer ids like 21,24, got {collaborative!r}") from None
        from uavgnc.cli.run_session import check_duration, check_out_folder, check_seed, exit_code

        check_seed(seed)
        check_duration(duration)
        check_out_folder(out)
        explicit = explicit_options(ctx)
        options = {"arena": arena, "rounds": rounds, "seed": seed, "perception": perception, "duration": duration,
                   "takeoff_pad": takeoff_pad, "reward": reward, "collaborative": collab}
        from uavgnc.cli.vo_model_option import load_vo_model_option, vo_model_input, with_vo_model

        model = load_vo_model_option(vo_model)
        summary, sessions = fly_scenario(with_vo_model(ldc2021_scenario(scenario, explicit, options), model), out,
                                         not as_json, scenario, vo_model_input(vo_model))
        results = summary["round_results"]
        total = summary["contest_score"]
        if as_json:
            report("uavgnc mission ldc2021", summary, True)
        else:
            print_sheet(results, Console())
            Console().print(f"contest score {total} (best {min(3, len(results))} rounds); reports: "
                            + ", ".join(str(Path(r['run_dir']) / 'report.html') for r in results))
        if code := exit_code(sessions):
            raise typer.Exit(code)
