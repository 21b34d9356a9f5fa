"""OctoMap insertion throughput (points/s at 0.1 m with ray casting) and geometric point clouds per second.

Clouds: the ZED of ROG-2 along a lawn-mower flight over the LDC 2021 arena (4 rows, 2 altitudes, 4 headings;
``sim.ray_depth.RayDepthCamera``, the stereo noise of ``sim.stereo``), transformed into ``map``. Mapping:
``nav.mapping.OctoMapper.insert_cloud`` (OctoMap's batch ``insertPointCloud``, every beam ray-cast, lazy
inner-node update) at 0.1 m, with the mapper's 5 m maximum range and with the ZED's full 20 m; the same
clouds through bare ``pyoctomap.OcTree.insertPointCloud`` with its default non-lazy update as the reference
(issue 7 goal: >= 0.5 M points/s; OctoMap itself is published at 0.25-0.64 M points/s). Then the map
queries (occupied voxel centres, a 3-D grid of the arena, a 2-D slice), and the same queries as the map grows
through ``--leaves`` (leaves of the maximum-likelihood tree, the mapper's leaf table): the leaf table is rebuilt
from OctoMap's ``.ot`` stream after each insertion ("table"), "slice after insert" is what a planner pays for a
slice right after a cloud (table + slice), the other queries use the cached table; "bt reference" times OctoMap's
own file path to the same leaves (write the pruned ``.bt`` of a copy, read it back, iterate the leaves in Python:
how the mapper read them before). Clouds: geometric clouds per second
(ray cast + stereo noise) at strides 2 and 4, against the rendered path (``CameraRenderer`` depth +
``StereoPointCloud``) in the same process (median frame times; ``LP_NUM_THREADS=1`` pins llvmpipe to one core).

Usage: ``MUJOCO_GL=egl python benchmarks/mapping_speed.py [--clouds 96] [--leaves 10000 30000 70000] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pyoctomap

from uavgnc.core.rotations import rotmat_to_quat
from uavgnc.core.transforms import Transform
from uavgnc.io.arena_yaml import load_arena
from uavgnc.nav.mapping import OctoMapParams, OctoMapper, cloud_to_map
from uavgnc.sim.camera_specs import vehicle_cameras
from uavgnc.sim.cameras import CameraRenderer
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.ray_depth import RayDepthCamera
from uavgnc.sim.stereo import StereoParams, StereoPointCloud
from uavgnc.sim.vehicles import vehicle_spec


def lawn_mower(engine: SimEngine) -> list[tuple[float, float, float, float]]:
    """(x, y, z, yaw) of the flight, away from the boxes."""
    arena = engine.arena
    X, Y, _ = arena.size_m
    poses = []
    for z in (1.3, 2.8):
        for j, y in enumerate(np.linspace(-Y / 2 + 0.8, Y / 2 - 0.8, 4)):
            xs = np.arange(-X / 2 + 1.0, X / 2 - 0.9, 2.0)
            for x in xs[::-1] if j % 2 else xs:
                if not any(b.contains_xy(x, y, 0.3) and z < b.height + 0.3 for b in arena.boxes):
                    poses.extend((float(x), float(y), z, yaw) for yaw in (0.0, math.pi / 2, math.pi, -math.pi / 2))
    return poses


def geometric_clouds(engine: SimEngine, poses: list, stride: int) -> list[tuple[np.ndarray, np.ndarray]]:
    cam = RayDepthCamera(engine.model, engine.data, next(c for c in vehicle_cameras("rog2") if c.name == "zed"),
                         stereo=StereoParams(stride=stride), rng=np.random.default_rng(0))
    out = []
    for x, y, z, yaw in poses:
        engine.reset((x, y), yaw, z_m=z)
        cloud = cam.measure(0)
        p, R = cam.pose_in_map()
        out.append(cloud_to_map(cloud, Transform(p, rotmat_to_quat(R))))
    return out


def insertion(clouds: list, max_range_m: float, repeat: int = 2) -> tuple[dict[str, float], OctoMapper]:
    """Best of ``repeat`` alternating runs of the mapper and of bare pyoctomap on the same clouds."""
    n = sum(len(p) for p, _ in clouds)
    best, best_ref = math.inf, math.inf
    mapper = OctoMapper()
    for _ in range(repeat):
        mapper = OctoMapper(OctoMapParams(resolution_m=0.1, max_range_m=max_range_m))
        t0 = time.perf_counter()
        for pts, origin in clouds:
            mapper.insert_cloud(pts, origin)
        mapper.sync()
        best = min(best, time.perf_counter() - t0)
        tree = pyoctomap.OcTree(0.1)
        t1 = time.perf_counter()
        for pts, origin in clouds:
            tree.insertPointCloud(np.ascontiguousarray(pts), origin, max_range=max_range_m)
        best_ref = min(best_ref, time.perf_counter() - t1)
        del tree
    return {"max_range_m": max_range_m, "points": n, "points_per_s": n / best, "ref_points_per_s": n / best_ref,
            "voxels_occupied": len(mapper.occupied_centres())}, mapper


def timed(fn, repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bt_reference_table(mapper: OctoMapper) -> int:
    """Leaves of the pruned maximum-likelihood tree through OctoMap's files and its Python leaf iterator."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = pyoctomap.OcTree(mapper.params.resolution_m)
        tree.readBinary(str(mapper.write_bt(Path(tmp) / "map.bt")))
    n = 0
    for it in tree.begin_leafs():
        c = np.array(it.getCoordinate())
        n += bool(tree.isNodeOccupied(tree.search(c))) >= 0
    return n


def queries_by_size(clouds: list, targets: list[int]) -> list[dict[str, float]]:
    """Query times [s] when the map first holds at least each target number of leaves (clouds in flight order)."""
    lo, hi, band = (-10.0, -5.0, -0.1), (10.0, 5.0, 3.0), (0.5, 1.0)
    mapper, out, todo = OctoMapper(), [], sorted(targets)
    for k, (pts, origin) in enumerate(clouds):
        mapper.insert_cloud(pts, origin)
        if not todo or len(mapper._leaf_table()[1]) < todo[0]:
            continue
        while todo and len(mapper._leaf_table()[1]) >= todo[0]:
            todo.pop(0)

        def fresh(fn):
            def run() -> None:
                mapper._leaves = None  # as after an insertion
                fn()
            return run

        t_write = timed(lambda: mapper.tree.write())
        out.append({"clouds": k + 1, "leaves": len(mapper._leaf_table()[1]),
                    "live_leaves": mapper.tree.getNumLeafNodes(), "ot_write": t_write,
                    "table": timed(fresh(mapper._leaf_table)),
                    "slice_after_insert": timed(fresh(lambda: mapper.slice_2d(band, lo[:2], hi[:2]))),
                    "slice": timed(lambda: mapper.slice_2d(band, lo[:2], hi[:2])),
                    "slice_unknown": timed(lambda: mapper.slice_2d(band, lo[:2], hi[:2], unknown_occupied=True)),
                    "occupied_centres": timed(mapper.occupied_centres),
                    "grid_3d": timed(lambda: mapper.occupancy_grid_3d(lo, hi)),
                    "bt_reference": timed(lambda: bt_reference_table(mapper), repeat=1)})
    return out


def clouds_per_second(engine: SimEngine, poses: list, stride: int) -> dict[str, float]:
    spec = next(c for c in vehicle_cameras("rog2") if c.name == "zed")
    params = StereoParams(stride=stride)
    cam = RayDepthCamera(engine.model, engine.data, spec, stereo=params, rng=np.random.default_rng(0))
    stereo = StereoPointCloud(params, np.random.default_rng(0))
    geo, ren = [], []
    with CameraRenderer(engine.model, engine.data, spec) as renderer:
        renderer.render(0)
        for k, (x, y, z, yaw) in enumerate(poses):
            engine.reset((x, y), yaw, z_m=z)
            t0 = time.perf_counter()
            cam.measure(k)
            t1 = time.perf_counter()
            frame = renderer.render(k)
            stereo.measure(frame.depth, frame.info)
            ren.append(time.perf_counter() - t1)
            geo.append(t1 - t0)
        backend = renderer.backend
    g, r = float(np.median(geo)), float(np.median(ren))  # medians: the machine is shared
    return {"stride": stride, "rays": cam.n_rays, "geometric_per_s": 1 / g, "rendered_per_s": 1 / r, "ratio": r / g,
            "backend": backend}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clouds", type=int, default=96, help="clouds of the flight to insert (<= 288)")
    ap.add_argument("--leaves", type=int, nargs="*", default=[10000, 30000, 70000],
                    help="time the queries when the map first has this many leaves")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()
    engine = SimEngine(load_arena("ldc2021"), vehicle_spec("rog2"))
    poses = lawn_mower(engine)
    poses = [poses[i] for i in np.linspace(0, len(poses) - 1, min(args.clouds, len(poses))).astype(int)]
    clouds = geometric_clouds(engine, poses, stride=2)
    out: dict[str, object] = {"clouds": len(clouds), "stride": 2, "resolution_m": 0.1, "insertion": [],
                              "queries_s": {}, "queries_by_size_s": [], "geometric_clouds": []}
    for r in (20.0, 5.0):
        res, mapper = insertion(clouds, r)
        out["insertion"].append(res)  # type: ignore[union-attr]
    lo, hi = (-10.0, -5.0, -0.1), (10.0, 5.0, 3.0)

    def fresh_centres() -> None:
        mapper._leaves = None  # time the leaf table (built once after each insertion) too
        mapper.occupied_centres()

    out["queries_s"] = {"occupied_centres": timed(fresh_centres),
                        "occupancy_grid_3d": timed(lambda: mapper.occupancy_grid_3d(lo, hi)),
                        "slice_2d": timed(lambda: mapper.slice_2d((0.5, 1.0), lo[:2], hi[:2])),
                        "classify_per_point_us": timed(lambda: mapper.classify(clouds[0][0][:2000])) / 2000 * 1e6}
    out["queries_by_size_s"] = queries_by_size(clouds, args.leaves)
    for stride in (2, 4):
        out["geometric_clouds"].append(clouds_per_second(engine, poses[:40], stride))  # type: ignore[union-attr]
    if args.json:
        print(json.dumps(out))
        return
    print(f"OctoMap insertion at 0.1 m, ray casting, {out['clouds']} ZED clouds (stride 2) of an LDC 2021 flight")
    print(f"  {'max range':>10s} {'points':>10s} {'OctoMapper':>14s} {'pyoctomap default':>18s} {'occupied':>9s}")
    for r in out["insertion"]:  # type: ignore[union-attr]
        print(f"  {r['max_range_m']:8.1f} m {r['points']:10d} {r['points_per_s'] / 1e6:10.2f} M/s "
              f"{r['ref_points_per_s'] / 1e6:14.2f} M/s {r['voxels_occupied']:9d}")
    q = out["queries_s"]
    print("map queries: " + ", ".join(f"{k} {v:.3g}" + ("" if k.endswith("_us") else " s")
                                      for k, v in q.items()))  # type: ignore[union-attr]
    print("map queries as the map grows [ms] (slice: band 0.5-1 m over the 20 m x 10 m arena at 0.1 m)")
    cols = ("ot_write", "table", "slice_after_insert", "slice", "slice_unknown", "occupied_centres", "grid_3d",
            "bt_reference")
    print(f"  {'clouds':>6s} {'leaves':>7s} {'live':>7s} " + " ".join(f"{c:>18s}" for c in cols))
    for r in out["queries_by_size_s"]:  # type: ignore[union-attr]
        print(f"  {r['clouds']:6d} {r['leaves']:7d} {r['live_leaves']:7d} "
              + " ".join(f"{1e3 * r[c]:18.1f}" for c in cols))
    print(f"  {'stride':>6s} {'rays':>7s} {'geometric':>14s} {'rendered+stereo':>18s} {'ratio':>6s}")
    for g in out["geometric_clouds"]:  # type: ignore[union-attr]
        print(f"  {g['stride']:6d} {g['rays']:7d} {g['geometric_per_s']:10.1f} /s {g['rendered_per_s']:14.1f} /s "
              f"{g['ratio']:6.2f}  ({g['backend']})")


if __name__ == "__main__":
    main()
