"""Cost of the fast-mode marker detector (``sim.virtual_detectors.VirtualMarkerDetector``) per camera frame.

ROG-2 in the LDC 2021 arena (thirteen ArUco targets: ten pads, three robot tops), its downward and forward
OpenMV cameras, at a few hover poses: over the take-off pad, beside the tall box b2, mid-field looking east
along the pads, low near robot a's region. For each (camera, pose) the detector's ``detect()`` (geometric
tests, corner noise, detection draw, PnP of each detection) and ``sightings()`` (the geometric part alone)
are called ``--calls`` times, the best of ``--repeats`` runs is kept (the machine is shared and noisy), on
one core. Printed: µs per call and the number of sightings at that pose; then the mean of the per-pose best
µs of ``detect()`` along a loop over the whole field at 1.5 m (the mix of frames a mission sees).

Usage: ``python benchmarks/detector_speed.py [--calls 300] [--repeats 7] [--loop-poses 120] [--loop-calls 10]
[--core 0] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np

from uavgnc.io.arena_yaml import load_arena
from uavgnc.sim.camera_specs import vehicle_cameras
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.vehicles import vehicle_spec
from uavgnc.sim.virtual_detectors import VirtualMarkerDetector, VirtualView

#: (name, (x, y) [m], yaw [rad], height [m])
POSES = (
    ("over pad 1", (-8.8, -0.8), 0.0, 1.5),
    ("beside box b2", (-6.5, -1.8), -math.pi / 2, 1.5),
    ("mid-field east", (-1.0, -2.0), 0.0, 2.0),
    ("low near robot a", (-6.5, 0.0), 0.0, 0.8),
)


def _loop(n: int) -> list[tuple[tuple[float, float], float]]:
    """``n`` poses ((x, y) [m], yaw [rad]) on an ellipse over the whole field (x ±8 m, y ±3.5 m), heading along it."""
    out = []
    for k in range(n):
        a = 2 * math.pi * k / n
        out.append(((8.0 * math.cos(a), 3.5 * math.sin(a)), math.atan2(3.5 * math.cos(a), -8.0 * math.sin(a))))
    return out


def _best_us(fn, calls: int, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return 1e6 * best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--loop-poses", type=int, default=120, help="poses of the loop over the field")
    ap.add_argument("--loop-calls", type=int, default=10, help="detect() calls per loop pose and repeat")
    ap.add_argument("--core", type=int, default=0, help="the CPU to pin the process to")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})  # one core
    arena = load_arena("ldc2021")
    engine = SimEngine(arena, vehicle_spec("rog2"))
    cams = {c.name: c for c in vehicle_cameras("rog2")}
    rows = []
    for cam in ("down", "front"):
        det = VirtualMarkerDetector(VirtualView(engine.model, engine.data, cams[cam]), arena,
                                    np.random.default_rng(0))
        for name, xy, yaw, z in POSES:
            engine.reset(xy, yaw, z_m=z)
            rows.append({"camera": cam, "pose": name, "sightings": len(det.sightings()),
                         "detect_us": _best_us(lambda d=det: d.detect(0), args.calls, args.repeats),
                         "sightings_us": _best_us(det.sightings, args.calls, args.repeats)})
    path = []
    for cam in ("down", "front"):
        det = VirtualMarkerDetector(VirtualView(engine.model, engine.data, cams[cam]), arena,
                                    np.random.default_rng(0))
        per_pose, seen = [], 0
        for xy, yaw in _loop(args.loop_poses):
            engine.reset(xy, yaw, z_m=1.5)
            seen += len(det.sightings())
            per_pose.append(_best_us(lambda d=det: d.detect(0), args.loop_calls, args.repeats))
        path.append({"camera": cam, "poses": len(per_pose), "sightings": seen, "detect_us": float(np.mean(per_pose))})
    if args.json:
        print(json.dumps({"rows": rows, "loop": path}))
        return
    for r in rows:
        print(f"{r['camera']:>6} {r['pose']:<18} {r['sightings']:2d} sightings: detect {r['detect_us']:7.1f} µs, "
              f"sightings {r['sightings_us']:7.1f} µs")
    for r in path:
        print(f"{r['camera']:>6} loop of {r['poses']} poses, {r['sightings']} sightings: "
              f"detect {r['detect_us']:7.1f} µs on average")


if __name__ == "__main__":
    main()
