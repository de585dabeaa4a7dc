"""Noise-free reconstruction of the driven steel beam (the default `msvi run`) converges with
the coarse grid: its error against a finer truth falls at the order of the scheme when Δt and
Δs are both halved inside the stable region (three grids). A slow study (the truth takes 5.2
million steps of 321 nodes, 10 to 20 minutes): `pytest -m slow tests/beam/test_reconstruction_convergence.py`."""

import math

import pytest

from msvi import Grid
from msvi.models.beam import Beam, CrossSection, Material
from msvi.models.beam.end_motion import WindowedTwist
from msvi.models.beam.reconstruction import driven_truth, errors, measure, reconstruct
from msvi.models.beam.seed import XI_0
from msvi.stability import Problem, stability_check

pytestmark = pytest.mark.slow


def test_the_reconstruction_error_falls_at_the_order_of_the_scheme():
    steel = Material.steel()
    beam = Beam(steel, CrossSection.square(0.01, steel))
    motion = WindowedTwist(tuple(XI_0), 2.0, "sin4")
    # one truth for the three grids: Δs = 0.0025 (twice as fine as the finest grid), kept
    # every 0.01 s
    truth = driven_truth(beam, Grid(N=200, A=160, dt=0.01, ds=0.005), motion, refine=2)
    largest = []
    for dt, ds in [(0.04, 0.02), (0.02, 0.01), (0.01, 0.005)]:
        grid = Grid(N=round(2.0 / dt), A=round(0.8 / ds), dt=dt, ds=ds)
        problem = Problem(model="beam", direction="space", dt=dt, ds=ds, N=grid.N, A=grid.A,
                          sides=("natural", "natural"), section=0.01)
        G = stability_check(problem, lagrangian=beam.lagrangian,
                            wave_speeds=beam.wave_speeds).amplification
        rec = reconstruct(beam, grid, measure(truth, grid))
        assert rec.completed, rec.failure
        error = float(errors(rec.g, truth, grid)["position"].max())
        # inside the stable region: the rounding of the data (1e-16 of the 0.8 m of the
        # beam), amplified by the predicted growth G, stays far below the error measured (G:
        # 5.1e5, 1.06e6 and 18 on these grids; the middle one is at the default bound 1e6 of
        # msvi run's check, docs/stability.md)
        assert G * 1e-16 * 0.8 < 1e-3 * error, (dt, ds, G, error)
        largest.append(error)
    orders = [math.log2(a / b) for a, b in zip(largest, largest[1:])]
    # second order: the study measured 2.7e-4, 6.7e-5, 1.3e-5 m, orders 2.04 and 2.31
    assert all(order > 1.7 for order in orders), (largest, orders)
