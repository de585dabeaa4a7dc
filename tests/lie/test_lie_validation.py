"""Validators and input errors: non-rotations, wrong shapes and non-finite values are rejected
with a ValueError that names the argument."""

from __future__ import annotations

import jax
import numpy as np
import pytest
from hypothesis import given, settings
import hypothesis.strategies as st

from lie_testing import batch_shapes, random_element, random_rotation, seeds
from msvi.lie import se3, so3

SETTINGS = settings(max_examples=30, deadline=None)


@SETTINGS
@given(seed=seeds, shape=batch_shapes)
def test_valid_elements_pass(seed, shape):
    rng = np.random.default_rng(seed)
    R, _ = random_rotation(rng, shape)
    np.testing.assert_array_equal(np.asarray(so3.check_rotation(R)), R)
    g, _ = random_element(rng, se3, shape)
    np.testing.assert_array_equal(np.asarray(se3.check(g)), g)


@SETTINGS
@given(seed=seeds, shape=batch_shapes, size=st.floats(1e-9, 1e-1), entry=st.integers(0, 8))
def test_perturbed_rotation_rejected(seed, shape, size, entry):
    """A perturbation above atol of any one entry of one element is caught and located."""
    rng = np.random.default_rng(seed)
    R, _ = random_rotation(rng, shape)
    idx = tuple(int(rng.integers(0, n)) for n in shape)
    R[idx + divmod(entry, 3)] += size * rng.choice([-1.0, 1.0])
    with pytest.raises(ValueError, match="R_test is not a rotation matrix") as err:
        so3.check_rotation(R, name="R_test", atol=1e-10)
    if shape:
        assert f"batch index {idx}" in str(err.value)
    g = np.zeros((*shape, 4, 4))
    g[..., :3, :3], g[..., 3, 3] = R, 1.0
    with pytest.raises(ValueError, match="rotation block of g_test"):
        se3.check(g, name="g_test")


def test_check_rotation_messages():
    with pytest.raises(ValueError, match=r"Q is not a rotation matrix.*det R = -1"):
        so3.check_rotation(np.diag([1.0, 1.0, -1.0]), name="Q")  # orthogonal, det -1
    with pytest.raises(ValueError, match=r"Q is not a rotation matrix: max \|R\^T R - I\|"):
        so3.check_rotation(1.001 * np.eye(3), name="Q")
    with pytest.raises(ValueError, match="Q contains non-finite values"):
        so3.check_rotation(np.full((2, 3, 3), np.nan), name="Q")
    R = np.broadcast_to(np.eye(3), (4, 3, 3)).copy()
    R[2, 0, 0] = np.inf
    with pytest.raises(ValueError, match=r"Q contains non-finite values .*\(2, 0, 0\)"):
        so3.check_rotation(R, name="Q")
    for bad in (np.eye(4), np.zeros(3), np.zeros((2, 3, 4))):
        with pytest.raises(ValueError, match=r"Q must have shape \(\.\.\., 3, 3\)"):
            so3.check_rotation(bad, name="Q")
    with pytest.raises(ValueError, match="Q must be a real array"):
        so3.check_rotation("not a matrix", name="Q")
    # the tolerance is honoured
    R = np.eye(3)
    R[0, 1] = 1e-12
    so3.check_rotation(R)
    with pytest.raises(ValueError, match="atol = 1e-14"):
        so3.check_rotation(R, atol=1e-14)
    assert so3.check_rotation(np.eye(3)).shape == (3, 3)
    assert so3.check_rotation(np.zeros((0, 3, 3))).shape == (0, 3, 3)


def test_se3_check_messages():
    g = np.eye(4)
    g[3, 2] = 1.0
    with pytest.raises(ValueError, match=r"g0 is not a homogeneous SE\(3\) matrix: last row"):
        se3.check(g, name="g0")
    g = np.broadcast_to(np.eye(4), (3, 4, 4)).copy()
    g[1, 3, 3] = 2.0
    with pytest.raises(ValueError, match=r"g0 .* at batch index \(1,\)"):
        se3.check(g, name="g0")
    g = np.eye(4)
    g[:3, :3] = np.diag([-1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="rotation block of g0 is not a rotation"):
        se3.check(g, name="g0")
    g = np.eye(4)
    g[0, 3] = np.nan
    with pytest.raises(ValueError, match="g0 contains non-finite values"):
        se3.check(g, name="g0")
    with pytest.raises(ValueError, match=r"g0 must have shape \(\.\.\., 4, 4\)"):
        se3.check(np.eye(3), name="g0")


def test_validators_under_tracing_are_transparent():
    """Host-side checks cannot see traced values; inside jit they return their input."""
    f = jax.jit(lambda g: (se3.check(g), so3.check_rotation(g[:3, :3])))
    g, R = f(2.0 * np.eye(4))  # not checked under tracing
    np.testing.assert_array_equal(np.asarray(g), 2.0 * np.eye(4))
    np.testing.assert_array_equal(np.asarray(R), 2.0 * np.eye(3))


@pytest.mark.parametrize(
    "fn, arg, message",
    [
        (so3.exp, np.zeros(4), r"so3.exp: w must have shape \(\.\.\., 3\)"),
        (so3.log, np.eye(4), r"so3.log: R must have shape \(\.\.\., 3, 3\)"),
        (so3.hat, np.zeros((2, 6)), r"so3.hat: w must have shape"),
        (so3.dcay_inv, np.zeros(()), r"so3.dcay_inv: w must have shape"),
        (se3.exp, np.zeros(3), r"se3.exp: xi must have shape \(\.\.\., 6\)"),
        (se3.log, np.eye(3), r"se3.log: g must have shape \(\.\.\., 4, 4\)"),
        (se3.cay_inv, np.eye(3), r"se3.cay_inv: g must have shape"),
        (se3.Ad, np.zeros((4, 3)), r"se3.Ad: g must have shape"),
        (se3.dexp_inv, np.zeros(5), r"se3.dexp_inv: xi must have shape"),
    ],
)
def test_shape_errors(fn, arg, message):
    with pytest.raises(ValueError, match=message):
        fn(arg)
