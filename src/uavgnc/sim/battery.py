"""Flight battery: rotor thrusts → electric power → LiPo pack with voltage sag → state of charge.

The thesis gives each vehicle's pack (cells in series, capacity) and its hover time at take-off weight
(Tables 2.1, 2.4, 2.5, 2.7, 2.8; the ``battery`` section of each vehicle file, ``VehicleSpec.battery_cells``
and ``battery_capacity_ah``) but no propulsion efficiency. The model:

**Power** (momentum theory). A rotor of disc area A making thrust T in hover needs the ideal induced power
T^{3/2} / sqrt(2 ρ A); profile drag, motor and ESC losses divide it by a figure of merit and efficiencies.
None of A·FoM·η is known per vehicle, so they fold into one constant k [W/N^{3/2}]:

    P = k · Σ_i T_i^{3/2} + P_aux,

with T_i the delivered thrust of rotor i (after the motor lag) and P_aux a constant avionics load
(default 0: the tables' hover time already includes it, so it is part of k). ``k`` is calibrated once at
construction so that hovering at take-off mass from a full, rested pack (every rotor at m g / n, constant P_h)
reaches *empty* after exactly the vehicle's hover time T_h, with the sag below included: the energy
delivered to the motors in that hover is P_h·T_h (``usable_energy_j``), and k = (P_h − P_aux) / (n (m g/n)^{3/2}).
P_h is the root of t_empty(P) = T_h (``scipy.optimize.brentq``; t_empty by stepping the pack at constant
power as the closed loop does, with 1 s steps and the empty instant interpolated inside the last step).

**Pack** (equivalent circuit with one RC pair; R₀, R₁ per cell, n_s cells in series, v₁ over the pack):

    V = n_s OCV(SoC) − v₁ − n_s R₀ I,    dv₁/dt = (n_s R₁ I − v₁) / τ₁,    dSoC/dt = −I / (3600 Q),

OCV: the resting-voltage chart of a LiPo cell (``LIPO_OCV_V``, 4.20 V full … 3.27 V empty at 5 % SoC steps,
linear in between); R₀: ohmic resistance (the instantaneous sag I·R₀ at a load step); R₁, τ₁ = R₁C₁: the
polarisation (the slower sag and the recovery after the load drops); Q [Ah]: the capacity (coulomb
counting). The load takes a power P, so the current solves P = V·I, a quadratic in I:

    I = 2 P / (E + sqrt(E² − 4 n_s R₀ P)),    E = n_s OCV − v₁

(the root on the stable side; if E² < 4 n_s R₀ P the pack cannot deliver P: the voltage collapses to E/2 and
the pack counts as empty).

**Empty** (latched): SoC ≤ ``empty_soc`` or the loaded cell voltage ≤ ``cutoff_v_cell`` (the ESCs' low-voltage
cut-off). An empty pack delivers nothing: the closed loop then cuts the motors. *Low* (land failsafe) is the
commander's business (``fcu.commander.CommanderParams.low_battery_fraction``) on the published percentage.

Assumed numbers (stated; not in the thesis): R₀ = 25 mΩ·Ah / Q per cell (hobby LiPo DC resistance: ≈ 1.6 mΩ
for a 16 Ah cell, ≈ 26 mΩ for a 950 mAh one), R₁ = R₀ / 2 and τ₁ = 20 s (typical one-RC fits of LiPo
cells), cut-off 3.3 V per cell.

Sanity check of the result: ROG-2 (3.03 kg, 20 min on 4S 16 Ah) hovers on P_h ≈ 706 W (≈ 43 A at
16.4 V on a full pack); the ideal induced power of eight 7" discs at 3.71 N each is ≈ 232 W, so the implied
FoM·η ≈ 0.33, plausible for small coaxial propellers with motor and ESC losses.

Speed: ``update`` works on plain floats (a few µs per call at the 250 Hz control rate).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from uavgnc.core.messages import BatteryState
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.sim.vehicles import VehicleSpec, vehicle_spec

#: Resting (open-circuit) voltage of one LiPo cell [V] at SoC = 0, 0.05, …, 1.0: the LiPo voltage chart
#: widely used for hobby packs (3.27 V empty, 3.84 V at half charge, 4.20 V full).
LIPO_OCV_V: tuple[float, ...] = (
    3.27, 3.61, 3.69, 3.71, 3.73, 3.75, 3.77, 3.79, 3.80, 3.82, 3.84,
    3.85, 3.87, 3.91, 3.95, 3.98, 4.02, 4.08, 4.11, 4.15, 4.20,
)

_R0_OHM_AH = 0.025  # assumed cell DC resistance × capacity [Ω·Ah]


@dataclass(frozen=True)
class BatteryParams:
    """A LiPo pack (see the module docstring for the model and the assumed numbers).

    ``battery_params_for(vehicle)`` gives the pack of a built-in vehicle (cells and capacity from the thesis
    tables, resistances scaled with the capacity).
    """

    n_cells: int = unit("-", 4, "LiPo cells in series (n_s)")
    capacity_ah: float = unit("Ah", 16.0, "rated capacity Q")
    r0_cell_ohm: float = unit("ohm", _R0_OHM_AH / 16.0, "ohmic resistance R0 per cell")
    r1_cell_ohm: float = unit("ohm", 0.5 * _R0_OHM_AH / 16.0, "RC-pair resistance R1 per cell (0: no RC pair)")
    tau1_s: float = unit("s", 20.0, "RC-pair time constant R1·C1")
    ocv_v: tuple[float, ...] = unit("V", LIPO_OCV_V, "cell open-circuit voltage at equally spaced SoC 0…1")
    cutoff_v_cell: float = unit("V", 3.3, "loaded cell voltage at which the pack is empty (ESC cut-off)")
    empty_soc: float = unit("-", 0.0, "state of charge at which the pack is empty")
    initial_soc: float = unit("-", 1.0, "state of charge at the start of the run (rested pack)")
    aux_power_w: float = unit("W", 0.0, "constant avionics load, also on the ground (0: folded into k)")

    def __post_init__(self) -> None:
        name = type(self).__name__
        if not (isinstance(self.n_cells, int) and self.n_cells >= 1):
            raise ValueError(f"{name}.n_cells must be an integer >= 1, got {self.n_cells!r}")
        check_positive(name, capacity_ah=self.capacity_ah, tau1_s=self.tau1_s)
        check_non_negative(name, r0_cell_ohm=self.r0_cell_ohm, r1_cell_ohm=self.r1_cell_ohm,
                           cutoff_v_cell=self.cutoff_v_cell, aux_power_w=self.aux_power_w)
        if len(self.ocv_v) < 2 or any(b < a for a, b in zip(self.ocv_v[:-1], self.ocv_v[1:], strict=True)):
            raise ValueError(f"{name}.ocv_v needs >= 2 non-decreasing voltages, got {self.ocv_v!r}")
        check_positive(name, ocv_full_v=self.ocv_v[-1])
        if not 0.0 <= self.empty_soc < 1.0:
            raise ValueError(f"{name}.empty_soc must be in [0, 1), got {self.empty_soc!r}")
        if not 0.0 <= self.initial_soc <= 1.0:
            raise ValueError(f"{name}.initial_soc must be in [0, 1], got {self.initial_soc!r}")

    def ocv_cell(self, soc: float) -> float:
        """Open-circuit cell voltage [V] at state of charge ``soc`` (clamped to [0, 1]), linear in the table."""
        table = self.ocv_v
        x = min(max(soc, 0.0), 1.0) * (len(table) - 1)
        i = min(int(x), len(table) - 2)
        return table[i] + (x - i) * (table[i + 1] - table[i])


def battery_params_for(vehicle: str | VehicleSpec, **overrides: object) -> BatteryParams:
    """The pack of a vehicle (a ``VehicleSpec`` or a built-in name: its file's ``battery`` cells and capacity),
    R₀ = 25 mΩ·Ah / Q and R₁ = R₀/2 per cell; keyword arguments override fields (e.g. ``initial_soc=0.2``).
    Raises ``KeyError`` naming the valid vehicles for an unknown name."""
    spec = vehicle if isinstance(vehicle, VehicleSpec) else vehicle_spec(vehicle)
    n, q = spec.battery_cells, spec.battery_capacity_ah
    r0 = _R0_OHM_AH / q
    return replace(BatteryParams(n_cells=n, capacity_ah=q, r0_cell_ohm=r0, r1_cell_ohm=0.5 * r0), **overrides)


def _current(p_w: float, e_v: float, r_ohm: float) -> tuple[float, bool]:
    """Current [A] that delivers ``p_w`` from a source ``e_v`` behind ``r_ohm``; flag: the pack collapsed."""
    if p_w <= 0.0:
        return 0.0, False
    if e_v <= 0.0:
        return 0.0, True
    if r_ohm <= 0.0:
        return p_w / e_v, False
    disc = e_v * e_v - 4.0 * r_ohm * p_w
    if disc < 0.0:
        return 0.5 * e_v / r_ohm, True  # maximum-power point: V = E/2
    return 2.0 * p_w / (e_v + math.sqrt(disc)), False


class _Pack:
    """The pack's state and its discrete step (shared by ``Battery`` and the calibration)."""

    def __init__(self, params: BatteryParams) -> None:
        self.params = p = params
        self._n = p.n_cells
        self._r0 = p.n_cells * p.r0_cell_ohm
        self._r1 = p.n_cells * p.r1_cell_ohm
        self._q_as = 3600.0 * p.capacity_ah
        self._v_cut = p.n_cells * p.cutoff_v_cell
        self._decay_dt = -1.0
        self._decay = 1.0
        self.soc = float(p.initial_soc)
        self.v1_v = 0.0  # RC-pair voltage of the pack [V]
        self.current_a = 0.0
        self.power_w = 0.0
        self.voltage_v = self._n * p.ocv_cell(self.soc)
        self.energy_j = 0.0
        self.charge_as = 0.0
        self.elapsed_s = 0.0
        self.empty_at_s: float | None = None
        self.min_voltage_v = self.voltage_v
        self.empty = self.soc <= p.empty_soc
        if self.empty:
            self.empty_at_s = 0.0
        self._margin = (self.soc - p.empty_soc, self.voltage_v - self._v_cut)

    def step_power(self, dt_s: float, power_w: float) -> None:
        """Advance by ``dt_s`` [s] delivering ``power_w`` [W] (0 once empty): current, sag, coulomb count.

        The current of the step solves P = V I at the start-of-step state; the RC pair is discretised
        exactly for that current held over ``dt_s``; ``voltage_v`` is the loaded voltage at the end of the
        step, on which the cut-off is judged. ``empty_at_s`` is interpolated inside the step.
        """
        if dt_s <= 0.0:
            return
        if dt_s != self._decay_dt:
            self._decay_dt, self._decay = dt_s, math.exp(-dt_s / self.params.tau1_s)
        e = self._n * self.params.ocv_cell(self.soc) - self.v1_v
        if self.empty:
            i, collapsed = 0.0, False
        else:
            i, collapsed = _current(power_w, e, self._r0)
        v_start = e - self._r0 * i
        self.charge_as += i * dt_s
        self.soc -= i * dt_s / self._q_as
        a = self._decay
        self.v1_v = a * self.v1_v + (1.0 - a) * self._r1 * i
        # loaded voltage at the end of the step (the cut-off is judged on it); energy by the trapezoid rule
        v = self._n * self.params.ocv_cell(self.soc) - self.v1_v - self._r0 * i
        self.current_a, self.voltage_v, self.power_w = i, v, v * i
        self.energy_j += 0.5 * (v_start + v) * i * dt_s
        if v < self.min_voltage_v:
            self.min_voltage_v = v
        t0 = self.elapsed_s
        self.elapsed_s = t0 + dt_s
        if self.empty:
            return
        m_soc, m_v = self.soc - self.params.empty_soc, v - self._v_cut
        if collapsed or m_soc <= 0.0 or m_v <= 0.0:
            self.empty = True
            # where inside the step the first margin reached zero (linear in the step)
            f = 1.0
            for before, now in zip(self._margin, (m_soc, m_v), strict=True):
                if now <= 0.0 < before:
                    f = min(f, before / (before - now))
            self.empty_at_s = t0 + (0.0 if collapsed else f * dt_s)
        self._margin = (m_soc, m_v)


def time_to_empty_s(params: BatteryParams, power_w: float, dt_s: float = 0.5, horizon_s: float = math.inf) -> float:
    """Time [s] a rested pack at ``params.initial_soc`` delivers a constant ``power_w`` [W] until empty,
    stepped as in the closed loop with ``dt_s`` [s]; ``horizon_s`` if not empty by then."""
    pack = _Pack(params)
    step = pack.step_power
    while not pack.empty and pack.elapsed_s < horizon_s:
        step(dt_s, power_w)
    return pack.empty_at_s if pack.empty_at_s is not None else horizon_s


def calibrate_hover_power_w(params: BatteryParams, hover_endurance_s: float) -> float:
    """Constant load [W] that empties a full, rested pack in exactly ``hover_endurance_s`` [s] (brentq).

    Raises ``ValueError`` when the pack loses more than half its energy in such a discharge.
    """
    check_positive("calibrate_hover_power_w", hover_endurance_s=hover_endurance_s)
    p = replace(params, initial_soc=1.0)
    # Without losses, the hover power is the open-circuit energy over the hover time: the upper bracket.
    grid = np.linspace(p.empty_soc, 1.0, 2001)
    ocv = np.array([p.ocv_cell(float(s)) for s in grid])
    energy_j = 3600.0 * p.capacity_ah * p.n_cells * float(np.trapezoid(ocv, grid))
    hi = energy_j / hover_endurance_s
    lo = 0.5 * hi  # losses of half the energy: no sensible pack
    horizon = 4.0 * hover_endurance_s
    dt = min(1.0, hover_endurance_s / 1000.0)

    def excess(power_w: float) -> float:
        return time_to_empty_s(p, power_w, dt, horizon) - hover_endurance_s

    if excess(hi) >= 0.0:
        return hi  # lossless pack (R0 = R1 = 0, cut-off below the empty OCV): exact
    if excess(lo) <= 0.0:
        raise ValueError(f"a {p.n_cells}S {p.capacity_ah} Ah pack loses more than half its energy in a "
                         f"{hover_endurance_s} s discharge: check its resistances and cut-off")
    from scipy.optimize import brentq  # 0.35 s to import: only when a pack is calibrated (start-up)

    return float(brentq(excess, lo, hi, xtol=1e-6 * hi))


@dataclass(frozen=True)
class BatterySummary:
    """What a run did to the pack.

    Attributes:
        energy_used_fraction: energy delivered to the load over the usable energy (``Battery.usable_energy_j``:
            what a hover from full to empty delivers); 1.0 after a full hover-to-empty.
        initial_percentage / final_percentage: state of charge at the start and the end [0..1].
        empty_time_s: run time at which the pack went empty [s] (None: it did not).
        energy_delivered_wh: electric energy delivered to the motors and avionics [Wh].
        charge_used_ah: charge drawn [Ah].
        min_voltage_v: lowest loaded pack voltage seen [V].
    """

    energy_used_fraction: float
    initial_percentage: float
    final_percentage: float
    empty_time_s: float | None
    energy_delivered_wh: float
    charge_used_ah: float
    min_voltage_v: float


class Battery(_Pack):
    """The pack of one vehicle, drained by its rotor thrusts (see the module docstring).

    Args:
        params: the pack.
        n_rotors: number of rotors.
        hover_thrust_per_rotor_n: thrust of one rotor in hover at take-off mass, m g / n [N].
        hover_endurance_s: hover time of a full pack at take-off mass [s] (the thesis tables).

    ``update(dt_s, thrusts_n)`` advances the pack by ``dt_s`` [s] at the delivered rotor thrusts [N];
    ``state(t_us)`` is the ``BatteryState`` message; ``empty`` says when the motors must stop.
    """

    def __init__(self, params: BatteryParams, n_rotors: int, hover_thrust_per_rotor_n: float,
                 hover_endurance_s: float) -> None:
        check_positive("Battery", n_rotors=n_rotors, hover_thrust_per_rotor_n=hover_thrust_per_rotor_n)
        self.params = p = params
        self.n_rotors = n_rotors
        self.hover_endurance_s = float(hover_endurance_s)
        self.hover_power_w = calibrate_hover_power_w(p, hover_endurance_s)
        if self.hover_power_w <= p.aux_power_w:
            raise ValueError(f"Battery: the avionics load {p.aux_power_w} W exceeds the hover power "
                             f"{self.hover_power_w:.1f} W that lasts {hover_endurance_s} s")
        #: k of P = k Σ T^{3/2} [W/N^{3/2}]
        self.k_w_per_n15 = (self.hover_power_w - p.aux_power_w) / (n_rotors * hover_thrust_per_rotor_n**1.5)
        #: energy a hover from full to empty delivers to the load [J]
        self.usable_energy_j = self.hover_power_w * self.hover_endurance_s
        super().__init__(p)

    @classmethod
    def for_vehicle(cls, vehicle: VehicleSpec, params: BatteryParams | None = None) -> Battery:
        """The battery of a vehicle: its pack (``battery_params_for(vehicle)`` unless ``params`` is
        given), its rotors, the hover thrust at take-off mass m g / n and the hover time of its table."""
        pack = params if params is not None else battery_params_for(vehicle)
        return cls(pack, vehicle.n_rotors, vehicle.hover_thrust_per_rotor_n, vehicle.hover_endurance_s)

    # --- model ----------------------------------------------------------------------------------------
    def motor_power_w(self, thrusts_n: Iterable[float]) -> float:
        """Electric power the rotors draw at these thrusts [W]: k Σ T_i^{3/2} (negative thrusts count 0)."""
        s = 0.0
        for t in thrusts_n:
            if t > 0.0:
                s += t * math.sqrt(t)
        return self.k_w_per_n15 * s

    def update(self, dt_s: float, thrusts_n: Iterable[float]) -> None:
        """Advance by ``dt_s`` [s] with the rotors at ``thrusts_n`` [N] (any iterable of floats; a numpy
        array is read with ``tolist()``)."""
        if isinstance(thrusts_n, np.ndarray):
            thrusts_n = thrusts_n.tolist()
        self.step_power(dt_s, self.motor_power_w(thrusts_n) + self.params.aux_power_w)

    # --- outputs --------------------------------------------------------------------------------------
    @property
    def percentage(self) -> float:
        """Remaining charge of the rated capacity, 0…1 (sensor_msgs/BatteryState.percentage)."""
        return min(max(self.soc, 0.0), 1.0)

    def state(self, t_us: int) -> BatteryState:
        """The pack as a ``BatteryState`` message stamped ``t_us``."""
        q = self.params.capacity_ah
        return BatteryState(t_us, self.voltage_v, self.current_a, self.percentage * q, q, self.percentage,
                            power_w=self.power_w, n_cells=self._n, empty=self.empty)

    def summary(self, start_s: float = 0.0) -> BatterySummary:
        """The run's ``BatterySummary``; ``start_s`` is the run time of the first ``update`` [s]."""
        return BatterySummary(
            energy_used_fraction=self.energy_j / self.usable_energy_j,
            initial_percentage=self.params.initial_soc,
            final_percentage=self.percentage,
            empty_time_s=start_s + self.empty_at_s if self.empty_at_s is not None else None,
            energy_delivered_wh=self.energy_j / 3600.0,
            charge_used_ah=self.charge_as / 3600.0,
            min_voltage_v=self.min_voltage_v,
        )
