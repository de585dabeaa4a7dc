"""The beam energies' scale (``magnitudes=True``) and the summary's relative energy variation,
which is measured against it (the energy of a cantilever released from rest is zero)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from msvi.lie import lie_time_stepping
from msvi.models.beam import space_energy, time_energy
from msvi.models.beam.scenarios import SCENARIOS
from msvi.runner import _beam_figures


@pytest.fixture(scope="module")
def cantilever():
    sc = SCENARIOS["cantilever"]        # at rest, straight, at the height of zero potential
    grid = dataclasses.replace(sc.grid, N=90, A=6, ds=0.12)
    g0, g1 = sc.data(grid)
    return sc.beam, lie_time_stepping(sc.beam.lagrangian, grid, g0, g1, left=g0[0])


def test_the_scale_bounds_the_energy_and_is_the_energy_without_potential(cantilever):
    beam, sol = cantilever
    grid, g = sol.grid, sol.phi
    for energy in (time_energy, space_energy):
        E, S = energy(beam, grid, g), energy(beam, grid, g, magnitudes=True)
        assert np.all(S >= np.abs(E) * (1 - 1e-14))
    # without gravity every term of E_L is non-negative: the scale is E_L itself
    weightless = dataclasses.replace(beam, gravity=(0.0, 0.0, 0.0))
    E = time_energy(weightless, grid, g)
    np.testing.assert_array_equal(time_energy(weightless, grid, g, magnitudes=True), E)
    # with it (the beam falls: Π <= 0 at every node), the scale exceeds E_L by twice the
    # magnitude of the potential energy, E_L without gravity minus E_L
    E_g = time_energy(beam, grid, g)
    S_g = time_energy(beam, grid, g, magnitudes=True)
    np.testing.assert_allclose(S_g - E_g, 2.0 * (E - E_g), rtol=1e-10, atol=1e-15 * S_g.max())
    assert np.all(E - E_g >= 0.0) and (E - E_g)[-1] > 0.0


def test_summary_energy_variation_is_relative_to_the_terms(cantilever):
    beam, sol = cantilever
    E = time_energy(beam, sol.grid, sol.phi)
    assert E[0] == 0.0                  # the ratio to E^0 would be infinite
    figures = _beam_figures(beam, sol)
    scale = time_energy(beam, sol.grid, sol.phi, magnitudes=True).max()
    assert figures["energy_relative_variation"] == pytest.approx(np.ptp(E) / scale, rel=1e-12)
    # a symplectic march's energy stays bounded, well below the size of its terms
    assert 0.0 < figures["energy_relative_variation"] < 0.05
