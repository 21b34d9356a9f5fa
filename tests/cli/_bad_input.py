"""The bad-input contract of the command line (issue 14), shared by the bad-input tests of every command.

A refused input gives exit code 2, exactly one stderr line that starts ``uavgnc: error:``, nothing on stdout,
no traceback, and leaves the working folder as it was (no run folder, no file).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from typer.testing import CliRunner


def tree(folder: Path) -> set[str]:
    """Every file and folder under ``folder`` (relative paths)."""
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def invoke(app, args: Sequence[object], cwd: Path):
    """Run ``uavgnc ARGS`` in-process with ``cwd`` as the working folder; returns typer's result."""
    here = Path.cwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(app, [str(a) for a in args], prog_name="uavgnc")
    finally:
        os.chdir(here)


def assert_refused(app, args: Sequence[object], cwd: Path, needle: str | None = None) -> str:
    """``uavgnc ARGS`` (run in ``cwd``) is refused by the contract; returns its error line. ``needle``: a text the
    line must contain (case-insensitive), such as the option or the file name."""
    before = tree(cwd)
    res = invoke(app, args, cwd)
    shown = f"uavgnc {' '.join(map(str, args))}\nstdout: {res.stdout!r}\nstderr: {res.stderr!r}"
    assert res.exit_code == 2, f"exit {res.exit_code} (exception {res.exception!r}) for {shown}"
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("uavgnc: error: "), shown
    assert "Traceback" not in res.stderr and res.stdout == "", shown
    assert tree(cwd) == before, f"files written: {sorted(tree(cwd) - before)} by {shown}"
    if needle is not None:
        assert needle.lower() in lines[0].lower(), f"{needle!r} not in {lines[0]!r}"
    return lines[0]
