"""Compiled CDR encoders for ROS 2 message definitions: the MCAP log's per-type serialiser (issue 13).

``mcap_ros2``'s dynamic encoder walks the parsed definition for every message (≈ 110 µs for an Odometry);
this module reads a concatenated ``ros2msg`` schema once and generates one Python function per type that
writes the same bytes with a few ``struct.pack`` calls: nested fixed-size fields are flattened, and runs of
primitives of one size are packed together (aligned once, as CDR aligns each primitive to its size).

The wire format is XCDR1, little endian, as ROS 2 and ``mcap_ros2`` write it: the 4-byte encapsulation header
``00 01 00 00``; each primitive aligned to its size (≤ 8) from the end of the header; ``string`` as a
``uint32`` length including the terminating NUL, then the bytes and the NUL; ``T[]`` and ``T[<=N]`` as a
``uint32`` count then the elements; ``T[N]`` as N elements. A missing field takes the definition's default
(or zero / "" / empty). ``tests/io/test_cdr_encoder.py`` checks every logged type byte for byte against
``mcap_ros2``'s encoder.
"""

from __future__ import annotations

import functools
import re
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

Encoder = Callable[[Mapping[str, Any]], bytes]

#: ROS 2 primitive → struct format character (little endian) and size [bytes].
PRIMITIVES: dict[str, tuple[str, int]] = {
    "bool": ("?", 1), "byte": ("B", 1), "char": ("B", 1), "uint8": ("B", 1), "int8": ("b", 1),
    "uint16": ("H", 2), "int16": ("h", 2), "uint32": ("I", 4), "int32": ("i", 4), "float32": ("f", 4),
    "uint64": ("Q", 8), "int64": ("q", 8), "float64": ("d", 8),
}
_SEPARATOR = re.compile(r"^={10,}\s*$", re.MULTILINE)
_FIELD = re.compile(r"^\s*([A-Za-z0-9_/]+)(<=\d+)?(\[(<=)?(\d*)\])?\s+([A-Za-z0-9_]+)\s*(.*)$")


@dataclass(frozen=True)
class Field:
    """One field of a message definition: its type (primitive, ``string`` or ``pkg/Type``), array kind
    (None, ``"fixed"`` with ``length``, or ``"sequence"``), name and default (a Python literal or None)."""

    type: str
    array: str | None
    length: int
    name: str
    default: Any


def _literal(text: str, type_: str) -> Any:
    text = text.strip()
    if not text:
        return None
    if type_ == "string":
        return text.strip("\"'")
    if type_ == "bool":
        return text.lower() in ("true", "1")
    if type_ in ("float32", "float64"):
        return float(text)
    return int(text, 0)


def parse_msgdef(datatype: str, text: str) -> dict[str, tuple[Field, ...]]:
    """The field lists of ``datatype`` and of every type its concatenated schema defines, keyed ``pkg/Type``."""
    sections = _SEPARATOR.split(text)
    out: dict[str, tuple[Field, ...]] = {}
    for k, section in enumerate(sections):
        lines = section.strip("\n").splitlines()
        if k == 0:
            name = _short(datatype)
        else:
            head = lines.pop(0).strip()
            if not head.startswith("MSG:"):
                raise ValueError(f"schema section {k} of {datatype} does not start with 'MSG: pkg/Type': {head!r}")
            name = _short(head[4:].strip())
        package = name.split("/")[0]
        fields = []
        for line in lines:
            line = line.split("#", 1)[0].rstrip()
            if not line.strip():
                continue
            m = _FIELD.match(line)
            if m is None:
                raise ValueError(f"cannot parse the field line {line!r} of {name}")
            type_, _, arr, bounded, n, fname, rest = m.groups()
            if rest.startswith("="):  # a constant: not serialised
                continue
            if type_ not in PRIMITIVES and type_ != "string":
                type_ = _resolve(type_, package)
            array = None if arr is None else ("sequence" if bounded or not n else "fixed")
            fields.append(Field(type_, array, int(n) if array == "fixed" else 0, fname,
                                None if array else _literal(rest, type_)))
        out[name] = tuple(fields)
    return out


def _short(datatype: str) -> str:
    parts = datatype.split("/")
    return f"{parts[0]}/{parts[-1]}"


def _resolve(type_: str, package: str) -> str:
    if "/" in type_:
        return _short(type_)
    if type_ == "Header":
        return "std_msgs/Header"
    return f"{package}/{type_}"


class _Generator:
    """Writes the source of one encoder function per type (``_enc_<n>(m, b)`` appends ``m`` to ``b``)."""

    def __init__(self, types: Mapping[str, tuple[Field, ...]]) -> None:
        self.types = types
        self.names: dict[str, str] = {}
        self.sources: list[str] = []
        self.constants: dict[str, Any] = {}

    def function(self, type_: str) -> str:
        if type_ not in self.names:
            if type_ not in self.types:
                raise ValueError(f"no definition of {type_} in the schema")
            self.names[type_] = f"_enc_{len(self.names)}"
            body: list[str] = []
            self._fields(type_, "m", body, 1)
            self.sources.append(f"def {self.names[type_]}(m, b):\n" + ("\n".join(body) or "    pass") + "\n")
        return self.names[type_]

    def _const(self, value: Any) -> str:
        key = f"_c{len(self.constants)}"
        self.constants[key] = value
        return key

    def _flat(self, type_: str, expr: str) -> list[tuple[str, int, str]] | None:
        """(format, size, value expression) of every primitive of a fixed-size type, in order; None when the
        type holds a string, a sequence or a fixed array of messages."""
        out: list[tuple[str, int, str]] = []
        for f in self.types[type_]:
            if f.type == "string" or f.array == "sequence":
                return None
            if f.type in PRIMITIVES:
                out.append(self._primitive(f, expr))
                continue
            if f.array == "fixed":
                return None
            inner = self._flat(f.type, f"{expr}.get({f.name!r}, _EMPTY)")
            if inner is None:
                return None
            out.extend(inner)
        return out

    def _primitive(self, f: Field, expr: str) -> tuple[str, int, str]:
        """A primitive field (or a fixed array of them) as (format, size, value expression)."""
        c, size = PRIMITIVES[f.type]
        if f.array == "fixed":
            zeros = self._const((False if f.type == "bool" else 0,) * f.length)
            return f"{f.length}{c}", size, f"*{expr}.get({f.name!r}, {zeros})"
        zero = False if f.type == "bool" else (0.0 if c in "fd" else 0)
        return c, size, f"{expr}.get({f.name!r}, {f.default if f.default is not None else zero!r})"

    def _fields(self, type_: str, expr: str, body: list[str], depth: int) -> None:
        pad = "    " * depth
        run: list[tuple[str, int, str]] = []

        def flush() -> None:
            if not run:
                return
            size = run[0][1]
            fmt = "<" + "".join(c for c, _, _ in run)
            body.append(f"{pad}_align(b, {size}); b += _pack({fmt!r}, {', '.join(v for _, _, v in run)})")
            run.clear()

        def add(items: list[tuple[str, int, str]]) -> None:
            for item in items:
                if run and run[-1][1] != item[1]:
                    flush()
                run.append(item)

        for f in self.types[type_]:
            value = f"{expr}.get({f.name!r})"
            if f.type in PRIMITIVES and f.array != "sequence":
                add([self._primitive(f, expr)])
            elif f.array is None and f.type != "string":
                flat = self._flat(f.type, f"{expr}.get({f.name!r}, _EMPTY)")
                if flat is not None:
                    add(flat)
                    continue
                flush()
                body.append(f"{pad}{self.function(f.type)}({expr}.get({f.name!r}, _EMPTY), b)")
            elif f.type == "string" and f.array is None:
                flush()
                default = repr(f.default or "")
                body.append(f"{pad}_string(b, {expr}.get({f.name!r}, {default}))")
            elif f.type in PRIMITIVES:  # a sequence of primitives
                flush()
                c, size = PRIMITIVES[f.type]
                body.append(f"{pad}_sequence(b, {value}, {c!r}, {size})")
            else:  # strings or messages, fixed or sequence
                flush()
                item = "_string(b, v)" if f.type == "string" else f"{self.function(f.type)}(v, b)"
                seq = f"{value} or ()"
                if f.array == "sequence":
                    body.append(f"{pad}_align(b, 4); b += _pack('<I', len({seq}))")
                body.append(f"{pad}for v in {seq}:")
                body.append(f"{pad}    {item}")
        flush()


def align(b: bytearray, size: int) -> None:
    """Pad ``b`` (the 4-byte encapsulation header included) so the payload offset is a multiple of ``size``."""
    r = (len(b) - 4) % size
    if r:
        b += bytes(size - r)


@functools.lru_cache(maxsize=1024)
def string_bytes(s: str) -> bytes:
    """A CDR string after its alignment: uint32 length with the NUL, UTF-8 bytes, NUL (frame ids, names and
    other strings repeat from message to message, so each is encoded once)."""
    data = s.encode("utf-8")
    return struct.pack("<I", len(data) + 1) + data + b"\x00"


def write_string(b: bytearray, s: str) -> None:
    """Append a CDR string: its uint32 length aligned to 4, the UTF-8 bytes, the NUL."""
    align(b, 4)
    b += string_bytes(s)


def _sequence(b: bytearray, values: Any, char: str, size: int) -> None:
    align(b, 4)
    if values is None:
        b += b"\x00\x00\x00\x00"
        return
    if char == "B" and isinstance(values, (bytes, bytearray, memoryview)):
        b += struct.pack("<I", len(values))
        b += values
        return
    n = len(values)
    b += struct.pack("<I", n)
    if n:
        align(b, size)
        b += struct.pack(f"<{n}{char}", *values)


def compile_encoder(datatype: str, schema_text: str) -> Encoder:
    """The encoder of ``datatype`` (``pkg/msg/Type``) from its concatenated ``ros2msg`` schema: a function of a
    field mapping (nested mappings, sequences, ``bytes`` for ``uint8[]``) returning the CDR payload."""
    types = parse_msgdef(datatype, schema_text)
    gen = _Generator(types)
    top = gen.function(_short(datatype))
    namespace: dict[str, Any] = {"_pack": struct.pack, "_align": align, "_string": write_string,
                                 "_sequence": _sequence, "_EMPTY": {}, **gen.constants}
    exec(compile("\n".join(reversed(gen.sources)), f"<cdr encoder {datatype}>", "exec"), namespace)
    encode_into = namespace[top]

    def encode(message: Mapping[str, Any]) -> bytes:
        b = bytearray(b"\x00\x01\x00\x00")
        encode_into(message, b)
        return bytes(b)

    encode.__doc__ = f"CDR payload of a {datatype} given as a field mapping."
    return encode
