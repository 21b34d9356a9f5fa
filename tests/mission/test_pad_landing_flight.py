"""Vision landing on LDC 2021 pads in the closed loop (thesis Fig. 4.13, §4.3.4): ROG-2 on EKF2 + drifting VO with
the marker-map localization, fast perception; the referee reads the landing-gear feet from the MuJoCo model.

A landing is valid (ARENAS.md) when every contact point of the gear lies inside the pad's 1 × 1 m square and
the drone ends disarmed at rest.
"""

import dataclasses
import logging
import math

import mujoco
import numpy as np
import pytest

from uavgnc.harness.localization_run import LocalizationRunParams, build_marker_localization_run, camera_extrinsics
from uavgnc.harness.sensing import SensorRig
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.companion import CompanionInputs, ProgramSequence
from uavgnc.mission.pad_landing import LandingPad, PadLanding, Relaunch
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.camera_specs import vehicle_cameras
from uavgnc.sim.vehicles import vehicle_spec


@pytest.fixture(autouse=True)
def _quiet_filters():
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    yield
    logging.getLogger("uavgnc.nav").setLevel(logging.NOTSET)


def _pad(arena: ArenaSpec, name: str) -> LandingPad:
    pad = next(p for p in arena.pads if p.name == name)
    return LandingPad(float(pad.center_xy[0]), float(pad.center_xy[1]), pad.z + pad.thickness_m, int(name),
                      pad.marker_size_m, pad.size)


def _landing(arena: ArenaSpec, name: str, altitude_m: float) -> PadLanding:
    down = next(c for c in vehicle_cameras("rog2") if c.name == "down")
    return PadLanding(_pad(arena, name), altitude_m, [SensorRig.detections_topic(down.name, "markers")],
                      camera_extrinsics("rog2"), rest_height_m=-vehicle_spec("rog2").layout().foot_bottom_z)


def _foot_contacts(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Lowest point of each gear capsule ``uav:gear<i>`` [m]: the lower end of its axis minus the radius; the
    foot touches within one radius of it horizontally (checked against the square with that margin)."""
    feet = []
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if not name.startswith("uav:gear"):
            continue
        radius, half = model.geom_size[g][:2]
        axis = data.geom_xmat[g].reshape(3, 3)[:, 2]
        ends = [data.geom_xpos[g] + s * half * axis for s in (1.0, -1.0)]
        low = min(ends, key=lambda p: p[2]).copy()
        low[2] -= radius
        feet.append(low)
    assert len(feet) == 4
    return np.array(feet)


def _inside_square(feet: np.ndarray, pad: LandingPad, radius: float) -> np.ndarray:
    """Per foot: the contact disk (radius of the capsule) within the pad's square."""
    half = pad.size_m / 2 - radius
    return (np.abs(feet[:, 0] - pad.x_m) <= half) & (np.abs(feet[:, 1] - pad.y_m) <= half)


def _start_on(arena: ArenaSpec, name: str) -> ArenaSpec:
    pad = next(p for p in arena.pads if p.name == name)
    return dataclasses.replace(arena, start_position=(float(pad.center_xy[0]), float(pad.center_xy[1]), pad.z))


GEAR_RADIUS_M = vehicle_spec("rog2").gear.radius_m


def test_take_off_from_pad_1_and_land_on_floor_pad_4():
    """LDC arena (2021 layout): take off from pad 1 (−8.8, −0.8), fly 8.3 m at 1.5 m to pad 4 (−1.0, −3.5), align
    on its ArUco with the PI, descend with the pad tracked, touch down and disarm.

    Measured: the body origin rests 2.0 cm from the pad centre for seed 0 (2.8 cm for seed 1; 4.2 cm on
    ``ldc2021`` with its black wall), every foot contact 0.35 m or more inside the square's edge; the alignment
    ends 0.9 cm off by the companion's estimate, touchdown at 21.1 s."""
    arena = load_arena("ldc")
    landing = _landing(arena, "4", 1.5)
    run = build_marker_localization_run(arena, LocalizationRunParams(vehicle="rog2", duration_s=40.0),
                                        ProgramSequence([Relaunch(1.0), landing]))
    result = run.run()
    assert not result.crashed
    assert landing.done, landing.reason
    assert result.final_status is not None and not result.final_status.armed
    assert result.resting_on_gear
    pad = landing.pad
    sim = run.loop.sim
    feet = _foot_contacts(sim.model, sim.data)
    assert np.all(_inside_square(feet, pad, GEAR_RADIUS_M)), feet
    assert np.allclose(feet[:, 2], pad.top_z_m, atol=0.01)  # resting on the pad's surface
    offset = np.array(sim.ground_truth().position[:2]) - [pad.x_m, pad.y_m]
    assert np.linalg.norm(offset) < 0.08
    r = landing.report
    assert r.aborts == 0 and r.detections_used >= 50 and r.touchdown == "landed"
    assert result.simulated_s < 40.0


def test_land_on_pad_10_on_the_two_metre_box_and_take_off_again():
    """Pad 10 tops box b5 (1 × 1 × 2 m): the pad is the whole box top. From pad 6 (2.7, 0.8) climb to 2.8 m, fly
    over b5, align (the down camera 0.75 m above the marker, which fills 70 % of the image height), descend to
    the box top, disarm, rest 1 s, re-arm and take off 0.8 m above the box.

    Measured: at rest on the box the body origin is 3.1 cm from the pad centre for seed 0 (0.6 cm for seed 1),
    every foot contact at least 0.34 m inside the edge; touchdown 3.5 s after the descent started (pad 7 on the
    0.7 m box b4, from pad 6 at 1.5 m: 1.1 cm)."""
    arena = _start_on(load_arena("ldc"), "6")
    landing = _landing(arena, "10", 2.8)
    relaunch = Relaunch(0.8, delay_s=1.0)
    seen: dict = {}

    def probe(index, inputs):
        if index == 2 and inputs.status is not None and not inputs.status.armed:  # waiting on the pad, disarmed
            sim = run.loop.sim
            seen.update(feet=_foot_contacts(sim.model, sim.data), rest=sim.resting_on_gear(),
                        position=np.array(sim.ground_truth().position))

    run = build_marker_localization_run(arena, LocalizationRunParams(vehicle="rog2", duration_s=40.0),
                                        ProgramSequence([Relaunch(1.0), landing, relaunch], probe))
    result = run.run()
    assert not result.crashed
    assert landing.done and relaunch.done, (landing.reason, relaunch.reason)
    pad = landing.pad
    assert seen["rest"]
    assert np.all(_inside_square(seen["feet"], pad, GEAR_RADIUS_M)), seen["feet"]
    assert np.allclose(seen["feet"][:, 2], 2.0 + 0.002, atol=0.01)
    assert np.linalg.norm(seen["position"][:2] - [pad.x_m, pad.y_m]) < 0.08
    final = result.trace.arrays()["position"][-1]
    assert final[2] > pad.top_z_m + 0.5  # airborne again above the box
    assert result.final_status is not None and result.final_status.armed


def test_the_flight_altitude_must_let_the_down_camera_see_the_marker():
    arena = load_arena("ldc")
    with pytest.raises(ValueError, match="flight_altitude_m"):
        _landing(arena, "10", 2.5)


class _KinematicLoop:
    """A perfect flight controller for the state machine alone: the position follows each set-point one 20 ms
    step later (a NaN height integrates the commanded v_z), OFFBOARD on request, landed at the touchdown height,
    disarmed on DISARM or on landing (the commander's auto-disarm). The down camera sees the pad at
    ``seen_pad`` (the map's pad may be off) whenever the camera is ≥ 0.55 m above it."""

    def __init__(self, program, start, seen_pad, z_touch):
        from uavgnc.core.messages import FlightMode

        self.program, self.p, self.seen_pad, self.z_touch = program, np.array(start, float), np.array(seen_pad), z_touch
        self.v = np.zeros(3)
        self.mode, self.armed, self.landed = FlightMode.HOLD, True, False
        self.T_BC = camera_extrinsics("rog2")["down_optical_frame"]
        self.commands = []

    def run(self, seconds):
        from uavgnc.core.detections import MarkerDetection, PoseWithCovariance
        from uavgnc.core.messages import CommandKind, FlightMode, Odometry, VehicleStatus

        topic = self.program.subscriptions[0]
        for k in range(round(seconds / 0.02)):
            t = k * 20_000
            odom = Odometry(t, self.p.copy(), (1.0, 0.0, 0.0, 0.0), self.v.copy(), np.zeros(3))
            status = VehicleStatus(t, self.mode, self.armed, self.landed, False)
            p_CM = self.T_BC.apply_inverse(self.seen_pad - self.p)  # level, heading east: R_MB = I
            msgs = ()
            if p_CM[2] >= 0.55:
                det = MarkerDetection(t, 4, np.zeros((4, 2)), "DICT_4X4_50", "down_optical_frame",
                                      PoseWithCovariance(p_CM, (1.0, 0.0, 0.0, 0.0), np.eye(6) * 1e-4), 0.5)
                msgs = ((topic, det),)
            out = self.program.step(CompanionInputs(t, odom, status, msgs))
            for c in out.commands:
                self.commands.append(c.kind)
                if c.kind is CommandKind.OFFBOARD:
                    self.mode = FlightMode.OFFBOARD
                if c.kind is CommandKind.DISARM and self.landed:
                    self.armed, self.mode = False, FlightMode.DISARMED
            if self.armed and not self.landed and out.setpoint is not None:
                sp = out.setpoint
                new = np.array(sp.position, float)
                if np.isnan(new[2]):
                    new[2] = self.p[2] + 0.02 * sp.velocity[2]
                new[2] = max(new[2], self.z_touch)
                self.v, self.p = (new - self.p) / 0.02, new
                self.landed = self.p[2] <= self.z_touch + 1e-9
            elif self.landed:
                self.v = np.zeros(3)
            if self.program.finished:
                return


def test_the_pi_lands_on_the_pad_the_camera_sees_when_the_map_is_off():
    """The map puts pad 4 at (−1.0, −3.5) but the camera sees it 0.10 m east and 0.05 m south of that: the PI's
    integral carries the 0.112 m (p_cam → (0.10, −0.05), time constant (1 + K_p)/K_i = 3.75 s), so the error
    left at the end of the alignment (< 5 cm) keeps shrinking in the descent and the drone touches down over the
    seen pad; then DISARM is requested and the program reports done. Measured: 3.8 cm at the descent start, 1.4 cm
    at the touchdown 3.68 s later, the first-order decay exp(−3.68/3.75) = 0.37."""
    from uavgnc.core.messages import CommandKind

    arena = load_arena("ldc")
    landing = _landing(arena, "4", 1.5)
    seen = np.array([-0.9, -3.55, 0.002])
    loop = _KinematicLoop(landing, (-3.0, -3.0, 1.5), seen, landing.z_touch_m)
    loop.run(60.0)
    assert landing.done, landing.reason
    assert loop.commands[0] is CommandKind.OFFBOARD and loop.commands[-1] is CommandKind.DISARM
    r = landing.report
    touchdown_error = float(np.linalg.norm(loop.p[:2] - seen[:2]))
    descent_s = (r.touchdown_us - r.descent_start_us) * 1e-6
    decay = touchdown_error / float(np.linalg.norm(r.align_error_m))
    assert touchdown_error < 0.02 and decay == pytest.approx(math.exp(-descent_s / 3.75), rel=0.1)
    assert np.linalg.norm(r.touchdown_error_m) == pytest.approx(touchdown_error, abs=0.003)
    assert np.allclose(landing.pi.output, [0.10, -0.05], atol=0.02)
    assert landing.report.touchdown == "landed" and landing.report.aborts == 0


def test_a_pad_whose_marker_is_never_seen_fails_with_a_reason_and_holds():
    arena = load_arena("ldc")
    landing = _landing(arena, "4", 1.5)
    loop = _KinematicLoop(landing, (-3.0, -3.0, 1.5), np.array([5.0, 5.0, 0.0]), landing.z_touch_m)  # never in view
    loop.run(40.0)
    assert landing.failed and landing.reason == "marker 4 not seen"
    assert loop.armed and loop.p[2] == pytest.approx(1.5)  # hovering at the flight altitude, over the known pad
    assert np.allclose(loop.p[:2], [-1.0, -3.5], atol=1e-6)
