"""``uavgnc scenario list | show | run`` and ``--scenario``: a built-in scenario copied, edited and flown."""

import json
from pathlib import Path

from typer.testing import CliRunner

from uavgnc.cli.main import app
from uavgnc.cli.mission import ldc2021_scenario
from uavgnc.cli.sim_localization import localization_scenario
from uavgnc.io.scenario_yaml import list_scenarios, load_scenario


class _Proc:
    """The parts of a finished command the tests read (in-process: one import of the CLI for the file)."""

    def __init__(self, result):
        self.returncode, self.stdout, self.stderr = result.exit_code, result.stdout, result.stderr


def uavgnc(*args):
    return _Proc(CliRunner().invoke(app, [str(a) for a in args]))


def test_list_and_show_give_the_shipped_files():
    listed = json.loads(uavgnc("scenario", "list", "--json").stdout)["scenarios"]
    assert set(listed) == set(list_scenarios()) and listed["ldc2022-localization"]["localization"] == "hybrid"
    shown = uavgnc("scenario", "show", "ldc2020-localization")
    assert shown.returncode == 0 and "method: ekf_slam" in shown.stdout


def test_a_shown_scenario_edited_to_eight_seconds_flies(tmp_path):
    copy = tmp_path / "my.yaml"
    text = uavgnc("scenario", "show", "ldc2021-localization").stdout
    copy.write_text(text.replace("duration_s: 600", "duration_s: 8").replace("mapping: true", "mapping: false"))
    assert load_scenario(copy) != load_scenario("ldc2021-localization")
    proc = uavgnc("scenario", "run", str(copy), "--out", str(tmp_path / "runs"), "--json")
    assert proc.returncode == 0, proc.stderr
    m = json.loads(proc.stdout)
    assert m["scenario_name"] == "ldc2021-localization" and m["localization"] == "marker_map"
    assert m["duration_s"] == 8.0 and m["crashed"] is False and m["vehicle"] == "rog2"
    assert json.loads((Path(m["run_dir"]) / "metrics.json").read_text())["seed"] == 0


def test_a_bad_scenario_file_is_one_error_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\narena: ldc2021\nmission: {program: localization, tour: {altitude_m: -1}}\n")
    for args in (("scenario", "run", str(bad)), ("sim", "localization", "--scenario", str(bad)),
                 ("mission", "ldc2021", "--scenario", str(bad))):
        proc = uavgnc(*args, "--out", str(tmp_path / "runs"))
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and lines[0].startswith("uavgnc: error:"), proc.stderr
        assert str(bad) in lines[0] and "altitude_m" in lines[0] and "-1" in lines[0]
    assert not (tmp_path / "runs").exists()


def test_a_scenario_sets_defaults_that_the_options_given_override():
    options = {"arena": "ldc2021", "rounds": 2, "seed": 7, "perception": "fast", "duration": 60.0,
               "takeoff_pad": None, "reward": None, "collaborative": None}
    s = ldc2021_scenario("ldc2021", frozenset({"rounds", "seed"}), options)
    assert (s.mission.params.rounds, s.seeds.base, s.mission.params.duration_s) == (2, 7, 1800.0)
    assert ldc2021_scenario(None, frozenset(), options).mission.params.duration_s == 60.0  # no scenario: all
    loc = localization_scenario("ldc2021", None, 12.0, 3, scenario="ldc2022-localization",
                                explicit=frozenset({"duration"}))
    assert (loc.arena, loc.vehicle, loc.localization.method, loc.seeds.base) == ("ldc2022", "rog3", "hybrid", 0)
    assert loc.mission.params.duration_s == 12.0 == loc.mission.params.tour.flight_time_s
    # without --scenario: the arena's built-in scenario (the field, not code, names the localization)
    assert localization_scenario("ldc2020", None, 12.0, 3, explicit=frozenset()).localization.method == "ekf_slam"
    fallback = localization_scenario("flyart", None, 12.0, 3, explicit=frozenset())
    assert (fallback.arena, fallback.localization.method, fallback.seeds.base) == ("flyart", "marker_map", 3)
