"""Static equilibria of a cantilever (msvi.models.beam.statics) against exact solutions:
Timoshenko's tip deflection, the roll-up under a tip moment (circular arcs), and the
elastica under a dead tip force (computed here by an independent quadrature)."""

import numpy as np
import pytest
from scipy import integrate, optimize

from msvi import NewtonError
from msvi.lie import Exponential, se3
from msvi.models.beam import Beam, CrossSection, Material
from msvi.models.beam.statics import cantilever_equilibrium

L = 0.8
STEEL = Material.steel()
SECTION = CrossSection.square(0.01, nu=STEEL.nu)
BEAM = Beam(STEEL, SECTION)
EI = STEEL.E * SECTION.I1


def orders(errors):
    errors = np.abs(np.asarray(errors))
    return np.log2(errors[:-1] / errors[1:])


def test_tip_load_converges_to_timoshenko_at_second_order():
    """A small tip force (FL²/EI = 1e-4): the tip deflection against FL³/(3EI) + FL/(kGA),
    measured order 2 over A = 10..80, error below 1e-4 at A = 80; every load step at rtol."""
    F = 1e-4 * EI / L ** 2
    exact = F * L ** 3 / (3 * EI) + F * L / (SECTION.k1 * STEEL.G * SECTION.A)
    errors = []
    for A in (10, 20, 40, 80):
        sol = cantilever_equilibrium(BEAM, A, L / A, tip_force=(F, 0.0, 0.0))
        assert float(sol.residual.max()) <= 1e-12
        errors.append(sol.tip[0] / exact - 1)
    assert np.all(orders(errors) >= 1.95), errors
    assert abs(errors[-1]) <= 1e-4, errors


def arc(kappa):
    """The tip of the circular arc of curvature ``kappa`` about ``d_1`` (from the clamp at
    the origin along ``z``): ``(0, -(1 - cos κL)/κ, sin(κL)/κ)``."""
    return np.array([0.0, -(1 - np.cos(kappa * L)) / kappa, np.sin(kappa * L) / kappa])


def test_roll_up_under_a_tip_moment():
    """A follower tip moment M = λ 2πEI/L about d_1 in 8 load steps rolls the beam up to a
    full circle: at every load step the tip converges to the arc of curvature M/EI at second
    order (Cayley, A = 20, 40, 80; at A = 80 within 2.1e-3 L at the full circle, 6e-4 L at
    half of it); with the exponential map each element is an exact arc, so the discrete tip
    is the exact one to round-off."""
    M = 2 * np.pi * EI / L
    errors = []
    for A in (20, 40, 80):
        sol = cantilever_equilibrium(BEAM, A, L / A, tip_follower_moment=(M, 0.0, 0.0),
                                     load_steps=8)
        assert np.allclose(sol.load_factors, np.arange(1, 9) / 8)
        assert float(sol.residual.max()) <= 1e-12
        exact = np.stack([arc(f * M / EI) for f in sol.load_factors])
        errors.append(np.linalg.norm(sol.path[:, -1, :3, 3] - exact, axis=1) / L)
    errors = np.array(errors)                       # (grid, load step)
    assert np.all(orders(errors) >= 1.9), errors
    assert errors[-1, -1] <= 2.1e-3 and errors[-1, 3] <= 6e-4, errors[-1]
    exact_beam = Beam(STEEL, SECTION, retraction=Exponential(se3))
    sol = cantilever_equilibrium(exact_beam, 20, L / 20, tip_follower_moment=(M, 0.0, 0.0),
                                 load_steps=8)
    exact = np.stack([arc(f * M / EI) for f in sol.load_factors])
    assert np.max(np.linalg.norm(sol.path[:, -1, :3, 3] - exact, axis=1)) <= 1e-10 * L


def elastica_tip(load):
    """The inextensible cantilever under a dead tip force ``P`` perpendicular to its axis,
    ``load = PL²/EI``: ``(deflection, axial position)/L`` of the tip, from
    ``EI θ'' = -P cos θ``, ``θ(0) = 0``, ``θ'(L) = 0`` and its first integral
    ``θ'² = 2(P/EI)(sin θ_0 - sin θ)``, in the variable ``sin θ = sin θ_0 sin² φ`` (regular
    integrands): ``L k = sqrt(2 sin θ_0) ∫ sin φ / cos θ dφ`` (``k² = P/EI``), the axial
    ``x = sqrt(2 sin θ_0)/k`` and the deflection
    ``y = sqrt(2 sin θ_0) sin θ_0 ∫ sin³ φ / cos θ dφ / k``."""
    k = np.sqrt(load)          # with L = 1

    def integral(power, s0):
        def f(phi):
            return np.sin(phi) ** power / np.sqrt(1 - s0 ** 2 * np.sin(phi) ** 4)
        return integrate.quad(f, 0, np.pi / 2, epsabs=1e-14, epsrel=1e-13)[0]

    def length(theta0):
        s0 = np.sin(theta0)
        return np.sqrt(2 * s0) * integral(1, s0) - k

    theta0 = optimize.brentq(length, 1e-9, np.pi / 2 - 1e-3, xtol=1e-15)
    s0 = np.sin(theta0)
    return np.array([np.sqrt(2 * s0) * s0 * integral(3, s0) / k, np.sqrt(2 * s0) / k])


@pytest.mark.parametrize("load", [1.0, 2.0, 5.0])
def test_large_deflection_under_a_dead_tip_force_is_the_elastica(load):
    """A dead tip force along x with FL²/EI = 1, 2, 5 (the steel beam's shear and axial
    compliance are about 1e-4 of its bending compliance): the tip matches the inextensible
    elastica to 1e-4 of L at A = 80 (measured: 1.5e-5, 6.5e-6, 5.0e-5)."""
    sol = cantilever_equilibrium(BEAM, 80, L / 80, tip_force=(load * EI / L ** 2, 0.0, 0.0),
                                 load_steps=4)
    deflection, axial = elastica_tip(load)
    assert abs(sol.tip[0] / L - deflection) <= 1e-4 and abs(sol.tip[2] / L - axial) <= 1e-4
    assert abs(sol.tip[1]) <= 1e-12


def test_bad_input_and_a_failed_load_step():
    with pytest.raises(ValueError, match="A must be a positive integer, got 0"):
        cantilever_equilibrium(BEAM, 0, 0.1)
    with pytest.raises(ValueError, match="ds must be a positive finite number, got -0.1"):
        cantilever_equilibrium(BEAM, 4, -0.1)
    with pytest.raises(ValueError, match="the loads must be finite"):
        cantilever_equilibrium(BEAM, 4, 0.2, tip_force=(np.nan, 0, 0))
    # a moment of 50 turns in one step, one Newton iteration and no bisection
    with pytest.raises(NewtonError, match=r"static solve failed at node \(j, a\) = \(0, \d+\) "
                                          r"at load factor 1 after 1 iterations") as err:
        cantilever_equilibrium(BEAM, 4, 0.2, tip_follower_moment=(100 * np.pi * EI / L, 0, 0),
                               max_iter=1, max_bisections=0)
    assert err.value.phi.shape == (1, 5, 4, 4) and err.value.residual > 1e-12


def shooting_follower(load, slender):
    """The inextensible, unshearable cantilever under a follower tip force ``P``
    perpendicular to its tip (``load = PL²/EI``, ``L = 1``), by shooting: for a trial tip
    angle ``θ_L`` the force is the constant spatial vector ``P (cos θ_L, -sin θ_L)`` (in the
    plane of ``(x, z)``, the tangent ``(sin θ, cos θ)``), the bending moment about ``y``,
    ``m' = -(r' × n)_y`` with ``m(L) = 0``, and ``θ' = m`` (``EI = 1``) are integrated from
    the tip to the clamp, and ``θ_L`` is found where ``θ(0) = 0``. Returns the tip ``(x, z)``."""
    from scipy.integrate import solve_ivp

    def shoot(theta_tip):
        n = load * np.array([np.cos(theta_tip), -np.sin(theta_tip)])

        def rhs(s, y):
            theta, m, x, z = y
            tx, tz = np.sin(theta), np.cos(theta)
            return [m, -(tz * n[0] - tx * n[1]), tx, tz]

        sol = solve_ivp(rhs, (1.0, 0.0), [theta_tip, 0.0, 0.0, 0.0], rtol=1e-12, atol=1e-14)
        theta0, _, x0, z0 = sol.y[:, -1]
        return theta0, np.array([-x0, -z0])        # the tip relative to the clamp

    theta_tip = optimize.brentq(lambda t: shoot(t)[0], 1e-6, slender, xtol=1e-14)
    return shoot(theta_tip)[1]


@pytest.mark.parametrize("load, A", [(1.0, 80), (3.0, 160)])
def test_follower_tip_force_against_a_shooting_method(load, A):
    """A follower tip force perpendicular to the tip (along its body d_1), PL²/EI = 1 and 3,
    on a slender steel beam (2 mm square: shear and axial compliance about 5e-6 of the
    bending compliance), 8 load steps: the tip is that of the inextensible rod computed by
    shooting to 1e-4 of L. (Measured errors of the axial coordinate, A = 40, 80, 160: 1.2e-5,
    2.6e-6, 1.9e-7 at PL²/EI = 1; 5.3e-4, 1.3e-4, 2.9e-5 at 3: second order.)"""
    section = CrossSection.square(0.002, nu=STEEL.nu)
    beam = Beam(STEEL, section)
    EI2 = STEEL.E * section.I2
    sol = cantilever_equilibrium(beam, A, L / A,
                                 tip_follower_force=(load * EI2 / L ** 2, 0.0, 0.0),
                                 load_steps=8)
    assert float(sol.residual.max()) <= 1e-12
    x, z = shooting_follower(load, np.pi)
    assert abs(sol.tip[0] / L - x) <= 1e-4 and abs(sol.tip[2] / L - z) <= 1e-4, (
        sol.tip / L, x, z)
    assert abs(sol.tip[1]) <= 1e-12
