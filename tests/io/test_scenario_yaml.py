"""Scenario files (``io.scenario_yaml``): shipped files validate and round-trip, bad fields are named."""

import dataclasses

import pytest

from uavgnc.harness.scenario_run import LocalizationFlight, build_localization_flight, default_localization_params
from uavgnc.io.arena_yaml import load_arena
from uavgnc.io.scenario_yaml import ScenarioFileError, dump_scenario, list_scenarios, load_scenario


@pytest.mark.parametrize("name", list_scenarios())
def test_every_shipped_scenario_validates_and_its_dump_loads_back_equal(name, tmp_path):
    s = load_scenario(name)
    path = tmp_path / "copy.yaml"
    path.write_text(dump_scenario(s))
    assert load_scenario(path) == s


def test_the_shipped_flights_are_the_editions_and_the_contest():
    by_method = {n: (load_scenario(n).localization.method, load_scenario(n).vehicle) for n in list_scenarios()}
    assert by_method["ldc2020-localization"] == ("ekf_slam", "rog1")
    assert by_method["ldc2022-localization"] == ("hybrid", "rog3")
    assert by_method["ldc2021-localization"] == ("marker_map", "rog2")
    assert load_scenario("ldc2021").mission.program == "ldc2021" and load_scenario("ldc2021").referee == "ldc2021"


def test_edits_apply_and_derived_defaults_follow_the_flight(tmp_path):
    """Algorithm 4's scan band is the tour altitude ± 0.3 m unless the file sets it: at 2.0 m, (1.7, 2.3)."""
    path = tmp_path / "s.yaml"
    path.write_text("name: s\narena: ldc2022\nvehicle: rog3\nlocalization: {method: hybrid, scan: {n_beams: 30}}\n"
                    "mission: {program: localization, duration_s: 20, tour: {altitude_m: 2.0}}\nseeds: {base: 4}\n")
    s = load_scenario(path)
    assert isinstance(s.mission.params, LocalizationFlight) and s.mission.params.duration_s == 20.0
    assert s.localization.params.scan.n_beams == 30
    assert s.localization.params.scan.z_band_m == pytest.approx((1.7, 2.3))
    assert default_localization_params(s).scan.z_band_m == pytest.approx((1.7, 2.3)) and s.seeds.base == 4


def test_the_localization_comes_from_the_field_not_from_the_arena_name():
    s = dataclasses.replace(load_scenario("ldc2022-localization"), localization=dataclasses.replace(
        load_scenario("ldc2021-localization").localization), vehicle="rog2")
    run, _ = build_localization_flight(s, load_arena(s.arena))
    assert run.localizer is not None and not hasattr(run, "hybrid")  # the marker-map KF over the 2022 arena


@pytest.mark.parametrize(("text", "field", "value"), [
    ("mission: {program: localization, tour: {altitude_m: -1.0}}", "altitude_m", "-1.0"),
    ("localization: {method: amcl2}", "localization.method", "'amcl2'"),
    ("seeds: {base: x}", "seeds.base", "'x'"),
    ("mission: {program: localization, tour: {altitud_m: 1.0}}", "mission.tour", "'altitud_m'"),
    ("referee: ldc2021", "referee", "'ldc2021'"),
])
def test_a_bad_field_names_the_file_the_field_and_the_value(tmp_path, text, field, value):
    path = tmp_path / "bad.yaml"
    path.write_text(f"name: bad\narena: ldc2021\n{text}\n")
    with pytest.raises(ScenarioFileError) as err:
        load_scenario(path)
    message = str(err.value)
    assert str(path) in message and field in message and value in message, message


def test_a_scenario_flies_a_vo_model_file_or_an_inline_model(tmp_path):
    """``sensors.vo_model`` (issue 15): a ``vo_model.yaml`` next to the scenario, or the model inline (the dump
    writes it inline, so a dumped scenario carries its model); the sensor and the filters both get it."""
    from uavgnc.core.vo_model import AxisErrorModel, VoErrorModel
    from uavgnc.harness.localization_run import drift_psds
    from uavgnc.harness.scenario_run import localization_run_params
    from uavgnc.io.vo_model_yaml import write_vo_model

    axis = AxisErrorModel(k_m_per_sqrt_s=0.02)
    model = VoErrorModel(axis, axis, axis, source="a fit")
    (tmp_path / "models").mkdir()
    write_vo_model(model, tmp_path / "models" / "vo_model.yaml")
    (tmp_path / "s.yaml").write_text("name: mine\narena: ldc2021\nsensors: {vo_model: models/vo_model.yaml}\n")
    s = load_scenario(tmp_path / "s.yaml")
    assert s.sensors.vo_model == model
    p = localization_run_params(s)
    assert p.effective_vo_model == model
    # the filter is told: the matched PSD grows as K² (0.02² against the thesis' 8.59e-5)
    default = drift_psds(dataclasses.replace(p, vo_model=VoErrorModel()))
    assert drift_psds(p)[0] / default[0] == pytest.approx(0.02**2 / 8.59e-5, rel=0.01)
    (tmp_path / "dumped.yaml").write_text(dump_scenario(s))
    assert load_scenario(tmp_path / "dumped.yaml").sensors.vo_model == model
    (tmp_path / "bad.yaml").write_text("name: bad\narena: ldc2021\nsensors: {vo_model: {axes: {x: {}}}}\n")
    with pytest.raises(ScenarioFileError, match=r"sensors\.vo_model: axes\.x\.n_m_sqrt_s is required"):
        load_scenario(tmp_path / "bad.yaml")
    (tmp_path / "gone.yaml").write_text("name: gone\narena: ldc2021\nsensors: {vo_model: nowhere.yaml}\n")
    with pytest.raises(ScenarioFileError, match=r"cannot read VO model file .*nowhere\.yaml"):
        load_scenario(tmp_path / "gone.yaml")


def test_drift_psds_set_in_a_scenario_are_kept_not_replaced_by_the_model(tmp_path):
    """A marker-map scenario that sets the KF's drift PSD flies with it (never silently replaced); without it
    the PSDs come from the VO model."""
    from uavgnc.harness.localization_run import model_drift_localizer
    from uavgnc.harness.scenario_run import localization_run_params

    (tmp_path / "own.yaml").write_text("name: own\narena: ldc2021\nlocalization: {method: marker_map, "
                                       "drift_psd_xy: 0.004}\nmission: {program: localization}\n")
    own = model_drift_localizer(localization_run_params(load_scenario(tmp_path / "own.yaml")))
    assert own.drift_psd_xy == 0.004
    (tmp_path / "model.yaml").write_text("name: model\narena: ldc2021\nlocalization: {method: marker_map}\n"
                                         "mission: {program: localization}\n")
    model = model_drift_localizer(localization_run_params(load_scenario(tmp_path / "model.yaml")))
    assert model.drift_psd_xy == pytest.approx(7.73e-4, rel=0.01)  # 8.59e-5 × 3.0² (0.5 m/s, 1.5 m) + the GM share
