"""Never silently wrong (issue 20), the checks on what a march computed: a beam whose strains
or rates leave the admissible range (refused in the initial data with exit 2, flagged during
a run with exit 1 and the node: ``-m slow``, a beam run of about 30 s each), and a scalar
field that grows beyond the bound of its data (exit 1 at the first level beyond it); the
march itself stops after the chunk that produced a bad level. Each check is shown triggered and just inside its
limit (docs/safety.md)."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from test_safety import (assert_refused, beam_spec, invoke, no_nonfinite_written,  # noqa: E402
                         wave_spec, write)

from msvi import Grid  # noqa: E402
from msvi.config import build, parse_config  # noqa: E402
from msvi.io.results import read_netcdf  # noqa: E402
from msvi.models.beam import Beam, CrossSection, Material, from_strain  # noqa: E402
from msvi.safety import (BEAM_RANGES, GROWTH_FACTOR, InputError, check_initial_beam,  # noqa: E402
                         first_growth, first_inadmissible, growth_bound)

# -- the admissible range of the beam, on fields made by hand ---------------------------------

BEAM = Beam(Material.rubber(), CrossSection.square(0.01, Material.rubber()))
GRID = Grid(N=4, A=4, dt=1e-3, ds=0.1)


def field(strains) -> np.ndarray:
    """The levels ``j`` of the shape with the constant strain ``strains[j]``: each level at
    rest relative to its neighbours but for the stretch's motion of the nodes."""
    return np.stack([from_strain(GRID, s) for s in strains])


def straight(stretch: float = 1.0, shear: float = 0.0, bend: float = 0.0):
    return [bend, 0.0, 0.0, shear, 0.0, stretch]


@pytest.mark.parametrize("last, quantity", [
    (straight(stretch=1e-3), None), (straight(stretch=-1e-3), "stretch Gamma3"),
    (straight(stretch=0.0), "stretch Gamma3"),
    (straight(stretch=BEAM_RANGES["stretch"][1]), None),
    (straight(stretch=BEAM_RANGES["stretch"][1] * 1.001), "stretch Gamma3"),
    (straight(shear=BEAM_RANGES["shear"]), None),
    (straight(shear=BEAM_RANGES["shear"] * 1.001), "shear |(Gamma1, Gamma2)|"),
])
def test_first_inadmissible_finds_the_first_level_outside_the_range(last, quantity):
    g = field([straight()] * 4 + [last])
    found = first_inadmissible(BEAM, GRID, g)
    if quantity is None:
        assert found is None
        return
    assert found["quantity"] == quantity and found["level"] == 4 and found["node"][0] == 4
    # in space stepping the same strain belongs to the slice after its edge
    space = first_inadmissible(BEAM, GRID, np.swapaxes(g, 0, 1).copy(), "space")
    assert space is not None and space["level"] == 1


@pytest.mark.parametrize("size, flagged", [(0.999, False), (1.001, True)])
def test_first_inadmissible_flags_a_section_turning_by_pi_per_element(size, flagged):
    """A beam bent (at rest) by the Cayley coordinate ``ds |Ω|`` just below and above π."""
    g = field([straight(bend=size * math.pi / GRID.ds)] * 5)
    found = first_inadmissible(BEAM, GRID, g)
    assert (found is not None) == flagged, found
    if flagged:
        assert found["quantity"] == "section rotation per element ds |Omega|"
        assert found["level"] == 0 and found["value"] == pytest.approx(size * math.pi)


def test_first_inadmissible_flags_a_section_turning_by_pi_in_a_step():
    """The rate ``dt |ω|`` of the retraction's coordinates: a level rotated about the axis
    by the Cayley coordinate just below and just above π."""
    from msvi.lie import Cayley, se3

    base = field([straight()] * 5)
    for size, flagged in ((0.999 * math.pi, False), (1.001 * math.pi, True)):
        turn = np.asarray(Cayley(se3).tau(np.array([0.0, 0.0, size, 0.0, 0.0, 0.0])))
        g = base.copy()
        g[3:] = g[3:] @ turn            # every node of the levels 3, 4 turned about d_3
        found = first_inadmissible(BEAM, GRID, g)
        assert (found is not None) == flagged, found
        if flagged:
            assert found["quantity"] == "section rotation per step dt |omega|"
            assert found["level"] == 3


# -- the beam's initial data and runs --------------------------------------------------------


def beam_with_velocity(velocity) -> dict:
    data = beam_spec()
    data["initial"]["velocity"] = list(velocity)
    return data


def test_initial_data_outside_the_range_are_refused_with_exit_2(tmp_path):
    """A body velocity of 1e8 m/s (issue 20: positions of 2e5 m, axial strain 3.3e4, exit 0):
    the first step shears the bent beam by 1e4. Refused before anything is computed."""
    out = tmp_path / "out"
    result, seconds = invoke("run", write(tmp_path, beam_with_velocity([0, 0, 0, 1e8, 0, 0])),
                             "--out", out)
    assert_refused(result, seconds, "the initial data (levels 0 and 1",
                   "shear |(Gamma1, Gamma2)| is 10000 at node (1, 0)", "admissible <= 10")
    assert not out.exists()


@pytest.mark.parametrize("speed, refused", [(-5000.0, True), (-4999.0, False)])
def test_the_first_step_may_not_turn_a_section_inside_out(speed, refused):
    """A transverse body velocity ``v2`` of the bent beam (curvature ``Ω1 = 2``) compresses it
    at the rate ``2 v2``: ``Γ3 = 1 + 2 v2 Δt`` after the first step, 0 at ``v2 = -5000``."""
    scenario = build(parse_config(beam_with_velocity([0, 0, 0, 0, speed, 0])))
    if not refused:
        check_initial_beam(scenario)
        return
    with pytest.raises(InputError, match=r"the stretch Gamma3 is -?\d.*e-1\d at node \(1, "):
        check_initial_beam(scenario)


@pytest.mark.slow
def test_a_beam_turned_inside_out_during_the_run_stops_there_with_exit_1(tmp_path):
    """``v2 = -2500`` m/s: admissible initial data (``Γ3 = 0.5`` after the first step), then the
    section is turned inside out (``Γ3 = -0.042``) at level 7. Exit 1 naming the level, the
    node and the value; the outputs hold the levels before it, all admissible."""
    out = tmp_path / "out"
    result, _ = invoke("run", write(tmp_path, beam_with_velocity([0, 0, 0, 0, -2500.0, 0])),
                       "--out", out, "-q")
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output and "internal error" not in result.output
    assert "left the admissible range of the beam at level j = 7" in result.output
    assert "the stretch Gamma3 is -0.04" in result.output and "at node (7, 0)" in result.output
    summary = json.loads((out / "summary.json").read_text())
    failure = summary["failure"]
    assert summary["status"] == "failed" and failure["kind"] == "inadmissible"
    assert failure["quantity"] == "stretch Gamma3" and failure["value"] < 0
    assert failure["node"] == [7, 0] and failure["bound"] == "(0, 10]"
    assert summary["steps_computed"] == 5
    no_nonfinite_written(out)
    eta = read_netcdf(out / "solution.nc")["eta"].values
    assert eta.shape[0] == 7 and eta[..., 5].min() > 0          # levels 0..6, admissible


@pytest.mark.slow
def test_a_run_that_stays_just_inside_the_range_exits_0(tmp_path):
    """``v2 = +1000`` m/s: the stretch comes down to 0.021 at level 10, never to 0."""
    out = tmp_path / "out"
    result, _ = invoke("run", write(tmp_path, beam_with_velocity([0, 0, 0, 0, 1000.0, 0])),
                       "--out", out, "-q")
    assert result.exit_code == 0, result.output
    eta = read_netcdf(out / "solution.nc")["eta"].values
    assert eta.shape[0] == 13 and 0 < eta[..., 5].min() < 0.05


# -- the growth bound of a scalar field ------------------------------------------------------


def test_growth_bound_is_K_times_the_data_and_their_rates():
    grid = Grid(N=9, A=4, dt=0.1, ds=0.5)
    phi = np.zeros((10, 5))
    phi[:2] = 1.0                     # M = 1, no rate in the data
    assert growth_bound(phi, grid, "time", (False, False)) == GROWTH_FACTOR
    phi[5, 2] = GROWTH_FACTOR
    assert first_growth(phi, grid, "time", (False, False)) is None       # at the bound
    phi[5, 2] = GROWTH_FACTOR * (1 + 1e-9)
    assert first_growth(phi, grid, "time", (False, False)) == {
        "level": 5, "node": [5, 2], "value": phi[5, 2], "bound": GROWTH_FACTOR}
    phi[1, 0] = 2.0                   # a rate |Δφ|/Δt = 10 over T = 0.9, M = 2
    assert growth_bound(phi, grid, "time", (False, False)) == pytest.approx(
        GROWTH_FACTOR * (2.0 + 10.0 * 0.9))
    # space stepping: the same in the transposed picture, prescribed sides count as data
    bound = growth_bound(phi.T.copy(), dataclasses.replace(grid, N=4, A=9, dt=0.5, ds=0.1),
                         "space", (False, False))
    assert bound == pytest.approx(GROWTH_FACTOR * (2.0 + 10.0 * 0.9))
    side = np.zeros((10, 5))
    side[2:, 0] = 3.0        # a prescribed side rising to 3 after the initial levels
    assert growth_bound(side, grid, "time", (False, False)) == 0.0
    assert growth_bound(side, grid, "time", (True, False)) == pytest.approx(
        GROWTH_FACTOR * (3.0 + 3.0 / grid.dt * 0.9))


def test_a_forced_unstable_wave_stops_where_it_grows_beyond_the_bound(tmp_path):
    """``c Δt/Δs = 2``, forced (issue 20: max|phi| of 1e39 to 1e55 with exit 0): exit 1 at
    level 12, where |phi| = 2.5e8 passes the bound 2.2e7; the outputs hold levels 0..11."""
    out = tmp_path / "out"
    result, _ = invoke("run", write(tmp_path, wave_spec(dt=0.1)), "--out", out, "--force", "-q")
    assert result.exit_code == 1, result.output
    assert "grew beyond the bound of its initial and side data at level j = 12" in result.output
    summary = json.loads((out / "summary.json").read_text())
    failure = summary["failure"]
    assert failure["kind"] == "growth" and failure["quantity"] == "|phi|"
    assert failure["value"] > failure["bound"] == pytest.approx(2.2100030903603233e7)
    assert summary["stability"]["forced"] is True and summary["stability"]["verdict"] == "unstable"
    no_nonfinite_written(out)
    phi = read_netcdf(out / "solution.nc")["phi"].values
    assert phi.shape[0] == 12 and np.abs(phi).max() <= failure["bound"]


def test_a_forced_wave_that_overflows_stops_at_the_growth_bound(tmp_path):
    """``c Δt/Δs = 3`` for 400 steps (growth by about 34 per step, past 1e308 within the run,
    the Newton solve failing with an infinite residual): stopped at level 9 by the growth
    bound, long before the overflow, and summary.json is strict JSON."""
    out = tmp_path / "out"
    result, _ = invoke("run", write(tmp_path, wave_spec(dt=0.15, N=400)), "--out", out,
                       "--force", "-q")
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output and "internal error" not in result.output
    assert "at level j = 9" in result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failure"]["kind"] == "growth"
    no_nonfinite_written(out)
    assert read_netcdf(out / "solution.nc")["phi"].shape[0] == 9


def test_a_long_unstable_wave_is_stopped_after_the_chunk_that_grew(tmp_path):
    """The wave of the test above over 20 000 steps in chunks of 16: the march stops after
    the first chunk that holds a level beyond the bound (level 17) instead of marching on to
    j = 20 000. The bound is that of the march so far (``D`` = the 1.7 s marched, not the
    2000 s asked for), as for any march that stopped early: level 11 is beyond it; the
    outputs hold levels 0..10."""
    out = tmp_path / "out"
    data = wave_spec(dt=0.1, N=20000)
    data["march"]["chunk"] = 16
    result, seconds = invoke("run", write(tmp_path, data), "--out", out, "--force", "-q")
    assert result.exit_code == 1, result.output
    assert "grew beyond the bound of its initial and side data at level j = 11" in result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped_after_level"] == 17 and summary["failure"]["kind"] == "growth"
    # below the bound of the 40-step run above (D = 4 s there)
    assert summary["failure"]["bound"] < 2.2100030903603233e7
    no_nonfinite_written(out)
    assert read_netcdf(out / "solution.nc")["phi"].shape[0] == 11


def test_the_guard_stops_a_beam_march_at_the_chunk_of_an_inadmissible_level():
    """:class:`MarchGuard` on the reports of a beam march: levels admissible up to the chunk
    that holds a stretch ``Γ3 < 0``, which raises with the levels so far (grid frame); a
    space march's slices are checked in the transposed frame."""
    from msvi.lie.march_state import MarchState
    from msvi.safety import MarchGuard, MarchStopped

    g = np.broadcast_to(np.eye(4), (GRID.N + 1, GRID.A + 1, 4, 4)).copy()
    g[..., 2, 3] = GRID.ds * np.arange(GRID.A + 1)          # straight, unstrained
    bad = g.copy()
    bad[4:, 2, 2, 3] = bad[4:, 1, 2, 3] - 0.1 * GRID.ds    # Γ3 = -0.1 on segment 1, j >= 4

    def report(field, level):
        return MarchState(level, field[: level + 1], None, None, None, ())

    guard = MarchGuard(GRID, "time", beam=BEAM)
    guard(report(bad, 3))                                   # levels 2, 3: admissible
    with pytest.raises(MarchStopped) as info:
        guard(report(bad, 4))
    assert info.value.levels.shape == (5, GRID.A + 1, 4, 4) and guard.done == 4
    np.testing.assert_array_equal(info.value.levels, bad)
    space = MarchGuard(GRID, "space", beam=BEAM)
    space(report(np.swapaxes(g, 0, 1), 2))
    space(report(np.swapaxes(g, 0, 1), GRID.A))              # all admissible: no stop
    assert space.done == GRID.A


def test_a_forced_wave_just_beyond_its_courant_bound_that_stays_bounded_exits_0(tmp_path):
    """``c Δt/Δs = 1.05`` on 40 steps: predicted unstable (refused without --force), but the
    smooth data grow far less than K = 1e6 within the run: exit 0, the prediction recorded."""
    out = tmp_path / "out"
    result, _ = invoke("run", write(tmp_path, wave_spec(dt=0.0525)), "--out", out, "--force",
                       "-q")
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["stability"]["forced"] is True
    phi = read_netcdf(out / "solution.nc")["phi"].values
    grid = parse_config(wave_spec(dt=0.0525)).grid
    assert first_growth(phi, grid, "time", (True, True)) is None
