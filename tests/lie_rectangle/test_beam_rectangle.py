"""The beam (5.1) on rectangle cells: scenarios with a quadrature, the free beam's momentum
maps, and the cantilever's bending and torsion frequencies against Timoshenko."""

import copy

import numpy as np
import pytest

from msvi.grid import RECTANGLE
from msvi.lie.rectangle import (
    LieRectangleLagrangian,
    rectangle_momentum_maps,
    rectangle_stationarity,
    rectangle_stationarity_scale,
)
from msvi.models.beam import Beam, CrossSection, Material
from msvi.models.beam.scenarios import SPECS, build
from msvi.models.beam.vibration import convergence_study, rectangle_cantilever_modes
from msvi.structure.evolution import time_momenta

QUADRATURES = ("trapezoidal", "midpoint")
STEEL = Material.steel()
#: one beam per rule, shared by the tests so that their compiled linearizations are reused
BEAMS = {q: Beam(STEEL, CrossSection.square(0.01, nu=STEEL.nu), quadrature=q)
         for q in QUADRATURES}


def rel(x, scale):
    return float(np.max(np.abs(x)) / np.max(np.abs(scale)))


def test_scenario_quadrature_key():
    spec = copy.deepcopy(SPECS["free-beam"])
    assert build(spec).beam.quadrature == "triangle"
    for q in (*QUADRATURES, "time-midpoint"):
        spec["quadrature"] = q
        lag = build(spec).beam.lagrangian
        assert isinstance(lag, LieRectangleLagrangian) and lag.quadrature == q
    spec["quadrature"] = "simpson"
    with pytest.raises(ValueError, match="quadrature must be one of triangle, trapezoidal, "
                                         "midpoint, time-midpoint, got 'simpson'"):
        build(spec)
    with pytest.raises(ValueError, match="quadrature must be one of"):
        Beam(STEEL, CrossSection.square(0.01, STEEL), quadrature="box")


@pytest.mark.parametrize("quadrature", QUADRATURES)
def test_free_beam_conserves_momentum_maps(quadrature):
    """The free rubber beam released bent (curvature 0.3/m, twist 0.1/m) with a spin (the
    free-beam scenario on a short grid): the rows at round-off, J_L^+ constant over the
    strips to 1e-12 of its terms. (With the scenario's curvature 2/m the midpoint rule's
    spurious checkerboard mode grows until its Newton solve fails: docs/rectangle_lie.md.)"""
    spec = copy.deepcopy(SPECS["free-beam"])
    spec["quadrature"] = quadrature
    spec["grid"] = {"N": 80, "A": 10, "dt": 1e-4, "ds": 0.08}
    spec["initial"]["strain"] = [0.3, 0.0, 0.1, 0.0, 0.0, 1.0]
    scenario = build(spec)
    sol = scenario.run()
    lag, grid, g, xi = scenario.beam.lagrangian, scenario.grid, sol.phi, sol.info["xi"]
    r = rectangle_stationarity(lag, grid, g, xi)
    sc = rectangle_stationarity_scale(lag, grid, g, xi)
    assert rel(r[1:-1], sc) <= 1e-12
    J = rectangle_momentum_maps(lag, grid, g, xi=xi)
    Jm, Jp, scale = (np.asarray(x) for x in time_momenta(J, RECTANGLE))
    assert rel(Jp - Jp[0], scale) <= 1e-12 and rel(Jp - Jm, scale) <= 1e-12
    assert np.abs(Jp[0, :3]).max() >= 1e-3 * scale.max()   # a genuine angular momentum


@pytest.fixture(scope="module", params=QUADRATURES)
def study(request):
    beam = BEAMS[request.param]
    return beam, convergence_study(beam, 0.8, As=(10, 20, 40, 80))


def test_cantilever_converges_to_timoshenko_at_second_order(study):
    """Bending 1, bending 2, torsion 1 of the clamped-free steel beam (L = 0.8 m): measured
    order >= 1.8 over A = 10..80 and error below 1% at A = 80, for both rectangle rules (the
    triangle's free end makes it first order: docs/beam_vibration.md)."""
    _, st = study
    assert np.all(st["order"] >= 1.8), st["order"]
    assert np.all(np.abs(st["error"][-1]) < 1e-2), st["error"][-1]
    steps = np.log2(np.abs(st["error"][:-1] / st["error"][1:]))
    assert np.all(steps >= 1.8), steps


def test_torsion_is_the_discrete_fixed_free_chain(study):
    """Torsion is a linear chain: trapezoidal = lumped masses (half at the free end) with
    Störmer-Verlet, ω = (2/Δt) arcsin((cΔt/Δs) sin((2n-1)π/(4A))); midpoint = the box
    scheme, ω = (2/Δt) arctan((cΔt/Δs) tan((2n-1)π/(4A))). To 1e-10."""
    beam, st = study
    m, s = beam.material, beam.section
    c = np.sqrt(m.G * s.It / (m.rho * (s.I1 + s.I2)))
    for i, A in enumerate(st["A"]):
        x = c * st["dt"][i] / st["ds"][i]
        k = np.pi / (4 * A)
        if beam.quadrature == "trapezoidal":
            exact = 2 / st["dt"][i] * np.arcsin(x * np.sin(k))
        else:
            exact = 2 / st["dt"][i] * np.arctan(x * np.tan(k))
        assert abs(st["omega"][i, 2] / exact - 1) <= 1e-10


@pytest.mark.parametrize("quadrature", QUADRATURES)
def test_linearized_rows_are_a_symmetric_recurrence(quadrature):
    """About the beam at rest the rows are P ζ^{j+1} + Q ζ^j + P ζ^{j-1} with P, Q symmetric
    (Hessians of the action), the straight beam is an equilibrium, and the four mode types
    decouple."""
    beam = BEAMS[quadrature]
    modes = rectangle_cantilever_modes(beam, 0.8, 12)
    assert modes.asymmetry <= 1e-12 and modes.coupling <= 1e-14
    assert modes.equilibrium <= 1e-12 * np.max(beam.stiffness)


@pytest.mark.slow
@pytest.mark.parametrize("quadrature", QUADRATURES)
def test_cantilever_study_to_320_elements(quadrature):
    st = convergence_study(BEAMS[quadrature], 0.8, As=(20, 40, 80, 160, 320))
    assert np.all(st["order"] >= 1.9), st["order"]
    assert np.all(np.abs(st["error"][-1]) < 5e-5), st["error"][-1]   # midpoint bending 2: 3.7e-5


@pytest.mark.parametrize("quadrature", QUADRATURES)
def test_diagnostics_of_a_rectangle_beam(quadrature):
    """momentum_maps and the energies accept a rectangle beam: J_L equals the rectangle
    momentum maps' strip sums; a rigid translation has E_L = kinetic energy ½ ρA L |v|²."""
    from msvi import Grid
    from msvi.models.beam import (
        advance,
        momentum_maps,
        space_energy,
        straight,
        time_energy,
    )

    beam = Beam(Material.rubber(), CrossSection.square(0.01, Material.rubber()), quadrature=quadrature)
    grid = Grid(N=3, A=4, dt=1e-3, ds=0.05)
    v = np.array([0.0, 0.0, 0.0, 0.2, -0.1, 0.0])
    levels = [straight(grid)]
    for _ in range(grid.N):
        levels.append(advance(levels[-1], v, grid.dt))
    g = np.stack(levels)
    E = time_energy(beam, grid, g)
    mass = beam.material.rho * beam.section.A * grid.L
    np.testing.assert_allclose(E, 0.5 * mass * 0.05, rtol=1e-12)
    assert space_energy(beam, grid, g).shape == (grid.A,)
    JL, _, _, _ = momentum_maps(beam, grid, g)
    np.testing.assert_allclose(JL[:, 3:], np.broadcast_to(mass * v[3:], (grid.N, 3)),
                               rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_seed_space_stepping_with_rectangles():
    """docs/rectangle_lie.md: on the seed's grid the trapezoidal rule completes where the
    triangle does (deviation 0.3, J_N constant to 1e-12) and fails at the same node where it
    fails (the seed's data, (34, 2)); the midpoint rule fails already at deviation 0.01 (and
    on the seed's data in the first slice)."""
    from msvi import NewtonError
    from msvi.models.beam import momentum_maps

    failures = {}
    for q in ("triangle", "trapezoidal", "midpoint"):
        spec = copy.deepcopy(SPECS["seed-beam-literal"])
        spec["quadrature"] = q
        with pytest.raises(NewtonError) as info:
            build(spec).run()
        failures[q] = info.value
    assert failures["triangle"].node == failures["trapezoidal"].node == (34, 2)
    # the midpoint rule's first slice diverges (residual near 1): the row named, that of the
    # largest residual of the diverged iterate, moves with the rounding
    assert failures["midpoint"].node[1] == 1 and failures["midpoint"].residual > 0.5
    spec = copy.deepcopy(SPECS["seed-beam-literal"])
    spec["quadrature"] = "trapezoidal"
    spec["initial"]["deviation"] = 0.3
    scenario = build(spec)
    sol = scenario.run()
    _, JN, _, sn = momentum_maps(scenario.beam, scenario.grid, sol.phi, eta=sol.info["eta"])
    assert rel(JN - JN[0], sn) <= 1e-12
    spec["quadrature"] = "midpoint"
    spec["initial"]["deviation"] = 0.01
    with pytest.raises(NewtonError):
        build(spec).run()
