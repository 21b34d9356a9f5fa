"""The launch wrapper alone (``mission.launch``), on scripted status/odometry streams.

The expected command sequences come from the commander's PX4-like rules (DESIGN.md, ``fcu.commander``): ARM only
disarmed and landed with an estimate, TAKEOFF only from ARMED, the take-off ends in HOLD, OFFBOARD only with a
live set-point (so the first set-point travels with it), LAND only airborne, DISARM on the ground; one test
drives the real ``Commander`` with the wrapper's commands and checks that it accepts every one of them.
"""

import math

import numpy as np
import pytest

from uavgnc.core.messages import CommandKind, FlightMode, Odometry, TrajectorySetpoint, VehicleStatus
from uavgnc.core.rotations import IDENTITY_QUAT
from uavgnc.fcu.commander import Commander, CommanderParams
from uavgnc.mission.companion import CompanionInputs, CompanionOutputs
from uavgnc.mission.launch import Launcher, LaunchParams
from uavgnc.mission.pad_landing import Relaunch

STEP_US = 20_000  # a 50 Hz companion


def odom(z=0.0, vz=0.0, t_us=0, position=None):
    p = np.array([1.0, 2.0, z]) if position is None else np.asarray(position, float)
    return Odometry(t_us, p, IDENTITY_QUAT, np.array([0.0, 0.0, vz]), np.zeros(3))


def status(mode, landed=False, failsafe=False, reason=""):
    return VehicleStatus(0, mode, mode is not FlightMode.DISARMED, landed, failsafe, reason)


class Program:
    """A program that hovers where it was handed over for ``length_us`` and records what it was given."""

    def __init__(self, length_us=60_000):
        self.length_us = length_us
        self.begun_at = None
        self.flown = []
        self.observed = []
        self.subscriptions = ("/topic",)

    def observe(self, inputs):
        self.observed.append(inputs.t_us)

    def begin(self, inputs):
        self.begun_at = inputs.t_us
        self.hover = np.array(inputs.odometry.position)
        return TrajectorySetpoint(inputs.t_us, self.hover)

    def fly(self, inputs):
        self.flown.append((inputs.t_us, inputs.messages))
        if self.done:
            return CompanionOutputs()
        return CompanionOutputs(setpoint=TrajectorySetpoint(inputs.t_us, self.hover))

    @property
    def done(self):
        return self.begun_at is not None and bool(self.flown) and self.flown[-1][0] - self.begun_at >= self.length_us

    @property
    def phase(self):
        return "over" if self.done else "hovering"


def run(launcher, script, first_step=0):
    """Step ``launcher`` through ``(status, odometry, messages)`` rows, one per companion step from
    ``first_step``; the command kinds of each step and the last outputs."""
    kinds = []
    for k, (st, od, *msgs) in enumerate(script, first_step):
        out = launcher.step(CompanionInputs(k * STEP_US, od, st, tuple(msgs)))
        kinds.append([c.kind for c in out.commands])
        last = out
    return kinds, last


def test_arm_take_off_settle_hand_over_fly_and_land():
    prog = Program(length_us=40_000)
    launcher = Launcher(prog, LaunchParams(altitude_m=1.5, settled_speed_m_s=0.05, land_at_end=True))
    assert launcher.subscriptions == ("/topic",)
    msg = ("/topic", "hello")
    script = [
        (None, None),                                           # 0: nothing yet from the flight controller
        (status(FlightMode.DISARMED, landed=True), odom()),     # 1: ARM
        (status(FlightMode.ARMED, landed=True), odom()),        # 2: armed → TAKEOFF to 1.5 m
        (status(FlightMode.TAKEOFF), odom(0.8, 0.5)),           # 3: climbing: wait
        (status(FlightMode.HOLD), odom(1.5, 0.2)),              # 4: in HOLD but still moving: wait
        (status(FlightMode.HOLD), odom(1.5, 0.01)),             # 5: settled → OFFBOARD + first set-point
        (status(FlightMode.OFFBOARD), odom(1.5), msg),          # 6: the program flies
        (status(FlightMode.OFFBOARD), odom(1.5)),               # 7: the program is done → LAND
        (status(FlightMode.LAND), odom(0.7, -0.5)),             # 8: descending: wait
        (status(FlightMode.DISARMED, landed=True), odom()),     # 9: auto-disarmed at touchdown → finished
    ]
    kinds, _ = run(launcher, script[:6])
    A, T, OB, L = CommandKind.ARM, CommandKind.TAKEOFF, CommandKind.OFFBOARD, CommandKind.LAND
    assert kinds == [[], [A], [T], [], [], [OB]]
    assert launcher.stage == "hovering" and launcher.handover_us == 5 * STEP_US == prog.begun_at
    np.testing.assert_allclose(prog.hover, [1.0, 2.0, 1.5])
    out = launcher.step(CompanionInputs(6 * STEP_US, odom(1.5), script[6][0], (msg,)))
    assert out.setpoint is not None and not out.commands and prog.flown == [(6 * STEP_US, (msg,))]
    out = launcher.step(CompanionInputs(7 * STEP_US, odom(1.5), script[7][0]))
    assert [c.kind for c in out.commands] == [L] and launcher.stage == "landing" and not launcher.finished
    out = launcher.step(CompanionInputs(8 * STEP_US, script[8][1], script[8][0]))
    assert not out.commands and not launcher.finished
    launcher.step(CompanionInputs(9 * STEP_US, script[9][1], script[9][0]))
    assert launcher.finished and launcher.stage == "done" and not launcher.failed
    assert len(prog.flown) == 2  # not stepped while landing
    assert prog.observed == [k * STEP_US for k in range(10)]  # from the first step, estimate or not


def test_the_takeoff_command_carries_the_altitude_and_is_sent_once():
    launcher = Launcher(Program(), LaunchParams(altitude_m=2.25))
    out = launcher.step(CompanionInputs(0, odom(), status(FlightMode.ARMED, landed=True)))
    (cmd,) = out.commands
    assert cmd.kind is CommandKind.TAKEOFF and cmd.param == 2.25 and cmd.t_us == 0
    for k in range(1, 4):  # the status lags or stays ARMED: no second TAKEOFF
        assert not launcher.step(CompanionInputs(k * STEP_US, odom(), status(FlightMode.ARMED, landed=True))).commands


def test_without_landing_the_program_keeps_streaming_and_finishes_when_done():
    prog = Program(length_us=40_000)
    launcher = Launcher(prog, LaunchParams())
    run(launcher, [(status(FlightMode.DISARMED, landed=True), odom()), (status(FlightMode.ARMED, landed=True), odom()),
                   (status(FlightMode.HOLD), odom(1.0))])
    assert launcher.handover_us == 2 * STEP_US and not launcher.finished
    kinds, last = run(launcher, [(status(FlightMode.OFFBOARD), odom(1.0))] * 4, first_step=3)
    assert launcher.finished and launcher.stage == "over"
    assert kinds == [[]] * 4 and last.setpoint is None  # the program decides what to stream once done
    assert len(prog.flown) == 4


def test_arming_refused_is_retried_then_the_launch_times_out_with_the_commanders_reason():
    launcher = Launcher(Program(), LaunchParams(timeout_s=0.1))
    refused = status(FlightMode.DISARMED, landed=True, reason="arm rejected: not landed")
    kinds, _ = run(launcher, [(refused, odom())] * 8)  # steps at 0 … 140 ms: timeout after 100 ms
    assert kinds == [[CommandKind.ARM]] * 6 + [[], []]
    assert launcher.failed and launcher.finished and launcher.stage == "failed"
    assert launcher.launch.reason == "no take-off within 0.1 s: arm rejected: not landed"


def test_a_launch_that_never_settles_fails_and_lands_then_disarms_on_the_ground():
    launcher = Launcher(Program(), LaunchParams(timeout_s=0.05))
    kinds, _ = run(launcher, [(status(FlightMode.DISARMED, landed=True), odom()),
                              (status(FlightMode.ARMED, landed=True), odom()),
                              (status(FlightMode.HOLD), odom(1.0, 0.3)),   # hovering, never settled
                              (status(FlightMode.HOLD), odom(1.0, 0.3)),   # 60 ms > 50 ms: failed → LAND
                              (status(FlightMode.HOLD), odom(1.0, 0.3)),   # LAND not yet seen: again
                              (status(FlightMode.LAND), odom(0.5, -0.5)),  # landing: nothing
                              (status(FlightMode.DISARMED, landed=True), odom())])
    L = CommandKind.LAND
    assert kinds == [[CommandKind.ARM], [CommandKind.TAKEOFF], [], [L], [L], [], []]
    assert launcher.failed and launcher.program.begun_at is None
    on_ground = Launcher(Program(), LaunchParams(timeout_s=0.01))  # armed, take-off refused: stays ARMED
    kinds, _ = run(on_ground, [(status(FlightMode.ARMED, landed=True), odom())] * 3)
    assert kinds == [[CommandKind.TAKEOFF], [CommandKind.DISARM], [CommandKind.DISARM]]


def test_a_flight_controller_failsafe_during_the_launch_fails_it():
    launcher = Launcher(Program(), LaunchParams())
    kinds, _ = run(launcher, [(status(FlightMode.DISARMED, landed=True), odom()),
                              (status(FlightMode.ARMED, landed=True), odom()),
                              (status(FlightMode.LAND, failsafe=True, reason="failsafe: battery low → land"),
                               odom(0.5))])
    assert kinds == [[CommandKind.ARM], [CommandKind.TAKEOFF], []]  # the commander is already landing
    assert launcher.failed and launcher.launch.reason == "flight controller failsafe: failsafe: battery low → land"


@pytest.mark.parametrize("bad", [odom(position=[math.nan, 0.0, 0.0]), odom(vz=math.inf)])
def test_no_command_is_sent_on_a_missing_or_non_finite_estimate(bad):
    launcher = Launcher(Program(), LaunchParams(timeout_s=0.1))
    ground = status(FlightMode.DISARMED, landed=True)
    kinds, _ = run(launcher, [(ground, None), (ground, bad), (ground, bad), (ground, odom())])
    assert kinds == [[], [], [], [CommandKind.ARM]]
    assert not launcher.failed
    # an estimate that stays bad until the timeout: the reason says so
    stuck = Launcher(Program(), LaunchParams(timeout_s=0.03))
    run(stuck, [(ground, bad)] * 4)
    assert stuck.failed and stuck.launch.reason == "no take-off within 0.03 s: the state estimate is not finite"
    # in HOLD with a non-finite velocity the hover is not taken as settled
    held = Launcher(Program(), LaunchParams())
    kinds, _ = run(held, [(ground, odom()), (status(FlightMode.ARMED, landed=True), odom()),
                          (status(FlightMode.HOLD), odom(1.0, math.nan))])
    assert kinds == [[CommandKind.ARM], [CommandKind.TAKEOFF], []] and held.handover_us is None


def test_the_real_commander_accepts_every_command_of_the_launch():
    """Close the loop on ``fcu.commander.Commander`` with a scripted climb (the estimate follows the commander's
    take-off ramp): ARM, TAKEOFF and OFFBOARD are all accepted, in that order, and OFFBOARD is reached."""
    commander = Commander()
    launcher = Launcher(Program(length_us=10**9), LaunchParams(altitude_m=1.0))
    z, sent = 0.0, []
    for k in range(200):
        t = k * STEP_US
        landed = z < 0.05
        est = odom(z, 0.0, t)
        commander.advance(t, est, landed)
        out = launcher.step(CompanionInputs(t, est, commander.status))
        if out.setpoint is not None:  # the harness order: set-point first, then the commands
            commander.handle_setpoint(out.setpoint)
        for c in out.commands:
            sent.append((c.kind, commander.handle_command(c, est, landed), commander.reason))
        sp = commander.setpoint(t)
        if sp is not None:
            z = float(sp.position[2])  # a perfect position loop
        if commander.mode is FlightMode.OFFBOARD:
            break
    assert [(k, ok) for k, ok, _ in sent] == [(CommandKind.ARM, True), (CommandKind.TAKEOFF, True),
                                              (CommandKind.OFFBOARD, True)], sent
    assert commander.mode is FlightMode.OFFBOARD and launcher.stage == "hovering"
    assert abs(z - 1.0) <= CommanderParams().takeoff_acceptance_m  # handed over at the take-off height


def test_relaunch_fails_through_the_launch_timeout():
    relaunch = Relaunch(0.7, timeout_s=0.05)
    refused = status(FlightMode.DISARMED, landed=True, reason="arm rejected: battery low")
    kinds = [[c.kind for c in relaunch.step(CompanionInputs(k * STEP_US, odom(), refused)).commands]
             for k in range(5)]
    assert kinds == [[CommandKind.ARM]] * 3 + [[], []]
    assert relaunch.failed and relaunch.reason == "no take-off within 0.05 s: arm rejected: battery low"


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan])
def test_bad_timeouts_are_refused_with_the_field_named(bad):
    with pytest.raises(ValueError, match=r"LaunchParams\.timeout_s"):
        LaunchParams(timeout_s=bad)
    assert Launcher(Program(), LaunchParams(timeout_s=math.inf)).launch.timeout_s == math.inf
