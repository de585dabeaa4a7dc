"""The rectangle level step: the structure found at the plan (affine rows, constant blocks),
the fast paths against the full banded Newton method, the project's criterion at the level
returned, and exact first variations through the nonlinear solve."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from rectangle_helpers import coupled_lagrangian, string_lagrangian

import msvi  # noqa: F401
from msvi import Grid, time_stepping
from msvi.grid import RECTANGLE
from msvi.lagrangian import DiscreteLagrangian
from msvi.models import klein_gordon, sine_gordon
from msvi.quadrature import discretize
from msvi.solvers import cyclic_reduction
from msvi.solvers import level_step as ls
from msvi.solvers.banded import banded_jacobian, block_row_sums, newton_banded, row_test
from msvi.solvers.boundary import as_condition
from msvi.solvers.dependence import dependencies
from msvi.solvers.evolution_maps import time_evolution
from msvi.solvers.marching import plan_for

A = 12


def explicit_trapezoidal():
    """Affine rows whose blocks change with the step: the inertia depends on ``j``."""
    def density(y00, y10, y01, y11, dt, ds, j, a):
        rho = 1.0 + 0.1 * j + 0.05 * a
        vt0, vt1 = (y10 - y00) / dt, (y11 - y01) / dt
        vs0, vs1 = (y01 - y00) / ds, (y11 - y10) / ds
        return 0.25 * dt * ds * (rho * (vt0**2 + vt1**2) - vs0**2 - vs1**2
                                 - jnp.sum(y00**2 + y11**2))
    return DiscreteLagrangian(density, (), cell=RECTANGLE, explicit=True, name="explicit")


CASES = {
    "sine-gordon trapezoidal": (lambda: sine_gordon("trapezoidal"), (True, True, "diagonal")),
    "klein-gordon midpoint": (lambda: klein_gordon(1.0, 2.0, "midpoint"), (True, True, "dense")),
    "coupled trapezoidal": (lambda: discretize(coupled_lagrangian, (), "trapezoidal"),
                            (True, True, "dense")),
    "string trapezoidal": (lambda: discretize(string_lagrangian(), (3,), "trapezoidal"),
                           (True, True, "diagonal")),
    "explicit trapezoidal": (explicit_trapezoidal, (True, False, "banded")),
    "sine-gordon midpoint": (lambda: sine_gordon("midpoint"), (False, False, "banded")),
    "string midpoint": (lambda: discretize(string_lagrangian(), (3,), "midpoint"),
                        (False, False, "banded")),
}


def setup(make, left, right, seed=0):
    lag = make()
    m = lag.fiber_size
    grid = Grid(N=6, A=A, dt=0.05, ds=0.1)
    rng = np.random.default_rng(seed)
    base = rng.standard_normal((1, A + 1, m)) * 0.3
    prev = base + 0.01 * rng.standard_normal((1, A + 1, m))
    cur = base + 0.01 * rng.standard_normal((1, A + 1, m))
    shape = lag.fiber_shape
    sides = {"natural": "natural", "prescribed": np.full(shape, 0.2)}
    plan, lv, rv = plan_for(lag, grid, as_condition(sides[left], "a=0"),
                            as_condition(sides[right], "a=A"), 1e-12, 25)
    return plan, jnp.asarray(prev[0]), jnp.asarray(cur[0]), jnp.asarray(lv), jnp.asarray(rv)


def target_of(plan, lv, rv, j, cur):
    fixed = ls._masks(plan)[0]
    target = jnp.zeros_like(cur)
    if fixed[0]:
        target = target.at[0].set(lv[j + 1])
    if fixed[-1]:
        target = target.at[-1].set(rv[j + 1])
    return fixed, target


def test_dependencies_are_exact_and_conservative():
    deps = dependencies(lambda x, y, z: (x * 0.0 + 1.0, jnp.sin(y) * x, x - x, 2.0), 1.0, 2.0, 3.0)
    assert deps == [frozenset({0}), frozenset({0, 1}), frozenset({0}), frozenset()]
    # followed into jit-compiled calls
    inner = jax.jit(lambda a, b: (a + 1.0, b))
    assert dependencies(lambda x, y: inner(x, y)[0], 1.0, 2.0) == [frozenset({0})]


@pytest.mark.parametrize("name", list(CASES))
def test_structure_of_the_level_system(name):
    make, (linear, constant, solver) = CASES[name]
    plan = setup(make, "natural", "prescribed")[0]
    st = ls._structure(plan)
    assert (st.linear, st.constant, st.solver) == (linear, constant, solver)
    if constant:
        # the stored blocks are the blocks at any level
        _, prev, cur, lv, rv = setup(make, "natural", "prescribed", seed=3)
        _fixed, target = target_of(plan, lv, rv, 2, cur)
        bands = ls._Level(plan, prev, cur, target, 2).full(2 * cur - prev)[2]
        for b, stored in zip(bands, ls.level_constants(plan).bands, strict=True):
            stored = np.asarray(stored)
            np.testing.assert_allclose(np.asarray(b), stored, rtol=0, atol=1e-14 * np.abs(stored).max())


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("left,right", [("prescribed", "natural"), ("natural", "prescribed")])
def test_step_matches_the_full_newton_and_meets_the_criterion(name, left, right):
    make = CASES[name][0]
    plan, prev, cur, lv, rv = setup(make, left, right)
    j = 2
    _, u, ok, rel, _it = ls.level_step(plan, prev, cur, j, lv, rv)
    assert bool(ok) and float(rel) <= plan.rtol
    # the reference: the full banded Newton with colored-JVP Jacobians of the same rows
    fixed, target = target_of(plan, lv, rv, j, cur)
    level = ls._Level(plan, prev, cur, target, j)
    guess = jnp.where(fixed[:, None], target, 2 * cur - prev)
    ref = newton_banded(level.rows, guess, plan.rtol, plan.max_iter)
    assert bool(jnp.all(ref.converged))
    scale = float(jnp.max(jnp.abs(ref.z)))
    assert float(jnp.max(jnp.abs(u - ref.z))) <= 1e-12 * scale
    # the criterion at the level returned, with blocks independent of the step's own
    e, s = level.rows(u)
    n, m = u.shape
    bands = banded_jacobian(lambda v: jax.jvp(lambda w: level.rows(w)[0], (u,), (v,))[1], n, m)
    done, _ = row_test(e, s, block_row_sums(*bands), u, plan.rtol)
    assert bool(jnp.all(done | fixed))


def test_constant_blocks_of_a_large_level_are_solved_by_their_cyclic_reduction():
    """More than DENSE_LIMIT unknowns: the constant blocks are reduced once per program, and
    the step is the full banded Newton's level, meeting the criterion."""
    lag = klein_gordon(1.0, 2.0, "midpoint")
    n = ls.DENSE_LIMIT + 45
    grid = Grid(N=6, A=n - 1, dt=0.05, ds=0.1)
    rng = np.random.default_rng(4)
    prev = jnp.asarray(0.3 * rng.standard_normal((n, 1)))
    cur = prev + jnp.asarray(0.01 * rng.standard_normal((n, 1)))
    plan, lv, rv = plan_for(lag, grid, as_condition("natural", "a=0"),
                            as_condition(np.full((), 0.2), "a=A"), 1e-12, 25)
    st = ls._structure(plan)
    assert (st.linear, st.constant, st.solver) == (True, True, "banded")
    assert isinstance(ls.level_constants(plan).inverse, cyclic_reduction.ScalarCyclicReduction)
    j = 2
    _, u, ok, rel, _ = ls.level_step(plan, prev, cur, j, jnp.asarray(lv), jnp.asarray(rv))
    assert bool(ok) and float(rel) <= plan.rtol
    fixed, target = target_of(plan, jnp.asarray(lv), jnp.asarray(rv), j, cur)
    level = ls._Level(plan, prev, cur, target, j)
    ref = newton_banded(level.rows, jnp.where(fixed[:, None], target, 2 * cur - prev),
                        plan.rtol, plan.max_iter)
    assert float(jnp.max(jnp.abs(u - ref.z))) <= 1e-12 * float(jnp.max(jnp.abs(ref.z)))


def test_a_march_of_nonlinear_rows_carries_the_known_part_of_its_rows():
    """The last evaluation of a step's cells gives the next step's known part (the partials
    of their upper vertices): it is the one the next step would compute, and the march that
    carries it is the march that recomputes it at every step (chunks of one step) and the
    differentiable flow, which always recomputes it."""
    lag = sine_gordon("midpoint")
    grid = Grid(N=40, A=A, dt=0.05, ds=0.1)
    s = grid.positions
    phi0 = np.asarray(4 * np.arctan(np.exp(s - 0.6)))
    phi1 = np.asarray(4 * np.arctan(np.exp(s - 0.6 - 0.5 * grid.dt)))
    sides = dict(left="natural", right=float(phi0[-1]))
    plan, lv, rv = plan_for(lag, grid, as_condition("natural", "a=0"),
                            as_condition(sides["right"], "a=A"), 1e-12, 25)
    assert ls.carries_known(plan)
    assert not ls.carries_known(setup(CASES["klein-gordon midpoint"][0], "natural",
                                      "prescribed")[0])
    prev, cur = jnp.asarray(phi0[:, None]), jnp.asarray(phi1[:, None])
    lv, rv = jnp.asarray(lv), jnp.asarray(rv)
    known = ls.known_part(plan, prev, cur, 1)
    *_, u, ok, _rel, _it, nxt = ls.level_step_carried(plan, prev, cur, 1, lv, rv, known)
    assert bool(ok)
    fresh = ls.known_part(plan, cur, u, 2)
    for x, y in zip(nxt, fresh, strict=True):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=0,
                                   atol=1e-14 * float(jnp.max(jnp.abs(y))))
    _, u_plain, *_ = ls.level_step(plan, prev, cur, 1, lv, rv)
    assert float(jnp.max(jnp.abs(u - u_plain))) <= 1e-14 * float(jnp.max(jnp.abs(u)))
    carried = time_stepping(lag, grid, phi0, phi1, chunk=grid.N, **sides).phi
    afresh = time_stepping(lag, grid, phi0, phi1, chunk=1, **sides).phi
    flow = np.asarray(time_evolution(lag, grid, **sides)(phi0, phi1)[0])
    scale = np.abs(carried).max()
    assert np.abs(carried - afresh).max() <= 1e-13 * scale
    assert np.abs(carried - flow).max() <= 1e-13 * scale


@pytest.mark.parametrize("name", ["sine-gordon midpoint", "string midpoint",
                                  "explicit trapezoidal", "klein-gordon midpoint"])
def test_first_variations_of_the_step_are_those_of_the_implicit_function(name):
    """δu solves the linearized rows: J δu + ∂R/∂(φ^{j-1}, φ^j) δ = 0, to round-off."""
    make = CASES[name][0]
    plan, prev, cur, lv, rv = setup(make, "natural", "prescribed")
    j = 2
    rng = np.random.default_rng(7)
    dprev, dcur = (jnp.asarray(rng.standard_normal(prev.shape)) for _ in range(2))

    def step(prev, cur):
        return ls.level_step(plan, prev, cur, j, lv, rv)[1]

    u, du = jax.jvp(step, (prev, cur), (dprev, dcur))
    _fixed, target = target_of(plan, lv, rv, j, cur)

    def rows(prev, cur, u):
        return ls._Level(plan, prev, cur, target, j).rows(u)[0]

    _, lin = jax.jvp(rows, (prev, cur, u), (dprev, dcur, du))
    _, terms = jax.jvp(rows, (prev, cur, u), (dprev, dcur, jnp.zeros_like(du)))
    assert float(jnp.max(jnp.abs(lin))) <= 1e-11 * float(jnp.max(jnp.abs(terms)))


@pytest.mark.parametrize("name", ["sine-gordon midpoint", "string midpoint"])
def test_stored_cell_quantities_are_the_same_values(name):
    """Storing the transcendental intermediates (x / (1 + 0 x) = x for finite x) changes no
    value, bit for bit, nor the forward-mode derivative."""
    make = CASES[name][0]
    plan, prev, cur, _lv, _rv = setup(make, "natural", "prescribed", seed=5)
    cells = ls._cells(plan)
    rng = np.random.default_rng(11)
    values = [jnp.asarray(rng.standard_normal((A, plan.lagrangian.fiber_size))) for _ in range(4)]
    a_idx = jnp.arange(A)

    def plain(*v):
        return cells.lower_and_blocks(*v, 2, a_idx)

    def stored(*v):
        return ls._stored(cells.lower_and_blocks)(*v, 2, a_idx)

    for x, y in zip(jax.tree.leaves(jax.jit(plain)(*values)),
                    jax.tree.leaves(jax.jit(stored)(*values)), strict=True):
        assert np.array_equal(np.asarray(x), np.asarray(y))
    tangents = [jnp.asarray(rng.standard_normal(v.shape)) for v in values]
    _, d_plain = jax.jvp(plain, values, tangents)
    _, d_stored = jax.jvp(stored, values, tangents)
    for x, y in zip(jax.tree.leaves(d_plain), jax.tree.leaves(d_stored), strict=True):
        np.testing.assert_allclose(np.asarray(y), np.asarray(x), rtol=1e-15, atol=1e-15)
