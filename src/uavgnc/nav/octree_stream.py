"""Reading an OctoMap's leaves fast (``nav.mapping``): the live tree's ``.ot`` stream walked by numba kernels.

``OcTree.write()`` streams the tree in OctoMap's ``.ot`` layout (depth first, children 0..7, each node a float32
log-odds and a byte whose bit i says that child i exists); ``stream_leaves`` walks it into the leaves' keys,
depths and classes, and ``max_likelihood_prune`` replays OctoMap's ``toMaxLikelihood`` + ``prune`` (which
``writeBinary`` applies before writing a ``.bt``) on that list, so the leaves are those, in the order, of the
``.bt`` read back. ``key_centres`` gives their centres and sides, ``split_classes`` the occupied and free sets.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import pyoctomap
from numpy.typing import NDArray

Array = NDArray[np.float64]

_TREE_DEPTH = 16  # OctoMap keys have 16 bits an axis; key 2^15 is the root's centre (coordinate 0)
_OT_NODE = np.dtype([("log_odds", "<f4"), ("children", "u1")])  # one node of the .ot stream
_KEY_AXES = 1 + (1 << 16) + (1 << 32)  # a packed key is x + y·2^16 + z·2^32 (one 16-bit field an axis)


@nb.njit(cache=True)
def split_classes(centres: Array, sizes: Array, occupied: NDArray[np.bool_]
                   ) -> tuple[tuple[Array, Array, Array], tuple[Array, Array, Array]]:
    """The occupied and the free leaves, each as (centres (n, 3) [m], sides (n,) [m], extent (2, 3) [m]: the
    lower and upper corner of the box of their cubes; zeros when there are none), in table order."""
    out = []
    for cls in (True, False):
        n = 0
        for i in range(len(sizes)):
            n += occupied[i] == cls
        c, s = np.empty((n, 3)), np.empty(n)
        extent = np.zeros((2, 3))
        if n:
            extent[0, :], extent[1, :] = np.inf, -np.inf
        j = 0
        for i in range(len(sizes)):
            if occupied[i] != cls:
                continue
            c[j], s[j] = centres[i], sizes[i]
            for a in range(3):
                extent[0, a] = min(extent[0, a], centres[i, a] - 0.5 * sizes[i])
                extent[1, a] = max(extent[1, a], centres[i, a] + 0.5 * sizes[i])
            j += 1
        out.append((c, s, extent))
    return out[0], out[1]


def ot_nodes(tree: pyoctomap.OcTree) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """(log-odds, child bit masks) of the nodes of ``tree`` in its ``.ot`` stream (``OcTree::writeNodesRecurs``:
    depth first, children 0..7; bit i of the mask set when child i exists), read from ``OcTree.write()``."""
    buf = tree.write()
    if not isinstance(buf, bytes):
        raise OSError("OctoMap could not serialise the tree")
    start = buf.index(b"\ndata\n") + len(b"\ndata\n")
    size = next(int(line.split()[1]) for line in buf[:start].split(b"\n") if line.startswith(b"size "))
    nodes = np.frombuffer(buf, dtype=_OT_NODE, count=size, offset=start)
    return nodes["log_odds"], nodes["children"]


@nb.njit(cache=True)
def child_key(key: int, depth: int, slot: int) -> int:
    """Packed minimum-corner key of child ``slot`` (x + 2y + 4z, OctoMap's ``computeChildIdx``) of the node at
    ``depth`` whose minimum-corner key is ``key``."""
    step = np.int64(1) << (_TREE_DEPTH - 1 - depth)
    return key + step * ((slot & 1) + (((slot >> 1) & 1) << 16) + (((slot >> 2) & 1) << 32))


@nb.njit(cache=True)
def stream_leaves(children: NDArray[np.uint8], log_odds: NDArray[np.float32], threshold: np.float32
                   ) -> tuple[NDArray[np.int64], NDArray[np.int8], NDArray[np.bool_], int]:
    """Walk a depth-first ``.ot`` stream given its nodes' child masks and log-odds: (packed minimum-corner
    key, depth, log-odds >= ``threshold``) of each leaf in stream order, and the number of nodes the walk
    used (``len(children)`` when the stream is consistent)."""
    n = len(children)
    occupied = np.empty(n, np.bool_)
    key = np.empty(n, np.int64)
    depth = np.empty(n, np.int8)
    mask = np.zeros(_TREE_DEPTH, np.int64)  # the inner nodes from the root down to the current node
    corner = np.zeros(_TREE_DEPTH, np.int64)
    slot = np.zeros(_TREE_DEPTH, np.int64)  # the child of each of them being walked
    k = n_leaf = 0
    cur_key, cur_depth, top = np.int64(0), 0, -1
    while k < n:
        m = np.int64(children[k])
        k += 1
        if m != 0:  # inner node: descend into its first child
            if cur_depth >= _TREE_DEPTH:
                return key[:0], depth[:0], occupied[:0], -1
            top = cur_depth
            mask[top], corner[top] = m, cur_key
            s = 0
            while not (m >> s) & 1:
                s += 1
            slot[top] = s
            cur_key, cur_depth = child_key(cur_key, top, s), top + 1
            continue
        key[n_leaf], depth[n_leaf], occupied[n_leaf] = cur_key, cur_depth, log_odds[k - 1] >= threshold
        n_leaf += 1
        while top >= 0:  # climb to the next existing child of an ancestor
            s = slot[top] + 1
            while s < 8 and not (mask[top] >> s) & 1:
                s += 1
            if s < 8:
                slot[top] = s
                cur_key, cur_depth = child_key(corner[top], top, s), top + 1
                break
            top -= 1
        if top < 0:
            break
    if top >= 0:  # the stream ended inside the tree
        return key[:0], depth[:0], occupied[:0], -1
    return key[:n_leaf], depth[:n_leaf], occupied[:n_leaf], k


@nb.njit(cache=True)
def max_likelihood_prune(key: NDArray[np.int64], depth: NDArray[np.int8], occupied: NDArray[np.bool_]
                          ) -> tuple[NDArray[np.int64], NDArray[np.int8], NDArray[np.bool_]]:
    """OctoMap's ``toMaxLikelihood`` + ``prune`` on a depth-first leaf list: from depth 15 up to 1, a node
    whose 8 children are leaves of one class becomes a leaf of that class; OctoMap stops at the first depth
    where nothing merges. The 8 children of such a node are consecutive in depth-first order."""
    key, depth, occupied = key.copy(), depth.copy(), occupied.copy()
    n = len(key)
    for d in range(_TREE_DEPTH - 1, 0, -1):
        span = _TREE_DEPTH - d  # a node at depth d spans 2^span keys an axis
        parent_bits = ~(((np.int64(1) << span) - 1) * _KEY_AXES)
        first_bit = (np.int64(1) << (span - 1)) * _KEY_AXES
        out = i = merged = 0
        while i < n:
            step = 1
            if i + 7 < n and depth[i] == d + 1 and (key[i] & first_bit) == 0:
                parent = key[i] & parent_bits
                step = 8
                for j in range(i + 1, i + 8):
                    if depth[j] != d + 1 or occupied[j] != occupied[i] or (key[j] & parent_bits) != parent:
                        step = 1
                        break
            key[out], occupied[out] = key[i], occupied[i]
            if step == 8:
                depth[out] = d
                merged += 1
            else:
                depth[out] = depth[i]
            out += 1
            i += step
        n = out
        if merged == 0:
            break
    return key[:n], depth[:n], occupied[:n]


@nb.njit(cache=True)
def key_centres(key: NDArray[np.int64], depth: NDArray[np.int8], resolution_m: float) -> tuple[Array, Array]:
    """(centres (n, 3) [m], sides (n,) [m]) of nodes given their packed keys and depths, as OctoMap's
    ``keyToCoord(key, depth)`` and ``getNodeSize(depth)``; centres rounded to float32 like its ``point3d``."""
    n = len(key)
    centres = np.zeros((n, 3))
    sizes = np.empty(n)
    origin = np.int64(1) << (_TREE_DEPTH - 1)
    for i in range(n):
        span = _TREE_DEPTH - np.int64(depth[i])
        sizes[i] = resolution_m * float(np.int64(1) << span)
        if depth[i] == 0:
            continue  # the root is centred on the origin
        for a in range(3):
            k = ((key[i] >> (16 * a)) & 0xFFFF) - origin
            centres[i, a] = np.float32((float(k >> span) + 0.5) * sizes[i])
    return centres, sizes


# --- scoring against ground truth ------------------------------------------------------------------------
