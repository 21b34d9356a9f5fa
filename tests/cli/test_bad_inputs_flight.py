"""Every flying command refuses bad input by the contract of ``_bad_input``: exit 2, one ``uavgnc: error:`` line
naming the option or file, no traceback, no run folder (issue 14). The bad files are written here byte by byte;
the table crosses each kind of bad value (empty, binary, truncated, wrong type, NaN/inf, huge, negative,
directory, missing, unreadable) with the options and files of ``sim``, ``mission``, ``scenario`` and ``vehicle``."""

import os

import pytest
from _bad_input import assert_refused

BAD_FILES = {
    "empty.yaml": b"",
    "binary.yaml": bytes(range(256)),
    "truncated.yaml": b"name: cut\nsize_m: [20, 10",
    "list.yaml": b"- 1\n- 2\n",
    "nosize.yaml": b"name: nosize\nboxes: []\n",
    "nan_size.yaml": b"name: x\nsize_m: [.nan, 10, 3]\n",
    "neg_size.yaml": b"name: x\nsize_m: [-20, 10, 3]\n",
    "string_size.yaml": b"name: x\nsize_m: big\n",
    "binary.csv": b"\x00\xff\xfe\x01" * 64,
    "letters.csv": b"1,2,3\na,b,c\n",
    "short.csv": b"1,2\n",
    "inf.csv": b"1,2,inf\n",
    "vo_no_z.yaml": b"axes:\n  x: {n_m_sqrt_s: 2e-4, k_m_per_sqrt_s: 9e-3, q_b_m2_per_s: 1e-6, t_b_s: 25}\n"
                    b"  y: {n_m_sqrt_s: 2e-4, k_m_per_sqrt_s: 9e-3, q_b_m2_per_s: 1e-6, t_b_s: 25}\n",
    "vo_neg_tb.yaml": b"axes:\n" + b"".join(b"  %s: {n_m_sqrt_s: 2e-4, k_m_per_sqrt_s: 9e-3, q_b_m2_per_s: 1e-6, "
                                            b"t_b_s: -1}\n" % a for a in (b"x", b"y", b"z")),
    "vo_unknown.yaml": b"axes: {}\ndrift: 3\n",
}


@pytest.fixture
def work(tmp_path):
    for name, data in BAD_FILES.items():
        (tmp_path / name).write_bytes(data)
    (tmp_path / "folder.yaml").mkdir()
    (tmp_path / "a_file").write_text("not a folder\n")
    locked = tmp_path / "locked.yaml"
    locked.write_text("name: x\n")
    locked.chmod(0)
    yield tmp_path
    locked.chmod(0o644)


FILE_KINDS = ["empty.yaml", "binary.yaml", "truncated.yaml", "list.yaml", "folder.yaml", "missing.yaml"]
if os.geteuid() != 0:  # root reads any file
    FILE_KINDS.append("locked.yaml")


@pytest.mark.parametrize("name", FILE_KINDS)
@pytest.mark.parametrize("command", [
    ["sim", "hover", "--duration", "1", "--arena"],
    ["sim", "hover", "--duration", "1", "--vehicle"],
    ["sim", "localization", "--duration", "1", "--arena"],
    ["sim", "localization", "--duration", "1", "--scenario"],
    ["mission", "ldc2021", "--duration", "1", "--arena"],
    ["mission", "ldc2021", "--duration", "1", "--scenario"],
    ["scenario", "run"],
    ["scenario", "show"],
    ["vehicle", "show"],
])
def test_bad_files_are_named(app, work, command, name):
    assert_refused(app, [*command, name, "--out", "runs"] if command[0] != "vehicle" and command[1] != "show"
                   else [*command, name], work, needle=name)


@pytest.mark.parametrize("name", ["nosize.yaml", "nan_size.yaml", "neg_size.yaml", "string_size.yaml"])
def test_bad_arena_fields_are_named(app, work, name):
    line = assert_refused(app, ["sim", "hover", "--duration", "1", "--arena", name, "--out", "runs"], work,
                          needle=name)
    assert "size_m" in line


@pytest.mark.parametrize(("args", "needle"), [
    # values of the wrong type, NaN, infinite, negative, huge
    (["sim", "hover", "--duration", "abc"], "--duration"),
    (["sim", "hover", "--duration", "nan"], "--duration"),
    (["sim", "hover", "--duration", "inf"], "--duration"),
    (["sim", "hover", "--duration", "-3"], "--duration"),
    (["sim", "hover", "--duration", "1e12"], "--duration"),
    (["sim", "hover", "--seed", "-1"], "--seed"),
    (["sim", "hover", "--seed", "1.5"], "--seed"),
    (["sim", "hover", "--altitude", "nan"], "--altitude"),
    (["sim", "hover", "--altitude", "-1"], "--altitude"),
    (["sim", "hover", "--altitude", "100"], "ceiling"),
    (["sim", "circle", "--angular-rate", "100"], "speed limit"),
    (["sim", "circle", "--angular-rate", "0"], "--angular-rate"),
    (["sim", "circle", "--angular-rate", "2.8"], "tilt limit"),
    (["sim", "hover", "--estimator", "kalman"], "kalman"),
    (["sim", "hover", "--vehicle", "f450"], "f450"),
    (["sim", "barrel-roll"], "barrel-roll"),
    (["sim"], "scenario"),
    (["sim", "hover", "--sed", "1"], "--sed"),
    # options the scenario does not use are refused, not ignored
    (["sim", "hover", "--waypoints", "0,0,1"], "--waypoints"),
    (["sim", "hover", "--tilt-max", "5"], "--tilt-max"),
    (["sim", "hover", "--scenario", "ldc2021"], "--scenario"),
    (["sim", "localization", "--sensors"], "--sensors"),
    (["sim", "localization", "--angular-rate", "1"], "--angular-rate"),
    (["sim", "localization", "--vehicle", "f450"], "f450"),
    (["sim", "localization", "--altitude", "-2"], "--altitude"),
    (["sim", "localization", "--seed", "-1"], "--seed"),
    (["sim", "localization", "--duration", "0"], "--duration"),
    (["sim", "trajectory", "--waypoints", "0,0,1", "--angular-rate", "1"], "--angular-rate"),
    # waypoints: files, numbers, the arena's free space, the vehicle's limits
    (["sim", "trajectory"], "--waypoints"),
    (["sim", "trajectory", "--waypoints", "binary.csv"], "binary.csv"),
    (["sim", "trajectory", "--waypoints", "letters.csv"], "line 2"),
    (["sim", "trajectory", "--waypoints", "short.csv"], "short.csv"),
    (["sim", "trajectory", "--waypoints", "inf.csv"], "inf.csv"),
    (["sim", "trajectory", "--waypoints", "missing.csv"], "missing.csv"),
    (["sim", "trajectory", "--waypoints", "folder.yaml"], "folder.yaml"),
    (["sim", "trajectory", "--waypoints", "-8.8,-0.8,1;-8.8,50,1"], "outside arena"),
    (["sim", "trajectory", "--waypoints", "-8.8,-0.8,1;-7,-0.8,-1"], "floor"),
    (["sim", "trajectory", "--waypoints", "-8.8,-0.8,1;-8.8,-0.8,4"], "ceiling"),
    (["sim", "trajectory", "--waypoints", "-8.8,-0.8,1;0,0,1"], "obstacle"),
    (["sim", "trajectory", "--waypoints", "-8.8,-0.8,1;-7,-0.8,1", "--speed", "1000"], "--speed"),
    (["sim", "trajectory", "--waypoints", "-8.8,-0.8,1;-7,-0.8,1", "--speed", "nan"], "--speed"),
    (["sim", "trajectory", "--waypoints", "-8.8,-0.8,1;-7,-0.8,1", "--tilt-max", "90"], "--tilt-max"),
    (["sim", "trajectory", "--waypoints", "-8.8,-0.8,1;-7,-0.8,1", "--estimator", "x"], "'x'"),
    # VO model files (issue 15)
    (["sim", "hover", "--sensors", "--vo-model", "missing.yaml"], "missing.yaml"),
    (["sim", "hover", "--sensors", "--vo-model", "binary.yaml"], "binary.yaml"),
    (["sim", "hover", "--sensors", "--vo-model", "vo_no_z.yaml"], "axes.z is required"),
    (["sim", "hover", "--sensors", "--vo-model", "vo_neg_tb.yaml"], "t_b_s"),
    (["sim", "localization", "--vo-model", "vo_unknown.yaml"], "unknown key 'drift'"),
    (["sim", "hover", "--vo-model", "vo_no_z.yaml"], "--sensors"),
    (["mission", "ldc2021", "--vo-model", "vo_no_z.yaml"], "axes.z"),
    # mission rounds
    (["mission", "ldc2021", "--rounds", "0"], "--rounds"),
    (["mission", "ldc2021", "--seed", "-1"], "--seed"),
    (["mission", "ldc2021", "--duration", "nan"], "--duration"),
    (["mission", "ldc2021", "--duration", "1e12"], "--duration"),
    (["mission", "ldc2021", "--perception", "magic"], "--perception"),
    (["mission", "ldc2021", "--takeoff-pad", "99"], "99"),
    (["mission", "ldc2021", "--reward", "abc"], "reward"),
    (["mission", "ldc2021", "--collaborative", "1"], "collaborative"),
    (["mission", "ldc2021", "--collaborative", "a,b"], "--collaborative"),
    (["mission", "ldc2021", "--scenario", "ldc-localization"], "ldc2021 program"),
    (["scenario", "run", "nowhere"], "nowhere"),
    (["scenario", "show", "nowhere"], "nowhere"),
    (["vehicle", "show", "nowhere"], "nowhere"),
])
def test_bad_options_and_impossible_requests(app, work, args, needle):
    assert_refused(app, [*args, "--out", "runs"] if "--out" not in args and args[:2] not in (
        ["scenario", "show"], ["vehicle", "show"]) and args != ["sim"] else args, work, needle=needle)


@pytest.mark.parametrize("command", [["sim", "hover", "--duration", "1"], ["mission", "ldc2021", "--duration", "1"],
                                     ["scenario", "run", "ldc-localization"]])
def test_out_naming_a_file_is_refused(app, work, command):
    assert_refused(app, [*command, "--out", "a_file"], work, needle="a_file")
    assert_refused(app, [*command, "--out", "a_file/below"], work, needle="a_file")
