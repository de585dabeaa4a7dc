"""Linear stability on rectangle cells (docs/stability.md, "Rectangle cells"): the box
(midpoint) scheme is neutrally stable for the wave equation at every Courant number in both
marching directions, its symbol degenerates to a Jordan block at the Nyquist wavenumber (the
checkerboard grows linearly), the trapezoidal rule keeps the leapfrog's boundaries
``cΔt = Δs`` with no finite-grid margin; predictions against the library's rectangle marches."""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from msvi import Grid
from stability_helpers import library_jacobian
from msvi.models import klein_gordon, wave
from msvi.solvers.evolution_maps import space_evolution, time_evolution
from msvi.solvers.space_stepping import space_stepping
from msvi.solvers.time_stepping import time_stepping
from msvi.stability.cli import stability
from msvi.stability.linear import one_step_matrix, scalar_stencil, symbol
from msvi.stability.maps import rectangle_map
from msvi.stability.observe import observe
from msvi.stability.predict import predict, stencil_of as predict_stencil
from msvi.stability.problems import Problem
from msvi.stability.sweep import sweep

THETAS = np.linspace(0.0, np.pi, 41)
COURANT = (0.05, 0.5, 1.0, 1.7, 4.0, 25.0)
#: the box density of the wave equation, c = 1 (the object the problems below use, so that its
#: compiled programs are shared)
BOX = Problem("wave", "time", 0.1, 0.1, 4, 4, quadrature="midpoint").lagrangian()
KG_BOX = klein_gordon(c=1.0, mass=3.0, quadrature="midpoint")


def _box_trace(C, b):
    """z + 1/z of the box scheme: 2 (C - b)/(C + b), C = cos²(θ/2), b as derived."""
    return 2 * (C - b) / (C + b)


@pytest.mark.parametrize("direction", ["time", "space"])
def test_box_symbol_is_unimodular_at_every_courant_number(direction):
    """Wave equation, midpoint rule: for every θ the two factors of one step have z1 z2 = 1
    and z1 + z2 = 2(C - r²S)/(C + r²S) ∈ [-2, 2] (C, S = cos², sin² of θ/2; r = cΔt/Δs for
    time stepping, Δs/(cΔt) for space stepping): |z| = 1 to round-off, at every Courant number.
    """
    c, ds = 1.3, 0.05
    lag = wave(c, "midpoint")
    for r in COURANT:
        dt = r * ds / c if direction == "time" else ds / (r * c)
        st = scalar_stencil(lag, dt, ds)
        st = st if direction == "time" else st.transposed()
        for theta in THETAS:
            S = symbol(st, theta)
            C, s2 = np.cos(theta / 2) ** 2, np.sin(theta / 2) ** 2
            trace, det = np.trace(S), np.linalg.det(S)
            assert abs(trace - _box_trace(C, r**2 * s2)) < 1e-12
            assert abs(det - 1) < 1e-12 and abs(trace.imag) < 1e-14 and abs(trace) <= 2 + 1e-12
            # the eigenvalues themselves: 1e-7 covers the double roots at θ = 0 and π
            assert np.max(np.abs(np.abs(np.linalg.eigvals(S)) - 1)) < 1e-7


def test_box_dispersion_relation():
    """z = e^{±iωΔt} with tan(ωΔt/2) = r tan(θ/2) (the box scheme's frequency
    ω = (2/Δt) arctan(r tan(θ/2)), below π/Δt for every r)."""
    st = scalar_stencil(BOX, 0.15, 0.05)     # r = 3
    for theta in np.linspace(0.2, np.pi - 0.2, 9):
        angle = np.max(np.angle(np.linalg.eigvals(symbol(st, theta))))
        assert angle == pytest.approx(2 * np.arctan(3.0 * np.tan(theta / 2)), abs=1e-12)


def test_box_nyquist_symbol_is_a_jordan_block():
    """At θ = π (C = 0) the step polynomial is (c²Δt/Δs)(z + 1)²: the double root z = -1 is
    defective, (S + I)² = 0 with S + I ≠ 0, for time and space stepping and any Courant number;
    with a mass m the same (the mass term carries the factor cos²(θ/2))."""
    for lag in (BOX, KG_BOX):
        for dt in (0.01, 0.05, 0.3):
            for st in (scalar_stencil(lag, dt, 0.05), scalar_stencil(lag, dt, 0.05).transposed()):
                E = symbol(st, np.pi) + np.eye(2)
                assert np.max(np.abs(E @ E)) < 1e-12 * np.max(np.abs(E))
                assert np.max(np.abs(E)) > 0.5


def test_checkerboard_of_the_finite_grid():
    """With natural sides (3.5) on rectangles the checkerboard (-1)^a is a mode of the finite
    grid: M maps (α(-1)^a, β(-1)^a) to (β(-1)^a, -(α + 2β)(-1)^a) exactly."""
    n = 9
    st = scalar_stencil(BOX, 0.12, 0.05)
    for s in (st, st.transposed()):
        step = one_step_matrix(s, n)
        assert len(step.free) == n + 1          # the natural last node is free, not slaved
        chk = (-1.0) ** np.arange(n + 1)
        out = step.M @ np.concatenate([0.3 * chk, -0.7 * chk])
        assert np.max(np.abs(out - np.concatenate([-0.7 * chk, -(0.3 - 1.4) * chk]))) < 1e-12


SLOW = pytest.mark.slow
#: the grids of the runs: 39 steps over 17 transverse nodes, natural sides
RUN = {"time": dict(N=40, A=16), "space": dict(N=16, A=40)}


def _run_problem(quadrature, direction, r, ds=0.05):
    return Problem("wave", direction, dt=r * ds, ds=ds, quadrature=quadrature, **RUN[direction])


def _march(p, first, second):
    """The library's march of ``p`` from two levels, in the marching frame."""
    if p.direction == "time":
        return np.asarray(time_stepping(p.lagrangian(), p.grid, first, second).phi)
    return np.asarray(space_stepping(p.lagrangian(), p.grid, first, second).phi).T


@pytest.mark.parametrize("direction", ["time", pytest.param("space", marks=SLOW)])
def test_the_box_march_is_the_one_step_matrix(direction):
    """For the (linear) wave equation the library's midpoint march is the linear map: from
    random data its levels are the powers of M applied to them, to round-off, over all 39
    steps at r = 4 (far outside the leapfrog's region, r = Δs/(cΔt) = 4 for space stepping)."""
    p = _run_problem("midpoint", direction, 4.0 if direction == "time" else 0.25)
    step = one_step_matrix(predict_stencil(p), p.transverse)
    x = np.random.default_rng(5).standard_normal(2 * (p.transverse + 1))
    phi = _march(p, x[: p.transverse + 1], x[p.transverse + 1:])
    state = x.copy()
    for k in range(2, p.steps + 2):
        state = step.M @ state
        assert np.max(np.abs(state[p.transverse + 1:] - phi[k])) < 1e-11 * k


@pytest.mark.parametrize("direction", ["time", pytest.param("space", marks=SLOW)])
def test_the_box_march_grows_the_checkerboard_linearly(direction):
    """The library's midpoint march, natural sides, at r = 4 (r = Δs/(cΔt) = 4 in space):
    from the data φ^0 = 0, φ^1 = -ε(-1)^a the solution is φ^j = ε j (-1)^{j+a} (the double
    root z = -1): the linear growth of the degenerate Nyquist mode."""
    p = _run_problem("midpoint", direction, 4.0 if direction == "time" else 0.25)
    eps, n = 1e-3, p.transverse
    chk = (-1.0) ** np.arange(n + 1)
    j = np.arange(p.steps + 2)[:, None]
    phi = _march(p, 0 * chk, -eps * chk)
    assert np.max(np.abs(phi - eps * j * (-1.0) ** j * chk)) < 1e-12 * p.steps


def test_box_growth_is_linear_with_natural_sides_and_bounded_with_prescribed_ones():
    """Over the whole march the defective roots z = ±1 (θ = 0, π, both modes of the finite grid
    with natural sides) make G grow like the number of steps: from 39 to 399 steps G gains
    log10(399/39) = 1.01 decades (to 0.05). With prescribed sides neither mode exists and G
    stays put (to 0.05 decades); the spectral radius is 1 in both cases, r = 4."""
    gain = {}
    for sides in (("natural", "natural"), ("prescribed", "prescribed")):
        g = [predict(Problem("wave", "time", 0.2, 0.05, N=N, A=16, sides=sides,
                             quadrature="midpoint")) for N in (40, 400)]
        assert all(abs(x.radius - 1) < 1e-6 for x in g)
        gain[sides[0]] = g[1].log10_amplification - g[0].log10_amplification
    assert abs(gain["natural"] - np.log10(399 / 39)) < 0.05
    assert abs(gain["prescribed"]) < 0.05


def test_klein_gordon_box_time_stable_space_evanescent():
    """φ_tt - c²φ_ss + m²φ = 0, midpoint rule. Time stepping: b = r²S + (mΔt)²C/4 >= 0, so
    |z| = 1 for every step. Space stepping: b = ρ²S - (mΔs/c)²C/4 with ρ = Δs/(cΔt); the
    temporal frequencies below the mass are evanescent, at θ = 0 the real factor
    z = (1 + μ/2)/(1 - μ/2), μ = mΔs/c."""
    c, mass, ds = 1.0, 3.0, 0.05
    lag = KG_BOX
    for dt in (0.01, 0.05, 0.5, 2.0):
        st = scalar_stencil(lag, dt, ds)
        r, mu_t = c * dt / ds, mass * dt
        for theta in THETAS:
            C, s2 = np.cos(theta / 2) ** 2, np.sin(theta / 2) ** 2
            S = symbol(st, theta)
            assert abs(np.trace(S) - _box_trace(C, r**2 * s2 + mu_t**2 * C / 4)) < 1e-12
            assert abs(np.linalg.det(S) - 1) < 1e-12 and abs(np.trace(S)) <= 2 + 1e-12
        sp = st.transposed()
        rho, mu = ds / (c * dt), mass * ds / c
        for theta in THETAS:
            C, s2 = np.cos(theta / 2) ** 2, np.sin(theta / 2) ** 2
            assert abs(np.trace(symbol(sp, theta)) - _box_trace(C, rho**2 * s2 - mu**2 * C / 4)) \
                < 1e-12
        radius = np.max(np.abs(np.linalg.eigvals(symbol(sp, 0.0))))
        assert radius == pytest.approx((1 + mu / 2) / (1 - mu / 2), rel=1e-12)


@pytest.mark.parametrize("c", [1.0, pytest.param(2.5, marks=pytest.mark.slow)])
def test_trapezoidal_boundaries_without_margin(c):
    """The trapezoidal rule's interior is the leapfrog, z + 1/z = 2 - 4r² sin²(θ/2): time
    stepping per-step stable iff cΔt <= Δs, space stepping iff cΔt >= Δs (at r = 1 ∓ 1e-3).
    Its natural rows are the even reflections about the side nodes, so the Nyquist mode is a mode
    of the finite grid (A = 16): the finite matrix is unstable for every r > 1, with
    ρ = exp(arccosh(2r² - 1)), unlike the triangle's margin r* = 1/sin(π(A-1)/(2A))."""
    ds, A = 0.05, 16
    for factor, time_ok in ((1 - 1e-3, True), (1 + 1e-3, False)):
        dt = factor * ds / c
        t = predict(Problem("wave", "time", dt, ds, N=20, A=A, c=c, quadrature="trapezoidal"))
        s = predict(Problem("wave", "space", dt, ds, N=A, A=20, c=c, quadrature="trapezoidal"))
        assert t.per_step_stable is time_ok and s.per_step_stable is (not time_ok)
        r = factor if not time_ok else 1 / factor          # the Courant number beyond 1
        unstable = s if time_ok else t
        rho = np.exp(np.arccosh(2 * r**2 - 1))
        assert unstable.symbol_radius == pytest.approx(rho, rel=1e-9)
        assert unstable.radius == pytest.approx(rho, rel=1e-9)
        assert unstable.symbol_theta == pytest.approx(np.pi)


@pytest.mark.parametrize("quadrature, direction, r", [
    pytest.param("midpoint", "time", 0.5, marks=SLOW), ("midpoint", "time", 4.0),
    ("midpoint", "space", 0.25), pytest.param("midpoint", "space", 3.0, marks=SLOW),
    pytest.param("trapezoidal", "time", 0.8, marks=SLOW), ("trapezoidal", "time", 1.05),
    ("trapezoidal", "space", 0.95), pytest.param("trapezoidal", "space", 2.0, marks=SLOW),
])
def test_predicted_growth_matches_the_rectangle_marches(quadrature, direction, r):
    """Wave equation, natural sides, 39 steps over 17 transverse nodes, r = cΔt/Δs. The
    verdicts agree, stable exactly where the derivation says (midpoint: always; trapezoidal:
    r <= 1 in time, r >= 1 in space), and the measured root-mean-square growth of eight random
    perturbations of the library's march matches the predicted G to 0.15 decades. Unstable
    cases grow like ρ^k with ρ = exp(arccosh(2r'² - 1)), r' = max(r, 1/r)."""
    p = _run_problem(quadrature, direction, r)
    pred, obs = predict(p), observe(p)
    expect_unstable = quadrature == "trapezoidal" and ((r > 1) == (direction == "time"))
    assert pred.unstable is obs.unstable is expect_unstable
    assert abs(pred.log10_amplification - obs.log10_amplification) < 0.15
    if expect_unstable:
        rr = max(r, 1 / r)
        assert pred.radius == pytest.approx(np.exp(np.arccosh(2 * rr**2 - 1)), rel=1e-9)
    else:
        assert abs(pred.radius - 1) < 1e-6 and pred.log10_amplification < 2


@pytest.mark.slow
@pytest.mark.parametrize("quadrature, direction", [
    ("midpoint", "time"), ("midpoint", "space"), ("trapezoidal", "time"),
    ("trapezoidal", "space"),
])
def test_one_step_matrix_is_the_jacobian_of_the_rectangle_march(quadrature, direction):
    """M with the rectangle's boundary rows (T1 + T2 at a = 0, T3 + T4 at a = n, a free node)
    equals the forward-mode Jacobian of one step of the library's march, to 1e-14
    (Klein-Gordon; time stepping prescribed/natural, space stepping natural/prescribed)."""
    lag, dt, ds, n = klein_gordon(c=1.3, mass=0.7, quadrature=quadrature), 0.04, 0.05, 7
    st = scalar_stencil(lag, dt, ds)
    if direction == "time":
        step = one_step_matrix(st, n, "prescribed", "natural")
        ev = time_evolution(lag, Grid(N=2, A=n, dt=dt, ds=ds), left=0.0, right="natural")
    else:
        step = one_step_matrix(st.transposed(), n, "natural", "prescribed")
        ev = space_evolution(lag, Grid(N=n, A=2, dt=dt, ds=ds), initial="natural", final=0.0)
    assert np.max(np.abs(library_jacobian(ev, step, n, direction) - step.M)) < 1e-14


def test_cli_selects_the_cell():
    """``--cell`` (alias ``--quadrature``): at cΔt/Δs = 2 the box scheme is stable in time
    stepping, the trapezoidal rule is not; the default stays the triangle."""
    runner = CliRunner()
    base = ["predict", "--model", "wave", "--dt", "0.1", "--ds", "0.05", "--N", "30", "--A", "12",
            "--json"]
    out = runner.invoke(stability, [*base, "--cell", "midpoint"])
    assert out.exit_code == 0, out.output
    d = json.loads(out.output)
    assert d["problem"]["quadrature"] == "midpoint" and d["verdict"] == "stable"
    assert d["per_step_stable"] and d["symbol_radius"] == pytest.approx(1.0, abs=1e-6)
    out = runner.invoke(stability, [*base, "--quadrature", "trapezoidal"])
    d = json.loads(out.output)
    assert out.exit_code == 0 and d["verdict"] == "unstable"
    assert d["radius"] == pytest.approx(np.exp(np.arccosh(7.0)), rel=1e-9)
    d = json.loads(runner.invoke(stability, base).output)
    assert "quadrature" not in d["problem"] and not d["per_step_stable"]
    out = runner.invoke(stability, [*base[:-1], "--cell", "midpoint"])
    assert out.exit_code == 0 and "midpoint rectangle cells" in out.output
    out = runner.invoke(stability, [*base, "--cell", "hexagon"])
    assert out.exit_code != 0 and "hexagon" in out.output


def test_bad_cells_name_the_value():
    with pytest.raises(ValueError, match="'box'"):
        Problem("wave", "time", dt=0.1, ds=0.1, N=4, A=4, quadrature="box")
    with pytest.raises(ValueError, match="midpoint"):
        Problem("beam", "space", dt=0.04, ds=0.02, N=4, A=4, quadrature="midpoint")


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["time", "space"])
def test_rectangle_maps(direction, tmp_path):
    """The maps of docs/stability.md (N = A = 40, cΔt/Δs from 0.21 to 5): every verdict
    agrees; the midpoint rule is stable in every cell, the trapezoidal rule exactly on the side
    of cΔt = Δs that its Courant condition says (no cell lies on the line).
    ``MSVI_STABILITY_DIR=folder`` reuses the cells of a previous sweep."""
    spec = rectangle_map(direction)
    root = os.environ.get("MSVI_STABILITY_DIR")
    folder = Path(root) / spec.name if root else tmp_path / spec.name
    ds = sweep(spec, folder, n_workers=2, resume=True, progress=False).dataset
    assert ds.attrs["cells_done"] == ds.attrs["cells"] == 90 and ds.attrs["agreement"] == 1.0
    r = np.asarray(ds["dt"])[:, None] / np.asarray(ds["ds"])[None, :]
    values = list(ds["param"].values)
    trap = np.asarray(ds["predicted_unstable"][values.index("trapezoidal")]) == 1
    mid = np.asarray(ds["predicted_unstable"][values.index("midpoint")]) == 1
    assert not mid.any()
    assert np.array_equal(trap, r > 1 if direction == "time" else r < 1)
