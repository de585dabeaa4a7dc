"""Identities that hold for any field: (3.8), Σ_k Ω^k = 0, (3.11), (3.19)-(3.20), (3.22),
(3.26)-(3.27), Lemma 3.12."""

import numpy as np
import pytest

from msvi import DiscreteLagrangian, Grid
from msvi.equations import assemble, stationarity
from msvi.models import elastic_string, sine_gordon
from msvi.structure import (cartan_one_forms, cartan_two_forms, exterior_derivative_of_density,
                            legendre_transforms, momentum_maps, noether_rectangle, rotations,
                            space_del_residual, space_momentum_maps, space_symplectic_form,
                            time_del_residual, time_momentum_maps, time_symplectic_form)

from structure_helpers import coupled_density

MODELS = {
    "sine-gordon": (sine_gordon(), ()),
    "string": (elastic_string(), (3,)),
    "coupled": (DiscreteLagrangian(coupled_density), ()),
}


def field(rng, grid, F, scale=1.0):
    base = rng.standard_normal((*grid.shape, *F))
    if F == (3,):  # keep the string away from |φ_s| = 0
        base = base * 0.05 + np.stack([np.zeros(grid.shape), np.zeros(grid.shape),
                                       np.broadcast_to(grid.positions, grid.shape)], axis=-1)
    return scale * base


@pytest.mark.parametrize("name", MODELS)
def test_dL_is_the_sum_of_the_cartan_forms(name, rng):
    """(3.8): dL_d = Θ^1 + Θ^2 + Θ^3, and Ω^1 + Ω^2 + Ω^3 = 0."""
    lag, F = MODELS[name]
    g = Grid(N=4, A=5, dt=0.1, ds=0.2)
    phi, V, W = field(rng, g, F), rng.standard_normal((*g.shape, *F)), rng.standard_normal((*g.shape, *F))
    dL = np.asarray(exterior_derivative_of_density(lag, g, phi, V))
    theta = np.asarray(cartan_one_forms(lag, g, phi, V))
    assert np.abs(dL - theta.sum(axis=0)).max() <= 1e-13 * np.abs(theta).sum(axis=0).max()
    omega = np.asarray(cartan_two_forms(lag, g, phi, V, W))
    assert np.abs(omega.sum(axis=0)).max() <= 1e-13 * np.abs(omega).sum(axis=0).max()
    # antisymmetry Ω^k(V, W) = -Ω^k(W, V)
    np.testing.assert_allclose(omega, -np.asarray(cartan_two_forms(lag, g, phi, W, V)),
                               rtol=0, atol=1e-14 * np.abs(omega).max())


def test_dcel_is_the_matching_of_the_legendre_momenta(rng):
    """(3.11): F^1(Δ_a^j) + F^2(Δ_a^{j-1}) + F^3(Δ_{a-1}^j) at the node (j, a)."""
    lag, F = MODELS["string"]
    g = Grid(N=4, A=5, dt=0.1, ds=0.2)
    phi = field(rng, g, F)
    pairs = legendre_transforms(lag, g, phi)
    for (base, _), (dj, da) in zip(pairs, lag.cell.offsets, strict=True):
        np.testing.assert_array_equal(base, phi[dj:dj + g.N, da:da + g.A])
    matched = assemble([p for _, p in pairs], lag.cell, g)
    np.testing.assert_array_equal(np.asarray(matched), np.asarray(stationarity(lag, g, phi)))


@pytest.mark.parametrize("name", MODELS)
def test_del_of_evolution_lagrangians_are_rows_and_columns_of_3_2(name, rng):
    """(3.19): the DEL of L_d are the rows j = 1..N-1 of (3.2); (3.26): the DEL of N_d are
    its columns a = 1..A-1."""
    lag, F = MODELS[name]
    g = Grid(N=5, A=4, dt=0.1, ds=0.2)
    phi = field(rng, g, F)
    r = np.asarray(stationarity(lag, g, phi))
    size = np.abs(r).max()
    assert np.abs(np.asarray(time_del_residual(lag, g, phi)) - r[1:-1]).max() <= 1e-13 * size
    assert np.abs(np.asarray(space_del_residual(lag, g, phi)) - r[:, 1:-1]).max() <= 1e-13 * size


@pytest.mark.parametrize("name", MODELS)
def test_symplectic_forms_two_sides_of_3_22(name, rng):
    lag, F = MODELS[name]
    g = Grid(N=4, A=5, dt=0.1, ds=0.2)
    phi, V, W = field(rng, g, F), rng.standard_normal((*g.shape, *F)), rng.standard_normal((*g.shape, *F))
    for form in (time_symplectic_form, space_symplectic_form):
        plus, minus, scale = (np.asarray(x) for x in form(lag, g, phi, V, W))
        assert np.abs(plus - minus).max() <= 1e-13 * scale.max()


def test_lemma_3_12(rng):
    """(3.29), (3.30): the covariant Noether quantity of a full-width (full-height) rectangle
    is its boundary sum plus the change of J_{L_d} (J_{N_d}); an identity for any field."""
    lag, F = MODELS["string"]
    g = Grid(N=6, A=5, dt=0.1, ds=0.2)
    phi = field(rng, g, F)
    sym = rotations()
    J = np.asarray(momentum_maps(lag, g, phi, sym))
    Jm, Jp, _ = (np.asarray(x) for x in time_momentum_maps(lag, g, phi, sym))
    Nm, Np, _ = (np.asarray(x) for x in space_momentum_maps(lag, g, phi, sym))
    K, L, B, C = 1, 4, 1, 3
    full_width = np.asarray(noether_rectangle(lag, g, phi, sym, (K, L, 0, g.A - 1))[0])
    side = sum(J[0, j, 0] + J[1, j - 1, 0] + J[2, j, g.A - 1] for j in range(K + 1, L + 1))
    np.testing.assert_allclose(full_width, side + Jp[L] - Jm[K], rtol=1e-13, atol=1e-13)
    full_height = np.asarray(noether_rectangle(lag, g, phi, sym, (0, g.N - 1, B, C))[0])
    bottom_top = sum(J[0, 0, a] + J[1, g.N - 1, a] + J[2, 0, a - 1] for a in range(B + 1, C + 1))
    np.testing.assert_allclose(full_height, bottom_top + Np[C] - Nm[B], rtol=1e-13, atol=1e-13)
