"""Arena specs and files: built-ins compile in MuJoCo with the ARENAS.md layout; bad files name file+field+value."""

import mujoco
import numpy as np
import pytest

from uavgnc.harness.sensing import SensingParams, SensorRig
from uavgnc.io.arena_yaml import ArenaFileError, builtin_arena_names, builtin_base, load_arena
from uavgnc.sim.arena import ArenaSpec, BoxObstacle, Pad
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.mjcf import build_mjcf
from uavgnc.sim.vehicles import vehicle_spec


def _model(arena, vehicle="rog2"):
    return mujoco.MjModel.from_xml_string(build_mjcf(arena, vehicle_spec(vehicle)))


def _geom(model, name):
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    assert gid >= 0, f"no geom {name}"
    return gid


def test_builtin_names():
    assert set(builtin_arena_names()) >= {"ldc", "ldc2020", "ldc2021", "ldc2022", "flyart"}


@pytest.mark.parametrize("name", builtin_arena_names())
def test_every_builtin_arena_compiles_with_its_boxes_nets_and_pads(name):
    arena = load_arena(name)
    model = _model(arena)
    assert model.opt.timestep == pytest.approx(0.001)
    assert model.opt.gravity[2] == pytest.approx(-9.81)
    assert model.vis.quality.shadowsize == 0 and model.vis.quality.offsamples == 0
    for b in arena.boxes:
        gid = _geom(model, f"obstacle:{b.name}")
        np.testing.assert_allclose(model.geom_size[gid], [b.footprint[0] / 2, b.footprint[1] / 2, b.height / 2])
        np.testing.assert_allclose(model.geom_pos[gid], [*b.center_xy, b.height / 2])
    for side in ("north", "south", "east", "west"):
        gid = _geom(model, f"net:{side}")
        assert model.geom_contype[gid] != 0 and model.geom_size[gid, 2] == pytest.approx(arena.size_m[2] / 2)
    for p in arena.pads:
        gid = _geom(model, f"pad:{p.name}")
        assert model.geom_contype[gid] == 0 and model.geom_conaffinity[gid] == 0
        assert model.geom_pos[gid, 2] == pytest.approx(p.z + p.thickness_m / 2)
    for p in arena.poles:
        gid = _geom(model, f"pole:{p.name}")
        np.testing.assert_allclose(model.geom_size[gid, :2], [p.radius, p.height / 2])


def test_ldc_2021_layout_of_arenas_md():
    arena = load_arena("ldc")
    assert arena.size_m == (20.0, 10.0, 3.0) and arena.nets
    assert len(arena.boxes) == 8 and len(arena.pads) == 10
    assert arena.box("b4").center_xy == (0.5, 3.0) and arena.box("b4").height == 0.7
    assert arena.pad("7").z == 0.7 and arena.pad("7").center_xy == (0.5, 3.0)
    assert arena.pad("10").z == 2.0 and arena.pad("10").center_xy == (1.0, -1.0)
    assert arena.pad("3").center_xy == (2.5, -4.5) and arena.pad("3").marker == "aruco:3"
    assert all(p.rgba[:3] == (0.0, 0.85, 0.9) and p.size == 1.0 for p in arena.pads)
    assert load_arena("ldc2021").boxes == arena.boxes


def test_ldc_2020_poles_and_qr_pads_and_2022_grid():
    a20 = load_arena("ldc2020")
    assert [p.name for p in a20.poles] == ["red", "green", "blue", "yellow", "magenta", "orange"]
    assert all(p.height == 3.0 and p.radius == 0.1 for p in a20.poles)
    assert a20.pad("10").marker == "qr:LDC-10" and a20.start_position == (-9.0, -3.0, 0.0)
    a22 = load_arena("ldc2022")
    assert a22.floor.mark == "edge" and a22.floor.tile_m == 1.0
    assert [p.name for p in a22.pads] == ["1"] and a22.pad("1").center_xy == (-8.5, 0.5)
    fly = load_arena("flyart")
    assert fly.size_m == (12.0, 6.0, 4.0) and not fly.boxes and len(fly.pads) >= 4


_GOOD = """\
name: test
size_m: [10.0, 6.0, 3.0]
start_position: [-4.0, -2.0, 0.0]
boxes:
  - {name: a, center_xy: [0.0, 0.0], footprint: [1.0, 1.0], height: 1.0}
  - {name: b, center_xy: [2.0, 0.0], footprint: [1.0, 1.0], height: 1.0}
  - {name: c, center_xy: [-2.0, 0.0], footprint: [1.0, 1.0], height: 2.0}
pads:
  - {name: "1", center_xy: [3.0, 2.0]}
  - {name: "2", on_box: c}
"""


def _write(tmp_path, text):
    path = tmp_path / "arena.yaml"
    path.write_text(text)
    return path


def test_a_valid_file_loads(tmp_path):
    arena = load_arena(_write(tmp_path, _GOOD))
    assert arena.name == "test" and arena.pad("2").z == 2.0 and arena.pad("2").center_xy == (-2.0, 0.0)


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("footprint: [1.0, 1.0], height: 2.0", "footprint: [1.0], height: 2.0",
         "boxes[2].footprint must be a list of 2 numbers, got (1.0,)"),
        ("[1.0, 1.0], height: 2.0", "[1.0, 1.0], height: -1", "boxes[2].height must be > 0, got -1"),
        ("center_xy: [2.0, 0.0]", "center_xy: [4.8, 0.0]", "boxes[1].center_xy puts box 'b'"),
        ("height: 1.0}\n  - {name: b", "heigth: 1.0}\n  - {name: b", "boxes[0]: unknown key 'heigth'"),
        ("on_box: c", "on_box: zz", "pads[1].on_box names no box, got 'zz'"),
        ('{name: "1", center_xy: [3.0, 2.0]}', '{name: "1", center_xy: [2.0, 0.0]}',
         "pads[0].center_xy puts a floor pad"),
        ("size_m: [10.0, 6.0, 3.0]", "size_m: [10.0, 6.0]", "size_m must be a list of 3 numbers, got (10.0, 6.0)"),
        ("name: test\n", "name: test\ncolour: red\n", "unknown key 'colour'"),
    ],
)
def test_bad_fields_name_the_file_the_field_and_the_value(tmp_path, old, new, expected):
    assert old in _GOOD
    path = _write(tmp_path, _GOOD.replace(old, new, 1))
    with pytest.raises(ArenaFileError) as err:
        load_arena(path)
    msg = str(err.value)
    assert str(path) in msg and expected in msg, msg


def test_invalid_yaml_and_missing_file(tmp_path):
    with pytest.raises(ArenaFileError, match="invalid YAML"):
        load_arena(_write(tmp_path, "name: [unclosed\n"))
    with pytest.raises(ArenaFileError, match="cannot read"):
        load_arena(tmp_path / "nope.yaml")


def test_unknown_arena_name_lists_the_builtins():
    with pytest.raises(ArenaFileError) as err:
        load_arena("ldc2099")
    assert "ldc2099" in str(err.value) and all(n in str(err.value) for n in builtin_arena_names())


def test_base_file_overrides_keys(tmp_path):
    path = _write(tmp_path, "base: ldc\nname: mine\nstart_position: [0.0, -4.0, 0.0]\n")
    arena = load_arena(path)
    assert arena.name == "mine" and arena.start_position == (0.0, -4.0, 0.0)
    assert arena.boxes == load_arena("ldc").boxes


def test_arena_spec_validation_names_the_field():
    box = BoxObstacle("a", (9.8, 0.0), (1.0, 1.0), 1.0)
    with pytest.raises(ValueError, match=r"arena 'x': boxes\[0\]\.center_xy"):
        ArenaSpec("x", (20.0, 10.0, 3.0), boxes=(box,))
    with pytest.raises(ValueError, match=r"box 'a': height must be > 0, got -1"):
        BoxObstacle("a", (0.0, 0.0), (1.0, 1.0), -1)
    with pytest.raises(ValueError, match=r"pads\[0\]\.z matches no box top"):
        ArenaSpec("x", (20.0, 10.0, 3.0), pads=(Pad("p", (0.0, 0.0), z=0.5),))
    ok = ArenaSpec("x", (20.0, 10.0, 3.0)).with_boxes(BoxObstacle("a", (3.0, 0.0), (1.0, 1.0), 1.0))
    assert ok.surface_height(3.2, 0.2) == 1.0 and ok.surface_height(2.0, 0.0) == 0.0
    with pytest.raises(ValueError, match=r"start_position z must be the surface height 1"):
        ok.with_boxes(BoxObstacle("b", (0.0, 0.0), (1.0, 1.0), 1.0))


def test_the_black_wall_comes_with_the_arena_file_drawn_and_degrading_the_vo():
    assert load_arena("ldc2021").black_wall and not load_arena("ldc").black_wall
    for name, expected in (("ldc2021", True), ("ldc2022", False)):
        engine = SimEngine(load_arena(name), vehicle_spec("rog2"))
        drawn = mujoco.mj_name2id(engine.model, mujoco.mjtObj.mjOBJ_GEOM, "black_wall") >= 0
        rig = SensorRig(engine, "rog2", 0, SensingParams(cameras=False))
        assert drawn is expected and bool(rig.suite.config.vo.zones) is expected
        rig.close()


def test_builtin_base_follows_a_files_base_chain_not_its_name(tmp_path):
    """An arena file is of the edition its ``base`` chain starts from, whatever its ``name`` (issue 14: a
    ``base: ldc2020`` file named otherwise flew the 2021 localization)."""
    (tmp_path / "hall.yaml").write_text("base: ldc2020\nname: ldc2021\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "mine.yaml").write_text("base: ../hall.yaml\nname: mine\n")
    (tmp_path / "own.yaml").write_text("name: own\nsize_m: [10, 10, 3]\n")
    assert builtin_base(tmp_path / "sub" / "mine.yaml") == "ldc2020"
    assert builtin_base(tmp_path / "hall.yaml") == "ldc2020"
    assert builtin_base(tmp_path / "own.yaml") is None
    assert builtin_base("ldc2022") == "ldc2022" and builtin_base("moon") is None
