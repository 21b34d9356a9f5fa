"""MuJoCo engine: one vehicle in one arena, stepped in integer microseconds, with contact classification.

Physics runs inside MuJoCo (``mj_step(..., nstep=k)``): rotor thrusts with first-order motor lag and
saturation are MuJoCo actuators (``sim.mjcf``); linear drag is a body force held over each ``advance``
interval. After each interval the contacts are classified by geom-name prefix (``sim.mjcf``):

* vehicle ↔ ``net:``/``pole:`` → crash; vehicle ↔ ``obstacle:`` → crash, except the landing gear on a box
  top (contact normal within ``top_landing_max_tilt_rad`` of vertical), which counts like the floor;
* a non-gear vehicle part ↔ ``floor`` faster than ``impact_crash_speed_m_s`` → crash;
* every new contact pair gives a ``ContactEvent`` (ground truth, for the referee and metrics only).

Contacts are sampled at the end of each interval, so a touch shorter than one interval can be missed.
MuJoCo's free joint stores the linear velocity in the world frame and the angular velocity in the body
frame; ``ground_truth`` returns both in the body frame (nav_msgs/Odometry).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.messages import ContactEvent, Odometry
from uavgnc.core.rotations import quat_normalize, quat_rotate_floats, quat_to_rotmat
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.mjcf import VEHICLE_PREFIX, build_model
from uavgnc.sim.params import SimParams
from uavgnc.sim.vehicles import VehicleSpec

Array = NDArray[np.float64]

# geom classes
_OTHER, _FLOOR, _OBSTACLE, _NET, _POLE, _PAD, _VEHICLE = range(7)
_CLASS_OF_PREFIX = {"obstacle": _OBSTACLE, "net": _NET, "pole": _POLE, "pad": _PAD}

__all__ = ["GearContacts", "SimEngine", "SimParams"]


@dataclass(frozen=True)
class GearContacts:
    """Where the landing gear touches the world, in ``map`` (ground truth, for the referee only).

    Attributes:
        points_m: (k, 3) MuJoCo contact points of gear legs touching something [m] (a foot on a flat
            surface gives one, at the bottom of its end sphere).
        legs: (k,) leg index of each point (``uav:gear<i>``; FR, FL, RL, RR as ``LandingGear.legs``).
        touching: (k,) name of the geom each point touches (``floor``, ``obstacle:b4``, ...).
        other_parts: (vehicle geom, touched geom) of every contact of a non-gear part (body, motor, rotor).
        feet_m: (n_legs, 3) lowest point of each foot (foot centre − radius along the world z) [m],
            touching or not.
    """

    points_m: Array
    legs: tuple[int, ...]
    touching: tuple[str, ...]
    other_parts: tuple[tuple[str, str], ...]
    feet_m: Array

    @property
    def legs_in_contact(self) -> frozenset[int]:
        return frozenset(self.legs)


def _contiguous_view(array: Array, index: NDArray[np.integer]) -> Array | None:
    """``array[index]`` as a view when ``index`` is a run of consecutive entries, else None."""
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return array[int(index[0]):int(index[0]) + len(index)]
    return None


class SimEngine:
    """The simulated world of one vehicle.

    Args:
        arena: the world (``sim.arena``).
        vehicle: the multirotor (``sim.vehicles``).
        params: physics settings (``SimParams``).

    Attributes:
        model, data: the MuJoCo model and data (read them; sensors may render from them).
        crashed: True once a crash contact happened; ``first_crash`` is its event.
    """

    def __init__(self, arena: ArenaSpec, vehicle: VehicleSpec, params: SimParams | None = None) -> None:
        self.arena = arena
        self.vehicle = vehicle
        self.params = params or SimParams()
        self.model = build_model(arena, vehicle, self.params)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._dt_us = self.params.timestep_us
        self._body_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, VEHICLE_PREFIX)
        qadr = m.jnt_qposadr[m.body_jntadr[self._body_id]]
        vadr = m.jnt_dofadr[m.body_jntadr[self._body_id]]
        self._qpos = slice(int(qadr), int(qadr) + 7)
        self._qvel = slice(int(vadr), int(vadr) + 6)
        self._n = vehicle.n_rotors
        self._act_ids = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor{i}")
                                  for i in range(self._n)])
        self._act_adr = m.actuator_actadr[self._act_ids]
        # the rotors' ctrl and act entries as views when they are contiguous (they are: build_mjcf adds them in
        # order), else copies through the index arrays
        self._ctrl = _contiguous_view(self.data.ctrl, self._act_ids)
        self._act = _contiguous_view(self.data.act, self._act_adr)
        self._max_thrust_n = vehicle.geometry.max_thrust_per_rotor_n
        self._drag = np.asarray(vehicle.linear_drag_n_s_m, dtype=float)
        # Views into MuJoCo's state (valid for the life of ``data``): the hot paths read them without slicing.
        self._position = self.data.qpos[self._qpos.start:self._qpos.start + 3]
        self._quat = self.data.qpos[self._qpos.start + 3:self._qpos.stop]
        self._v_world = self.data.qvel[self._qvel.start:self._qvel.start + 3]
        self._w_body = self.data.qvel[self._qvel.start + 3:self._qvel.stop]
        self._R = np.empty(9)  # scratch for mju_quat2Mat
        self._R33 = self._R.reshape(3, 3)
        self._drag_force = self.data.xfrc_applied[self._body_id, :3]
        self._names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) or "" for i in range(m.ngeom)]
        self._class = np.full(m.ngeom, _OTHER, dtype=np.int8)
        self._is_gear = np.zeros(m.ngeom, dtype=bool)
        for i, name in enumerate(self._names):
            head = name.split(":", 1)[0]
            if name == "floor":
                self._class[i] = _FLOOR
            elif head == VEHICLE_PREFIX and m.geom_bodyid[i] == self._body_id:
                self._class[i] = _VEHICLE
                self._is_gear[i] = name.startswith(f"{VEHICLE_PREFIX}:gear")
            elif head in _CLASS_OF_PREFIX:
                self._class[i] = _CLASS_OF_PREFIX[head]
        self._cos_top = math.cos(self.params.top_landing_max_tilt_rad)
        self._pairs: dict[tuple[int, int], bool] = {}
        self._events: list[ContactEvent] = []
        self.first_crash: ContactEvent | None = None
        self._t_us = 0
        self._rest_offset_m = -vehicle.layout().foot_bottom_z
        self._rest_offset_m = self._settled_offset()
        x, y, _ = arena.start_position
        self.reset((x, y), arena.start_yaw_rad)

    # --- state set-up --------------------------------------------------------------------------------
    def _settled_offset(self) -> float:
        """CoM height above the surface when resting on the gear, found by letting it settle once [m]."""
        x, y, _ = self.arena.start_position
        self.reset((x, y), 0.0)
        z0 = self.arena.surface_height(x, y)
        n = max(1, round(self.params.settle_s * 1e6 / self._dt_us))
        mujoco.mj_step(self.model, self.data, nstep=n)
        return float(self.data.qpos[self._qpos][2] - z0)

    def reset(self, position_xy: ArrayLike, yaw_rad: float = 0.0, z_m: float | None = None, *,
              velocity_m_s: ArrayLike | None = None, thrust_n: float | None = None,
              orientation: ArrayLike | None = None) -> None:
        """Put the vehicle at ``position_xy`` [m] with yaw [rad], at rest on its gear, at time 0.

        Args:
            position_xy: (x, y) in ``map`` [m].
            yaw_rad: heading (ENU, 0 = east) [rad].
            z_m: CoM height [m]; default: resting on the surface below (floor or a box top).
            velocity_m_s: initial world-frame velocity [m/s] (default 0).
            thrust_n: initial commanded and delivered thrust of every rotor [N] (default 0; e.g. the hover
                thrust ``vehicle.hover_thrust_per_rotor_n`` to start in the air without a motor transient).
            orientation: full attitude q_MB (w, x, y, z), overriding ``yaw_rad`` (e.g. for tipped starts).
        """
        x, y = (float(v) for v in np.asarray(position_xy, dtype=float).reshape(2))
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw_rad)):
            raise ValueError(f"reset needs a finite position and yaw, got {(x, y)!r}, {yaw_rad!r}")
        z = self.arena.surface_height(x, y) + self._rest_offset_m if z_m is None else float(z_m)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        q = (np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)]) if orientation is None
             else quat_normalize(orientation))
        d.qpos[self._qpos] = (x, y, z, *q)
        if velocity_m_s is not None:
            d.qvel[self._qvel.start:self._qvel.start + 3] = np.asarray(velocity_m_s, dtype=float).reshape(3)
        if thrust_n is not None:
            f = float(np.clip(thrust_n, 0.0, self._max_thrust_n))
            d.ctrl[self._act_ids] = f
            d.act[self._act_adr] = f
        mujoco.mj_forward(m, d)
        self._t_us = 0
        self._events.clear()
        self.first_crash = None
        self._pairs = {p: False for p in self._current_pairs()}

    # --- inputs and stepping --------------------------------------------------------------------------
    def set_motor_commands(self, control: ArrayLike) -> None:
        """Commanded thrust of each rotor, normalised ∈ [0, 1] of its maximum (clipped); NaN → ValueError."""
        u = np.asarray(control, dtype=float).reshape(-1)
        if u.shape != (self._n,):
            raise ValueError(f"set_motor_commands needs {self._n} values, got {u.shape[0]}")
        if not math.isfinite(sum(u.tolist())):  # any NaN or ±inf makes the sum non-finite
            raise ValueError(f"set_motor_commands got a non-finite command: {u!r}")
        thrust = np.minimum(np.maximum(u, 0.0), 1.0) * self._max_thrust_n  # u clipped to [0, 1]
        if self._ctrl is None:
            self.data.ctrl[self._act_ids] = thrust
        else:
            self._ctrl[:] = thrust

    def advance(self, t_from_us: int, t_to_us: int) -> None:
        """Step physics from ``t_from_us`` (must be ``time_us``) to ``t_to_us``, a whole number of steps."""
        if t_from_us != self._t_us:
            raise ValueError(f"advance from {t_from_us} us but the engine is at {self._t_us} us")
        duration = t_to_us - t_from_us
        if duration < 0 or duration % self._dt_us:
            raise ValueError(f"advance over {duration} us: must be >= 0 and a multiple of the {self._dt_us} us step")
        if duration == 0:
            return
        d = self.data
        speed_before = self.speed_m_s
        if self.params.linear_drag:
            # F_W = R (−D ⊙ Rᵀ v_W): per-axis body-frame drag, held over the interval
            mujoco.mju_quat2Mat(self._R, self._quat)
            R = self._R33
            self._drag_force[:] = R @ (-self._drag * (self._v_world @ R))
        mujoco.mj_step(self.model, d, nstep=duration // self._dt_us)
        self._t_us = t_to_us
        if d.ncon == 0 and not self._pairs:  # nothing touches, nothing touched: no event (the usual case in flight)
            return
        self._classify(max(speed_before, self.speed_m_s))

    # --- contacts -------------------------------------------------------------------------------------
    def _vehicle_contacts(self) -> list[tuple[int, int, int]]:
        """(vehicle geom, other geom, contact index) of the vehicle's current contacts."""
        n = self.data.ncon
        if n == 0:
            return []
        g = self.data.contact.geom[:n]
        veh = self._class[g] == _VEHICLE
        out = []
        for k in np.flatnonzero(veh[:, 0] ^ veh[:, 1]):
            a, b = int(g[k, 0]), int(g[k, 1])
            out.append((a, b, int(k)) if veh[k, 0] else (b, a, int(k)))
        return out

    def _current_pairs(self) -> set[tuple[int, int]]:
        return {(v, o) for v, o, _ in self._vehicle_contacts()}

    def _on_top(self, vg: int, og: int, k: int) -> bool:
        """True for a gear leg touching an obstacle's top face (treated like the floor)."""
        if not self._is_gear[vg]:
            return False
        normal_z = abs(float(self.data.contact.frame[k, 2]))
        top = self.model.geom_pos[og, 2] + self.model.geom_size[og, 2]
        return normal_z >= self._cos_top and float(self.data.contact.pos[k, 2]) >= top - 0.01

    def _classify(self, speed: float) -> None:
        pairs: dict[tuple[int, int], bool] = {}
        for vg, og, k in self._vehicle_contacts():
            cls = self._class[og]
            if cls in (_NET, _POLE):
                crash = True
            elif cls == _OBSTACLE:
                crash = not self._on_top(vg, og, k)
            elif cls in (_FLOOR, _PAD):
                crash = not self._is_gear[vg] and speed > self.params.impact_crash_speed_m_s
            else:
                crash = False
            pairs[(vg, og)] = pairs.get((vg, og), False) or crash
        for (vg, og), crash in pairs.items():
            before = self._pairs.get((vg, og))
            if before is None or (crash and not before):
                event = ContactEvent(self._t_us, self._names[og], crash, speed)
                self._events.append(event)
                if crash and self.first_crash is None:
                    self.first_crash = event
        self._pairs = {p: c or self._pairs.get(p, False) for p, c in pairs.items()}

    def pop_contact_events(self) -> list[ContactEvent]:
        """Contact events since the last call (new contact pairs, and pairs that became crashes)."""
        out, self._events = self._events, []
        return out

    @property
    def crashed(self) -> bool:
        return self.first_crash is not None

    def resting_on_gear(self) -> bool:
        """True if only gear legs (at least three) touch, only the floor, pads or box tops, and it is still."""
        contacts = self._vehicle_contacts()
        legs = set()
        for vg, og, k in contacts:
            if not self._is_gear[vg] or self._class[og] not in (_FLOOR, _PAD, _OBSTACLE):
                return False
            if self._class[og] == _OBSTACLE and not self._on_top(vg, og, k):
                return False
            legs.add(vg)
        w = self.data.qvel[self._qvel][3:]
        return (len(legs) >= min(3, int(self._is_gear.sum())) and self.speed_m_s < self.params.rest_speed_m_s
                and float(np.linalg.norm(w)) < self.params.rest_rate_rad_s)

    def foot_points_m(self) -> Array:
        """(n_legs, 3) lowest point of each foot in ``map`` [m]: ``p + R f_B − r ẑ`` with ``f_B`` the foot
        centre of ``VehicleSpec.layout()`` and ``r`` the leg radius."""
        feet_b = np.array([foot for _, foot in self.vehicle.layout().legs])
        R = quat_to_rotmat(self._quat)
        feet = self._position + feet_b @ R.T
        feet[:, 2] -= self.vehicle.gear.radius_m
        return feet

    def gear_contacts(self) -> GearContacts:
        """The gear's current contact points with what each touches, the other parts' contacts and the feet."""
        points, legs, touching, others = [], [], [], []
        for vg, og, k in self._vehicle_contacts():
            if self._is_gear[vg]:
                points.append(np.array(self.data.contact.pos[k]))
                legs.append(int(self._names[vg].removeprefix(f"{VEHICLE_PREFIX}:gear")))
                touching.append(self._names[og])
            else:
                others.append((self._names[vg], self._names[og]))
        pts = np.array(points).reshape(-1, 3)
        return GearContacts(pts, tuple(legs), tuple(touching), tuple(others), self.foot_points_m())

    # --- outputs --------------------------------------------------------------------------------------
    @property
    def time_us(self) -> int:
        return self._t_us

    @property
    def speed_m_s(self) -> float:
        """Linear speed of the vehicle [m/s]."""
        vx, vy, vz = self._v_world.tolist()
        return math.sqrt(vx * vx + vy * vy + vz * vz)

    def ground_truth(self, t_us: int | None = None) -> Odometry:
        """True pose of ``base_link`` (the CoM) in ``map`` and its body-frame twist, stamped ``t_us``."""
        qw, qx, qy, qz = q = self._quat.tolist()
        v_body = quat_rotate_floats((qw, -qx, -qy, -qz), self._v_world.tolist())  # q* ⊗ v_W ⊗ q (eq. 1.20)
        return Odometry.from_state(self._t_us if t_us is None else int(t_us),
                                   (*self._position.tolist(), *q, *v_body, *self._w_body.tolist()))

    def rotor_thrusts_n(self) -> Array:
        """Delivered thrust of each rotor [N] (after the motor lag)."""
        return np.array(self.data.act[self._act_adr] if self._act is None else self._act)

    def commanded_thrusts_n(self) -> Array:
        """Commanded (saturated) thrust of each rotor [N]."""
        return np.array(self.data.ctrl[self._act_ids])

    @property
    def mass_kg(self) -> float:
        """Total mass of the vehicle [kg] (MuJoCo's, from the geoms)."""
        return float(self.model.body_subtreemass[self._body_id])

    @property
    def inertia_kg_m2(self) -> Array:
        """Inertia tensor about the CoM in ``base_link`` [kg·m²] (from MuJoCo's principal inertia)."""
        R = quat_to_rotmat(self.model.body_iquat[self._body_id])
        return R @ np.diag(self.model.body_inertia[self._body_id]) @ R.T

    @property
    def inertia_diag_kg_m2(self) -> Array:
        """Diagonal (Ixx, Iyy, Izz) of ``inertia_kg_m2`` [kg·m²], the flight controller's nominal model."""
        return np.diag(self.inertia_kg_m2).copy()

    @property
    def com_offset_m(self) -> Array:
        """CoM position in the body frame [m] (≈ 0 by construction of ``VehicleSpec.layout``)."""
        return np.array(self.model.body_ipos[self._body_id])

    @property
    def rest_height_m(self) -> float:
        """CoM height above the surface when resting on the gear [m]."""
        return self._rest_offset_m

    @property
    def n_rotors(self) -> int:
        return self._n
