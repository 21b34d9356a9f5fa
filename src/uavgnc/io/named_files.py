"""Files given by a built-in name or a path (arenas, scenarios, vehicles): one rule for all three.

A string ending in ``.yaml``/``.yml`` or holding a path separator is a file path (relative paths resolved
against ``relative_to`` when given); anything else names a shipped file ``uavgnc/data/<folder>/<name>.yaml``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path


def looks_like_path(s: str) -> bool:
    """True if ``s`` is a file path rather than a built-in name."""
    return s.endswith((".yaml", ".yml")) or os.sep in s or "/" in s


def builtin_dir(folder: str) -> Traversable:
    """The package folder of the shipped files of one kind (``arenas``, ``scenarios``, ``vehicles``)."""
    return resources.files("uavgnc") / "data" / folder


def builtin_names(folder: str) -> tuple[str, ...]:
    """Names of the shipped ``.yaml`` files in ``uavgnc/data/<folder>``, sorted."""
    return tuple(sorted(p.name[: -len(".yaml")] for p in builtin_dir(folder).iterdir() if p.name.endswith(".yaml")))


def read_named(name_or_path: str | os.PathLike[str], folder: str, kind: str, error: type[Exception],
               relative_to: Path | None = None, choices: Sequence[str] | None = None) -> tuple[str, str]:
    """(source label, text) of a ``kind`` file given as a path or a built-in name; ``error`` (message naming the
    file, or the unknown name and the ``choices``, default the shipped names sorted) when it cannot be read."""
    s = os.fspath(name_or_path)
    if looks_like_path(s):
        p = Path(s)
        if not p.is_absolute() and relative_to is not None:
            p = relative_to / p
        try:
            return str(p), p.read_text(encoding="utf-8")
        except OSError as e:
            raise error(f"{p}: cannot read the {kind} file: {e.strerror or e}") from e
        except UnicodeDecodeError as e:
            raise error(f"{p}: the {kind} file is not UTF-8 text (byte {e.start} is {e.object[e.start]:#04x})") from e
    entry = builtin_dir(folder) / f"{s}.yaml"
    if not entry.is_file():
        raise error(f"unknown {kind} {s!r}; built-in {kind}s: {', '.join(choices or builtin_names(folder))} "
                    "(or give the path of a .yaml file)")
    return str(entry), entry.read_text(encoding="utf-8")
