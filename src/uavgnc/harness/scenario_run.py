"""Runs built from a scenario: the description of a run as data (DESIGN.md "Scenarios, vehicles and missions are
data"), and the builders that turn it into a closed loop.

A ``Scenario`` names the arena, the vehicle, the sensors, the estimator, the localization (by its ``method``,
never by the arena's name), the mission program with its parameters, the referee and the base seed. Files are
read and validated by ``io.scenario_yaml``; the types live here because the harness builds from them (a layer
never imports a higher one).

Programs:

* ``localization`` (``LocalizationFlight``): the localization flights of issue 7 (``harness.localization_run``)
  with the ``marker_map`` (§4.3.2), ``ekf_slam`` (§4.2.2) or ``hybrid`` (§4.4.2) localization, refereed by
  their localization (and map) figures;
* ``ldc2021`` (``Ldc2021Rounds``): LDC 2021 rounds (``harness.ldc2021_run``) on the marker-map localization,
  refereed by ``harness.ldc2021_referee``; round k flies seed ``seeds.base + k``.

Seeds: ``seeds.base`` is split by component name (``core.rng.component_rng``): ``actors`` and ``sensors`` (the
loop), ``amcl`` (the hybrid localization), ``round``, ``ptz_detector`` and ``reward_reader`` (an LDC 2021
round). Adding a component never changes another's stream.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from uavgnc.core.airframe import airframe_names
from uavgnc.core.params import check_positive, unit
from uavgnc.core.vo_model import VoErrorModel
from uavgnc.harness.estimation import ESTIMATORS, HEIGHT_SOURCES
from uavgnc.harness.ldc2021_referee import contest_score
from uavgnc.harness.ldc2021_round import RoundRules
from uavgnc.harness.ldc2021_run import Ldc2021RoundRun, Ldc2021RunParams, build_ldc2021_round
from uavgnc.harness.localization_run import (
    HybridFlightParams,
    LocalizationRun,
    LocalizationRunParams,
    MappingViewParams,
    build_hybrid_run,
    build_marker_localization_run,
    build_slam_run,
    default_hybrid_params,
    hybrid_metrics,
    localization_metrics,
    slam_metrics,
)
from uavgnc.harness.loop import RunResult
from uavgnc.harness.sensing import DETECTOR_KINDS
from uavgnc.mission.ldc2021 import Ldc2021Params
from uavgnc.mission.tour import TourParams
from uavgnc.nav.ekf_slam import EkfSlamParams
from uavgnc.nav.hybrid_localization import HybridLocalizerParams
from uavgnc.nav.marker_localization import MarkerLocalizerParams
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.spec_checks import SpecError

PERCEPTIONS = ("fast", "rendered")

LOCALIZATIONS: dict[str, type] = {"marker_map": MarkerLocalizerParams, "ekf_slam": EkfSlamParams,
                                  "hybrid": HybridLocalizerParams}
"""Localization method → the parameters of its filter (§4.3.2 marker-map KF, Algorithm 1, Algorithm 4)."""


@dataclass(frozen=True)
class SensorsChoice:
    """The sensor suite's settings (``harness.sensing.SensingParams``); the vehicle's file gives the sensors."""

    perception: str = unit("", "fast", "fast (geometric detections) or rendered (frames through OpenCV)")
    rendered_cameras: tuple[str, ...] | None = unit("", None, "rendered perception: the cameras rendered (None: "
                                                    "all; the others stay fast)")
    detectors: tuple[str, ...] | None = unit("", None, "detectors; None: those the localization needs")
    vo_model: VoErrorModel | None = field(default=None, metadata={"unit": "", "doc": (
        "the ZED's error model (a vo_model.yaml from uavgnc vo-model; None: §3.5.3), the simulated sensor's and "
        "the filters' alike")})
    vo_drift_scale: float = unit("", 1.0, "× the VO model's drift (Fig. 4.21 stress; the filters are told)")
    black_wall: bool | None = unit("", None, "the black wall's VO zone (§4.3.7); None: the arena's")
    point_cloud_rate_hz: float = unit("Hz", 2.0, "ZED clouds of a mapping flight")

    def __post_init__(self) -> None:
        if self.perception not in PERCEPTIONS:
            raise SpecError("sensors", "sensors.perception", f"must be one of {', '.join(PERCEPTIONS)}",
                            self.perception)
        bad = [d for d in self.detectors or () if d not in DETECTOR_KINDS]
        if bad:
            raise SpecError("sensors", "sensors.detectors", f"must be among {', '.join(DETECTOR_KINDS)}", bad[0])
        check_positive("sensors", vo_drift_scale=self.vo_drift_scale, point_cloud_rate_hz=self.point_cloud_rate_hz)


@dataclass(frozen=True)
class EstimatorChoice:
    """The flight controller's estimator (``harness.estimation``)."""

    name: str = unit("", "ekf2", "ekf2 (Appendix A) or ground-truth")
    height_source: str | None = unit("", "ev", "EKF2's height: ev (vision, §4.3.7), range or baro; None: vehicle's")

    def __post_init__(self) -> None:
        if self.name not in ESTIMATORS:
            raise SpecError("estimator", "estimator.name", f"must be one of {', '.join(ESTIMATORS)}", self.name)
        if self.height_source is not None and self.height_source not in HEIGHT_SOURCES:
            raise SpecError("estimator", "estimator.height_source", f"must be one of {', '.join(HEIGHT_SOURCES)}",
                            self.height_source)


@dataclass(frozen=True)
class LocalizationChoice:
    """The companion's localization: ``method`` and its filter's parameters (None: the flight's defaults)."""

    method: str = "marker_map"
    params: MarkerLocalizerParams | EkfSlamParams | HybridLocalizerParams | None = None

    def __post_init__(self) -> None:
        if self.method not in LOCALIZATIONS:
            raise SpecError("localization", "localization.method", f"must be one of {', '.join(LOCALIZATIONS)}",
                            self.method)
        if self.params is not None and not isinstance(self.params, LOCALIZATIONS[self.method]):
            raise SpecError("localization", "localization.params",
                            f"must be {LOCALIZATIONS[self.method].__name__} for {self.method}", self.params)


@dataclass(frozen=True)
class LocalizationFlight:
    """Mission program ``localization``: the tour of the pads, or with ``mapping`` the views of the known faces."""

    duration_s: float = unit("s", 600.0, "simulated flight (the tour lands after tour.flight_time_s)")
    mapping: bool = unit("", True, "build the OctoMap and fly the mapping views")
    tour: TourParams = field(default_factory=TourParams)
    mapping_views: MappingViewParams = field(default_factory=MappingViewParams)
    hybrid: HybridFlightParams = field(default_factory=HybridFlightParams)

    def __post_init__(self) -> None:
        check_positive("mission", duration_s=self.duration_s)


@dataclass(frozen=True)
class Ldc2021Rounds:
    """Mission program ``ldc2021``: rounds of the contest (None: the round's facts drawn from its seed)."""

    duration_s: float = unit("s", 1800.0, "longest round (rules: 30 min)")
    rounds: int = unit("", 1, "rounds flown, seeds base … base + rounds − 1; the best three count")
    takeoff_pad: str | None = None
    reward: str | None = None
    collaborative_ids: tuple[int, int] | None = None
    mission: Ldc2021Params = field(default_factory=Ldc2021Params)
    rules: RoundRules = field(default_factory=RoundRules)

    def __post_init__(self) -> None:
        check_positive("mission", duration_s=self.duration_s)
        if isinstance(self.rounds, bool) or not isinstance(self.rounds, int) or self.rounds < 1:
            raise SpecError("mission", "mission.rounds", "must be an integer >= 1", self.rounds)


PROGRAMS: dict[str, type] = {"localization": LocalizationFlight, "ldc2021": Ldc2021Rounds}
"""Mission program → its parameters."""

REFEREES: dict[str, str] = {"localization": "localization", "ldc2021": "ldc2021"}
"""Mission program → the referee that scores it (the localization figures; the LDC 2021 rules of ARENAS.md)."""


@dataclass(frozen=True)
class MissionChoice:
    """The mission program and its parameters."""

    program: str = "localization"
    params: LocalizationFlight | Ldc2021Rounds = field(default_factory=LocalizationFlight)

    def __post_init__(self) -> None:
        if self.program not in PROGRAMS:
            raise SpecError("mission", "mission.program", f"must be one of {', '.join(PROGRAMS)}", self.program)
        if not isinstance(self.params, PROGRAMS[self.program]):
            raise SpecError("mission", "mission", f"parameters must be {PROGRAMS[self.program].__name__}",
                            self.params)


@dataclass(frozen=True)
class SeedChoice:
    """The scenario's base seed; components draw streams keyed by their names (module docstring)."""

    base: int = unit("", 0, "base seed (non-negative integer)")

    def __post_init__(self) -> None:
        if isinstance(self.base, bool) or not isinstance(self.base, int) or self.base < 0:
            raise SpecError("seeds", "seeds.base", "must be a non-negative integer", self.base)


@dataclass(frozen=True)
class Scenario:
    """One run described as data (module docstring); ``arena`` is a built-in arena name or a file path."""

    name: str
    arena: str
    vehicle: str = "rog2"
    description: str = ""
    sensors: SensorsChoice = field(default_factory=SensorsChoice)
    estimator: EstimatorChoice = field(default_factory=EstimatorChoice)
    localization: LocalizationChoice = field(default_factory=LocalizationChoice)
    mission: MissionChoice = field(default_factory=MissionChoice)
    referee: str = "localization"
    seeds: SeedChoice = field(default_factory=SeedChoice)

    def __post_init__(self) -> None:
        for key in ("name", "arena"):
            v = getattr(self, key)
            if not isinstance(v, str) or not v:
                raise SpecError("scenario", key, "must be a non-empty string", v)
        if self.vehicle not in airframe_names():
            raise SpecError("scenario", "vehicle", f"must be one of {', '.join(airframe_names())}", self.vehicle)
        program = self.mission.program
        if self.referee != REFEREES[program]:
            raise SpecError("scenario", "referee", f"must be {REFEREES[program]!r} for mission program {program}",
                            self.referee)
        if program == "ldc2021":
            self._check_ldc2021()

    def _check_ldc2021(self) -> None:
        """``harness.ldc2021_run`` flies ROG-2's stack as built: only what it takes as parameters may change."""
        fixed = ((self.localization, LocalizationChoice(), "localization",
                  "the ldc2021 program flies the marker-map localization with its default parameters"),
                 (self.estimator, EstimatorChoice(), "estimator", "the ldc2021 program flies EKF2 on vision height"),
                 (dataclasses.replace(self.sensors, perception="fast", rendered_cameras=None), SensorsChoice(),
                  "sensors", "the ldc2021 program sets only sensors.perception and sensors.rendered_cameras"))
        for value, default, key, reason in fixed:
            if value != default:
                diff = next(f.name for f in dataclasses.fields(default) if getattr(value, f.name) !=
                            getattr(default, f.name))
                raise SpecError("scenario", f"{key}.{diff}", f"is fixed ({reason})", getattr(value, diff))


_DRIFT_FIELDS = ("drift_psd_xy", "drift_psd_z", "drift_psd_yaw")


def localization_run_params(s: Scenario) -> LocalizationRunParams:
    """The ``LocalizationRunParams`` of a ``localization`` scenario."""
    flight = s.mission.params
    if not isinstance(flight, LocalizationFlight):
        raise ValueError(f"scenario {s.name!r}: mission program {s.mission.program} is not a localization flight")
    loc = s.localization
    extra: dict[str, object] = {}
    if loc.method == "marker_map" and loc.params is not None:
        default = MarkerLocalizerParams(estimate_yaw=True)
        own_psds = any(getattr(loc.params, f) != getattr(default, f) for f in _DRIFT_FIELDS)
        extra = {"localizer": loc.params, "drift_from_model": not own_psds}  # PSDs given in the file are kept
    return LocalizationRunParams(
        vehicle=s.vehicle, duration_s=flight.duration_s, seed=s.seeds.base, tour=flight.tour,
        black_wall=s.sensors.black_wall, vo_drift_scale=s.sensors.vo_drift_scale, mapping=flight.mapping,
        vo_model=s.sensors.vo_model or VoErrorModel(),
        detectors=s.sensors.detectors, perception=s.sensors.perception,
        rendered_cameras=s.sensors.rendered_cameras, point_cloud_rate_hz=s.sensors.point_cloud_rate_hz,
        estimator=s.estimator.name, ekf2_height_source=s.estimator.height_source,
        mapping_views=flight.mapping_views, hybrid=flight.hybrid, **extra)


def default_localization_params(s: Scenario) -> MarkerLocalizerParams | EkfSlamParams | HybridLocalizerParams:
    """The filter parameters a ``localization`` scenario flies when it sets none (``LocalizationChoice.params``
    None): the marker-map KF with the heading drift, Algorithm 1's, Algorithm 4's derived from the flight."""
    if s.mission.program != "localization":
        return MarkerLocalizerParams(estimate_yaw=True) if s.localization.method == "marker_map" else \
            LOCALIZATIONS[s.localization.method]()
    p = localization_run_params(dataclasses.replace(s, localization=LocalizationChoice(s.localization.method)))
    return {"marker_map": lambda: p.localizer, "ekf_slam": EkfSlamParams,
            "hybrid": lambda: default_hybrid_params(p)}[s.localization.method]()


Metrics = Callable[[Any, RunResult], dict[str, float | int]]


def build_localization_flight(s: Scenario, arena: ArenaSpec) -> tuple[LocalizationRun, Metrics]:
    """The localization flight of scenario ``s`` over ``arena`` (loaded from ``s.arena``), and its referee."""
    p = localization_run_params(s)
    loc = s.localization
    if loc.method == "ekf_slam":
        return build_slam_run(arena, p, slam_params=loc.params), slam_metrics  # type: ignore[arg-type]
    if loc.method == "hybrid":
        return build_hybrid_run(arena, p, hybrid_params=loc.params), hybrid_metrics  # type: ignore[arg-type]
    return build_marker_localization_run(arena, p), localization_metrics


def ldc2021_run_params(s: Scenario) -> Ldc2021RunParams:
    """The ``Ldc2021RunParams`` of an ``ldc2021`` scenario."""
    r = s.mission.params
    if not isinstance(r, Ldc2021Rounds):
        raise ValueError(f"scenario {s.name!r}: mission program {s.mission.program} is not ldc2021")
    return Ldc2021RunParams(vehicle=s.vehicle, duration_s=r.duration_s, perception=s.sensors.perception,
                            rendered_cameras=s.sensors.rendered_cameras,
                            mission=r.mission, rules=r.rules, takeoff_pad=r.takeoff_pad, reward=r.reward,
                            collaborative_ids=r.collaborative_ids, vo_model=s.sensors.vo_model or VoErrorModel(),
                            vo_drift_scale=s.sensors.vo_drift_scale)


def round_seeds(s: Scenario) -> tuple[int, ...]:
    """The seeds of an ``ldc2021`` scenario's rounds: base … base + rounds − 1."""
    r = s.mission.params
    n = r.rounds if isinstance(r, Ldc2021Rounds) else 1
    return tuple(s.seeds.base + k for k in range(n))


def build_round(s: Scenario, arena: ArenaSpec, seed: int) -> Ldc2021RoundRun:
    """Round ``seed`` of an ``ldc2021`` scenario (``harness.ldc2021_run.build_ldc2021_round``)."""
    return build_ldc2021_round(arena, seed, ldc2021_run_params(s))


def run_scenario(s: Scenario, arena: ArenaSpec,
                 progress: Callable[[float, float], None] | None = None) -> dict[str, Any]:
    """Fly scenario ``s`` over ``arena`` and return the referee's figures: a localization flight's metrics, or an
    LDC 2021 scenario's rounds (``round_results``) with the contest score (best three)."""
    if s.mission.program == "localization":
        run, score = build_localization_flight(s, arena)
        result = run.run(progress=progress)
        return {"crashed": result.crashed, "duration_s": result.simulated_s,
                "real_time_factor": result.real_time_factor, **score(run, result)}
    rounds = [build_round(s, arena, seed).fly(progress)[2] for seed in round_seeds(s)]
    scores = [r["score"] for r in rounds]
    return {"rounds": len(rounds), "contest_score": contest_score(scores) if len(scores) > 1 else scores[0],
            "round_results": rounds}
