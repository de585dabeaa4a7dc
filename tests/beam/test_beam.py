"""The geometrically exact beam (Sec. 5): sections, the density, space stepping of the seed's
end motion, and time stepping of a free beam."""

import re

import numpy as np
import pytest

from msvi import Grid, NewtonError
from msvi.grid import TRIANGLE
from msvi.lie import lie_momentum_maps, lie_space_stepping, lie_time_stepping, stationarity
from msvi.lie.equations import stationarity_scale
from msvi.models.beam import (Beam, CrossSection, Material, advance, from_strain, momentum_maps,
                              seed_end_motion, strain_range, time_energy)
from msvi.structure.momentum import rectangle_sum


def test_section_constants_and_validation():
    sq = CrossSection.square(0.01, 0.3)
    assert sq.A == pytest.approx(1e-4) and sq.I1 == pytest.approx(1e-8 / 12)
    assert sq.It == pytest.approx(0.1406 * 1e-8, rel=2e-3)      # Saint-Venant, square
    circle = CrossSection.circle(0.01, 0.3)
    assert circle.It == pytest.approx(circle.I1 + circle.I2)      # polar moment
    steel = Material.steel()
    assert steel.G == pytest.approx(210e9 / 2.6)
    beam = Beam(steel, sq)
    np.testing.assert_allclose(beam.inertia, 7850 * np.array([sq.I1, sq.I2, 2 * sq.I1, 1e-4, 1e-4, 1e-4]))
    assert beam.stiffness[5] == pytest.approx(210e9 * 1e-4)
    with pytest.raises(ValueError, match="E must be positive and finite, got E=-1"):
        Material(E=-1, nu=0.3, rho=1.0)
    with pytest.raises(ValueError, match="-1 < nu <= 0.5, got nu=0.7"):
        Material(E=1.0, nu=0.7, rho=1.0)
    with pytest.raises(ValueError, match="got nu=-1"):
        Material(E=1.0, nu=-1.0, rho=1.0)
    assert Material(E=3.0, nu=0.5, rho=1.0).G == pytest.approx(1.0)   # incompressible limit
    with pytest.raises(ValueError, match="exactly one of nu"):
        Material(E=1.0, rho=1.0)
    with pytest.raises(ValueError, match="side must be positive|b must be positive"):
        CrossSection.square(0.0, 0.3)


def test_named_sections_take_the_materials_poisson_ratio():
    """The Cowper shear factor 10(1+nu)/(12+11nu) is the material's, not steel's: no default."""
    rubber, steel = Material.rubber(), Material.steel()
    assert CrossSection.square(0.01, rubber).k1 == pytest.approx(10 * 1.45 / (12 + 11 * 0.45))
    assert CrossSection.square(0.01, steel).k1 == pytest.approx(10 * 1.3 / (12 + 11 * 0.3))
    assert CrossSection.circle(0.01, rubber).k2 == pytest.approx(6 * 1.45 / (7 + 6 * 0.45))
    assert CrossSection.rectangle(0.02, 0.01, 0.45) == CrossSection.rectangle(0.02, 0.01, rubber)
    with pytest.raises(TypeError, match="nu must be a number, got nu='0.3'"):
        Material(E=1.0, nu="0.3", rho=1.0)
    with pytest.raises(TypeError, match="rho must be a number, got rho='x'"):
        Material(E=1.0, nu=0.3, rho="x")
    with pytest.raises(TypeError, match="needs the material's Poisson's ratio"):
        CrossSection.square(0.01)
    with pytest.raises(ValueError, match="got nu=0.7"):
        CrossSection.circle(0.01, 0.7)
    for side in (1e-300, 1e308):    # area and second moments would underflow or overflow
        with pytest.raises(ValueError, match=rf"side must lie in .*got side={re.escape(repr(side))}"):
            CrossSection.square(side, steel)


def rel(x, scale):
    return float(np.max(np.abs(x)) / np.max(np.abs(scale)))


def space_structure(beam, grid, g, eta):
    """J_N drift along a and the covariant Noether quantity over the whole grid."""
    JL, JN, sl, sn = momentum_maps(beam, grid, g, eta=eta)
    J = lie_momentum_maps(beam.lagrangian, grid, g, eta=eta)
    value, scale = rectangle_sum(J, TRIANGLE, grid, None)
    return rel(JN - JN[0], sn), rel(value, scale)


def test_space_stepping_gentle_seed_motion_conserves_J_N_and_covariant_noether():
    """Steel, the seed's grid, the seed's end motion with 1% of its non-rigid part: the run
    completes; J_N is constant along a and the covariant Noether quantity vanishes."""
    grid = Grid(N=50, A=40, dt=0.04, ds=0.02)
    beam = Beam(Material.steel(), CrossSection.square(0.01, Material.steel()))
    g0, g1 = seed_end_motion(grid, deviation=0.01)
    sol = lie_space_stepping(beam.lagrangian, grid, g0, g1)
    drift, noether = space_structure(beam, grid, sol.phi, sol.info["eta"])
    assert drift <= 1e-12 and noether <= 1e-10
    r, s = stationarity(beam.lagrangian, grid, sol.phi), stationarity_scale(beam.lagrangian, grid, sol.phi)
    assert rel(r[1:-1, 1:-1], s) <= 1e-12 and rel(r[[0, -1], 1:-1], s) <= 1e-12  # (4.7), (4.9)


@pytest.mark.parametrize("material", [Material.steel(), Material.rubber()])
def test_space_stepping_of_the_seed_data_fails_at_the_second_slices_with_structure_intact(material):
    """The seed's data (deviation 1) shear the end by |Γ_1| ~ 1 and stretch it by ~40%; the
    march needs relative rotations near π between the first sections and its Legendre solve
    fails there. What was computed before is kept, and on it J_N and the covariant Noether
    quantity hold."""
    grid = Grid(N=50, A=40, dt=0.04, ds=0.02)
    beam = Beam(material, CrossSection.square(0.01, material))
    g0, g1 = seed_end_motion(grid)
    with pytest.raises(NewtonError) as info:
        lie_space_stepping(beam.lagrangian, grid, g0, g1)
    j, a = info.value.node
    assert 2 <= a <= 3 and 20 <= j <= 40
    kept = info.value.phi
    done = Grid(N=50, A=kept.shape[1] - 1, dt=0.04, ds=0.02)
    strains = strain_range(beam, done, kept)
    assert strains["shear"] > 0.5 and strains["axial"] > 0.3
    from msvi.lie import strains as strain_field
    eta = np.asarray(strain_field(beam.lagrangian, done, kept))[:-1]
    drift, noether = space_structure(beam, done, kept, eta)
    assert drift <= 1e-12 and noether <= 1e-10


def free_beam(N, A=20):
    """A rubber beam, free at both ends, no gravity, released bent and twisted with a spin."""
    grid = Grid(N=N, A=A, dt=1e-4, ds=0.8 / A)
    beam = Beam(Material.rubber(), CrossSection.square(0.01, Material.rubber()))
    g0 = from_strain(grid, [2.0, 0.0, 1.0, 0.0, 0.0, 1.0])
    g1 = advance(g0, [0.0, 0.0, 3.0, 0.1, 0.0, 0.0], grid.dt)
    return beam, grid, g0, g1


@pytest.fixture(scope="module")
def free_runs():
    """10^4 steps of the free beam by the generic local solve and by the closed-form one."""
    beam, grid, g0, g1 = free_beam(10_000)
    generic = lie_time_stepping(beam.lagrangian, grid, g0, g1)
    closed = lie_time_stepping(beam.lagrangian, grid, g0, g1, closed_form=True)
    tight = lie_time_stepping(beam.lagrangian, grid, g0, g1, closed_form=True, rtol=1e-14)
    return beam, grid, generic, (closed, tight)


def test_free_beam_conserves_linear_and_angular_momentum_over_1e4_steps(free_runs):
    beam, grid, sol, _ = free_runs
    JL, _, sl, _ = momentum_maps(beam, grid, sol.phi, xi=sol.info["xi"])
    assert rel(JL - JL[0], sl) <= 1e-12
    assert rel(JL[0], sl) > 0.1  # a nonzero momentum to conserve


def test_closed_form_step_follows_the_generic_solve_and_conserves_momentum(free_runs):
    beam, grid, generic, (closed, tight) = free_runs
    # both solve (4.7); the levels agree to the tolerance of the solves. The generic Newton
    # step lands far below its rtol of 1e-12 and the closed form stops once below it: over
    # N = 10^4 steps they agree to N rtol; with rtol 1e-14 for the closed form, to round-off.
    # The generic residuals are at round-off, 100 ε = 2.2e-14 (measured: at most 1.02e-14)
    assert generic.residual.max() <= 100 * np.finfo(np.float64).eps
    assert np.max(np.abs(tight.phi - generic.phi)) <= 1e-11
    assert np.max(np.abs(closed.phi - generic.phi)) <= grid.N * 1e-12
    assert rel(closed.info["xi"] - generic.info["xi"], generic.info["xi"]) <= 1e-8
    JL, _, sl, _ = momentum_maps(beam, grid, closed.phi, xi=closed.info["xi"])
    # rounding accumulated step by step: below n ε = 2.2e-12 for n = 10^4 steps (one rounding
    # of the momentum balance per step; docs/performance.md)
    assert rel(JL - JL[0], sl) <= 2e-12


def test_free_beam_energy_is_bounded_without_drift_over_1e5_steps():
    beam, grid, g0, g1 = free_beam(100_000, A=10)
    sol = lie_time_stepping(beam.lagrangian, grid, g0, g1, chunk=4096, closed_form=True)
    energy = time_energy(beam, grid, sol.phi)
    error = np.abs(energy - energy[0])
    tenth = len(error) // 10
    assert error[-tenth:].max() <= 2 * error[:tenth].max()
    assert error.max() <= 0.1 * energy[0]


def test_cantilever_under_gravity_keeps_its_clamp_and_energy():
    from msvi.models.beam.scenarios import SCENARIOS
    from msvi.lie import velocities

    sc = SCENARIOS["cantilever"]
    grid = Grid(N=1000, A=20, dt=1e-4, ds=0.04)
    sc = type(sc)(sc.name, sc.description, sc.beam, grid, sc.direction, sc.data, sc.sides)
    sol = sc.run()
    np.testing.assert_array_equal(sol.phi[:, 0], np.broadcast_to(sol.phi[0, 0], (grid.N + 1, 4, 4)))
    xi = sol.info["xi"]  # the velocities solved for: recomputing them loses ε/(Δt|ξ|)
    r = np.asarray(stationarity(sc.beam.lagrangian, grid, sol.phi, xi=xi))
    s = np.asarray(stationarity_scale(sc.beam.lagrangian, grid, sol.phi, xi=xi))
    assert rel(r[1:-1, 1:-1], s) <= 1e-12 and rel(r[1:-1, -1], s) <= 1e-12  # (4.7), (4.8)
    assert sol.phi[-1, -1, 2, 3] < -1e-3                                     # the tip falls
    energy = time_energy(sc.beam, grid, sol.phi)
    xi = velocities(sc.beam.lagrangian, grid, sol.phi)[:, :-1]
    kinetic = np.asarray(grid.ds * sc.beam.kinetic(xi).sum(axis=1))
    assert np.abs(energy - energy[0]).max() <= 1e-3 * kinetic.max()


def test_bad_beam_input():
    beam = Beam(Material.rubber(), CrossSection.square(0.01, Material.rubber()))
    grid = Grid(N=10, A=5, dt=1e-4, ds=0.1)
    g0 = from_strain(grid, [0, 0, 0, 0, 0, 1.0])
    bad = g0.copy()
    bad[2, :3, :3] *= 1.01
    with pytest.raises(ValueError, match=r"rotation block of g0 .*batch index \(2,\)"):
        lie_time_stepping(beam.lagrangian, grid, bad, g0)
    bad = g0.copy()
    bad[1, 3, 0] = 0.5
    with pytest.raises(ValueError, match="g1 is not a homogeneous SE"):
        lie_time_stepping(beam.lagrangian, grid, g0, bad)
    with pytest.raises(ValueError, match=r"g0 must have shape \(6, 4, 4\)"):
        lie_time_stepping(beam.lagrangian, grid, g0[:4], g0)
    with pytest.raises(ValueError, match="prescribed values for side first must be"):
        lie_time_stepping(beam.lagrangian, grid, g0, g0, left=np.stack([np.eye(4)] * 3))
    flipped = g0.copy()
    flipped[:, :3, :3] = np.diag([1.0, -1.0, -1.0])  # a half turn: outside the Cayley domain
    with pytest.raises(ValueError, match="outside the domain of the Cayley map"):
        lie_time_stepping(beam.lagrangian, grid, g0, flipped)
