"""``uavgnc vehicle list/show`` and ``--vehicle FILE``: JSON listing, show > file > fly, bad files exit 2."""

import json

import yaml
from typer.testing import CliRunner

from uavgnc.cli.main import app


class _Proc:
    """The parts of a finished command the tests read (in-process: one import of the CLI for the file)."""

    def __init__(self, result):
        self.returncode, self.stdout, self.stderr = result.exit_code, result.stdout, result.stderr


def uavgnc(*args):
    return _Proc(CliRunner().invoke(app, [str(a) for a in args]))


def test_vehicle_list_names_the_five_airframes_with_their_tables():
    proc = uavgnc("vehicle", "list", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)["vehicles"]
    assert list(rows) == ["rog1", "rog2", "rog3", "antx", "carrier1"]
    # Tables 2.4 and 2.7: ROG-2 3.03 kg, 8 rotors, 20 min on 4S 16 Ah; ANT-X 0.3 kg, 4 rotors, 6.5 min on 3S
    assert rows["rog2"] == {**rows["rog2"], "takeoff_mass_kg": 3.03, "rotors": 8, "pack": "4S 16 Ah",
                            "hover_endurance_min": 20.0}
    assert (rows["antx"]["rotors"], rows["antx"]["hover_endurance_min"]) == (4, 6.5)
    text = uavgnc("vehicle", "list").stdout
    assert all(name in text for name in rows)


def test_show_gives_an_editable_copy_that_flies(tmp_path):
    proc = uavgnc("vehicle", "show", "rog2")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("# ROG-2 (thesis Table 2.4)")  # the shipped file, comments included
    data = yaml.safe_load(proc.stdout)
    data.update(name="mine", takeoff_mass_kg=3.4)
    mine = tmp_path / "mine.yaml"
    mine.write_text(yaml.safe_dump(data))
    shown = uavgnc("vehicle", "show", str(mine))
    assert shown.returncode == 0 and yaml.safe_load(shown.stdout)["takeoff_mass_kg"] == 3.4
    flown = uavgnc("sim", "hover", "--vehicle", str(mine), "--duration", "4", "--out", str(tmp_path), "--json")
    assert flown.returncode == 0, flown.stderr
    metrics = json.loads(flown.stdout)
    assert metrics["vehicle"] == "mine" and metrics["crashed"] is False


def test_a_bad_vehicle_file_is_one_error_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(uavgnc("vehicle", "show", "antx").stdout.replace("max_thrust_n: 2.5", "max_thrust_n: -2.5"))
    for args in (("vehicle", "show", str(bad)), ("sim", "hover", "--vehicle", str(bad), "--out", str(tmp_path)),
                 ("sim", "trajectory", "--vehicle", str(bad), "--waypoints", "0,0,1", "--out", str(tmp_path))):
        proc = uavgnc(*args)
        assert proc.returncode == 2, args
        assert proc.stderr == f"uavgnc: error: {bad}: rotors.max_thrust_n must be > 0, got -2.5\n", proc.stderr
    proc = uavgnc("vehicle", "show", "quadzilla")
    assert proc.returncode == 2 and proc.stderr.startswith("uavgnc: error: unknown vehicle 'quadzilla'")
