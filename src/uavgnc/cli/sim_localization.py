"""``uavgnc sim localization``: the LDC localization flights (issue 7) from the command line.

The edition's stack, on EKF2 + drifting VO with perception in its geometric fast mode:

* ``--arena ldc2021`` (or ``ldc``, the same layout without the black wall, or any arena with known ArUco pads):
  the §4.3.2 marker-map KF, ROG-2, the mapping views of the known faces and the pads;
* ``--arena ldc2022``: the §4.4.2 hybrid localization (one ArUco pad + AMCL on the ZED2i point cloud) with the
  altimeter-compensated VO fed to EKF2, ROG-3, the mapping views at the flight altitude and the pad;
* ``--arena ldc2020``: the §4.2.2 EKF-SLAM on the known poles and the QR pads it meets, ROG-1.

Every run builds the OctoMap from the ZED point clouds at the localized pose and scores it against the true
arena. The run folder receives ``metrics.json``, ``log.mcap`` and ``map.bt``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rich.console import Console

from uavgnc.cli.errors import InputError
from uavgnc.cli.progress import run_with_progress
from uavgnc.harness.localization_run import (
    LocalizationRunParams,
    build_hybrid_run,
    build_marker_localization_run,
    build_slam_run,
    hybrid_metrics,
    localization_metrics,
    slam_metrics,
)
from uavgnc.io.arena_yaml import ArenaFileError, load_arena
from uavgnc.io.mcap_log import McapLogger
from uavgnc.io.run_folder import RunFolder
from uavgnc.mission.tour import TourParams

EDITION_VEHICLE = {"ldc2020": "rog1", "ldc2021": "rog2", "ldc": "rog2", "ldc2022": "rog3"}


#: arena name → (run builder, metrics) of that edition's stack; other arenas fly the marker-map KF
_STACKS: dict[str, tuple[Callable[..., Any], Callable[..., dict[str, Any]]]] = {
    "ldc2020": (build_slam_run, slam_metrics),
    "ldc2022": (build_hybrid_run, hybrid_metrics),
}


def run_localization(arena: str, vehicle: str | None, duration_s: float, seed: int, out: Path,
                     altitude: float | None = None, show_progress: bool = True) -> dict[str, object]:
    """Fly the localization tour and return its metrics (also written to the run folder)."""
    try:
        spec = load_arena(arena)
    except (ArenaFileError, ValueError, KeyError) as exc:
        raise InputError(str(exc).strip("'\"")) from None
    vehicle = vehicle or EDITION_VEHICLE.get(spec.name, "rog2")
    tour = TourParams(flight_time_s=duration_s, **({} if altitude is None else {"altitude_m": altitude}))
    params = LocalizationRunParams(vehicle=vehicle, duration_s=duration_s, seed=seed, tour=tour, mapping=True)
    build, score = _STACKS.get(spec.name, (build_marker_localization_run, localization_metrics))
    try:
        run = build(spec, params)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    run_dir = RunFolder.create(out, f"localization-{spec.name}")
    # Rejected readings are counted in the metrics; the per-reading warnings would flood the terminal.
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    with McapLogger(run_dir.log_mcap) as logger:
        run.loop.bus.add_recorder(logger.record)
        result = run_with_progress(run.run, f"localization · {spec.name}", duration_s, Console(stderr=True),
                                   show_progress)
    metrics: dict[str, object] = {"scenario": "localization", "arena": spec.name, "vehicle": vehicle, "seed": seed,
                                  "duration_s": result.simulated_s, "crashed": result.crashed,
                                  "real_time_factor": result.real_time_factor,
                                  **score(run, result), "run_dir": str(run_dir.path)}
    if run.flight.mapping is not None:
        run.flight.mapping.mapper.write_bt(run_dir.map_bt)  # opens in octovis
    run_dir.write_metrics(metrics)
    return metrics
