"""Kinematic actors: ground robots bouncing randomly in their regions (§4.3–4.4) and the CARRIER-1 target
flying its circle or line (§5.2).

A robot moves at constant speed on straight segments. A segment ends when the robot's footprint touches
the region's border, where the velocity is reflected and turned by a uniform random angle within
± ``bounce_jitter_rad`` (kept pointing inward), or at a spontaneous turn (a Poisson process of rate
``turn_rate_hz``) to a uniformly random heading. Random numbers are drawn only at these events, so the
path depends on the seed alone, not on how often ``update`` is called. The yaw follows the heading.

``WorldActors.update(t_us)`` writes the robots' mocap poses and the carrier's joint positions and
velocities (its joints are unpowered and gravity compensated, so between updates it coasts at the
trajectory velocity and a vehicle resting on its plate is carried by friction). Call it before each
``SimEngine.advance``; time must not go backwards. ``SimEngine.reset`` puts the bodies back to their
initial model pose (``mj_resetData``): call ``update`` again after a reset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.content import CarrierSpec, GroundRobot, carrier_state

Array = NDArray[np.float64]
_EPS_S = 1e-9


@dataclass(frozen=True)
class _Segment:
    t0_s: float
    p0: Array  # (x, y) [m]
    heading_rad: float
    t1_s: float  # end time [s]
    wall: tuple[bool, bool]  # which axes hit the border at t1 (both False: a spontaneous turn)


class GroundRobotActor:
    """The path of one ground robot: ``pose(t_s)`` → (x, y) [m], yaw [rad], for non-decreasing t.

    Args:
        spec: the robot (region, speed, turn rate, jitter).
        rng: its own random generator (start point, start heading, turns, bounce jitter).
    """

    def __init__(self, spec: GroundRobot, rng: np.random.Generator) -> None:
        self.spec = spec
        self._rng = rng
        self._lo, self._hi = (np.array(b) for b in spec.centre_bounds)
        self._lo_xy, self._hi_xy = self._lo.tolist(), self._hi.tolist()
        p0 = self._lo + rng.random(2) * (self._hi - self._lo)
        self._next_turn_s = self._draw_turn(0.0)
        self._seg = self._segment(0.0, p0, float(rng.uniform(-math.pi, math.pi)))

    def _draw_turn(self, t_s: float) -> float:
        rate = self.spec.turn_rate_hz
        return t_s + float(self._rng.exponential(1.0 / rate)) if rate > 0 else math.inf

    def _segment(self, t0: float, p0: Array, heading: float) -> _Segment:
        v = self.spec.speed_m_s * np.array([math.cos(heading), math.sin(heading)])
        hit = np.full(2, math.inf)
        for i in range(2):
            if v[i] > 1e-12:
                hit[i] = (self._hi[i] - p0[i]) / v[i]
            elif v[i] < -1e-12:
                hit[i] = (self._lo[i] - p0[i]) / v[i]
        t_wall = t0 + float(max(0.0, hit.min()))
        if self._next_turn_s < t_wall:
            return _Segment(t0, p0, heading, self._next_turn_s, (False, False))
        return _Segment(t0, p0, heading, t_wall, (bool(hit[0] - hit.min() < _EPS_S), bool(hit[1] - hit.min() < _EPS_S)))

    def _position(self, seg: _Segment, t_s: float) -> Array:
        """p0 + v (t − t0), clipped to the region (on floats: this runs at the control rate)."""
        speed, dt = self.spec.speed_m_s, t_s - seg.t0_s
        (x0, y0), (lo_x, lo_y), (hi_x, hi_y) = seg.p0.tolist(), self._lo_xy, self._hi_xy
        x = x0 + speed * math.cos(seg.heading_rad) * dt
        y = y0 + speed * math.sin(seg.heading_rad) * dt
        return np.array([min(max(x, lo_x), hi_x), min(max(y, lo_y), hi_y)])

    def _next(self) -> None:
        seg = self._seg
        p = self._position(seg, seg.t1_s)
        if not any(seg.wall):  # spontaneous turn
            self._next_turn_s = self._draw_turn(seg.t1_s)
            heading = float(self._rng.uniform(-math.pi, math.pi))
        else:
            vx, vy = math.cos(seg.heading_rad), math.sin(seg.heading_rad)
            vx, vy = (-vx if seg.wall[0] else vx), (-vy if seg.wall[1] else vy)
            j = self.spec.bounce_jitter_rad
            heading = math.atan2(vy, vx) + (float(self._rng.uniform(-j, j)) if j > 0 else 0.0)
            vx, vy = math.cos(heading), math.sin(heading)
            for i, (low, high) in enumerate(zip(p <= self._lo + 1e-9, p >= self._hi - 1e-9, strict=True)):
                c = (vx, vy)[i]
                if (low and c < 0) or (high and c > 0):  # the jitter turned it outward: mirror that axis
                    vx, vy = (-vx, vy) if i == 0 else (vx, -vy)
            heading = math.atan2(vy, vx)
        self._seg = self._segment(seg.t1_s, p, heading)

    def pose(self, t_s: float) -> tuple[Array, float]:
        """(x, y) of the centre [m] and yaw [rad] at ``t_s`` [s] (≥ the time of the previous call's segment)."""
        if t_s < self._seg.t0_s - _EPS_S:
            raise ValueError(f"robot {self.spec.name!r}: time went back to {t_s} s (path is at {self._seg.t0_s} s)")
        while t_s > self._seg.t1_s:
            self._next()
        return self._position(self._seg, t_s), self._seg.heading_rad


class WorldActors:
    """All actors of an arena, moved in a MuJoCo model built from it (``sim.mjcf``).

    Args:
        model, data: the world (e.g. ``SimEngine.model``/``.data``).
        arena: its description.
        rng: the actors' generator; one child per robot is spawned from it, in the arena's order.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, arena: ArenaSpec, rng: np.random.Generator) -> None:
        self.model, self.data, self.arena = model, data, arena
        self.robots = {r.name: GroundRobotActor(r, g) for r, g in zip(arena.robots, rng.spawn(len(arena.robots)),
                                                                      strict=True)}
        self._mocap = {}
        for r in arena.robots:
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"robot:{r.name}")
            if body < 0 or model.body_mocapid[body] < 0:
                raise ValueError(f"the model has no mocap body robot:{r.name}: build it from the same arena")
            self._mocap[r.name] = int(model.body_mocapid[body])
        self.carrier: CarrierSpec | None = arena.carrier
        if self.carrier is not None:
            jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"carrier:{a}") for a in ("x", "y", "z", "yaw")]
            if min(jid) < 0:
                raise ValueError("the model has no carrier joints: build it from the same arena")
            self._cq = np.array([model.jnt_qposadr[j] for j in jid])
            self._cv = np.array([model.jnt_dofadr[j] for j in jid])
            self._carrier_p0 = carrier_state(self.carrier, 0.0)[0]
        self.t_us = 0
        self.update(0)

    def update(self, t_us: int) -> None:
        """Move every actor to time ``t_us`` [µs]."""
        t = t_us * 1e-6
        for name, actor in self.robots.items():
            xy, yaw = actor.pose(t)
            k = self._mocap[name]
            self.data.mocap_pos[k, :2] = xy
            self.data.mocap_quat[k] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        if self.carrier is not None:
            p, v = carrier_state(self.carrier, t)
            self.data.qpos[self._cq] = (*(p - self._carrier_p0), self.carrier.yaw_rad)
            self.data.qvel[self._cv] = (*v, 0.0)
        self.t_us = t_us

    def robot_pose(self, name: str) -> tuple[Array, float]:
        """Ground truth (x, y) [m] and yaw [rad] of robot ``name`` at the last update (referee only)."""
        return self.robots[name].pose(self.t_us * 1e-6)

    def carrier_pose(self) -> tuple[Array, Array]:
        """Ground truth position [m] and velocity [m/s] of the carrier's CoM at the last update."""
        if self.carrier is None:
            raise ValueError(f"arena {self.arena.name!r} has no carrier")
        return carrier_state(self.carrier, self.t_us * 1e-6)
