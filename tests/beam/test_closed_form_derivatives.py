"""The derivatives that the closed-form local solve of the beam uses (msvi.models.beam.closed_form):
the ``3 x 3`` Jacobian of its rotational rows in closed form, and the component helper whose
tangent makes reverse mode cheap. Both are checked against JAX's own differentiation."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from msvi.models.beam import closed_form
from msvi.models.beam.closed_form import _rotational_jacobian, _rows, entries, rows

# a rubber beam of 1 cm square section, 40 elements of 2 cm, a time step of 1e-3 s: large
# enough that Δt |ω| is not small (the p-dependence of the rows then matters)
RHO, SIDE, DT, DS = 1100.0, 0.01, 1e-3, 0.02
M = RHO * SIDE**2
JW = RHO * SIDE**4 / 12.0 * jnp.array([[1.0], [1.0], [2.0]])


def _data(seed, n=7):
    rng = np.random.default_rng(seed)
    omega = jnp.asarray(rng.normal(scale=30.0, size=(3, n)))     # rad/s
    kw = jnp.asarray(rng.normal(scale=1e-6, size=(3, n)))
    kv = jnp.asarray(rng.normal(scale=1e-2, size=(3, n)))
    dgv = jnp.asarray(rng.normal(scale=1e-3, size=(3, n)))
    return omega, kw, kv, dgv


def _rotational_rows(omega, kw, kv, dgv):
    return _rows(DT, DS, JW, M, kw, kv, dgv, (dgv - kv) / DS, omega)[4]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_closed_form_jacobian_is_the_derivative_of_the_rotational_rows(seed):
    """``∂E_w/∂ω = Δs dF/dω`` with ``p``'s dependence on ``ω`` (the Jacobian the tangent rule
    of the local solve inverts) equals forward-mode differentiation of the rows, node by node,
    to round-off; with ``p`` held fixed it does not (the test can tell the two apart)."""
    omega, kw, kv, dgv = _data(seed)
    n = omega.shape[1]
    p = _rows(DT, DS, JW, M, kw, kv, dgv, (dgv - kv) / DS, omega)[2]
    # column k: the derivative of the rows of every node with respect to ω_k of every node
    columns = jnp.stack([jax.jvp(lambda o: _rotational_rows(o, kw, kv, dgv), (omega,),
                                 (jnp.zeros_like(omega).at[k].set(1.0),))[1]
                         for k in range(3)], axis=1)
    exact = DS * _rotational_jacobian(DT, JW, M, omega, p, True)
    fixed = DS * _rotational_jacobian(DT, JW, M, omega, p, False)
    scale = float(jnp.max(jnp.abs(columns)))
    assert exact.shape == columns.shape == (3, 3, n)
    assert float(jnp.max(jnp.abs(exact - columns))) <= 1e-13 * scale
    assert float(jnp.max(jnp.abs(fixed - columns))) >= 1e-6 * scale


def test_rows_are_the_components_and_differentiate_like_indexing():
    """The values of :func:`rows` (and :func:`entries`) are the indexed components; their
    tangents and cotangents are those of indexing (the same numbers, gathered by one
    ``stack``), for rows, columns and entries."""
    rng = np.random.default_rng(3)
    a = jnp.asarray(rng.normal(size=(3, 5)))
    M = jnp.asarray(rng.normal(size=(3, 3, 5)))

    def by_rows(a, M):
        a0, a1, a2 = rows(a)
        c0, c1, c2 = rows(M, axis=1)
        e = entries(M)
        return jnp.sum(a0 * a1 * c0 + a2 * c1 * a0 + jnp.sin(c2) * a1 + e[2][1] * e[0][2] ** 2)

    def by_index(a, M):
        return jnp.sum(a[0] * a[1] * M[:, 0] + a[2] * M[:, 1] * a[0]
                       + jnp.sin(M[:, 2]) * a[1] + M[2, 1] * M[0, 2] ** 2)

    for k in range(3):
        np.testing.assert_array_equal(rows(a)[k], a[k])
        np.testing.assert_array_equal(rows(M, axis=1)[k], M[:, k])
        for i in range(3):
            np.testing.assert_array_equal(entries(M)[k][i], M[k, i])
    g_rows = jax.grad(by_rows, argnums=(0, 1))(a, M)
    g_index = jax.grad(by_index, argnums=(0, 1))(a, M)
    for x, y in zip(g_rows, g_index, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-15, atol=1e-15)
    t_rows = jax.jvp(by_rows, (a, M), (a[::-1], M[::-1]))[1]
    t_index = jax.jvp(by_index, (a, M), (a[::-1], M[::-1]))[1]
    np.testing.assert_allclose(t_rows, t_index, rtol=1e-14)


def test_a_tuple_of_components_is_passed_through():
    """:func:`rows` of components already taken returns them as they are (a helper given the
    components of an array used several times does not take them again)."""
    a = jnp.arange(6.0).reshape(3, 2)
    parts = rows(a)
    assert rows(parts) is parts
    np.testing.assert_array_equal(closed_form.matvec(rows(jnp.eye(3)[:, :, None] * a[0], axis=1),
                                                     a), a * a[0])


def test_reverse_mode_stores_the_roots_and_keeps_the_values_of_the_iterations():
    """The tangent rule of the local solve tags its root and values
    (msvi.solvers.stepper.SAVED_ROOT), which the flow's checkpoint stores: the backward pass
    of ``jax.grad`` recomputes each step without its Newton loop (the gradient's program has
    one ``while``, the forward pass's, against two when the step is recomputed whole), and
    the primal values of ``jax.jvp`` are the forward flow's, bit for bit."""
    from jax.extend.core import jaxprs_in_params

    import msvi
    from msvi import Grid
    from msvi.models.beam import Beam, CrossSection, Material, from_strain
    from msvi.models.beam.params import section_params
    from msvi.models.beam.scenarios import HORIZONTAL

    material = Material(E=1e6, nu=0.45, rho=RHO)
    beam = Beam(material, CrossSection.square(SIDE, material), gravity=(0.0, 0.0, -9.81))
    grid = Grid(N=20, A=4, dt=1e-4, ds=0.05)
    g0 = jnp.asarray(np.einsum("ij,ajk->aik", HORIZONTAL,
                               from_strain(grid, [0, 0, 0, 0, 0, 1.0])))

    def field(E):
        params = section_params(beam.section, E=E, G=E / 2.9, rho=RHO, gravity=beam.gravity)
        return msvi.time_flow(beam.lagrangian.with_params(params), grid, g0, g0, left=g0[0],
                              closed_form=True).field

    def loops(jaxpr):
        count = 0
        for eqn in jaxpr.eqns:
            count += eqn.primitive.name == "while"
            for sub in jaxprs_in_params(eqn.params):
                count += loops(sub)
        return count

    gradient = jax.make_jaxpr(jax.grad(lambda E: field(E)[-1, -1, 2, 3]))(1e6)
    assert loops(gradient.jaxpr) == 1
    values = jax.jit(field)(1e6)
    primal, tangent = jax.jit(lambda E: jax.jvp(field, (E,), (1.0,)))(1e6)
    assert bool(jnp.all(primal == values))
    assert float(jnp.max(jnp.abs(tangent))) > 0
