"""The ``uavgnc vehicle`` commands: the vehicle files a user copies to fly their own drone.

``uavgnc vehicle list [--json]`` lists the built-in vehicles (thesis Tables 2.1–2.8) with take-off mass, rotors,
hover thrust fraction, pack and hover time. ``uavgnc vehicle show NAME|FILE`` validates the vehicle and prints
its YAML file on stdout: a built-in's shipped file with its comments (``uavgnc vehicle show rog2 > my.yaml``
gives an editable copy), a user file normalised. ``--vehicle my.yaml`` flies it (``uavgnc sim``). A bad file
prints one line ``uavgnc: error: <file>: <field> <reason>, got <value>`` and exits with code 2.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Annotated

import typer

from uavgnc.cli.errors import InputError, fail
from uavgnc.cli.output import report

if TYPE_CHECKING:
    from uavgnc.sim.vehicles import VehicleSpec

# Vehicle files are validated by the simulator's types (``uavgnc.sim`` pulls in OpenCV): imported inside the
# functions, so that the command line starts fast (issue 13).


def resolve_vehicle(name_or_path: str | None, default: str = "rog2") -> VehicleSpec:
    """The vehicle of a ``--vehicle NAME|FILE`` option (``default`` when None); ``InputError`` naming the file,
    field and value when it is bad."""
    from uavgnc.io.vehicle_yaml import VehicleFileError, load_vehicle

    try:
        return load_vehicle(name_or_path if name_or_path is not None else default)
    except VehicleFileError as exc:
        raise InputError(str(exc)) from None


def register(app: typer.Typer) -> None:
    """Add the ``vehicle`` command group (``vehicle list``, ``vehicle show``) to ``app``."""
    vehicle_app = typer.Typer(no_args_is_help=True, help="Vehicle files (airframe, rotors, motors, pack).")
    app.add_typer(vehicle_app, name="vehicle")

    @vehicle_app.command("list")
    def list_(as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False) -> None:
        """List the built-in vehicles (print one with ``uavgnc vehicle show NAME``)."""
        from uavgnc.io.vehicle_yaml import list_vehicles, load_vehicle

        rows = {}
        for name in list_vehicles():
            v = load_vehicle(name)
            rows[name] = {"takeoff_mass_kg": v.takeoff_mass_kg, "rotors": v.n_rotors,
                          "hover_thrust_fraction": round(v.hover_thrust_fraction, 4),
                          "pack": f"{v.battery_cells}S {v.battery_capacity_ah:g} Ah",
                          "hover_endurance_min": round(v.hover_endurance_s / 60.0, 2)}
        if as_json:
            report("", {"vehicles": rows}, True)
            return
        for name, row in rows.items():
            typer.echo(f"{name:9s} {row['takeoff_mass_kg']:5.2f} kg  {row['rotors']} rotors  hover at "
                       f"{row['hover_thrust_fraction']:.0%} thrust  {row['pack']:>9s}  "
                       f"{row['hover_endurance_min']:g} min")

    @vehicle_app.command("show")
    def show(name: Annotated[str, typer.Argument(metavar="NAME|FILE", help="built-in vehicle or a YAML file")]
             ) -> None:
        """Print a vehicle's YAML file (``> my.yaml`` gives an editable copy)."""
        from uavgnc.io.vehicle_yaml import dump_vehicle, list_vehicles
        from uavgnc.sim.vehicles import builtin_vehicle_text

        try:
            spec = resolve_vehicle(name)
        except InputError as exc:
            raise fail(str(exc)) from None
        text = builtin_vehicle_text(name) if name in list_vehicles() else dump_vehicle(spec)
        sys.stdout.write(text)
