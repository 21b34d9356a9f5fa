"""``uavgnc mission ldc2021`` on bad input (issue 12): one ``uavgnc: error:`` line naming the field, exit 2,
before anything is flown or written."""

import subprocess
import sys

import pytest

LDC2021_PAD_INSIDE_A_BOX = """\
base: ldc2021
name: pad-in-a-box
pads:
  - {name: "1", center_xy: [-8.8, -0.8], marker: "aruco:1"}
  - {name: "2", center_xy: [-7.0, 2.0], marker: "aruco:2"}
"""  # (-7, 2) is the centre of box b1 (2 x 2 m, 1.5 m high) and the pad lies on the floor: under the box


def uavgnc(*args, cwd):
    return subprocess.run([sys.executable, "-m", "uavgnc.cli.main", "mission", "ldc2021", *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.mark.parametrize(("args", "names"), [
    (("--takeoff-pad", "11"), ("takeoff_pad", "11")),
    (("--reward", "123456789"), ("reward", "123456789")),
    (("--collaborative", "20,27"), ("collaborative_ids", "20")),
    (("--collaborative", "21"), ("collaborative",)),
    (("--perception", "photoreal"), ("--perception", "photoreal")),
])
def test_bad_round_facts_are_one_error_line_naming_the_field(tmp_path, args, names):
    proc = uavgnc(*args, "--out", str(tmp_path / "runs"), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("uavgnc: error:"), proc.stderr
    for name in names:
        assert name in lines[0], lines[0]
    assert not (tmp_path / "runs").exists()  # nothing flown, nothing written


def test_an_arena_file_with_a_pad_inside_a_box_is_refused(tmp_path):
    arena = tmp_path / "bad_arena.yaml"
    arena.write_text(LDC2021_PAD_INSIDE_A_BOX)
    proc = uavgnc("--arena", str(arena), "--out", str(tmp_path / "runs"), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("uavgnc: error:"), proc.stderr
    assert "bad_arena.yaml" in lines[0] and "pads[1]" in lines[0] and "box" in lines[0], lines[0]
    assert not (tmp_path / "runs").exists()
