"""Milliseconds per frame of the rendered perception (``SensingParams.perception="rendered"``): render + detect.

Each camera of the vehicle renders the LDC 2021 arena (boxes, ten textured pads, robots) from over pad 5 at
1.5 m while the vehicle drifts and turns (no frame repeats), exactly as ``harness.sensing.SensorRig`` does in
rendered mode: ``CameraRenderer`` (colour only, the spec's resolution and lens distortion), then the image
detectors of ``harness.sensing.FrameDetectors`` (OpenCV ArUco + IPPE-square PnP for the markers). Printed per
camera: render ms, detection ms, their sum, and the markers found per frame. The OpenGL back end is MuJoCo's
EGL (Mesa llvmpipe without a GPU); ``LP_NUM_THREADS=1`` pins llvmpipe to one core.

Usage: ``MUJOCO_GL=egl LP_NUM_THREADS=1 python benchmarks/rendered_detection_speed.py [--vehicle rog2]
[--frames 200] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from uavgnc.harness.sensing import FrameDetectors
from uavgnc.io.arena_yaml import load_arena
from uavgnc.sim.camera_specs import vehicle_cameras
from uavgnc.sim.cameras import CameraRenderer
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.vehicles import vehicle_spec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="rog2")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    arena = load_arena("ldc2021")
    engine = SimEngine(arena, vehicle_spec(args.vehicle))
    pad = np.asarray(arena.pad("5").center_xy, dtype=float)
    out = {}
    for spec in vehicle_cameras(args.vehicle):
        renderer = CameraRenderer(engine.model, engine.data, spec, depth=False)
        detectors = FrameDetectors(("markers",), arena, engine.model)
        t_render = t_detect = 0.0
        found = 0
        for k in range(args.frames + 10):
            s = k / args.frames
            engine.reset(pad + 0.3 * np.array([np.cos(6 * s), np.sin(6 * s)]), yaw_rad=2.0 * s, z_m=1.5)
            t0 = time.perf_counter()
            frame = renderer.render(k)
            t1 = time.perf_counter()
            detections = detectors.detect(frame)
            t2 = time.perf_counter()
            if k >= 10:  # after the context's warm-up
                t_render += t1 - t0
                t_detect += t2 - t1
                found += len(detections)
        renderer.close()
        n = args.frames
        out[spec.name] = {"resolution": spec.resolution, "rate_hz": spec.rate_hz, "backend": renderer.backend,
                          "render_ms": 1e3 * t_render / n, "detect_ms": 1e3 * t_detect / n,
                          "total_ms": 1e3 * (t_render + t_detect) / n, "markers_per_frame": found / n,
                          "ms_per_simulated_s": 1e3 * (t_render + t_detect) / n * spec.rate_hz}
    if args.json:
        print(json.dumps(out))
        return
    for name, r in out.items():
        print(f"{name:6s} {r['resolution']:5s} {r['rate_hz']:4.0f} Hz  render {r['render_ms']:6.2f} ms  "
              f"detect {r['detect_ms']:6.2f} ms  total {r['total_ms']:6.2f} ms/frame  "
              f"({r['ms_per_simulated_s']:5.0f} ms per simulated s)  {r['markers_per_frame']:.2f} markers/frame")


if __name__ == "__main__":
    main()
