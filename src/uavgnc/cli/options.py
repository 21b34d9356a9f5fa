"""Which options of a command the user gave (``--scenario`` files take their values from the others)."""

from __future__ import annotations

import click


def explicit_options(ctx: click.Context) -> frozenset[str]:
    """The parameters of a command given on the command line (not left at their defaults)."""
    return frozenset(name for name in ctx.params
                     if ctx.get_parameter_source(name) is click.core.ParameterSource.COMMANDLINE)
