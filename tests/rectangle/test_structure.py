"""Structure of the rectangle cells along solutions: Cartan forms Θ^1..Θ^4 (3.7)-(3.8), the
multisymplectic form formula (3.10), symplecticity of the time and space evolutions, the
Legendre transforms (3.11), the momentum maps and Noether theorems (3.12)-(3.15) and
Theorem 3.13 with four-vertex cells."""

import jax.numpy as jnp
import numpy as np
import pytest

from msvi import Grid
from msvi.equations import stationarity
from msvi.models import kink
from msvi.quadrature import discretize
from msvi.solvers import space_evolution, time_evolution
from msvi.structure import (cartan_one_forms, exterior_derivative_of_density,
                            legendre_transforms, local_noether, momentum_maps,
                            multisymplectic_form_formula, noether_rectangle, rotations,
                            space_momentum_change, space_momentum_maps, space_one_forms,
                            space_symplectic_form, symplecticity_defect, time_momentum_change,
                            time_momentum_maps, time_one_forms, time_symplectic_form,
                            translations)
from msvi.structure.evolution import space_lagrangian, time_lagrangian

from rectangle_helpers import (RECTANGLE_RULES, coupled_lagrangian, first_variations, helix,
                               string_lagrangian)


def sine_gordon_lagrangian(y, vt, vs):
    return 0.5 * vt**2 - 0.5 * vs**2 - (1 - jnp.cos(y))


def kink_start(g):
    exact = kink(velocity=0.4)
    return np.asarray(exact(0.0, g.positions)), np.asarray(exact(g.dt, g.positions))


def string_start(g):
    q0 = helix(g.positions)
    return q0, q0 + g.dt * np.cross([0.3, 0.1, 1.0], q0)


CASES = {
    "sine-gordon": (sine_gordon_lagrangian, (), Grid(N=30, A=24, dt=0.05, ds=0.1, s0=-1.2),
                    kink_start),
    "coupled": (coupled_lagrangian, (), Grid(N=24, A=16, dt=0.05, ds=0.1, s0=-0.8), kink_start),
}
STRING_GRID = Grid(N=30, A=16, dt=0.02, ds=0.05)


@pytest.fixture(scope="module", params=[
    pytest.param((q, name), id=f"{q}-{name}",
                 marks=[pytest.mark.slow] if name == "coupled" else [])
    for q in RECTANGLE_RULES for name in CASES])
def solution(request):
    quadrature, name = request.param
    L, fiber, g, start = CASES[name]
    lag = discretize(L, fiber, quadrature)
    phi, (V, W) = first_variations(time_evolution(lag, g), *start(g), seed=1)
    return name, lag, g, phi, V, W


def test_cartan_forms_sum_to_dL_d(solution):
    """(3.8) with four vertices: dL_d = Θ^1 + Θ^2 + Θ^3 + Θ^4, Θ^k = D_k L_d dy_k (3.7)."""
    _, lag, g, phi, V, _ = solution
    theta = np.asarray(cartan_one_forms(lag, g, phi, V))
    assert theta.shape[0] == 4
    dL = np.asarray(exterior_derivative_of_density(lag, g, phi, V))
    assert np.abs(dL - theta.sum(0)).max() <= 1e-13 * np.abs(theta).sum(0).max()


def test_multisymplectic_form_formula_on_first_variations(solution):
    """(3.10) on the whole grid and on random rectangles of cells, to 1e-11 relative."""
    _, lag, g, phi, V, W = solution
    value, scale = multisymplectic_form_formula(lag, g, phi, V, W)
    assert abs(float(value)) <= 1e-11 * float(scale)
    rng = np.random.default_rng(2)
    for _ in range(5):
        K, L = sorted(rng.choice(g.N, 2, replace=False))
        B, C = sorted(rng.choice(g.A, 2, replace=False))
        value, scale = multisymplectic_form_formula(lag, g, phi, V, W, region=(K, L, B, C))
        assert abs(float(value)) <= 1e-11 * float(scale)
    noise = np.random.default_rng(3).standard_normal(np.shape(V))
    value, scale = multisymplectic_form_formula(lag, g, phi, V + 1e-3 * noise, W)
    assert abs(float(value)) >= 1e-6 * float(scale)


def test_time_evolution_with_zero_traction_is_symplectic(solution):
    """Prop. 3.5 for rectangles: Ω_{L_d} = Σ_a [Ω^2 + Ω^4] = -Σ_a [Ω^1 + Ω^3] is the same at
    every level."""
    _, lag, g, phi, V, W = solution
    values, other, scale = (np.asarray(x) for x in time_symplectic_form(lag, g, phi, V, W))
    assert symplecticity_defect(values, scale) <= 1e-11
    assert np.abs(values - other).max() <= 1e-11 * scale.max()
    V_bad = V.at[g.N // 2].add(1e-3)
    assert symplecticity_defect(time_symplectic_form(lag, g, phi, V_bad, W)[0], scale) >= 1e-6


def test_legendre_transforms_match_at_the_nodes(solution):
    """(3.11): the DCEL is F^1 L_a^j + F^2 L_a^{j-1} + F^3 L_{a-1}^j + F^4 L_{a-1}^{j-1} = 0 at
    the interior nodes, each F^k based at its vertex."""
    _, lag, g, phi, _, _ = solution
    pairs = legendre_transforms(lag, g, phi)
    assert len(pairs) == 4
    (y1, p1), (y2, p2), (y3, p3), (y4, p4) = (tuple(np.asarray(x) for x in pr) for pr in pairs)
    np.testing.assert_array_equal(y1[1:, 1:], y2[:-1, 1:])      # both at (j, a)
    np.testing.assert_array_equal(y1[1:, 1:], y4[:-1, :-1])
    total = p1[1:, 1:] + p2[:-1, 1:] + p3[1:, :-1] + p4[:-1, :-1]
    size = np.abs(p1[1:, 1:]) + np.abs(p2[:-1, 1:]) + np.abs(p3[1:, :-1]) + np.abs(p4[:-1, :-1])
    assert np.abs(total).max() <= 1e-12 * size.max()
    np.testing.assert_allclose(total, np.asarray(stationarity(lag, g, phi))[1:-1, 1:-1],
                               rtol=0, atol=1e-14 * size.max())


@pytest.mark.slow
def test_evolution_one_forms_are_those_of_L_d_and_N_d(solution):
    """Θ^±_{L_d} (Remark 3.4) and Θ^±_{N_d} (Remark 3.8) from the cell forms are the partial
    derivatives of L_d (3.16) and N_d (3.23) on rectangles."""
    import jax

    _, lag, g, phi, V, _ = solution
    phi, V = jnp.asarray(phi), jnp.asarray(V)
    m = lag.fiber_size
    Ld = time_lagrangian(lag, g)
    minus, plus = (np.asarray(x) for x in time_one_forms(lag, g, phi, V))
    for j in (0, g.N // 2, g.N - 1):
        d0, d1 = jax.grad(Ld, argnums=(1, 2))(j, phi[j], phi[j + 1])
        assert abs(float(-jnp.sum(d0 * V[j])) - minus[j]) <= 1e-12 * abs(minus[j]) + 1e-15
        assert abs(float(jnp.sum(d1 * V[j + 1])) - plus[j]) <= 1e-12 * abs(plus[j]) + 1e-15
    Nd = space_lagrangian(lag, g)
    minus, plus = (np.asarray(x) for x in space_one_forms(lag, g, phi, V))
    for a in (0, g.A - 1):
        d0, d1 = jax.grad(Nd, argnums=(1, 2))(a, phi[:, a], phi[:, a + 1])
        assert abs(float(-jnp.sum(d0 * V[:, a])) - minus[a]) <= 1e-12 * abs(minus[a]) + 1e-15
        assert abs(float(jnp.sum(d1 * V[:, a + 1])) - plus[a]) <= 1e-12 * abs(plus[a]) + 1e-15
    del m


@pytest.fixture(scope="module", params=RECTANGLE_RULES)
def space_run(request):
    """A string solution by space stepping with zero momentum (3.6) at j = 0, N, and two
    first variations."""
    lag = discretize(string_lagrangian(), (3,), request.param)
    g = Grid(N=16, A=14, dt=0.05, ds=0.05)
    t = g.times[:, None]
    phi0 = np.concatenate([0.1 * np.sin(t), 0.1 * np.cos(t), 0.0 * t], axis=1)
    phi1 = phi0 + np.array([0.02, 0.0, g.ds * 1.05])
    phi, (V, W) = first_variations(space_evolution(lag, g), phi0, phi1, seed=5)
    return lag, g, phi, V, W


def test_space_evolution_with_zero_momentum_is_symplectic(space_run):
    """Prop. 3.9 for rectangles: Ω_{N_d} = Σ_j [Ω^3 + Ω^4] is the same at every slice."""
    lag, g, phi, V, W = space_run
    values, other, scale = (np.asarray(x) for x in space_symplectic_form(lag, g, phi, V, W))
    assert symplecticity_defect(values, scale) <= 1e-11
    assert np.abs(values - other).max() <= 1e-11 * scale.max()


@pytest.fixture(scope="module", params=RECTANGLE_RULES)
def string_run(request):
    lag = discretize(string_lagrangian(), (3,), request.param)
    g = STRING_GRID
    phi, (V, W) = first_variations(time_evolution(lag, g), *string_start(g), seed=8)
    return lag, g, phi, V, W


def test_string_multisymplectic_form_formula(string_run):
    lag, g, phi, V, W = string_run
    value, scale = multisymplectic_form_formula(lag, g, phi, V, W, region=(3, 20, 2, 12))
    assert abs(float(value)) <= 1e-11 * float(scale)
    values, _, scale = time_symplectic_form(lag, g, phi, V, W)
    assert symplecticity_defect(values, scale) <= 1e-11


def rectangle_cells_3_15(J, K, L, B, C):
    """(3.15) for four-vertex cells written out node by node: at each node of the boundary
    of the box [K, L+1] x [B, C+1], the momentum maps of the cells of U that meet there."""
    offsets = ((0, 0), (1, 0), (0, 1), (1, 1))
    total = 0.0
    for j in range(K, L + 2):
        for a in range(B, C + 2):
            if K < j < L + 1 and B < a < C + 1:
                continue
            for k, (dj, da) in enumerate(offsets):
                jc, ac = j - dj, a - da
                if K <= jc <= L and B <= ac <= C:
                    total = total + J[k, jc, ac]
    return total


def test_local_and_global_noether_for_rotations(string_run):
    """(3.13) J^1 + J^2 + J^3 + J^4 = 0 on every cell; (3.15) on random rectangles, against
    the sum written out; and the negative control of a broken symmetry."""
    lag, g, phi, _, _ = string_run
    sym = rotations()
    local, local_scale = local_noether(lag, g, phi, sym)
    assert np.abs(np.asarray(local)).max() <= 1e-13 * np.asarray(local_scale).max()
    J = np.asarray(momentum_maps(lag, g, phi, sym))
    assert J.shape[0] == 4
    rng = np.random.default_rng(9)
    for _ in range(8):
        K, L = sorted(rng.choice(g.N, 2, replace=False))
        B, C = sorted(rng.choice(g.A, 2, replace=False))
        value, scale = (np.asarray(x) for x in noether_rectangle(lag, g, phi, sym, (K, L, B, C)))
        np.testing.assert_allclose(value, rectangle_cells_3_15(J, K, L, B, C), rtol=0,
                                   atol=1e-14 * scale.max())
        assert np.abs(value).max() <= 1e-12 * scale.max()
    base = string_lagrangian()

    def anisotropic(y, vt, vs):
        return base(y, vt, vs) - 0.3 * y[0] ** 2

    broken = discretize(anisotropic, (3,), "midpoint")
    phi_b, _ = first_variations(time_evolution(broken, g), *string_start(g), seed=8, n=1)
    assert np.abs(np.asarray(local_noether(broken, g, phi_b, sym)[0])).max() >= 1e-6
    value, scale = (np.asarray(x) for x in noether_rectangle(broken, g, phi_b, sym, (2, 25, 3, 12)))
    assert np.abs(value).max() >= 1e-6 * scale.max()


def test_theorem_3_13_zero_traction_conserves_J_L_and_J_N_changes_by_3_31(string_run):
    """J^+_{L_d} = Σ_a [J^2 + J^4] is conserved to 1e-12 relative; J_{N_d} changes by the
    boundary sum over the nodes of j = 0 and j = N."""
    lag, g, phi, _, _ = string_run
    sym = rotations()
    Jm, Jp, scale = (np.asarray(x) for x in time_momentum_maps(lag, g, phi, sym))
    size = scale.max()
    assert np.abs(Jp - Jp[0]).max() <= 1e-12 * size and np.abs(Jm - Jp).max() <= 1e-12 * size
    Nm, Np, nscale = (np.asarray(x) for x in space_momentum_maps(lag, g, phi, sym))
    for B, C in [(0, g.A - 1), (2, 11), (5, 6)]:
        change = Np[C] - Nm[B]
        predicted = np.asarray(space_momentum_change(lag, g, phi, sym, B, C))
        assert np.abs(change - predicted).max() <= 1e-12 * nscale.max()
        assert np.abs(change).max() >= 1e-4 * nscale.max()


def test_theorem_3_13_zero_momentum_conserves_J_N_and_J_L_changes_by_3_32(space_run):
    """J^+_{N_d} = Σ_j [J^3 + J^4] is conserved to 1e-12 relative; J_{L_d} changes by the
    boundary sum over the nodes of a = 0 and a = A."""
    lag, g, phi, _, _ = space_run
    sym = rotations()
    Nm, Np, scale = (np.asarray(x) for x in space_momentum_maps(lag, g, phi, sym))
    assert np.abs(Np - Np[0]).max() <= 1e-12 * scale.max()
    Jm, Jp, tscale = (np.asarray(x) for x in time_momentum_maps(lag, g, phi, sym))
    for K, L in [(0, g.N - 1), (3, 12)]:
        change = Jp[L] - Jm[K]
        predicted = np.asarray(time_momentum_change(lag, g, phi, sym, K, L))
        assert np.abs(change - predicted).max() <= 1e-12 * tscale.max()
        assert np.abs(change).max() >= 1e-4 * tscale.max()


@pytest.mark.parametrize("quadrature", ["midpoint",
                                        pytest.param("trapezoidal", marks=pytest.mark.slow)])
def test_wave_momentum_of_translations_is_conserved(quadrature):
    """The shift symmetry of the wave equation: Σ_a [D_2 + D_4] L_a^j, the discrete total
    momentum, is conserved with free ends."""
    from msvi.models import wave

    lag = wave(1.0, quadrature)
    g = Grid(N=40, A=30, dt=0.03, ds=0.04)   # c Δt <= Δs: the trapezoidal rule is leapfrog
    s = g.positions
    phi0 = np.exp(-20 * (s - 0.6) ** 2)
    phi1 = phi0 + g.dt * (0.3 + np.sin(3 * s))
    phi, _ = first_variations(time_evolution(lag, g), phi0, phi1, seed=12, n=1)
    _, Jp, scale = (np.asarray(x) for x in time_momentum_maps(lag, g, phi, translations()))
    assert np.abs(Jp - Jp[0]).max() <= 1e-12 * scale.max()
    assert abs(Jp[0, 0]) >= 1e-3 * scale.max()  # a momentum that is not zero
