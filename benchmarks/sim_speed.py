"""Real-time factor of the closed loop (MuJoCo dynamics + PX4-style control), and the ratio against RotorPy.

Both simulators fly the thesis' Table 3.1 circle (R = 1 m, 0.6 rad/s) in the same process, on one core:

* uavgnc: MuJoCo at 1 kHz, rate/attitude loop 250 Hz, position loop 50 Hz, companion 50 Hz, no logging;
* uavgnc + MCAP log: the same with every bus message written to an MCAP file;
* dynamics only: MuJoCo with the motor model, constant hover commands (the floor of our cost);
* with sensors: the closed loop plus the vehicle's sensor suite (IMU, VO, range, flow) on the ground-truth
  estimator, the same with EKF2 estimating from those sensors (issue 13's "sensors + EKF2" figure), then also
  its rendered cameras (JPEG-encoded) and ZED point clouds;
* RotorPy (if installed: ``pip install rotorpy``): its ``Environment`` with the Crazyflie parameters and its
  SE(3) controller at ``sim_rate`` 100 Hz (its default) and 250 Hz (our control rate).

Each figure is the best of ``--repeat`` runs (the machine's other load only ever slows a run down) and is
printed next to its goal (issue 13). The dynamics-only figure is the ceiling of every closed loop at MuJoCo's
1 kHz step: the closed loop adds the flight controller's Python to it.

Usage: ``python benchmarks/sim_speed.py [--duration 60] [--repeat 3] [--vehicle rog2] [--json]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from uavgnc.harness.loop import ClosedLoop, LoopParams
from uavgnc.harness.sensing import SensingParams
from uavgnc.io.arena_yaml import load_arena
from uavgnc.io.mcap_log import McapLogger
from uavgnc.mission.flights import FlightParams, ScriptedFlight, Shape
from uavgnc.sim.engine import SimEngine, SimParams
from uavgnc.sim.vehicles import vehicle_spec


def uavgnc_closed_loop(duration_s: float, vehicle: str, log: bool) -> float:
    """Real-time factor of one closed-loop circle flight."""
    flight = ScriptedFlight(Shape.CIRCLE, FlightParams(angular_rate_rad_s=0.6))
    arena = load_arena("flyart")
    if not log:
        loop = ClosedLoop(arena, vehicle_spec(vehicle), flight, LoopParams(duration_s=duration_s))
        return loop.run().real_time_factor
    with tempfile.TemporaryDirectory() as tmp, McapLogger(Path(tmp) / "log.mcap") as logger:
        loop = ClosedLoop(arena, vehicle_spec(vehicle), flight, LoopParams(duration_s=duration_s),
                          recorders=(logger.record,))
        t0 = time.perf_counter()
        result = loop.run()
        return result.simulated_s / (time.perf_counter() - t0)  # includes closing the log


def uavgnc_with_sensors(duration_s: float, vehicle: str, cameras: bool, estimator: str = "ground-truth") -> float:
    """Real-time factor of the closed loop with the vehicle's sensor suite (and rendered cameras), flown on
    ``estimator``."""
    loop = ClosedLoop(load_arena("ldc"), vehicle_spec(vehicle), ScriptedFlight(Shape.CIRCLE),
                      LoopParams(duration_s=duration_s), sensing=SensingParams(cameras=cameras), seed=0,
                      estimator=estimator)
    return loop.run().real_time_factor


def uavgnc_dynamics_only(duration_s: float, vehicle: str) -> float:
    """Real-time factor of MuJoCo with the rotor model alone, commands updated at 250 Hz."""
    spec = vehicle_spec(vehicle)
    engine = SimEngine(load_arena("flyart"), spec, SimParams())
    engine.reset((0.0, 0.0))
    hover = engine.mass_kg * 9.81 / spec.geometry.max_total_thrust_n
    command = np.full(spec.geometry.n_rotors, hover)
    period_us = 4000
    steps = int(duration_s * 1e6) // period_us
    t0 = time.perf_counter()
    for k in range(steps):
        engine.set_motor_commands(command)
        engine.advance(k * period_us, (k + 1) * period_us)
    return duration_s / (time.perf_counter() - t0)


def rotorpy_circle(duration_s: float, sim_rate_hz: int) -> float | None:
    """Real-time factor of RotorPy flying the same circle, or None if RotorPy is not installed."""
    if importlib.util.find_spec("rotorpy") is None:
        return None
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    freq_hz = 0.6 / (2 * np.pi)
    trajectory = ThreeDCircularTraj(center=np.array([0.0, 0.0, 1.0]), radius=np.array([1.0, 1.0, 0.0]),
                                    freq=np.array([freq_hz, freq_hz, 0.0]))
    env = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params), trajectory=trajectory,
                      sim_rate=sim_rate_hz)
    t0 = time.perf_counter()
    env.run(t_final=duration_s, plot=False, animate_bool=False, verbose=False)
    return duration_s / (time.perf_counter() - t0)


GOALS = {"uavgnc_closed_loop_rtf": (">=", 200.0), "ratio_vs_rotorpy_100hz": (">=", 25.0),
         "uavgnc_closed_loop_sensors_ekf2_rtf": (">=", 50.0)}


def best_of(repeat: int, run: Callable[[], float | None]) -> float | None:
    """The largest of ``repeat`` figures (None if the run is unavailable)."""
    values = [v for v in (run() for _ in range(repeat)) if v is not None]
    return max(values) if values else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run")
    parser.add_argument("--rotorpy-duration", type=float, default=20.0, help="simulated seconds for RotorPy")
    parser.add_argument("--sensors-duration", type=float, default=10.0, help="simulated seconds with sensors")
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure (the best is kept)")
    parser.add_argument("--vehicle", default="rog2")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core, as the goal states
    n, d, ds, v = args.repeat, args.duration, args.sensors_duration, args.vehicle
    figures: dict[str, float | None] = {
        "uavgnc_dynamics_only_rtf": best_of(n, lambda: uavgnc_dynamics_only(d, v)),
        "uavgnc_closed_loop_rtf": best_of(n, lambda: uavgnc_closed_loop(d, v, log=False)),
        "uavgnc_closed_loop_with_mcap_rtf": best_of(n, lambda: uavgnc_closed_loop(d, v, log=True)),
        "uavgnc_closed_loop_sensors_rtf": best_of(n, lambda: uavgnc_with_sensors(ds, v, cameras=False)),
        "uavgnc_closed_loop_sensors_ekf2_rtf": best_of(n, lambda: uavgnc_with_sensors(ds, v, False, "ekf2")),
        "uavgnc_closed_loop_sensors_cameras_rtf": best_of(1, lambda: uavgnc_with_sensors(ds, v, cameras=True)),
        "rotorpy_100hz_rtf": best_of(n, lambda: rotorpy_circle(args.rotorpy_duration, 100)),
        "rotorpy_250hz_rtf": best_of(n, lambda: rotorpy_circle(args.rotorpy_duration, 250)),
    }
    ours = figures["uavgnc_closed_loop_rtf"]
    for rate in ("100hz", "250hz"):
        peer = figures[f"rotorpy_{rate}_rtf"]
        figures[f"ratio_vs_rotorpy_{rate}"] = ours / peer if peer and ours else None
    if args.json:
        print(json.dumps(figures))
        return
    print(f"{'figure':40s} {'value':>9s}   goal")
    for key, value in figures.items():
        op, goal = GOALS.get(key, ("", None))
        met = "" if goal is None or value is None else \
            ("met" if (value >= goal if op == ">=" else value <= goal) else "NOT met")
        shown = "n/a" if value is None else f"{value:9.1f}"
        print(f"{key:40s} {shown:>9s}   {op} {goal if goal is not None else ''} {met}")


if __name__ == "__main__":
    main()
