"""One run folder's life on the command line (issue 14): made only once the flight is set up, logged to a
complete MCAP, stopped safely by SIGINT/SIGTERM, and its ``metrics.json`` saying how it was made.

Usage (every flying command)::

    session = RunSession(out, "hover-rog2", seed=seed, inputs={"arena": ("arenas", arena)})
    with session.flying() as run_dir:          # the folder and log.mcap; removed again if setup fails inside
        loop = ClosedLoop(..., recorders=(session.record,))
        session.stop_with(loop.request_stop)   # from here a signal finishes the current step, then stops
        result = loop.run()
    session.write_metrics(metrics)             # + provenance, stopped_early; session.exit_code() for the shell

The first SIGINT or SIGTERM asks the loop to stop after the simulated second it is in (the log is closed, the
metrics and map written, the progress bar and terminal restored); a second one interrupts at once.
"""

from __future__ import annotations

import hashlib
import math
import os
import shlex
import shutil
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import FrameType
from typing import Any

from uavgnc.cli.errors import EXIT_BAD_INPUT, EXIT_CRASHED, InputError
from uavgnc.io.mcap_log import McapLogger
from uavgnc.io.named_files import builtin_dir, looks_like_path
from uavgnc.io.run_folder import RunFolder

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def check_out_folder(out: Path) -> None:
    """``InputError`` unless ``--out`` is a folder or can become one (nothing is created here)."""
    for parent in (out, *out.parents):
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"--out {str(out)!r}: {str(parent)!r} is a file, not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise InputError(f"--out {str(out)!r}: the folder {str(parent)!r} is not writable")
            return


MAX_DURATION_S = 6 * 3600.0
"""Longest simulated run a command accepts [s] (a contest round is 1800 s; longer is a typing slip)."""


def check_duration(duration_s: float, option: str = "--duration") -> None:
    """``InputError`` unless ``0 < duration_s <= MAX_DURATION_S``."""
    if not (math.isfinite(duration_s) and 0 < duration_s <= MAX_DURATION_S):
        raise InputError(f"{option} must be a number of seconds in (0, {MAX_DURATION_S:g}], got {duration_s}")


def check_seed(seed: int, option: str = "--seed") -> None:
    """``InputError`` for a negative seed (NumPy seeds are non-negative integers)."""
    if seed < 0:
        raise InputError(f"{option} must be a non-negative integer, got {seed}")


def package_version() -> str:
    """The installed uavgnc version (``0+unknown`` when run from an uninstalled tree)."""
    try:
        return version("uavgnc")
    except PackageNotFoundError:
        return "0+unknown"


def describe_input(folder: str, name_or_path: str) -> dict[str, str]:
    """What a run read for one input: the name or path given, the file it resolved to and that file's SHA-256
    (a built-in name: the shipped file), so that a run can be told apart from one with an edited file."""
    if looks_like_path(name_or_path):
        path = Path(name_or_path).resolve()
        data = path.read_bytes()
    else:
        entry = builtin_dir(folder) / f"{name_or_path}.yaml"
        path = Path(str(entry))
        data = entry.read_bytes()
    return {"given": name_or_path, "file": str(path), "sha256": hashlib.sha256(data).hexdigest()}


class RunSession:
    """A run folder ``<out>/<name>-<UTC>/`` with its log, signals and metrics (module docstring).

    ``inputs`` maps a role (``arena``, ``vehicle``, ``scenario``) to ``(kind folder, name or path)``: recorded
    with their hashes in ``metrics.json``'s ``provenance``. ``argv`` defaults to this process' command line
    (``sys.argv``: the ``uavgnc`` command, or the script that called the harness).
    """

    def __init__(self, out: Path, name: str, seed: int, inputs: Mapping[str, tuple[str, str]] | None = None,
                 argv: list[str] | None = None) -> None:
        self.out = Path(out)
        self.name = name
        self.seed = seed
        self.inputs = dict(inputs or {})
        self.argv = list(sys.argv if argv is None else argv)
        self.run_dir: RunFolder | None = None
        self.logger: McapLogger | None = None
        self.stop_signal: int | None = None
        self.crashed = False
        self._stop: Callable[[], None] | None = None
        self._started_utc = datetime.now(UTC)

    # --- the folder ----------------------------------------------------------------------------------------
    @contextmanager
    def flying(self) -> Iterator[RunFolder]:
        """Create the run folder and its ``log.mcap`` and handle SIGINT/SIGTERM until the block ends. An
        exception before :meth:`stop_with` (setup: the world or the vehicle cannot be built) removes the folder
        again; one after it keeps the folder and its log (the closed log is complete either way)."""
        check_out_folder(self.out)
        self.run_dir = RunFolder.create(self.out, self.name)
        previous = self._install_handlers()
        try:
            with McapLogger(self.run_dir.log_mcap) as self.logger:
                yield self.run_dir
        except BaseException:
            if self._stop is None:  # failed while setting up: nothing was flown
                shutil.rmtree(self.run_dir.path, ignore_errors=True)
                self.run_dir = None
            raise
        finally:
            self._restore_handlers(previous)

    def record(self, topic: str, message: Any) -> None:
        """The bus recorder writing to this run's ``log.mcap``."""
        assert self.logger is not None, "RunSession.record outside flying()"
        self.logger.record(topic, message)

    def stop_with(self, request_stop: Callable[[], None]) -> None:
        """Setup is done: from now on a signal calls ``request_stop`` (the loop ends after its current step)."""
        self._stop = request_stop

    # --- signals -------------------------------------------------------------------------------------------
    def _install_handlers(self) -> dict[int, Any]:
        if threading.current_thread() is not threading.main_thread():
            return {}
        previous = {}
        for signum in _SIGNALS:
            previous[signum] = signal.getsignal(signum)
            signal.signal(signum, self._on_signal)
        return previous

    @staticmethod
    def _restore_handlers(previous: Mapping[int, Any]) -> None:
        for signum, handler in previous.items():
            signal.signal(signum, handler)

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        if self.stop_signal is not None or self._stop is None:
            # a second signal, or one during setup: stop now (setup leaves no folder)
            self.stop_signal = self.stop_signal or signum
            raise KeyboardInterrupt
        self.stop_signal = signum
        self._stop()

    @property
    def stopped_early(self) -> bool:
        return self.stop_signal is not None

    # --- results -------------------------------------------------------------------------------------------
    def provenance(self) -> dict[str, Any]:
        """How the run was made: command line, package version, seed, input files with hashes, start time."""
        return {"command": shlex.join(["uavgnc", *self.argv[1:]]), "uavgnc_version": package_version(),
                "python": sys.version.split()[0], "seed": self.seed,
                "started_utc": self._started_utc.strftime("%Y-%m-%dT%H:%M:%SZ"),
                "inputs": {role: describe_input(folder, given) for role, (folder, given) in self.inputs.items()}}

    def write_metrics(self, metrics: Mapping[str, Any]) -> dict[str, Any]:
        """Write ``metrics`` + ``stopped_early`` (+ ``stop_signal``) + ``provenance`` to ``metrics.json``;
        returns what was written."""
        assert self.run_dir is not None, "RunSession.write_metrics before flying()"
        full = {**metrics, "stopped_early": self.stopped_early, "provenance": self.provenance()}
        if self.stop_signal is not None:
            full["stop_signal"] = signal.Signals(self.stop_signal).name
        self.crashed = self.crashed or bool(metrics.get("crashed"))
        self.run_dir.write_metrics(full)
        return full


def exit_code(sessions: list[RunSession]) -> int:
    """The process' exit code after its runs (``cli.errors``): 128 + the signal if one stopped them, 3 if a
    vehicle crashed, else 0; says on stderr which run stopped or crashed."""
    code = 0
    for s in sessions:
        where = s.run_dir.path if s.run_dir is not None else s.out
        if s.stop_signal is not None:
            print(f"uavgnc: stopped by {signal.Signals(s.stop_signal).name}; the run folder is complete: {where}",
                  file=sys.stderr)
            return 128 + s.stop_signal
        if s.crashed:
            print(f"uavgnc: the vehicle crashed; see {where}/metrics.json", file=sys.stderr)
            code = EXIT_CRASHED
    return code


__all__ = ["EXIT_BAD_INPUT", "RunSession", "check_duration", "check_out_folder", "check_seed", "describe_input",
           "exit_code"]
