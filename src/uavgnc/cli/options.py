"""Which options of a command the user gave (``--scenario`` files take their values from the others)."""

from __future__ import annotations

from typing import Any


def explicit_options(ctx: Any) -> frozenset[str]:
    """The parameters of a command given on the command line (not left at their defaults).

    ``ctx`` is the command's ``typer.Context``. The source is compared by name: typer vendors its own click, whose
    ``ParameterSource`` enum is not the ``click`` package's.
    """
    return frozenset(name for name in ctx.params
                     if getattr(ctx.get_parameter_source(name), "name", None) == "COMMANDLINE")
