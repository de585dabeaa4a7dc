"""Loads and damping of the beam marches (msvi.models.beam.loads, msvi.lie.forcing): the forced
momentum balance to round-off on every cell, a damped cantilever under a tip load settling to
the independent static solve, the energy balance with the work of the damping forces, the
damping ratio of the first bending mode against the multipliers of the damped step, a table
against the same amplitude as a function, and bad loads refused by name."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from msvi import Grid
from msvi.lie import lie_time_stepping
from msvi.lie.forcing import level_forces, spatial_impulse
from msvi.models.beam import Beam, CrossSection, Material
from msvi.models.beam.damped_modes import damped_modes
from msvi.models.beam.diagnostics import momentum_maps, time_energy
from msvi.models.beam.loads import (
    BeamLoads,
    Damping,
    DistributedLoad,
    PointLoad,
    Table,
    work,
)
from msvi.models.beam.statics import cantilever_equilibrium

RUBBER = Material.rubber()
SECTION = CrossSection.square(0.01, RUBBER)
EI = RUBBER.E * SECTION.I1
L = 0.1                                 # a short cantilever: first bending mode at 30 rad/s
OMEGA1 = 3.516 * np.sqrt(EI / (RUBBER.rho * SECTION.A * L**4))
CLAMP = np.eye(4)
# the damped free vibrations: one grid (one compiled march) for the energy balance and the
# damping ratio
A_FREE, DT_FREE, N_FREE = 6, 1e-4, 20000


def straight(A, ds):
    g = np.tile(np.eye(4), (A + 1, 1, 1))
    g[:, 2, 3] = np.arange(A + 1) * ds
    return g


def arc(A, ds, kappa):
    """The beam bent to the arc of curvature ``kappa`` about ``d_1``, at rest."""
    g = np.tile(np.eye(4), (A + 1, 1, 1))
    th = kappa * np.arange(A + 1) * ds
    c, s = np.cos(th), np.sin(th)
    g[:, 1, 1], g[:, 1, 2], g[:, 2, 1], g[:, 2, 2] = c, -s, s, c
    g[:, 1, 3], g[:, 2, 3] = (1 - c) / kappa, s / kappa
    return g


EVERYTHING = BeamLoads(
    point=(PointLoad(node=8, force=(0.1, 0.2, 0.0), torque=(0.0, 0.01, 0.0)),
           PointLoad(node=3, force=(0.0, 0.0, -0.3), follower=True,
                     amplitude=Table([0.0, 3e-3], [0.0, 1.0]))),
    distributed=(DistributedLoad(force=(0.0, 0.05, 0.0), torque=(0.01, 0.0, 0.0),
                                 follower=True),
                 DistributedLoad(force=(0.02, 0.0, 0.0), amplitude=jnp.cos)),
    damping=Damping(mass=0.5, stiffness=1e-5))


@pytest.mark.parametrize("quadrature, closed_form", [
    ("triangle", True), ("triangle", False), ("trapezoidal", True), ("time-midpoint", False)])
def test_forced_momentum_balance(quadrature, closed_form):
    """A free beam (no gravity: G-invariant) under dead and follower point loads, distributed
    loads with a table and a function amplitude, and damping: ``J_L`` changes over each step
    by the impulse ``Δt Σ_a Ad*_{g_a^{-1}} f_a`` of the forces (the forced Noether theorem of
    msvi.lie.forcing), to 1e-11 of the sum of the magnitudes of its terms (measured 3e-14 on
    the explicit cells, 1.5e-12 on the time-midpoint cell, whose level solve stops at rtol
    1e-12), while the impulses themselves are 1e6 times larger."""
    A, N, ds, dt = 8, 40, 0.08, 1e-4
    grid = Grid(N=N, A=A, dt=dt, ds=ds)
    beam = Beam(RUBBER, SECTION, quadrature=quadrature)
    g0 = arc(A, ds, 0.3)
    sol = lie_time_stepping(beam.lagrangian, grid, g0, g0, closed_form=closed_form,
                            forcing=EVERYTHING)
    g = jnp.asarray(sol.phi)
    JL, _, scale, _ = momentum_maps(beam, grid, g, xi=sol.info["xi"])
    f = level_forces(EVERYTHING, beam.lagrangian, grid, g,
                     "triangle" if quadrature == "triangle" else "rectangle")
    impulse = np.asarray(spatial_impulse(beam.lagrangian, grid, g[1:-1], f))
    change = np.diff(JL, axis=0)
    assert np.abs(change - impulse).max() <= 1e-11 * np.abs(scale).max()
    assert np.abs(impulse).max() >= 1e6 * np.abs(change - impulse).max()


@pytest.mark.parametrize("quadrature, dt, N", [("triangle", 1e-4, 8000),
                                                ("time-midpoint", 1e-3, 800)])
def test_damped_cantilever_settles_to_the_static_equilibrium(quadrature, dt, N):
    """A cantilever (L = 0.1 m, A = 10) at rest under gravity and suddenly applied loads (a
    dead tip force with FL²/EI = 1, a follower force and torque at the middle node, a dead
    lateral load per length), its first mode critically damped (α = 2ω₁) and its fast ones
    by β = 2e-5 s: after 0.8 s every node stands where the independent Newton solve of the
    static problem (msvi.models.beam.statics with the same loads and the cell's weights)
    puts it, to 1e-9 L (measured 8e-12 L on triangles, 5e-11 L on time-midpoint cells at ten
    times the step), and the tip's last change per step is below 1e-12 m: the forced
    free-end condition of the triangles, the loaded natural row of the rectangles and the
    nodal forces are those of the static solve."""
    A = 10
    ds = L / A
    F = EI / L**2
    beam = Beam(RUBBER, SECTION, gravity=(0.0, -9.81, 0.0), quadrature=quadrature)
    loads = BeamLoads(point=(PointLoad(A, force=(0.0, F, 0.0)),
                             PointLoad(5, force=(0.3 * F, 0.0, 0.0),
                                       torque=(0.0, 0.0, 0.01 * F * L), follower=True)),
                      distributed=(DistributedLoad(force=(F / L, 0.0, 0.0)),))
    static = cantilever_equilibrium(beam, A, ds, loads=loads, load_steps=2)
    damped = BeamLoads(loads.point, loads.distributed,
                       Damping(mass=2 * OMEGA1, stiffness=2e-5))
    g0 = straight(A, ds)
    sol = lie_time_stepping(beam.lagrangian, Grid(N=N, A=A, dt=dt, ds=ds), g0, g0,
                            left=CLAMP, closed_form=quadrature == "triangle", forcing=damped)
    assert np.abs(sol.phi[-1, :, :3, 3] - static.g[:, :3, 3]).max() <= 1e-9 * L
    tip = sol.phi[:, -1, :3, 3]
    assert np.abs(tip[-1] - tip[-2]).max() <= 1e-12
    assert np.hypot(*tip[-1, :2]) >= 0.2 * L                  # a large deflection


def test_energy_balance_of_a_damped_free_decay():
    """The cantilever (A = 6) released from its static shape under FL²/EI = 1, with
    α = 0.04 ω₁ and β = 2e-5 s, over 2 s (about 11 periods; triangles, Δt = 1e-4): the
    energy lost equals the accumulated work of the damping forces up to the undamped
    march's own energy oscillation on the same grid (measured 6.9e-6 J against 8.8e-6 J, of
    1.09e-3 J lost from 1.19e-3 J); the damping's work is never positive, and the energy at each
    period is below the one before."""
    A, dt = A_FREE, DT_FREE
    ds = L / A
    beam = Beam(RUBBER, SECTION)
    g0 = np.asarray(cantilever_equilibrium(beam, A, ds, tip_force=(0.0, EI / L**2, 0.0)).g)
    grid = Grid(N=N_FREE, A=A, dt=dt, ds=ds)
    loads = BeamLoads(damping=Damping(mass=0.04 * OMEGA1, stiffness=2e-5))
    energies = {}
    for name, forcing in (("undamped", None), ("damped", loads)):
        sol = lie_time_stepping(beam.lagrangian, grid, g0, g0, left=CLAMP, closed_form=True,
                                forcing=forcing)
        energies[name] = time_energy(beam, grid, sol.phi)
    W = work(beam.lagrangian, grid, loads, sol.phi)
    E = energies["damped"]
    oscillation = np.abs(energies["undamped"] - energies["undamped"][0]).max()
    balance = E - E[0] - np.concatenate([[0.0], np.cumsum(W)])
    assert np.abs(balance).max() <= oscillation
    assert E[0] - E[-1] >= 50 * oscillation
    assert np.all(W <= 0)
    tip = sol.phi[:, -1, 1, 3]
    crossings = np.flatnonzero(np.diff(np.sign(tip)) > 0)       # one per period
    assert len(crossings) >= 10
    assert np.all(np.diff(E[crossings]) < 0)


def test_damping_ratio_of_the_first_bending_mode():
    """The cantilever (A = 6) with α = 0.04 ω₁ and β = 2e-5 s: started in the first bending
    mode of the damped step's multipliers (msvi.models.beam.damped_modes, 1e-5 small), the
    march's tip oscillation has, by its logarithmic decrement over 10 periods, the damping
    ratio of that multiplier to 1% (measured 1.1e-6 at A = 10); the multiplier's ratio is
    Rayleigh's α/(2ω) + βω/2 at its own frequency to 1e-3, and the step is stable (every
    multiplier inside the unit circle)."""
    A, dt = A_FREE, DT_FREE
    alpha, beta = 0.04 * OMEGA1, 2e-5
    loads = BeamLoads(damping=Damping(mass=alpha, stiffness=beta))
    beam = Beam(RUBBER, SECTION)
    modes = damped_modes(beam, L, A, loads, dt=dt, count=2)
    assert modes.spectral_radius < 1
    omega, zeta = modes.frequency[0], modes.damping_ratio[0]
    assert abs(zeta / (alpha / (2 * omega) + beta * omega / 2) - 1) <= 1e-3
    v = modes.vectors[0]
    g0, g1 = modes.levels(1e-5 * np.real(v / v[np.argmax(np.abs(v))]))
    N = N_FREE
    assert N >= 11 * 2 * np.pi / omega / dt
    sol = lie_time_stepping(beam.lagrangian, Grid(N=N, A=A, dt=dt, ds=L / A), g0, g1,
                            left=CLAMP, closed_form=True, forcing=loads)
    tip = sol.phi[:, -1, :3, 3] - np.array([0.0, 0.0, L])
    x = tip[:, np.argmax(np.abs(tip).max(axis=0))]
    peaks = [x[i] for i in range(1, N) if x[i] > x[i - 1] and x[i] >= x[i + 1]]
    decrement = np.log(peaks[0] / peaks[10]) / 10
    measured = decrement / np.hypot(2 * np.pi, decrement)
    assert abs(measured / zeta - 1) <= 0.01


def test_table_reproduces_the_function_and_zero_damping_changes_nothing():
    """A tip force ramped by a table of (t, value) rows and by the same ramp as a function of
    t give the same march to 1e-13 m; a Damping of zeros is no damping: the march is the
    undamped one bit for bit."""
    A, N, ds, dt = 6, 60, 0.02, 1e-4
    grid = Grid(N=N, A=A, dt=dt, ds=ds)
    beam = Beam(RUBBER, SECTION)
    T = N * dt / 2
    force = (0.0, 0.01, 0.0)
    g0 = straight(A, ds)

    def run(loads):
        return lie_time_stepping(beam.lagrangian, grid, g0, g0, left=CLAMP, closed_form=True,
                                 forcing=loads).phi

    table = run(BeamLoads(point=(PointLoad(A, force=force,
                                           amplitude=Table([0.0, T], [0.0, 1.0])),)))
    function = run(BeamLoads(point=(PointLoad(A, force=force,
                                              amplitude=lambda t: jnp.clip(t / T, 0, 1)),)))
    assert np.abs(table[..., :3, 3] - function[..., :3, 3]).max() <= 1e-13
    assert np.abs(table[-1, -1, :3, 3] - g0[-1, :3, 3]).max() >= 1e-6
    point = (PointLoad(A, force=force),)
    np.testing.assert_array_equal(run(BeamLoads(point=point, damping=Damping(0.0, 0.0))),
                                  run(BeamLoads(point=point)))


def test_bad_loads_are_refused_by_name():
    with pytest.raises(ValueError, match="node must be an integer 0..A, got -1"):
        PointLoad(-1, force=(1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="table row 2: the times must increase"):
        Table([0.0, 1.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="table row 1.*not finite"):
        Table([0.0, 1.0], [0.0, np.nan])
    with pytest.raises(ValueError, match="damping stiffness must be finite and >= 0"):
        Damping(mass=1.0, stiffness=-1e-5)
    with pytest.raises(ValueError, match="force"):
        PointLoad(2, force=(1.0, 0.0))
    beam, A = Beam(RUBBER, SECTION), 4
    g0 = straight(A, 0.02)
    with pytest.raises(ValueError, match=r"node must be 0..A = 0..4, got 5"):
        lie_time_stepping(beam.lagrangian, Grid(N=4, A=A, dt=1e-4, ds=0.02), g0, g0,
                          forcing=BeamLoads(point=(PointLoad(5, force=(1.0, 0.0, 0.0)),)))
    with pytest.raises(ValueError, match="forcing must be a msvi.lie.forcing.Forcing"):
        lie_time_stepping(beam.lagrangian, Grid(N=4, A=A, dt=1e-4, ds=0.02), g0, g0,
                          forcing="tip")


def test_gradient_with_respect_to_a_load_and_a_damping_coefficient():
    """Loads and damping are data of the compiled march: the derivative of the final tip
    height of a damped cantilever under a tip force, through msvi.flows.time_flow (the
    closed-form triangle step, its end solve differentiated implicitly), with respect to the
    force and to the mass damping α, agrees with central differences to 1e-6."""
    from msvi.flows import time_flow

    A, N, ds, dt = 4, 30, 0.025, 1e-4
    grid = Grid(N=N, A=A, dt=dt, ds=ds)
    beam = Beam(RUBBER, SECTION)
    g0 = jnp.asarray(straight(A, ds))

    def tip(p):
        loads = BeamLoads(point=(PointLoad(A, force=jnp.stack([0.0, p[0], 0.0])),),
                          damping=Damping(mass=p[1]))
        out = time_flow(beam.lagrangian, grid, g0, g0, left=CLAMP, closed_form=True,
                        forcing=loads, rtol=1e-14)
        return out.field[-1, -1, 1, 3]

    p = jnp.array([0.02, 5.0])
    value_and_grad = jax.jit(jax.value_and_grad(tip))   # one program: values and gradients
    grad = np.asarray(value_and_grad(p)[1])
    for k, h in enumerate((1e-4, 1e-3)):
        e = np.zeros(2)
        e[k] = h
        fd = (float(value_and_grad(p + e)[0]) - float(value_and_grad(p - e)[0])) / (2 * h)
        assert abs(grad[k] - fd) <= 1e-6 * abs(fd), (k, grad[k], fd)
    assert abs(grad[0]) > 0 and grad[1] != 0


def test_derivative_through_the_implicit_damping_of_the_time_midpoint_march():
    """The time-midpoint march takes its damping inside the level solve (at the rates centred
    on the level, msvi.lie.forcing): the derivative of the final tip height of a damped
    cantilever under a tip force, through msvi.flows.time_flow, with respect to the
    Kelvin–Voigt coefficient β and the force (forward mode through the level solve's
    implicit function, whose rows and blocks hold the damping), agrees with central
    differences to 1e-6 (measured 6.3e-9 and 2.5e-9; with the damping's blocks left out of
    the tangent solve it does not)."""
    from msvi.flows import time_flow

    A, N, ds, dt = 4, 30, 0.025, 5e-4
    grid = Grid(N=N, A=A, dt=dt, ds=ds)
    beam = Beam(RUBBER, SECTION, quadrature="time-midpoint")
    g0 = jnp.asarray(straight(A, ds))

    def tip(p):
        loads = BeamLoads(point=(PointLoad(A, force=jnp.stack([0.0, p[1], 0.0])),),
                          damping=Damping(stiffness=p[0]))
        out = time_flow(beam.lagrangian, grid, g0, g0, left=CLAMP, forcing=loads, rtol=1e-14)
        return jnp.where(out.converged, out.field[-1, -1, 1, 3], jnp.nan)

    p = jnp.array([2e-3, 0.02])
    jvp = jax.jit(lambda p, v: jax.jvp(tip, (p,), (v,)))     # one program: values and tangents
    zero = jnp.zeros(2)
    for k, h in enumerate((1e-6, 1e-4)):
        e = np.zeros(2)
        e[k] = 1.0
        d = float(jvp(p, jnp.asarray(e))[1])
        fd = (float(jvp(p + h * e, zero)[0]) - float(jvp(p - h * e, zero)[0])) / (2 * h)
        assert np.isfinite(d) and d != 0.0
        assert abs(d - fd) <= 1e-6 * abs(fd), (k, d, fd)
