"""The linearized triangle scheme: finite one-step matrices against the library's marches,
the Fourier symbol against the matrices and against its closed form, and the exact Courant
boundaries of both marching directions."""

import jax.numpy as jnp
import numpy as np
import pytest

from msvi import Grid
from msvi.lie import lie_space_stepping
from msvi.models import klein_gordon, wave
from msvi.solvers.evolution_maps import space_evolution, time_evolution
from msvi.stability.linear import lie_stencil, one_step_matrix, scalar_stencil, symbol
from msvi.stability.predict import predict
from msvi.stability.problems import Problem
from stability_helpers import library_jacobian


def test_one_step_matrix_is_the_jacobian_of_the_library_march():
    """M (with its boundary rows) equals the forward-mode Jacobian of one step of
    time_evolution / space_evolution, to round-off: time stepping with a prescribed first and
    a natural last side, space stepping with a natural first and a prescribed last side (the
    four kinds of boundary rows)."""
    lag, dt, ds, n = klein_gordon(c=1.3, mass=0.7), 0.04, 0.05, 7
    st = scalar_stencil(lag, dt, ds)
    step = one_step_matrix(st, n, "prescribed", "natural")
    ev = time_evolution(lag, Grid(N=2, A=n, dt=dt, ds=ds), left=0.0, right="natural")
    assert np.max(np.abs(library_jacobian(ev, step, n, "time") - step.M)) < 1e-14
    step = one_step_matrix(st.transposed(), n, "natural", "prescribed")
    ev = space_evolution(lag, Grid(N=n, A=2, dt=dt, ds=ds), initial="natural", final=0.0)
    assert np.max(np.abs(library_jacobian(ev, step, n, "space") - step.M)) < 1e-14


@pytest.mark.parametrize("make", [
    lambda: scalar_stencil(klein_gordon(c=1.3, mass=0.7), 0.04, 0.05),
    lambda: scalar_stencil(klein_gordon(c=1.3, mass=0.7), 0.04, 0.05).transposed(),
    lambda: lie_stencil(Problem("beam", "space", 0.04, 0.02, 4, 4).lagrangian(), 0.04, 0.02),
    lambda: lie_stencil(Problem("beam", "space", 0.04, 0.02, 4, 4).lagrangian(), 0.04,
                        0.02).transposed(),
])
def test_symbol_is_the_interior_of_the_one_step_matrix(make):
    """For ζ_a = e^{iθa} (ẑ_prev, ẑ_cur), the interior rows of M give e^{iθa} symbol(θ) ẑ."""
    st = make()
    n, m = 12, st.m
    step = one_step_matrix(st, n)
    rng = np.random.default_rng(1)
    z = rng.standard_normal(2 * m) + 1j * rng.standard_normal(2 * m)
    for theta in (0.0, 0.7, np.pi / 2, 2.9, np.pi):
        phase = np.exp(1j * theta * step.free)
        state = np.concatenate([np.kron(phase, z[:m]), np.kron(phase, z[m:])])
        out = (step.M @ state)[len(step.free) * m:].reshape(len(step.free), m)
        expect = np.outer(phase, (symbol(st, theta) @ z)[m:])
        interior = slice(2, len(step.free) - 2)
        assert np.max(np.abs(out[interior] - expect[interior])) < 1e-9 * np.max(np.abs(expect))


def test_wave_symbol_closed_form():
    """z + 1/z = 2 - 4 r² sin²(θ/2) - (Δt m)² (Klein-Gordon: leapfrog with a mass)."""
    c, mass, dt, ds = 1.3, 0.7, 0.04, 0.05
    st = scalar_stencil(klein_gordon(c=c, mass=mass), dt, ds)
    r = c * dt / ds
    for theta in np.linspace(0, np.pi, 7):
        b = 2 - 4 * r**2 * np.sin(theta / 2) ** 2 - (dt * mass) ** 2
        z = np.linalg.eigvals(symbol(st, theta))
        assert abs(np.sum(z) - b) < 1e-12 and abs(np.prod(z) - 1) < 1e-12


@pytest.mark.parametrize("c", [1.0, 2.5])
def test_exact_courant_boundaries_of_both_directions(c):
    """Wave equation: time stepping per-step stable iff c Δt <= Δs; space stepping iff
    c Δt >= Δs; at c Δt/Δs = 1 ± 1e-3."""
    ds = 0.05
    for factor, time_ok in ((1 - 1e-3, True), (1 + 1e-3, False)):
        dt = factor * ds / c
        t = predict(Problem("wave", "time", dt, ds, N=40, A=16, c=c))
        s = predict(Problem("wave", "space", dt, ds, N=16, A=40, c=c))
        assert t.per_step_stable is time_ok
        assert s.per_step_stable is (not time_ok)
        if not time_ok:   # at θ = π: z + 1/z = 2 - 4r², |z| = exp(arccosh(2r² - 1))
            assert t.symbol_radius == pytest.approx(np.exp(np.arccosh(2 * factor**2 - 1)),
                                                    rel=1e-9)
            assert t.symbol_theta == pytest.approx(np.pi)


def test_klein_gordon_courant_condition():
    """Time stepping of φ_tt - c²φ_ss + m²φ = 0: |z| = 1 for all θ iff r² + (mΔt)²/4 <= 1."""
    c, mass, ds = 1.0, 3.0, 0.05
    for factor, ok in ((1 - 1e-3, True), (1 + 1e-3, False)):
        # the largest Δt with r² + (m Δt)²/4 = 1, scaled
        dt = factor / np.sqrt((c / ds) ** 2 + mass**2 / 4)
        p = Problem("klein-gordon", "time", dt, ds, N=40, A=16, c=c, mass=mass)
        assert predict(p).per_step_stable is ok


def test_finite_grid_boundary_with_natural_sides():
    """With natural sides the transverse modes are cos(πq(a+½)/A), q = 0..A-1 (node A slaved):
    the finite matrix is stable iff r sin(π(A-1)/(2A)) <= 1, slightly beyond r = 1."""
    A, ds = 16, 0.05
    r_star = 1 / np.sin(np.pi * (A - 1) / (2 * A))
    st = [scalar_stencil(wave(1.0), f * r_star * ds, ds) for f in (1 - 1e-4, 1 + 1e-4)]
    radii = [np.max(np.abs(np.linalg.eigvals(one_step_matrix(s, A).M))) for s in st]
    assert radii[0] < 1 + 1e-6 < 1.005 < radii[1]


def test_lie_stencil_against_the_library_space_march():
    """One step of lie_space_stepping from the straight steel beam perturbed by ±h ζ (central
    differences) against the one-step matrix of the beam's linearized (4.7)."""
    p = Problem("beam", "space", dt=0.04, ds=0.02, N=5, A=2, material="steel")
    lag = p.lagrangian()
    tau = lag.retraction
    step = one_step_matrix(lie_stencil(lag, p.dt, p.ds).transposed(), p.N, *p.sides)
    f, m = len(step.free), 6
    from msvi.stability.observe import reference_data

    g0, g1, _, _ = reference_data(p)
    rng = np.random.default_rng(3)
    z = rng.standard_normal(2 * f * m)
    z /= np.linalg.norm(z)
    h = 1e-6

    def run(sign):
        a0, a1 = g0.copy(), g1.copy()
        a0[step.free] = a0[step.free] @ np.asarray(tau.tau(jnp.asarray(sign * h * z[:f * m].reshape(f, m))))
        a1[step.free] = a1[step.free] @ np.asarray(tau.tau(jnp.asarray(sign * h * z[f * m:].reshape(f, m))))
        sol = lie_space_stepping(lag, p.grid, a0, a1)
        g2 = jnp.asarray(sol.phi[:, 2][step.free])
        ref = jnp.asarray(g1 @ np.asarray(tau.tau(jnp.asarray(p.ds * np.asarray(p.strain)))))[step.free]
        return np.asarray(tau.tau_inv(lag.group.compose(lag.group.inverse(ref), g2))).ravel()

    fd = (run(1.0) - run(-1.0)) / (2 * h)
    lin = step.M[f * m:] @ z
    assert np.max(np.abs(fd - lin)) < 1e-5 * np.max(np.abs(lin))


def test_beam_time_stepping_rotary_shear_bound():
    """Time stepping of the straight beam: the uniform rotation mode θ_tt = -(kGA/ρI) θ
    (θ = 0 symbol) is stable iff Δt <= 2/sqrt(kGA/(ρI)), a bound independent of Δs
    (1.95e-6 s for the 1 cm steel section)."""
    p = Problem("beam", "time", dt=1e-6, ds=0.02, N=10, A=10, material="steel")
    beam = p.beam()
    bound = 2 / np.sqrt(beam.stiffness[3] / beam.inertia[0])
    assert predict(p.replace(dt=0.99 * bound)).per_step_stable
    unstable = predict(p.replace(dt=1.01 * bound))
    assert not unstable.per_step_stable and unstable.symbol_theta == 0.0


def test_strained_and_moving_references():
    """A stretched, twisted beam spinning about its axis is a uniform solution (commuting
    steps, interior DCEL satisfied); a curved beam translating sideways is not uniform."""
    lag = Problem("beam", "space", 0.04, 0.02, 4, 4).lagrangian()
    st = lie_stencil(lag, 0.04, 0.02, velocity=(0, 0, 2.0, 0, 0, 0.1),
                     strain=(0, 0, 0.5, 0, 0, 1.01))
    assert st.split and np.all(np.isfinite(symbol(st, 0.3)))
    with pytest.raises(ValueError, match="do not commute"):
        lie_stencil(lag, 0.04, 0.02, velocity=(0, 0, 0, 0, 0.3, 0), strain=(1.0, 0, 0, 0, 0, 1))
