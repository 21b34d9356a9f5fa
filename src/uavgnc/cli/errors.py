"""How the command line ends: one ``uavgnc: error:`` line and a documented exit code, never a traceback.

Exit codes (also in the README):

* 0 — done; 2 — bad input (an option, a file, a request the world or the vehicle cannot hold), nothing written;
* 3 — the run was flown and written, but the vehicle crashed (``crashed`` in ``metrics.json``);
* 70 — an internal error (a bug: please report it; ``UAVGNC_TRACEBACK=1`` shows the traceback);
* 130 / 143 — stopped by SIGINT (Ctrl-C) / SIGTERM: the run folder is complete, ``stopped_early: true``.

Commands raise :class:`InputError` (or return :func:`fail`'s exit) for bad input; :class:`OneLineErrors`, the
root command group, turns every other way out — click's usage errors, files that cannot be opened, an
interrupt, a bug — into one line on stderr.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Sequence
from typing import Any

import typer
from typer._click import exceptions as click_errors  # typer vendors click: not the ``click`` package's classes
from typer.core import TyperGroup

EXIT_BAD_INPUT = 2
EXIT_CRASHED = 3
EXIT_INTERNAL = 70
EXIT_SIGINT = 128 + signal.SIGINT
EXIT_SIGTERM = 128 + signal.SIGTERM


class InputError(ValueError):
    """A bad argument or input file of a command (the message names it: argument, file, line, value)."""


def fail(message: str) -> typer.Exit:
    """Print ``uavgnc: error: message`` on stderr and return the exit (code 2) to raise."""
    typer.echo(f"uavgnc: error: {one_line(message)}", err=True)
    return typer.Exit(EXIT_BAD_INPUT)


def one_line(message: str) -> str:
    """``message`` on one line (newlines of multi-line library messages become ``; ``)."""
    return "; ".join(part.strip() for part in str(message).splitlines() if part.strip())


def message_of(exc: BaseException) -> str:
    """The text of ``exc`` as its raiser wrote it (a KeyError's ``str`` adds quotes around it)."""
    if isinstance(exc, KeyError) and len(exc.args) == 1 and isinstance(exc.args[0], str):
        return exc.args[0]
    return str(exc)


def _os_error_line(exc: OSError) -> str:
    """``path: reason`` of a file that could not be read or written."""
    reason = exc.strerror or message_of(exc)
    if exc.filename is None:
        return reason
    return f"{os.fsdecode(exc.filename)}: {reason}"


class OneLineErrors(TyperGroup):
    """The root group of ``uavgnc``: runs a command and maps every failure to one stderr line + exit code."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True, **extra: Any) -> Any:
        code = self._run(args, prog_name, complete_var, **extra)
        if not standalone_mode:
            return code
        sys.exit(code)

    def _run(self, args: Sequence[str] | None, prog_name: str | None, complete_var: str | None,
             **extra: Any) -> int:
        try:
            rv = super().main(args=args, prog_name=prog_name, complete_var=complete_var, standalone_mode=False,
                              **extra)
        except click_errors.NoArgsIsHelpError as exc:  # ``uavgnc mission``: the group's help
            typer.echo(exc.ctx.get_help() if exc.ctx is not None else exc.format_message())
            return 0
        except click_errors.ClickException as exc:  # usage: unknown option, bad value, missing argument
            hint = ""
            if isinstance(exc, click_errors.UsageError) and exc.ctx is not None:
                hint = f" (see '{exc.ctx.command_path} --help')"
            return _error(f"{one_line(exc.format_message())}{hint}", EXIT_BAD_INPUT)
        except typer.Abort:
            return _error("interrupted", EXIT_SIGINT)
        except InputError as exc:
            return _error(one_line(message_of(exc)), EXIT_BAD_INPUT)
        except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
            return _error(_os_error_line(exc), EXIT_BAD_INPUT)
        except MemoryError:
            return _error("the request needs more memory than this machine has", EXIT_BAD_INPUT)
        except Exception as exc:  # a bug: one line, and the traceback on request
            if os.environ.get("UAVGNC_TRACEBACK"):
                raise
            return _error(f"internal error: {type(exc).__name__}: {one_line(message_of(exc))} (a bug: please "
                          "report it; UAVGNC_TRACEBACK=1 shows where)", EXIT_INTERNAL, prefix="uavgnc: ")
        return rv if isinstance(rv, int) else 0


def _error(message: str, code: int, prefix: str = "uavgnc: error: ") -> int:
    typer.echo(f"{prefix}{message}", err=True)
    return code
