"""The implicit rectangle marches of a stiff beam at a time step far above the explicit
bound: steel, 1 cm square, L = 0.8 m, Δs = 0.02, Δt = 1e-3 s, about 500 times the bound
2/sqrt(kGA/(ρI)) of the explicit cells (docs/rectangle_lie.md, "Stiff beams")."""

import copy

import numpy as np
import pytest

from msvi.grid import RECTANGLE
from msvi.lie.rectangle import rectangle_momentum_maps
from msvi.models.beam.diagnostics import time_energy
from msvi.models.beam.loads import work
from msvi.models.beam.scenarios import SPECS, build
from msvi.structure.evolution import time_momenta

DT, STEPS = 1e-3, 200


def steel(name, quadrature, damping=None, local_solve="generic"):
    spec = copy.deepcopy(SPECS[name])
    spec["march"] = {"local_solve": local_solve}
    if damping is not None:
        spec["damping"] = damping
    if name == "free-beam":           # released at rest from a uniform curvature of 0.3/m
        spec["initial"]["strain"] = [0.3, 0.0, 0.0, 0.0, 0.0, 1.0]
        spec["initial"]["velocity"] = [0.0] * 6
    spec["material"] = {"preset": "steel"}
    spec["quadrature"] = quadrature
    spec["grid"] = {"N": STEPS + 1, "A": 40, "dt": DT, "ds": 0.02}
    scenario = build(spec)
    return scenario, scenario.run()


@pytest.fixture(scope="module", params=["time-midpoint", "midpoint",
                                        "time-midpoint closed-form"])
def free(request):
    """The free steel beam on the cells ``request.param`` (with the generic cells of the
    banded solve, or the beam's closed-form ones: msvi.models.beam.midpoint_cells)."""
    quadrature, _, solve = request.param.partition(" ")
    return steel("free-beam", quadrature, local_solve=solve or "generic")


@pytest.fixture(scope="module")
def cantilevers():
    """The steel cantilever under gravity on time-midpoint cells, generic and closed form."""
    return {solve: steel("cantilever", "time-midpoint", local_solve=solve)
            for solve in ("generic", "closed-form")}


def energy_errors(scenario, sol):
    """The largest energy error in the first and in the last tenth of the run, and the
    energy's scale (the magnitudes of its terms)."""
    E = time_energy(scenario.beam, scenario.grid, sol.phi)
    scale = time_energy(scenario.beam, scenario.grid, sol.phi, magnitudes=True)
    err = np.abs(E - E[0])
    n = len(E) // 10
    return err[:n].max(), err[-n:].max(), scale.max()


def test_the_step_is_hundreds_of_times_the_explicit_bound(free):
    scenario, _ = free
    m, s = scenario.beam.material, scenario.beam.section
    bound = 2 / np.sqrt(min(s.k1, s.k2) * m.G * s.A / (m.rho * max(s.I1, s.I2)))
    assert DT >= 400 * bound, bound


def test_free_beam_converges_at_every_step_and_keeps_its_momentum_map(free):
    """Every level solve converged to rtol 1e-12 (the march raises otherwise, the residuals
    reported are below it) and J_L^+ of the strips is constant to 1e-12 of its terms."""
    scenario, sol = free
    assert sol.phi.shape[0] == STEPS + 2 and float(sol.residual.max()) <= 1.0
    lag, grid, g, xi = scenario.beam.lagrangian, scenario.grid, sol.phi, sol.info["xi"]
    Jm, Jp, scale = (np.asarray(x) for x in time_momenta(
        rectangle_momentum_maps(lag, grid, g, xi=xi), RECTANGLE))
    assert np.abs(Jp - Jp[0]).max() <= 1e-12 * scale.max()
    assert np.abs(Jp - Jm).max() <= 1e-12 * scale.max()
    tip = g[:, -1, :3, 3]
    assert np.abs(tip - tip[0]).max() >= 0.01          # a genuine motion (cm)


@pytest.mark.parametrize("free", ["time-midpoint", "time-midpoint closed-form"], indirect=True)
def test_time_midpoint_energy_is_bounded(free):
    """The time-midpoint cell: the energy error in the last tenth at most twice that of the
    first tenth. (The box scheme's energy ignores its checkerboard mode: measured 2.04 times
    here, documented in docs/rectangle_lie.md, not asserted.)"""
    scenario, sol = free
    assert scenario.beam.quadrature == "time-midpoint"
    first, last, scale = energy_errors(scenario, sol)
    assert last <= 2 * first and first <= 2e-2 * scale, (first, last, scale)


@pytest.mark.parametrize("solve", ["generic", "closed-form"])
def test_steel_cantilever_under_gravity(cantilevers, solve):
    """The clamped steel beam falling under gravity from rest: 200 steps converged, the
    energy (kinetic + strain + gravity) error bounded, the tip near twice its static
    deflection qL^4/(8EI) at its lowest."""
    scenario, sol = cantilevers[solve]
    assert float(sol.residual.max()) <= 1.0
    first, last, scale = energy_errors(scenario, sol)
    assert last <= 2 * first and first <= 1e-6 * scale, (first, last, scale)
    m, s = scenario.beam.material, scenario.beam.section
    static = m.rho * s.A * 9.81 * 0.8 ** 4 / (8 * m.E * s.I1)
    drop = -(sol.phi[:, -1, 2, 3] - sol.phi[0, -1, 2, 3]).min()
    assert 1.5 * static <= drop <= 2.2 * static, (drop, static)


def test_closed_form_cells_march_the_generic_levels(cantilevers):
    """The closed-form time-midpoint cells (msvi.models.beam.midpoint_cells) solve the same
    rows as the generic ones: the cantilever's 200 levels agree to 1e-10 of the tip's drop
    (positions) and 1e-10 (rotations), each step in the same number of chord iterations to
    one."""
    (_, g), (_, c) = cantilevers["generic"], cantilevers["closed-form"]
    drop = np.abs(g.phi[:, -1, :3, 3] - g.phi[0, -1, :3, 3]).max()
    assert drop >= 1e-3
    assert np.abs(c.phi[..., :3, 3] - g.phi[..., :3, 3]).max() <= 1e-10 * drop
    assert np.abs(c.phi[..., :3, :3] - g.phi[..., :3, :3]).max() <= 1e-10
    assert np.abs(c.iterations - g.iterations).max() <= 1


@pytest.mark.parametrize("free", ["time-midpoint"], indirect=True)
def test_kelvin_voigt_damping_at_the_implicit_step(free):
    """The free steel beam of the fixture with a Kelvin–Voigt damping of β = 1e-4 s (the
    damping ratio of a mode of frequency ω is βω/2), at the same Δt = 1e-3: the level solve
    takes the viscous stress at the strain rates centred on its level (msvi.lie.forcing), and
    every step converges (with the strain rates of the previous step, an explicit damping
    with a multiplier below -1 on the modes with βω²Δt > 2, the level solve failed at
    step 7). The damping is internal: the momentum map J_L^+ stays constant to 1e-12 of its
    terms (measured 3.6e-14). Its work is negative at every step (measured at most
    -4.1e-6 J), and the energy lost, 6.27 of 6.30 J, equals the accumulated work up to the
    undamped march's own energy oscillation on the same grid (measured 5.1e-3 J against
    1.1e-1 J)."""
    undamped_scenario, undamped = free
    scenario, sol = steel("free-beam", "time-midpoint", damping={"stiffness": 1e-4})
    assert float(sol.residual.max()) <= 1.0
    lag, grid, g, xi = scenario.beam.lagrangian, scenario.grid, sol.phi, sol.info["xi"]
    Jm, Jp, scale = (np.asarray(x) for x in time_momenta(
        rectangle_momentum_maps(lag, grid, g, xi=xi), RECTANGLE))
    assert np.abs(Jp - Jp[0]).max() <= 1e-12 * scale.max()
    W = work(lag, grid, scenario.options["forcing"], g)
    assert np.all(W < 0), W.max()
    E = time_energy(scenario.beam, grid, g)
    E_undamped = time_energy(undamped_scenario.beam, grid, undamped.phi)
    oscillation = np.abs(E_undamped - E_undamped[0]).max()
    balance = E - E[0] - np.concatenate([[0.0], np.cumsum(W)])
    assert np.abs(balance).max() <= oscillation, (np.abs(balance).max(), oscillation)
    assert E[0] - E[-1] >= 50 * oscillation
