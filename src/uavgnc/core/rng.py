"""Seeded random generators: one scenario seed, split per component with ``SeedSequence.spawn``.

The same seed and the same list of component names give the same generators, bit for bit.
"""

from __future__ import annotations

import zlib

import numpy as np


def make_rng(seed: int) -> np.random.Generator:
    """A PCG64 generator for an integer seed."""
    return np.random.default_rng(np.random.SeedSequence(seed))


def spawn_rngs(seed: int, names: list[str] | tuple[str, ...]) -> dict[str, np.random.Generator]:
    """Independent generators, one per component name, from one scenario seed.

    Order matters: the i-th name always gets the i-th child of ``SeedSequence(seed)``; append new
    components at the end to keep the streams of existing ones.
    """
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate component names in {names!r}")
    children = np.random.SeedSequence(seed).spawn(len(names))
    return {name: np.random.default_rng(child) for name, child in zip(names, children, strict=True)}


def component_seed(seed: int, name: str) -> np.random.SeedSequence:
    """The ``SeedSequence`` of the component ``name`` of a scenario seed, keyed by the name (a CRC-32 of it as
    the spawn key), not by position: adding or removing another component never changes this stream."""
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"a scenario seed must be a non-negative integer, got {seed!r}")
    return np.random.SeedSequence(seed, spawn_key=(zlib.crc32(name.encode("utf-8")),))


def component_rng(seed: int, name: str) -> np.random.Generator:
    """A generator of the component ``name`` of a scenario seed (``component_seed``)."""
    return np.random.default_rng(component_seed(seed, name))
