"""The float forms of the quaternion product and rotation (the array forms wrap them) and the cross product
agree with the array forms bit for bit and with independent formulations to rounding: R{p ⊗ q} = R{p} R{q}
(eq. 1.21), the rotation matrix, the skew-matrix product (eq. 1.19); ``cross`` gives ``np.cross``'s bits."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from uavgnc.core.rotations import (
    cross,
    quat_mul,
    quat_mul_floats,
    quat_rotate,
    quat_rotate_floats,
    quat_to_rotmat,
    skew,
)

_component = st.floats(-1.0, 1.0, allow_nan=False, width=64)
_quat = st.tuples(_component, _component, _component, _component).filter(lambda q: sum(c * c for c in q) > 1e-3)
_vec = st.tuples(*(st.floats(-50.0, 50.0, allow_nan=False),) * 3)


def _unit(q):
    return tuple((np.asarray(q) / np.linalg.norm(q)).tolist())


@settings(max_examples=300, deadline=None)
@given(_quat, _quat)
def test_product_is_bit_identical_and_composes_rotations(p, q):
    p, q = _unit(p), _unit(q)
    fast = np.array(quat_mul_floats(p, q))
    np.testing.assert_array_equal(fast, quat_mul(p, q))
    np.testing.assert_allclose(quat_to_rotmat(fast), quat_to_rotmat(p) @ quat_to_rotmat(q), atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(_quat, _vec)
def test_rotation_is_bit_identical_and_is_the_matrix_product(q, v):
    q = _unit(q)
    fast = np.array(quat_rotate_floats(q, v))
    np.testing.assert_array_equal(fast, quat_rotate(q, v))
    np.testing.assert_allclose(fast, quat_to_rotmat(q) @ np.array(v), atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40))
def test_cross_is_numpys_bit_for_bit_and_the_skew_product(seed, n):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(n, 3)) * 10.0, rng.normal(size=(n, 3))
    np.testing.assert_array_equal(cross(a, b), np.cross(a, b))
    np.testing.assert_array_equal(cross(a[0], b), np.cross(a[0], b))  # one vector against many
    np.testing.assert_array_equal(cross(a[0], b[0]), np.cross(a[0], b[0]))
    np.testing.assert_allclose(cross(a[0], b[0]), skew(a[0]) @ b[0], atol=1e-12)  # eq. 1.19
