"""Load a scenario (a shipped one or your edited copy), shorten it if you like, run it and read the referee.

    .venv/bin/uavgnc scenario show ldc2021 > my_contest.yaml      # an editable copy of the built-in contest
    python examples/run_scenario.py my_contest.yaml --rounds 1

A scenario is data (arena, vehicle, sensors, estimator, localization, mission program and its parameters,
referee, base seed): ``io.scenario_yaml`` validates it, ``harness.scenario_run`` builds and flies it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json

from uavgnc.harness.scenario_run import Ldc2021Rounds, run_scenario
from uavgnc.io.arena_yaml import load_arena
from uavgnc.io.scenario_yaml import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="ldc2021", help="built-in scenario name or YAML file")
    ap.add_argument("--rounds", type=int, help="LDC 2021 rounds to fly instead of the scenario's")
    ap.add_argument("--duration", type=float, help="simulated seconds per flight instead of the scenario's")
    args = ap.parse_args()

    scenario = load_scenario(args.scenario)
    params = scenario.mission.params
    changes: dict[str, object] = {}
    if args.duration is not None:
        changes["duration_s"] = args.duration
    if args.rounds is not None and isinstance(params, Ldc2021Rounds):
        changes["rounds"] = args.rounds
    mission = dataclasses.replace(scenario.mission, params=dataclasses.replace(params, **changes))
    scenario = dataclasses.replace(scenario, mission=mission)

    result = run_scenario(scenario, load_arena(scenario.arena))
    for r in result.get("round_results", []):
        print(f"round seed {r['round']['seed']}: {r['score']} of {r['max_achievable']} points, "
              f"{r['landings_valid']}/{r['landings_attempted']} landings valid, crashed {r['crashed']}")
    summary = {k: v for k, v in result.items() if k != "round_results"}
    print(json.dumps(summary, default=str))


if __name__ == "__main__":
    main()
