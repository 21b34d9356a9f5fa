"""The analysis commands refuse bad input by the contract of ``_bad_input`` (issue 14): ``allan``, ``vo-model``,
``doe``, ``detect``, ``ekf replay`` and ``plan bench`` give exit 2 and one ``uavgnc: error:`` line naming the
option or the file (and line), no traceback, nothing written.

Every file is written here with plain Python (text, ``struct``/``zlib`` for PNG headers), not with the code under
test. The table crosses the generic bad files (missing, a directory, empty, binary, a PX4 ULog header, a path
through a file, an unreadable file when not root) with every file argument and option of the six commands, and
adds the bad values of each format and option (NaN/inf, huge, negative, zero, truncated, wrong types, resource
guards: a 100000³ voxel map, a 20000 × 20000 image, a 1e6 Hz resampling)."""

from __future__ import annotations

import math
import struct
import zlib
from pathlib import Path

import pytest
from _bad_input import assert_refused

ULOG = b"ULog\x01\x12\x35\x01" + struct.pack("<Q", 123456) + bytes(range(256)) * 4  # a ULog file header
BINARY = bytes(range(256)) * 8
GENERIC = ("empty", "binary", "ulog")
SUFFIXES = (".txt", ".csv", ".png", ".yaml", ".map", ".map.scen", ".3dmap", ".3dscen")


# --- files built by hand ------------------------------------------------------------------------------------
def _tum(n: int, noise: float, t0: float = 0.0) -> list[str]:
    """A 15 Hz circle as TUM lines; ``noise``: a deterministic wiggle on x, y, z [m]."""
    out = []
    for i in range(n):
        t = t0 + i / 15.0
        w = noise * math.sin(1.7 * i) * math.cos(0.37 * i * i)
        out.append(f"{t:.6f} {math.cos(0.2 * t) + w:.6f} {math.sin(0.2 * t) - w:.6f} {1.0 + 0.5 * w:.6f} 0 0 0 1")
    return out


def _kitti(n: int, noise: float) -> list[str]:
    out = []
    for i in range(n):
        w = noise * math.sin(1.3 * i)
        out.append(f"1 0 0 {0.1 * i + w:.6f} 0 1 0 {w:.6f} 0 0 1 {-w:.6f}")
    return out


def _png(width: int, height: int, rows: bytes | None = None) -> bytes:
    """A greyscale PNG of ``width`` × ``height``: with ``rows`` (filter byte + pixels a row) its pixels, else
    the header only (IHDR, IEND)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    body = chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
    if rows is not None:
        body += chunk(b"IDAT", zlib.compress(rows))
    return b"\x89PNG\r\n\x1a\n" + body + chunk(b"IEND", b"")


def _doe_rows() -> list[tuple]:
    rows = []
    for i in range(16):
        a, b, c = 1 + (i & 1), (0.2, 0.6)[(i >> 1) & 1], "NY"[(i >> 2) & 1]
        rows.append((i + 1, a, b, c, 10 + 2 * a + 5 * b + (c == "Y") + 0.1 * math.sin(i)))
    return rows


def _table(header: str, rows: list[tuple]) -> str:
    return header + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n"


CI_HEADER = "Timestamp," + ",".join(f"state[{i}]" for i in range(24)) + "," + \
    ",".join(f"variance[{i}]" for i in range(24))


def _replay(seconds: float = 2.0, imu: str = "0.0,0.0,-9.80665,0.0,0.0,0.0") -> list[str]:
    out = []
    for t in range(4000, int(seconds * 1e6), 4000):
        out += [f"{t},imu,{imu}", f"{t},mag,0.2,0.0,0.4", f"{t},baro,100.0"]
    return out


def _files() -> dict[str, bytes | str]:
    est, gt = _tum(300, 0.01), _tum(300, 0.0)
    doe = _doe_rows()
    mapped = ["type octile", "height 4", "width 5", "map", ".....", ".@@..", ".....", "....."]
    files: dict[str, bytes | str] = {
        # allan
        "y.txt": "\n".join(f"{math.sin(i * 0.7):.6f}" for i in range(500)) + "\n",
        "y_nan.txt": "1\n2\nnan\n3\n", "y_inf.txt": "1\n2\n-inf\n3\n", "y_words.txt": "1\n2\nabc\n",
        "y_two.txt": "1 2\n3 4\n5 6\n", "y_huge.txt": "1\n1e300\n-1e300\n2\n", "y_short.txt": "1\n2\n",
        "y_comments.txt": "# only a comment\n\n",
        "y_long.txt": "0.5\n-0.5\n" * 100_001,
        # vo-model
        "est.txt": "\n".join(est) + "\n", "gt.txt": "\n".join(gt) + "\n",
        "est_nan.txt": "\n".join([*est[:2], est[2].replace(est[2].split()[1], "nan", 1), *est[3:]]) + "\n",
        "est_inf.txt": "\n".join([*est[:2], f"{est[2].split()[0]} 1 inf 1 0 0 0 1", *est[3:]]) + "\n",
        "est_zeroq.txt": "\n".join([*est[:4], est[4].rsplit(" ", 4)[0] + " 0 0 0 0", *est[5:]]) + "\n",
        "est_huge.txt": "\n".join([*est[:4], f"{est[4].split()[0]} 1e300 0 1 0 0 0 1", *est[5:]]) + "\n",
        "est_trunc.txt": "\n".join(est[:50]) + "\n" + est[50][:14] + "\n",
        "est_text.txt": "\n".join([*est[:7], "x y z", *est[8:]]) + "\n",
        "est_late.txt": "\n".join(_tum(300, 0.01, t0=1e5)) + "\n",
        "est_unsorted.txt": "\n".join([*est[:9], est[10], est[9], *est[11:]]) + "\n",
        "k_est.txt": "\n".join(_kitti(300, 0.01)) + "\n", "k_gt.txt": "\n".join(_kitti(300, 0.0)) + "\n",
        "k_times.txt": "\n".join(f"{i / 10:.3f}" for i in range(300)) + "\n",
        "k_short_times.txt": "\n".join(f"{i / 10:.3f}" for i in range(200)) + "\n",
        "k_nan_times.txt": "\n".join(["0.0", "0.1", "nan"] + [f"{i / 10:.3f}" for i in range(3, 300)]) + "\n",
        "k_scaled.txt": "\n".join(["2 0 0 0 0 2 0 0 0 0 2 0", *_kitti(299, 0.01)]) + "\n",
        "gt.csv": "t,x,y,z\n" + "\n".join(",".join(ln.split()[:4]) for ln in gt) + "\n",
        "est_header.csv": "t,x,y,z\n", "est_noheader.csv": "\n".join(",".join(ln.split()[:4]) for ln in est) + "\n",
        "est_bad.csv": "t,x,y,z\n0,1,2,3\n0.1,1,abc,3\n",
        # doe
        "doe.csv": _table("run,alt,speed,yaw,y", doe),
        "doe3.csv": _table("run,alt,speed,yaw,lvl,y", [(*r[:4], i % 3, *r[4:]) for i, r in enumerate(doe)]),
        "doe_const.csv": _table("run,alt,speed,yaw,y", [(*r[:4], 5.0) for r in doe]),
        "doe_rounding.csv": _table("run,alt,speed,yaw,y", [(*r[:4], 0.1 + 0.2 if i % 2 else 0.3)
                                                           for i, r in enumerate(doe)]),
        "doe_nan.csv": _table("run,alt,speed,yaw,y", [(*r[:4], "nan" if i == 3 else r[4]) for i, r in enumerate(doe)]),
        "doe_inf.csv": _table("run,alt,speed,yaw,y", [(*r[:4], "inf" if i == 3 else r[4]) for i, r in enumerate(doe)]),
        "doe_word.csv": _table("run,alt,speed,yaw,y", [(*r[:4], "abc" if i == 3 else r[4]) for i, r in enumerate(doe)]),
        "doe_huge.csv": _table("run,alt,speed,yaw,y", [(*r[:4], (-1) ** i * 1e+308) for i, r in enumerate(doe)]),
        "doe_ragged.csv": _table("run,alt,speed,yaw,y", [(*r, 1) if i == 3 else r for i, r in enumerate(doe)]),
        "doe_dup.csv": _table("run,alt,alt,yaw,y", doe), "doe_header.csv": "run,alt,speed,yaw,y\n",
        "doe_wide.csv": _table(",".join(f"f{j}" for j in range(25)) + ",y",
                               [(*((i >> (j % 5)) & 1 for j in range(25)), i * 0.1) for i in range(32)]),
        "doe_nofactor.csv": _table("run,alt,speed,yaw,y", [(r[0], "", *r[2:]) if i == 2 else r
                                                           for i, r in enumerate(doe)]),
        "doe_confounded.csv": _table("run,alt,speed,y", [(r[0], r[1], (0.2, 0.6)[r[1] - 1], r[4]) for r in doe]),
        # detect
        "marker.png": _png(64, 48, b"".join(b"\x00" + bytes([255] * 64) for _ in range(48))),
        "huge.png": _png(20000, 20000), "big.png": _png(10000, 9000),
        "cut.png": _png(64, 48, b"".join(b"\x00" + bytes([255] * 64) for _ in range(48)))[:60],
        "crc.png": _png(64, 48, b"".join(b"\x00" + bytes([255] * 64) for _ in range(48))).replace(b"IHDR", b"IHDr"),
        "cam.yaml": "width: 64\nheight: 48\nfx: 50\nfy: 50\ncx: 31.5\ncy: 23.5\n",
        "cam_small.yaml": "width: 32\nheight: 48\nfx: 50\nfy: 50\ncx: 15.5\ncy: 23.5\n",
        "cam_nan.yaml": "width: 64\nheight: 48\nfx: .nan\nfy: 50\ncx: 31.5\ncy: 23.5\n",
        "cam_word.yaml": "width: 64\nheight: 48\nfx: abc\nfy: 50\ncx: 31.5\ncy: 23.5\n",
        "cam_frac.yaml": "width: 64.5\nheight: 48\nfx: 50\nfy: 50\ncx: 31.5\ncy: 23.5\n",
        "cam_bool.yaml": "width: true\nheight: 48\nfx: 50\nfy: 50\ncx: 31.5\ncy: 23.5\n",
        "cam_huge.yaml": "width: 64\nheight: 48\nfx: 1.0e+300\nfy: 50\ncx: 31.5\ncy: 23.5\n",
        "cam_neg.yaml": "width: 64\nheight: 48\nfx: -50\nfy: 50\ncx: 31.5\ncy: 23.5\n",
        "cam_k.yaml": "width: 64\nheight: 48\nfx: 50\nfy: 50\ncx: 31.5\ncy: 23.5\ndistortion: [1.0e+300, 0, 0, 0]\n",
        "cam_dist.yaml": "width: 64\nheight: 48\nfx: 50\nfy: 50\ncx: 31.5\ncy: 23.5\ndistortion: 5\n",
        "cam_short.yaml": "width: 64\n", "cam_list.yaml": "- 1\n- 2\n", "cam_unclosed.yaml": "{unclosed",
        "ros_k3.yaml": "image_width: 64\nimage_height: 48\ncamera_matrix:\n  rows: 3\n  data: [1, 2, 3]\n",
        "cv_broken.yaml": "%YAML:1.0\n---\nimage_width: 64\ncamera_matrix: !!opencv-matrix\n   rows: 3\n"
                          "   cols: 3\n   dt: d\n   data: [ 50., 0., 31.5, 0., 50.\n",
        "cv_word.yaml": "%YAML:1.0\n---\nimage_width: abc\nimage_height: 48\ncamera_matrix: !!opencv-matrix\n"
                        "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 50., 0., 31.5, 0., 50., 23.5, 0., 0., 1. ]\n",
        "cv_nok.yaml": "%YAML:1.0\n---\nimage_width: 64\nimage_height: 48\n",
        "cv_kind.yaml": "%YAML:1.0\n---\nimage_width: 64\nimage_height: 48\ncamera_matrix:\n   rows: 3\n   cols: 3\n"
                        "   data: [ 50., 0., 31.5, 0., 50., 23.5, 0., 0., 1. ]\n",
        # ekf replay
        "replay.csv": "\n".join(_replay()) + "\n",
        "replay_1e30.csv": "\n".join([*_replay(0.1), "100000,imu,1e30,0,-9.8,0,0,0", *_replay(0.2)[75:]]) + "\n",
        "replay_gyro.csv": "\n".join([*_replay(0.1), "100000,imu,0,0,-9.8,0,0,1e5"]) + "\n",
        "replay_nan.csv": "\n".join([*_replay(0.1), "100000,baro,nan"]) + "\n",
        "replay_neg.csv": "-4000,baro,100\n" + "\n".join(_replay(0.1)) + "\n",
        "replay_long.csv": "\n".join([*_replay(0.1), "90000000000000,baro,100"]) + "\n",
        "replay_back.csv": "\n".join([*_replay(0.1), "1000,baro,100"]) + "\n",
        "replay_sensor.csv": "\n".join([*_replay(0.1), "100000,lidar,1"]) + "\n",
        "replay_count.csv": "\n".join([*_replay(0.1), "100000,imu,1,2,3"]) + "\n",
        "replay_landed.csv": "\n".join([*_replay(0.1), "100000,landed,7"]) + "\n",
        "replay_noimu.csv": "\n".join(ln for ln in _replay(0.5) if ",imu," not in ln) + "\n",
        "replay_time.csv": "\n".join([*_replay(0.1), "1e5,baro,100"]) + "\n",
        "ref.csv": CI_HEADER + "\n" + "\n".join(f"{t},1," + ",".join(["0"] * 47) for t in range(0, 2_000_000, 100_000))
                   + "\n",
        "ref_header.csv": CI_HEADER + "\n",
        "ref_nan.csv": CI_HEADER + "\n15000,1," + ",".join(["0"] * 6 + ["nan"] + ["0"] * 40) + "\n",
        "ref_cols.csv": CI_HEADER + "\n15000,1,2\n",
        "ref_time.csv": CI_HEADER + "\n1.5,1," + ",".join(["0"] * 47) + "\n",
        "ref_badheader.csv": "Time," + CI_HEADER.split(",", 1)[1] + "\n",
        "ref_late.csv": CI_HEADER + "\n" + "\n".join(f"{t},1," + ",".join(["0.5"] * 47)
                                                     for t in range(50_000_000, 51_000_000, 100_000)) + "\n",
        # plan bench
        "a.map": "\n".join(mapped) + "\n",
        # (0,0) to row 3, col 4 around the wall: 3 + √2 + 2 (no corner cutting past the @@ of row 1)
        "a.map.scen": "version 1\n0\ta.map\t5\t4\t0\t0\t4\t3\t6.41421\n",
        "huge.3dmap": "voxel 100000 100000 100000\n1 1 1\n",
        "huge.map": "type octile\nheight 100000\nwidth 100000\nmap\n",
        # the blocked voxel (3, 0, 0) is off the main diagonal: 3 √3
        "s.3dmap": "voxel 4 4 4\n3 0 0\n", "s.3dscen": "version 1\ns.3dmap\n0 0 0 3 3 3 5.19615 1\n",
        "badchar.map": "\n".join([*mapped[:5], ".x...", *mapped[6:]]) + "\n",
        "rows.map": "\n".join(mapped[:6]) + "\n", "neg.map": "type octile\nheight -4\nwidth 5\nmap\n",
        "out.map.scen": "version 1\n0\ta.map\t5\t4\t0\t0\t40\t3\t5.82843\n",
        "size.map.scen": "version 1\n0\ta.map\t512\t512\t0\t0\t4\t3\t5.82843\n",
        "nan.map.scen": "version 1\n0\ta.map\t5\t4\t0\t0\t4\t3\tnan\n",
        "negxy.map.scen": "version 1\n0\ta.map\t5\t4\t-1\t0\t4\t3\t5\n",
        "cut.map.scen": "version 1\n0\ta.map\t5\t4\t0\n",
        "header.map.scen": "version 1\n", "blocked.map.scen": "version 1\n0\ta.map\t5\t4\t1\t1\t4\t3\t5\n",
        "out.3dscen": "version 1\ns.3dmap\n0 0 0 9 3 3 5.19615 1\n",
        "out.3dmap": "voxel 4 4 4\n9 1 1\n",
        "afile.txt": "a file, not a folder\n", "existing.txt": "x\n",
    }
    for kind in GENERIC:
        for suffix in SUFFIXES:
            files[f"{kind}{suffix}"] = {"empty": b"", "binary": BINARY, "ulog": ULOG}[kind]
    return files


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """One folder with every file (module-wide: the refused commands write nothing, which each test asserts)."""
    root = tmp_path_factory.mktemp("bad_analysis")
    for name, data in _files().items():
        (root / name).write_bytes(data if isinstance(data, bytes) else data.encode())
    for suffix in SUFFIXES:
        (root / f"folder{suffix}").mkdir()
    return root


# --- the generic bad files against every file argument --------------------------------------------------------
SLOTS = {  # command with X where the file goes, and the suffix its file takes
    "allan": (["allan", "X"], ".txt"),
    "vo-model EST": (["vo-model", "X", "gt.txt"], ".txt"),
    "vo-model GT": (["vo-model", "est.txt", "X"], ".txt"),
    "vo-model --validate": (["vo-model", "est.txt", "gt.txt", "--validate", "X", "gt.txt"], ".txt"),
    "vo-model --times": (["vo-model", "k_est.txt", "k_gt.txt", "--format", "kitti", "--times", "X"], ".txt"),
    "vo-model csv": (["vo-model", "X", "gt.csv", "--format", "csv"], ".csv"),
    "doe": (["doe", "X", "--response", "y"], ".csv"),
    "detect": (["detect", "X"], ".png"),
    "detect --intrinsics": (["detect", "marker.png", "--intrinsics", "X"], ".yaml"),
    "ekf replay": (["ekf", "replay", "X"], ".csv"),
    "ekf replay --reference": (["ekf", "replay", "replay.csv", "--reference", "X"], ".csv"),
    "plan bench MAP": (["plan", "bench", "X", "a.map.scen"], ".map"),
    "plan bench SCEN": (["plan", "bench", "a.map", "X"], ".map.scen"),
    "plan bench 3-D MAP": (["plan", "bench", "X", "s.3dscen"], ".3dmap"),
    "plan bench 3-D SCEN": (["plan", "bench", "s.3dmap", "X"], ".3dscen"),
}
KINDS = ["missing", "folder", *GENERIC, "afile.txt/x"]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("slot", list(SLOTS))
def test_generic_bad_files_are_named(app, work, slot, kind):
    command, suffix = SLOTS[slot]
    name = f"{kind}{suffix}"
    assert_refused(app, [name if a == "X" else a for a in command], work, needle=name)


# --- each format's and option's bad values ---------------------------------------------------------------------
CASES = [
    # allan: samples and options
    (["allan", "y_nan.txt"], "y_nan.txt:3"), (["allan", "y_inf.txt"], "y_inf.txt:3"),
    (["allan", "y_words.txt"], "y_words.txt:3"), (["allan", "y_two.txt"], "2 columns"),
    (["allan", "y_huge.txt"], "y_huge.txt:2"), (["allan", "y_short.txt"], "y_short.txt"),
    (["allan", "y_comments.txt"], "y_comments.txt"),
    (["allan", "y.txt", "--rate", "0"], "--rate"), (["allan", "y.txt", "--rate", "-5"], "--rate"),
    (["allan", "y.txt", "--rate", "nan"], "--rate"), (["allan", "y.txt", "--rate", "inf"], "--rate"),
    (["allan", "y.txt", "--rate", "1e308"], "--rate"), (["allan", "y.txt", "--rate", "1e-308"], "--rate"),
    (["allan", "y.txt", "--rate", "fast"], "--rate"),
    (["allan", "y.txt", "--taus", "weekly"], "--taus"), (["allan", "y.txt", "--taus", "-1"], "--taus"),
    (["allan", "y.txt", "--taus", "1,nan"], "--taus"), (["allan", "y.txt", "--taus", ""], "--taus"),
    (["allan", "y.txt", "--taus", ",,"], "--taus"), (["allan", "y.txt", "--taus", "1e300"], "--taus"),
    (["allan", "y.txt", "--taus", "0.3"], "τ = 0.3 s"),
    (["allan", "y_long.txt", "--taus", "all"], "--taus all"),
    # vo-model: trajectories
    (["vo-model", "est_nan.txt", "gt.txt"], "est_nan.txt:3"), (["vo-model", "est_inf.txt", "gt.txt"], "est_inf.txt:3"),
    (["vo-model", "est_zeroq.txt", "gt.txt"], "est_zeroq.txt:5"),
    (["vo-model", "est_huge.txt", "gt.txt"], "est_huge.txt:5"),
    (["vo-model", "est_trunc.txt", "gt.txt"], "est_trunc.txt:51"),
    (["vo-model", "est_text.txt", "gt.txt"], "est_text.txt:8"),
    (["vo-model", "est_late.txt", "gt.txt"], "do not overlap"),
    (["vo-model", "est_unsorted.txt", "gt.txt"], "sorted (0.600000 s after 0.666667 s at line 11)"),
    (["vo-model", "gt.txt", "gt.txt"], "constant"),
    (["vo-model", "k_scaled.txt", "k_gt.txt", "--format", "kitti", "--times", "k_times.txt"], "k_scaled.txt:1"),
    (["vo-model", "k_est.txt", "k_gt.txt", "--format", "kitti", "--times", "k_short_times.txt"],
     "k_short_times.txt"),
    (["vo-model", "k_est.txt", "k_gt.txt", "--format", "kitti", "--times", "k_nan_times.txt"], "k_nan_times.txt:3"),
    (["vo-model", "k_est.txt", "k_gt.txt", "--format", "kitti"], "--times"),
    # the KITTI ground truth runs along a line: no rotation is determined
    (["vo-model", "k_est.txt", "k_gt.txt", "--format", "kitti", "--times", "k_times.txt"], "--align"),
    (["vo-model", "est.txt", "gt.txt", "--format", "kitti"], "est.txt:1"),
    (["vo-model", "est.txt", "gt.txt", "--format", "euroc"], "est.txt:1"),
    (["vo-model", "est_header.csv", "gt.csv", "--format", "csv"], "est_header.csv"),
    (["vo-model", "est_noheader.csv", "gt.csv", "--format", "csv"], "est_noheader.csv"),
    (["vo-model", "est_bad.csv", "gt.csv", "--format", "csv"], "est_bad.csv:3"),
    # vo-model: options (refused before any work)
    (["vo-model", "est.txt", "gt.txt", "--rate", "1e6"], "--rate"),
    (["vo-model", "est.txt", "gt.txt", "--rate", "0"], "--rate"),
    (["vo-model", "est.txt", "gt.txt", "--rate", "-1"], "--rate"),
    (["vo-model", "est.txt", "gt.txt", "--rate", "nan"], "--rate"),
    (["vo-model", "est.txt", "gt.txt", "--max-diff", "-1"], "--max-diff"),
    (["vo-model", "est.txt", "gt.txt", "--max-diff", "nan"], "--max-diff"),
    (["vo-model", "est.txt", "gt.txt", "--max-diff", "inf"], "--max-diff"),
    (["vo-model", "est.txt", "gt.txt", "--format", "bag"], "--format"),
    (["vo-model", "est.txt", "gt.txt", "--align", "sim3"], "--align"),
    (["vo-model", "est.txt", "gt.txt", "--method", "magic"], "--method"),
    (["vo-model", "est.txt", "gt.txt", "--out", "existing.txt"], "--out"),
    (["vo-model", "est.txt", "gt.txt", "--out", "afile.txt/report"], "--out"),
    (["vo-model", "est.txt", "gt.txt", "--validate", "est.txt"], "--validate"),
    (["vo-model", "est.txt", "gt.txt", "--times", "k_times.txt"], "--times"),
    # doe
    (["doe", "doe3.csv", "--response", "y"], "'lvl'"), (["doe", "doe3.csv", "--response", "y", "--factors",
                                                         "alt,lvl"], "3 levels"),
    (["doe", "doe_const.csv", "--response", "y"], "does not vary"),
    (["doe", "doe_rounding.csv", "--response", "y"], "does not vary"),
    (["doe", "doe_nan.csv", "--response", "y"], "doe_nan.csv:5"), (["doe", "doe_inf.csv", "--response", "y"],
                                                                  "doe_inf.csv:5"),
    (["doe", "doe_word.csv", "--response", "y"], "doe_word.csv:5"),
    (["doe", "doe_huge.csv", "--response", "y"], "doe_huge.csv:2"),
    (["doe", "doe_ragged.csv", "--response", "y"], "doe_ragged.csv:5"),
    (["doe", "doe_dup.csv", "--response", "y"], "'alt'"), (["doe", "doe_header.csv", "--response", "y"],
                                                           "doe_header.csv"),
    (["doe", "doe_nofactor.csv", "--response", "y"], "doe_nofactor.csv:4"),
    (["doe", "doe_confounded.csv", "--response", "y"], "'speed'"),
    (["doe", "doe_wide.csv", "--response", "y"], "25 factors"),
    (["doe", "doe.csv", "--response", "nope"], "--response"), (["doe", "doe.csv", "--response", "yaw"], "'yaw'"),
    (["doe", "doe.csv"], "--response"),
    (["doe", "doe.csv", "--response", "y", "--factors", ""], "--factors"),
    (["doe", "doe.csv", "--response", "y", "--factors", ","], "--factors"),
    (["doe", "doe.csv", "--response", "y", "--factors", "alt,alt"], "--factors"),
    (["doe", "doe.csv", "--response", "y", "--factors", "alt,nope"], "'nope'"),
    (["doe", "doe.csv", "--response", "y", "--factors", "y"], "--factors"),
    (["doe", "doe.csv", "--response", "y", "--factors", "run"], "'run'"),
    (["doe", "doe.csv", "--response", "y", "--out", "existing.txt"], "--out"),
    (["doe", "doe.csv", "--response", "y", "--out", "afile.txt/report"], "--out"),
    # detect: images, intrinsics, options
    (["detect", "huge.png"], "huge.png"), (["detect", "big.png"], "10000 × 9000"), (["detect", "cut.png"], "cut.png"),
    (["detect", "crc.png"], "crc.png"),
    (["detect", "marker.png", "--dictionary", ""], "--dictionary"),
    (["detect", "marker.png", "--dictionary", "5x5_42"], "5x5_42"),
    (["detect", "marker.png", "--marker-size", "0.2"], "--intrinsics"),
    *[(["detect", "marker.png", "--marker-size", v, "--intrinsics", "cam.yaml"], "--marker-size")
      for v in ("0", "-1", "nan", "inf", "1e300", "1e-300")],
    *[(["detect", "marker.png", "--intrinsics", name], name) for name in (
        "cam_nan.yaml", "cam_word.yaml", "cam_frac.yaml", "cam_bool.yaml", "cam_huge.yaml", "cam_neg.yaml",
        "cam_k.yaml", "cam_dist.yaml", "cam_short.yaml", "cam_list.yaml", "cam_unclosed.yaml", "ros_k3.yaml",
        "cv_broken.yaml", "cv_word.yaml", "cv_nok.yaml", "cv_kind.yaml", "cam_small.yaml")],
    (["detect", "marker.png", "--intrinsics", "cam_word.yaml"], "fx"),
    (["detect", "marker.png", "--intrinsics", "cv_word.yaml"], "image_width"),
    # ekf replay: rows, reference
    (["ekf", "replay", "replay_1e30.csv"], "replay_1e30.csv:73"), (["ekf", "replay", "replay_gyro.csv"], "gyro"),
    (["ekf", "replay", "replay_nan.csv"], "replay_nan.csv:73"), (["ekf", "replay", "replay_neg.csv"],
                                                                 "replay_neg.csv:1"),
    (["ekf", "replay", "replay_long.csv"], "replay_long.csv:73"), (["ekf", "replay", "replay_back.csv"],
                                                                   "replay_back.csv:73"),
    (["ekf", "replay", "replay_sensor.csv"], "'lidar'"), (["ekf", "replay", "replay_count.csv"], ":73"),
    (["ekf", "replay", "replay_landed.csv"], ":73"), (["ekf", "replay", "replay_noimu.csv"], "imu"),
    (["ekf", "replay", "replay_time.csv"], ":73"),
    (["ekf", "replay", "ulog.csv"], "ULog"), (["ekf", "replay", "replay.csv", "--reference", "ulog.csv"], "ULog"),
    (["ekf", "replay", "replay.csv", "--reference", "ref_header.csv"], "ref_header.csv"),
    (["ekf", "replay", "replay.csv", "--reference", "ref_nan.csv"], "ref_nan.csv:2"),
    (["ekf", "replay", "replay.csv", "--reference", "ref_cols.csv"], "ref_cols.csv:2"),
    (["ekf", "replay", "replay.csv", "--reference", "ref_time.csv"], "ref_time.csv:2"),
    (["ekf", "replay", "replay.csv", "--reference", "ref_badheader.csv"], "ref_badheader.csv:1"),
    (["ekf", "replay", "replay.csv", "--reference", "ref_late.csv"], "ref_late.csv"),
    (["ekf", "replay", "replay.csv", "--reference", "replay.csv"], "replay.csv:1"),
    (["ekf", "replay", "ref.csv"], "ref.csv:1"),
    # plan bench: maps, scenarios, options
    (["plan", "bench", "huge.3dmap", "s.3dscen"], "100000"), (["plan", "bench", "huge.map", "a.map.scen"], "100000"),
    (["plan", "bench", "badchar.map", "a.map.scen"], "badchar.map:6"),
    (["plan", "bench", "rows.map", "a.map.scen"], "rows.map"), (["plan", "bench", "neg.map", "a.map.scen"],
                                                                "neg.map:2"),
    (["plan", "bench", "out.3dmap", "s.3dscen"], "out.3dmap:2"),
    (["plan", "bench", "a.map", "out.map.scen"], "out.map.scen:2"),
    (["plan", "bench", "a.map", "size.map.scen"], "size.map.scen:2"),
    (["plan", "bench", "a.map", "nan.map.scen"], "nan.map.scen:2"),
    (["plan", "bench", "a.map", "negxy.map.scen"], "negxy.map.scen:2"),
    (["plan", "bench", "a.map", "cut.map.scen"], "cut.map.scen:2"),
    (["plan", "bench", "a.map", "header.map.scen"], "header.map.scen"),
    (["plan", "bench", "a.map", "blocked.map.scen"], "blocked.map.scen:2"),
    (["plan", "bench", "s.3dmap", "out.3dscen"], "out.3dscen:3"),
    (["plan", "bench", "a.map", "s.3dscen"], "s.3dscen"),
    *[(["plan", "bench", "a.map", "a.map.scen", "--weight", v], "--weight") for v in ("0.5", "0", "-1", "nan", "inf")],
    *[(["plan", "bench", "a.map", "a.map.scen", "--limit", v], "--limit") for v in ("0", "-3", "1.5", "many")],
]


@pytest.mark.parametrize(("args", "needle"), CASES, ids=[" ".join(a)[:60] for a, _ in CASES])
def test_bad_values_are_refused_naming_what(app, work, args, needle):
    assert_refused(app, args, work, needle=needle)


def test_the_good_files_of_this_table_are_accepted(app, work):
    """The table's baseline files are good: each refusal above is caused by its one bad value."""
    import json

    from _bad_input import invoke

    for args in (["allan", "y.txt", "--json"], ["doe", "doe.csv", "--response", "y", "--json"],
                 ["plan", "bench", "a.map", "a.map.scen", "--json"], ["plan", "bench", "s.3dmap", "s.3dscen", "--json"],
                 ["detect", "marker.png", "--intrinsics", "cam.yaml", "--json"]):
        res = invoke(app, args, work)
        assert res.exit_code == 0, (args, res.stderr)
        if args[0] == "plan":  # the hand-derived optima above
            assert json.loads(res.stdout)["mismatches"] == 0, res.stdout


def test_an_exact_fit_leaves_f_and_p_out_with_a_warning(app, work):
    """y = 10 + 2 alt + 5 speed + [yaw = Y] with no noise: the error sum of squares is rounding, so F and p would
    be ratios of rounding noise (they were 3e29 and 0.58/0.47 for the zero interactions)."""
    import json

    from _bad_input import invoke

    rows = [(r[0], r[1], r[2], r[3], 10 + 2 * r[1] + 5 * r[2] + (r[3] == "Y")) for r in _doe_rows()]
    (work / "exact.csv").write_text(_table("run,alt,speed,yaw,y", rows))
    try:
        res = invoke(app, ["doe", "exact.csv", "--response", "y", "--json"], work)
    finally:
        (work / "exact.csv").unlink()
    assert res.exit_code == 0, res.stderr
    assert res.stderr.count("uavgnc: warning:") == 2 and "exactly" in res.stderr
    out = json.loads(res.stdout)
    for table in out["anova"].values():
        assert all(row["F"] is None and row["p"] is None for row in table["table"])
    assert out["main_effects"]["alt"]["effect"] == pytest.approx(2.0)


def test_a_diverged_replay_estimate_is_named():
    """The replay's safety net behind the sensor limits: a logged estimate beyond 1e7 m, 1e4 m/s or non-finite."""
    import numpy as np

    from uavgnc.io.px4_replay import ReplayResult, divergence

    states = np.zeros((5, 24))
    states[:, 0] = 1.0
    ok = ReplayResult(np.arange(5, dtype=np.int64) * 100_000, states.copy(), 0.5, 0.01)
    assert divergence(ok) is None
    states[3, 7] = 6.7e25  # the 1e30 IMU sample's result before the limits
    why = divergence(ReplayResult(ok.t_us, states, 0.5, 0.01))
    assert why is not None and "t = 0.300 s" in why
    states[3, 7] = 0.0
    states[2, 5] = np.nan
    assert "t = 0.200 s" in divergence(ReplayResult(ok.t_us, states, 0.5, 0.01))
