"""Speed of whole missions (issue 13): real-time factors next to their goals, the cost of logging, start-up.

On one core (the process pins itself), fast perception, seeds fixed:

* ``ldc2021_round``: one LDC 2021 round (seed 0, ``--duration`` simulated seconds) with everything in the loop
  (EKF2, marker-map KF, Algorithm 2, the ground station's PTZ, the reward camera), without and with the MCAP log
  of every topic; goal ≥ 20× with MCAP, logging ≤ 10 % of the loop;
* ``localization_ldc2021``: ``uavgnc sim localization --arena ldc2021`` (its built-in scenario) without and
  with MCAP; goal ≥ 20× with MCAP, logging ≤ 10 %;
* ``startup_s``: a fresh ``python -c "import uavgnc.cli.main"``; ``first_run_s``: a whole short process
  (``uavgnc sim hover --duration 0.2``, imports and cached numba included) start to exit; goal ≤ 1.5 s;
* ``--profile``: where a round's loop time goes (cProfile, cumulative seconds of the loop's stages).

Usage: ``python benchmarks/mission_speed.py [--duration 60] [--repeat 1] [--profile] [--json]``.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import logging
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from uavgnc.harness.ldc2021_run import Ldc2021RunParams, build_ldc2021_round
from uavgnc.harness.scenario_run import build_localization_flight
from uavgnc.io.arena_yaml import load_arena
from uavgnc.io.mcap_log import McapLogger
from uavgnc.io.scenario_yaml import load_scenario

GOALS = {"ldc2021_round_mcap_rtf": (">=", 20.0), "localization_ldc2021_mcap_rtf": (">=", 20.0),
         "logging_share": ("<=", 0.10), "localization_logging_share": ("<=", 0.10), "startup_s": ("<=", 1.5),
         "first_run_s": ("<=", 1.5)}
STAGES = ("_advance_physics", "_sensor_step", "_fcu_step", "_companion_step", "record")


def round_rtf(duration_s: float, log: bool, profile: bool = False) -> tuple[float, dict[str, float]]:
    """RTF of LDC 2021 round 0 over ``duration_s`` (wall time of the loop, closing the log included)."""
    built = build_ldc2021_round(load_arena("ldc2021"), 0, Ldc2021RunParams(duration_s=duration_s))
    prof = cProfile.Profile() if profile else None
    with tempfile.TemporaryDirectory() as tmp:
        logger = McapLogger(Path(tmp) / "log.mcap") if log else None
        if logger is not None:
            built.run.loop.bus.add_recorder(logger.record)
        t0 = time.perf_counter()
        if prof is not None:
            prof.enable()
        result, _, _ = built.fly()
        if logger is not None:
            logger.close()
        if prof is not None:
            prof.disable()
        wall = time.perf_counter() - t0
    stages: dict[str, float] = {}
    if prof is not None:
        for (_, _, name), (_, _, _, cum, _) in pstats.Stats(prof).stats.items():  # type: ignore[attr-defined]
            if name in STAGES:
                stages[name] = stages.get(name, 0.0) + cum
        stages["loop_total"] = wall
    return result.simulated_s / wall, stages


def localization_rtf(duration_s: float, log: bool = True) -> float:
    """RTF of the ldc2021 localization flight (its built-in scenario), with or without the MCAP log (closing
    it included)."""
    s = load_scenario("ldc2021-localization")
    s = dataclasses.replace(s, mission=dataclasses.replace(
        s.mission, params=dataclasses.replace(s.mission.params, duration_s=duration_s)))
    run, _ = build_localization_flight(s, load_arena(s.arena))
    with tempfile.TemporaryDirectory() as tmp:
        logger = McapLogger(Path(tmp) / "log.mcap") if log else None
        if logger is not None:
            run.loop.bus.add_recorder(logger.record)
        t0 = time.perf_counter()
        result = run.run()
        if logger is not None:
            logger.close()
        return result.simulated_s / (time.perf_counter() - t0)


def startup_s() -> float:
    """Wall time of a fresh interpreter importing the command line (best of three)."""
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import uavgnc.cli.main"], check=True)
        best = min(best, time.perf_counter() - t0)
    return best


def first_run_s() -> float:
    """Wall time of a fresh ``uavgnc sim hover --duration 0.2 --json`` process, start to exit (best of three)."""
    best = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "uavgnc.cli.main", "sim", "hover", "--duration", "0.2", "--json",
                            "--out", tmp], check=True, stdout=subprocess.DEVNULL)
            best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=1, help="runs per figure (the best is kept)")
    ap.add_argument("--profile", action="store_true", help="also print where the round's loop time goes")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    n, d = args.repeat, args.duration
    plain = max(round_rtf(d, log=False)[0] for _ in range(n))
    logged = max(round_rtf(d, log=True)[0] for _ in range(n))
    loc_plain = max(localization_rtf(d, log=False) for _ in range(n))
    loc_logged = max(localization_rtf(d, log=True) for _ in range(n))
    figures = {"ldc2021_round_rtf": plain, "ldc2021_round_mcap_rtf": logged,
               "logging_share": 1.0 - logged / plain,  # share of the logged loop's time spent logging
               "localization_ldc2021_rtf": loc_plain, "localization_ldc2021_mcap_rtf": loc_logged,
               "localization_logging_share": 1.0 - loc_logged / loc_plain,
               "startup_s": startup_s(), "first_run_s": first_run_s()}
    stages = round_rtf(args.duration, log=True, profile=True)[1] if args.profile else {}
    if args.json:
        print(json.dumps({**figures, "profile_s": stages}))
        return
    print(f"{'figure':34s} {'value':>9s}   goal")
    for key, value in figures.items():
        op, goal = GOALS.get(key, ("", None))
        met = "" if goal is None else ("met" if (value >= goal if op == ">=" else value <= goal) else "NOT met")
        print(f"{key:34s} {value:9.3f}   {op} {goal if goal is not None else ''} {met}")
    if stages:
        total = stages["loop_total"]
        print(f"\nwhere a logged round's {total:.1f} s go (cumulative, profiled):")
        for name in STAGES:
            print(f"  {name:20s} {stages.get(name, 0.0):7.2f} s  {100 * stages.get(name, 0.0) / total:5.1f} %")


if __name__ == "__main__":
    main()
