"""Reading an input file as text, with the one message every command gives for a file that is not text."""

from __future__ import annotations

import os
from pathlib import Path


class TextFileError(ValueError):
    """An input file that cannot be read as UTF-8 text; the message names the file (and the line)."""


def read_text(path: str | os.PathLike[str], what: str) -> str:
    """The UTF-8 text of ``path`` (a byte-order mark dropped). ``TextFileError`` for a directory, a file that
    cannot be read, a byte that is not UTF-8 or a NUL byte, naming ``what`` the file is, its path and the line."""
    p = Path(path)
    if p.is_dir():
        raise TextFileError(f"cannot read {what} {str(p)!r}: is a directory")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise TextFileError(f"cannot read {what} {str(p)!r}: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise TextFileError(f"{p}:{line}: not a text {what} (byte 0x{data[exc.start]:02x} is not UTF-8)") from None
    if "\x00" in text:
        raise TextFileError(f"{p}:{text[: text.index(chr(0))].count(chr(10)) + 1}: not a text {what} (NUL byte)")
    return text


def number_of_text(value: object) -> object:
    """A number written as text as a float (YAML 1.1 reads ``5e2``, without a dot, as a string); any other value
    unchanged."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value
