"""The beam's time-midpoint cells in closed form (msvi.models.beam.midpoint_cells) against the
generic cells of the banded level solve (automatic differentiation of the density): the same
rows, Jacobian blocks, carried partials and rounding floor, to the rounding of the new
strain. (The marches with either cell: tests/lie_rectangle/test_stiff_implicit.py.)"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from msvi import Grid
from msvi.lie.rectangle_step import RectanglePlan, _banded_functions
from msvi.models.beam import Beam, CrossSection, Material
from msvi.models.beam.midpoint_cells import CayleyTimeMidpointBeamCells

EPS = float(np.finfo(np.float64).eps)
STEEL = Material.steel()
SECTION = CrossSection.square(0.01, STEEL)


def bent_level(A, ds, kappa=0.3):
    """A level bent about d_1 and twisted a little, off the identity in every component."""
    g = np.tile(np.eye(4), (A + 1, 1, 1))
    s = np.arange(A + 1) * ds
    th, ph = kappa * s, 0.05 * s
    c, sn, cp, sp = np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
    Rx = np.zeros((A + 1, 3, 3))
    Rx[:, 0, 0], Rx[:, 1, 1], Rx[:, 1, 2], Rx[:, 2, 1], Rx[:, 2, 2] = 1, c, -sn, sn, c
    Rz = np.zeros((A + 1, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = cp, -sp, sp, cp, 1
    g[:, :3, :3] = Rx @ Rz
    g[:, 1, 3], g[:, 2, 3] = (1 - c) / kappa, sn / kappa * (1 + 1e-4)
    return g


@pytest.fixture(scope="module")
def functions():
    """The functions of the banded level solve of a bent steel level under gravity (natural
    sides: every row tested), with the generic and with the closed-form cells, and
    velocities of every component."""
    A, ds, dt = 12, 0.02, 1e-3
    beam = Beam(STEEL, SECTION, gravity=(0.3, -1.0, -9.81), quadrature="time-midpoint")
    lag, grid = beam.lagrangian, Grid(N=4, A=A, dt=dt, ds=ds)
    g = jnp.asarray(bent_level(A, ds))
    rng = np.random.default_rng(0)
    xi = jnp.asarray(rng.normal(size=(A + 1, 6)) * np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1]))
    known = jnp.asarray(rng.normal(size=(A + 1, 6)))
    out = {}
    for closed in (False, True):
        plan = RectanglePlan(lag, grid, True, True, 1e-12, 25, closed_form=closed)
        out[closed] = tuple(jax.jit(f) for f in _banded_functions(plan, g, known, jnp.abs(known),
                                                                  xi, xi, 0.0))
    return out, xi


def test_the_beam_has_closed_form_time_midpoint_cells():
    beam = Beam(STEEL, SECTION, quadrature="time-midpoint")
    assert beam.lagrangian.closed_form_step == CayleyTimeMidpointBeamCells()
    assert Beam(STEEL, SECTION, quadrature="midpoint").lagrangian.closed_form_step is None


def test_closed_form_rows_are_the_generic_rows_to_the_rounding_of_the_new_strain(functions):
    """The rows ``R_a`` of the level and the partials carried to the next step differ by no
    more than the rounding of the two strains of their cells, plus ``8 ε`` of their scale:
    twice the rounding floor of the solve's test, ``4 ε Σ |∂R/∂η_1| |η_1|`` (the new strain
    is rounded to ``ε |η_1|`` however it is computed, the known level's ``η_0`` too, and the
    stress terms hold the two alike through ``η̄ = (η_0 + η_1)/2``; measured 1.24 times one
    floor). The scales agree to the same bound, the rounding floors to 1e-13."""
    (generic, closed), xi = functions[0].values(), functions[1]
    (rows_g, scale_g), (rows_c, scale_c) = generic[0](xi), closed[0](xi)
    floor_g, floor_c = generic[3](xi), closed[3](xi)
    bound = 2 * floor_g + 8 * EPS * scale_g[:, None]
    assert np.all(np.abs(rows_c - rows_g) <= bound)
    assert np.all(np.abs(scale_c - scale_g) <= np.max(bound, axis=1))
    assert np.abs(floor_c - floor_g).max() <= 1e-13 * np.abs(floor_g).max()
    assert np.abs(rows_g).min() > 1e3 * bound.max()          # the rows are far from zero
    (up_g, up_scale_g), (up_c, up_scale_c) = generic[2](xi), closed[2](xi)
    up_bound = 2 * floor_g + 8 * EPS * np.max(up_scale_g, axis=1, keepdims=True)
    assert np.all(np.abs(up_c - up_g) <= up_bound)
    assert np.all(np.abs(up_scale_c - up_scale_g) <= up_bound)


def test_closed_form_blocks_are_the_generic_blocks(functions):
    """The Jacobian blocks ``∂R_a/∂ξ_{a'}`` (forward-mode products of each cell's functions)
    agree to 1e-13 of their largest entry, and with central differences of the closed-form
    rows to 1e-6."""
    (generic, closed), xi = functions[0].values(), functions[1]
    for bg, bc in zip(generic[1](xi), closed[1](xi)):
        assert np.abs(bc - bg).max() <= 1e-13 * np.abs(bg).max()
    lower, diag, upper = closed[1](xi)
    a, k, h = 5, 2, 1e-6
    e = jnp.zeros_like(xi).at[a, k].set(h)
    column = (closed[0](xi + e)[0] - closed[0](xi - e)[0]) / (2 * h)
    for row, block in ((a - 1, upper[a - 1]), (a, diag[a]), (a + 1, lower[a + 1])):
        assert np.abs(column[row] - block[:, k]).max() <= 1e-6 * np.abs(block).max()
