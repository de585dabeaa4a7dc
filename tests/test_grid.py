import numpy as np
import pytest

from msvi import Grid
from msvi.grid import RECTANGLE, TRIANGLE


def test_grid_coordinates_and_transpose():
    g = Grid(N=4, A=3, dt=0.5, ds=0.25, t0=1.0, s0=-1.0)
    assert g.shape == (5, 4)
    assert g.T == 2.0 and g.L == 0.75
    np.testing.assert_array_equal(g.times, [1.0, 1.5, 2.0, 2.5, 3.0])
    np.testing.assert_array_equal(g.positions, [-1.0, -0.75, -0.5, -0.25])
    t = g.transposed()
    assert (t.N, t.A, t.dt, t.ds, t.t0, t.s0) == (3, 4, 0.25, 0.5, -1.0, 1.0)
    assert t.transposed() == g
    assert hash(g) == hash(Grid(N=4, A=3, dt=0.5, ds=0.25, t0=1.0, s0=-1.0))


def test_cells():
    assert TRIANGLE.offsets == ((0, 0), (1, 0), (0, 1))
    assert TRIANGLE.transposed().offsets == ((0, 0), (0, 1), (1, 0))
    assert RECTANGLE.n_vertices == 4


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(N=1, A=4, dt=0.1, ds=0.1), "N must be at least 2, got N=1"),
        (dict(N=4, A=0, dt=0.1, ds=0.1), "A must be at least 2, got A=0"),
        (dict(N=4.0, A=4, dt=0.1, ds=0.1), "N must be an integer"),
        (dict(N=4, A=4, dt=0.0, ds=0.1), "dt must be a positive finite step, got dt=0.0"),
        (dict(N=4, A=4, dt=0.1, ds=-2), "ds must be a positive finite step, got ds=-2"),
        (dict(N=4, A=4, dt=float("nan"), ds=0.1), "dt must be a positive finite step"),
        (dict(N=4, A=4, dt=0.1, ds=float("inf")), "ds must be a positive finite step"),
        (dict(N=4, A=4, dt=0.1, ds=0.1, t0=float("nan")), "t0 must be finite"),
    ],
)
def test_grid_rejects_bad_input(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        Grid(**kwargs)


def test_check_field_names_shape_and_nonfinite_entry():
    g = Grid(N=3, A=2, dt=0.1, ds=0.1)
    with pytest.raises(ValueError, match=r"phi must have shape .* = \(4, 3, 2\), got \(4, 3\)"):
        g.check_field(np.zeros((4, 3)), (2,))
    bad = np.zeros((4, 3))
    bad[2, 1] = np.inf
    with pytest.raises(ValueError, match=r"phi has a non-finite value inf at index \(2, 1\)"):
        g.check_field(bad, ())
