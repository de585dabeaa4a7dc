"""Small vibrations of the discrete cantilever against the Timoshenko beam (issue "beam").

The frequencies are those of the linearized one-step map of the time stepping (4.7), clamped at
``a = 0`` and free (4.8) at ``a = A``. Every reference number is a textbook value or a closed
form: the Timoshenko frequency equation, the Euler-Bernoulli roots ``β_n L``, Saint-Venant
torsion, and the fixed-free chain that the discrete torsion and axial problems reduce to.
"""

import math

import numpy as np
import pytest
import scipy.optimize

from msvi.models.beam import Beam, CrossSection, Material
from msvi.models.beam import timoshenko as tm
from msvi.models.beam.vibration import (cantilever_modes, convergence_study, default_time_step,
                                        measured_order, one_step_jacobian)

STEEL = Material.steel()
SQUARE = Beam(STEEL, CrossSection.square(0.01, nu=STEEL.nu))   # 1 cm square, L = 0.8 m
L = 0.8
GRIDS = (20, 40, 80, 160, 320)


@pytest.fixture(scope="module")
def modes():
    return {A: cantilever_modes(SQUARE, L, A, n_modes=48) for A in GRIDS}


# -- the textbook values --------------------------------------------------------------------

def test_euler_bernoulli_roots_are_the_textbook_beta_L():
    """``1 + cos(βL) cosh(βL) = 0``: ``β_n L = 1.8751, 4.6941, 7.8548, 10.9955`` and
    ``(2n-1)π/2`` asymptotically."""
    w = tm.euler_bernoulli_bending(1.0, 1.0, 1.0, 1.0, 1.0, 6)
    np.testing.assert_allclose(np.sqrt(w[:4]),
                               [1.875104068711961, 4.694091132974175, 7.854757438237613,
                                10.995540734875467], rtol=1e-12)
    np.testing.assert_allclose(np.sqrt(w[4:]), [(2 * n - 1) * math.pi / 2 for n in (5, 6)],
                               rtol=1e-6)


@pytest.mark.parametrize("length", [0.1, 0.8])
def test_timoshenko_frequency_equation_matches_the_transfer_matrix(length):
    """The roots of the closed-form equation (T) are the zeros of the determinant of the free
    end conditions on ``exp(L M(ω))`` (an independent derivation); shear and rotary inertia
    lower every frequency below Euler-Bernoulli's."""
    m, s = STEEL, SQUARE.section
    args = (length, m.E, m.G, m.rho, s.A, s.I1, s.k2)
    w = tm.timoshenko_bending(*args, n_modes=4)
    eb = tm.euler_bernoulli_bending(length, m.E, m.rho, s.A, s.I1, 4)
    for x in w:
        root = scipy.optimize.brentq(lambda y: tm.timoshenko_determinant(y, *args), 0.999 * x,
                                     1.001 * x, xtol=1e-14 * x)
        assert root == pytest.approx(x, rel=1e-10 if length < 0.5 else 2e-8)
    assert np.all(w < eb)
    assert np.all(np.diff(w / eb) < 0)      # the correction grows with the mode number


def test_timoshenko_tends_to_euler_bernoulli_for_a_slender_beam():
    m, s = STEEL, SQUARE.section
    w = tm.timoshenko_bending(100.0, m.E, m.G, m.rho, s.A, s.I1, s.k2, 3)
    eb = tm.euler_bernoulli_bending(100.0, m.E, m.rho, s.A, s.I1, 3)
    np.testing.assert_allclose(w, eb, rtol=1e-6)


def test_torsion_and_axial_formulas():
    m, s = STEEL, SQUARE.section
    ref = tm.cantilever_frequencies(SQUARE, L, 3)
    c = math.sqrt(m.G * s.It / (m.rho * (s.I1 + s.I2)))
    np.testing.assert_allclose(ref["torsion"], [math.pi / 2 * c / L * k for k in (1, 3, 5)])
    np.testing.assert_allclose(ref["axial"], math.pi / (2 * L) * math.sqrt(m.E / m.rho)
                               * np.array([1, 3, 5]))
    np.testing.assert_allclose(ref["bending_d1"], ref["bending_d2"])       # square section
    with pytest.raises(ValueError, match="theory must be"):
        tm.cantilever_frequencies(SQUARE, L, 3, theory="rayleigh")
    with pytest.raises(ValueError, match="L must be positive"):
        tm.torsion(-1.0, 1.0, 1.0, 1.0, 1.0)


# -- the linearized time stepping -----------------------------------------------------------

def test_linearized_time_step_is_the_recurrence_and_symplectic():
    """On a small grid the Jacobian of the actual time step (forward mode through its Newton
    solves) is ``[[0, I], [-I, 2I - Δt² M^{-1} K]]``: the multipliers lie on the unit circle and
    are ``exp(± i ω Δt)`` with the frequencies of the generalized problem ``K v = κ M v``."""
    A = 8
    n = 6 * (A - 1)
    F = one_step_jacobian(SQUARE, L, A)
    m = cantilever_modes(SQUARE, L, A, n_modes=n)
    mats, dt = m.matrices, m.grid.dt
    assert mats.asymmetry <= 1e-13 and mats.mass_mismatch <= 1e-14 and mats.end_residual <= 1e-14
    np.testing.assert_allclose(F[n:, :n], -np.eye(n), atol=1e-13)
    Q = 2 * np.eye(n) - dt**2 * np.linalg.solve(mats.dense_M(), mats.dense_K())
    np.testing.assert_allclose(F[n:, n:], Q, atol=1e-13)
    lam = np.linalg.eigvals(F)
    assert np.max(np.abs(np.abs(lam) - 1)) <= 1e-12
    upper = lam[lam.imag > 0]
    upper = upper[np.argsort(np.angle(upper))]
    assert len(upper) == n
    np.testing.assert_allclose(upper, m.multipliers, rtol=0, atol=1e-10)
    assert m.stability < 1


def test_time_step_bounds():
    ds = L / 40
    assert default_time_step(SQUARE, ds) <= 0.5 * ds / SQUARE.wave_speeds["axial"]
    s = SQUARE.section
    omega_c = math.sqrt(s.k1 * STEEL.G * s.A / (STEEL.rho * s.I1))
    assert default_time_step(SQUARE, ds) <= 1.0 / omega_c * (1 + 1e-12)
    with pytest.raises(ValueError, match="outside the stability range"):
        cantilever_modes(SQUARE, L, 8, dt=4.0 / omega_c)
    with pytest.raises(ValueError, match="without gravity"):
        cantilever_modes(Beam(STEEL, s, gravity=(0, 0, -9.81)), L, 8)
    with pytest.raises(ValueError, match="A must be an integer >= 3"):
        cantilever_modes(SQUARE, L, 2)


def test_torsion_and_axial_are_the_fixed_free_chain(modes):
    """Clamped node, ``A - 1`` node masses ``ρ I_p Δs`` (``ρ A Δs``), ``A - 1`` elastic segments
    and the unstrained last one: ``√κ_n = (2c/Δs) sin((2n-1)π/(2(2A-1)))``, ``ω = (2/Δt)
    arcsin(Δt √κ/2)``, exactly."""
    m, s = STEEL, SQUARE.section
    speeds = {"torsion": math.sqrt(m.G * s.It / (m.rho * (s.I1 + s.I2))),
              "axial": math.sqrt(m.E / m.rho)}
    for A, mo in modes.items():
        for kind, c in speeds.items():
            w = mo.of(kind)[:2]
            n = np.arange(1, len(w) + 1)
            kappa = (2 * c / mo.grid.ds * np.sin((2 * n - 1) * np.pi / (2 * (2 * A - 1)))) ** 2
            chain = 2 / mo.grid.dt * np.arcsin(mo.grid.dt * np.sqrt(kappa) / 2)
            assert len(w) == 2
            np.testing.assert_allclose(w, chain, rtol=1e-10)


def test_cantilever_converges_to_timoshenko(modes):
    """The must-show: first two bending frequencies and the first torsional frequency, error
    against the Timoshenko values, log-log order >= 0.9 over A = 20..320, error < 1% at 320."""
    ref = tm.cantilever_frequencies(SQUARE, L, 2)
    errors = []
    for A, mo in modes.items():
        assert mo.stability < 1 and min(mo.shares.max(axis=1)) >= 1 - 1e-10
        b1, b2, tor = mo.of("bending_d1"), mo.of("bending_d2"), mo.of("torsion")
        # I1 = I2: degenerate pairs, equal up to the rounding of K (condition ~ (ω_max/ω_1)²)
        np.testing.assert_allclose(b1[:2], b2[:2], rtol=1e-6)
        errors.append([b1[0] / ref["bending_d1"][0] - 1, b1[1] / ref["bending_d1"][1] - 1,
                       tor[0] / ref["torsion"][0] - 1])
    errors = np.array(errors)
    orders = [measured_order(GRIDS, errors[:, k]) for k in range(3)]
    assert min(orders) >= 0.9, orders
    assert np.max(np.abs(errors[-1])) < 0.01, errors[-1]


def test_error_is_the_half_segment_free_end(modes):
    """Against the continuum of length ``L - Δs/2`` (the length the free-end chain represents)
    the error is second order: the first order comes from the free-end boundary alone."""
    errors = []
    for A, mo in modes.items():
        ref = tm.cantilever_frequencies(SQUARE, L - mo.grid.ds / 2, 2)
        errors.append([mo.of("bending_d1")[0] / ref["bending_d1"][0] - 1,
                       mo.of("bending_d1")[1] / ref["bending_d1"][1] - 1,
                       mo.of("torsion")[0] / ref["torsion"][0] - 1])
    errors = np.array(errors)
    assert min(measured_order(GRIDS, errors[:, k]) for k in range(3)) >= 1.8


def test_stocky_cantilever_follows_timoshenko_not_euler_bernoulli():
    """L/h = 10: shear and rotary inertia lower the second frequency by 5%; the discrete values
    converge at second order to Timoshenko at ``L - Δs/2`` and stay far from Euler-Bernoulli."""
    length = 0.1
    study = convergence_study(SQUARE, length, As=(40, 80, 160))
    assert np.all(study["order_shifted"] >= 1.8), study["order_shifted"]
    eb = tm.cantilever_frequencies(SQUARE, length, 2, theory="euler-bernoulli")["bending_d1"]
    gap = np.abs(study["timoshenko"][:2] / eb - 1)
    assert gap[1] > 0.04
    assert np.all(np.abs(study["error_shifted"][-1, :2]) < 0.1 * gap)
    assert np.all(np.abs(study["error"][-1]) < 0.01)


def test_rectangle_modes_are_classified_by_plane():
    """A 10 x 5 mm section: the two bending planes have different frequencies (ratio about 2);
    every mode lies in one group, and each plane matches its own Timoshenko values."""
    beam = Beam(STEEL, CrossSection.rectangle(0.01, 0.005, nu=STEEL.nu))
    A = 40
    mo = cantilever_modes(beam, L, A, n_modes=40)
    assert min(mo.shares.max(axis=1)) >= 1 - 1e-10
    ref = tm.cantilever_frequencies(beam, L - L / A / 2, 2)
    for kind in ("bending_d1", "bending_d2"):
        np.testing.assert_allclose(mo.of(kind)[:2], ref[kind], rtol=5e-3)
    assert ref["bending_d2"][0] / ref["bending_d1"][0] == pytest.approx(2.0, rel=1e-3)
