"""An origin of the rates (``LieLagrangian(origin=...)``, docs/design.md choice 13): the beam's
density written in ``η - E6`` has the partials and momenta of the same density written in
``η``, its transposition exchanges the origins, and the space march that solves for the
deviations keeps ``J_N`` and the covariant Noether sums of a nearly rigid steel beam to
round-off, where the rates themselves leave them at the rounding of ``η_3 = 1 + ε``."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from lie_testing import random_element
from msvi import Grid
from msvi.grid import TRIANGLE
from msvi.lie import LieLagrangian, lie_momentum_maps, lie_space_stepping, se3
from msvi.models.beam import Beam, CrossSection, E6, Material
from msvi.models.beam.density import beam_lagrangian
from msvi.structure.evolution import space_momenta
from msvi.structure.momentum import rectangle_sum

STEEL = Material.steel()
BEAM = Beam(STEEL, CrossSection.square(0.01, STEEL))


def in_rates(g, xi, eta, dt, ds, params):
    """The beam's triangle density written in the strain ``η`` itself."""
    return dt * ds * beam_lagrangian(g, xi, eta, params)


FULL = LieLagrangian(in_rates, BEAM.retraction, invariant=True, params=BEAM.params,
                     name="beam in the rates")


def test_origin_is_checked():
    for bad, named in (((1.0, 2.0), "xi0"), ((None, None, None), "pair"),
                       ((None, (0.0,) * 5), "eta0"), (((np.nan,) * 6, None), "xi0"),
                       ("E6", "pair")):
        with pytest.raises(ValueError, match=named):
            LieLagrangian(in_rates, BEAM.retraction, params=BEAM.params, origin=bad)
    lag = LieLagrangian(in_rates, BEAM.retraction, params=BEAM.params, origin=(None, None))
    assert lag.origin is None     # no origin at all: the same program as without one
    assert BEAM.lagrangian.origin == (None, tuple(E6))
    assert BEAM.lagrangian.transposed().origin == (tuple(E6), None)


def test_the_density_in_deviations_has_the_partials_and_momenta_of_the_density_in_rates():
    """At random elements and rates: the same partials and momenta to rounding (full-rate
    methods), the deviation methods at ``η - E6`` agree with them, and the transposed
    densities agree at exchanged rates."""
    rng = np.random.default_rng(7)
    lag = BEAM.lagrangian
    for _ in range(5):
        g = jnp.asarray(random_element(rng, se3, ())[0])
        xi = jnp.asarray(rng.standard_normal(6)) * 0.3
        eta = jnp.asarray(E6 + rng.standard_normal(6) * 1e-3)
        dt, ds = 0.04, 0.02
        ref = FULL.momenta(g, xi, eta, dt, ds)
        got = lag.momenta(g, xi, eta, dt, ds)
        dev = lag.momenta_of_deviations(g, xi, eta - jnp.asarray(E6), dt, ds)
        for r, a, b in zip(ref, got, dev, strict=True):
            scale = float(jnp.max(jnp.abs(r))) + 1e-300
            assert float(jnp.max(jnp.abs(a - r))) <= 1e-14 * scale
            assert float(jnp.max(jnp.abs(b - r))) <= 1e-14 * scale
        assert float(lag(g, xi, eta, dt, ds)) == pytest.approx(float(FULL(g, xi, eta, dt, ds)),
                                                              rel=1e-13)
        swapped = lag.transposed().momenta(g, eta, xi, ds, dt)
        for a, b in zip(swapped, FULL.transposed().momenta(g, eta, xi, ds, dt), strict=True):
            assert float(jnp.max(jnp.abs(a - b))) <= 1e-14 * (float(jnp.max(jnp.abs(b))) + 1e-300)


def nearly_rigid(N=20, A=10):
    """Steel, the seed's steps: the end turns by the windowed twist ``θ(t) ξ_0`` with an
    unstrained first segment; the beam follows nearly rigidly (axial strain 3e-10)."""
    grid = Grid(N=N, A=A, dt=0.04, ds=0.02)
    t = grid.times
    T = grid.N * grid.dt
    theta = 0.3 * (t / T - np.sin(2 * np.pi * t / T) / (2 * np.pi))
    xi0 = jnp.asarray([0.0, -0.85, 0.0, 0.0, -0.1, 0.0])
    g0 = np.stack([np.asarray(se3.exp(th * xi0)) for th in theta])
    g1 = g0 @ np.asarray(se3.exp(jnp.asarray(grid.ds * E6)))
    return grid, g0, g1


def space_structure(lag, grid, sol):
    """The J_N drift along the beam and the covariant Noether sums, each against the sums of
    the magnitudes of their terms, from the rates the march solved for."""
    if "eta_deviation" in sol.info:
        J = lie_momentum_maps(lag, grid, sol.phi, eta=sol.info["eta_deviation"],
                              deviations=True)
    else:
        J = lie_momentum_maps(lag, grid, sol.phi, eta=sol.info["eta"])
    _, JN, sn = space_momenta(J)
    value, scale = rectangle_sum(J, TRIANGLE, grid)
    JN, sn, value, scale = (np.asarray(x) for x in (JN, sn, value, scale))
    return float(np.abs(JN - JN[0]).max() / np.abs(sn).max()), \
        float(np.abs(value).max() / np.abs(scale).max())


def test_the_space_march_of_a_nearly_rigid_steel_beam_keeps_J_N_to_round_off():
    """``J_N`` constant along the beam and the Noether sums zero to 1e-13 of their terms (the
    rates themselves would leave ``sqrt(N A) Δt E A 2^-53``, about 1e-8: the slow test
    below); the strains returned are ``E6 + e`` of the deviations solved for."""
    grid, g0, g1 = nearly_rigid()
    sol = lie_space_stepping(BEAM.lagrangian, grid, g0, g1)
    drift, noether = space_structure(BEAM.lagrangian, grid, sol)
    assert drift <= 1e-13 and noether <= 1e-13
    e = sol.info["eta_deviation"]
    np.testing.assert_array_equal(sol.info["eta"], np.asarray(E6 + e))
    assert 1e-11 < np.abs(e[..., 5]).max() < 1e-8      # a tiny axial strain, its digits kept


@pytest.mark.slow
def test_the_same_march_in_the_rates_is_held_at_the_rounding_of_the_unit_strain():
    """The same data marched with the density written in ``η``: the drift is at the floor
    ``sqrt(N A) Δt E A 2^-53 / max|terms|`` (within a factor of 10), far above round-off;
    the slices agree with the march in deviations to that floor."""
    grid, g0, g1 = nearly_rigid()
    sol = lie_space_stepping(FULL, grid, g0, g1)
    drift, noether = space_structure(FULL, grid, sol)
    J = lie_momentum_maps(FULL, grid, sol.phi, eta=sol.info["eta"])
    floor = (np.sqrt(grid.N * grid.A) * grid.dt * float(BEAM.stiffness[5]) * 2.0**-53
             / float(np.abs(np.asarray(space_momenta(J)[2])).max()))
    assert floor / 10 <= drift <= 10 * floor and noether <= 10 * floor
    dev = lie_space_stepping(BEAM.lagrangian, grid, g0, g1)
    assert np.abs(sol.phi[..., :3, 3] - dev.phi[..., :3, 3]).max() <= 1e-9
