"""Reverse mode through the marches: ``jax.grad`` of a final-time scalar with respect to an
initial condition, a side datum, ``dt`` and a model or material parameter agrees with central
finite differences (to 1e-6 relative) and with forward mode (``jax.jvp``, to 1e-10).

The local solves are differentiated by the implicit function theorem at their roots
(:mod:`msvi.solvers.newton`, the beam's closed-form step): these are derivatives of the
discrete solution, not of a truncated iteration.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import msvi
from msvi import DiscreteLagrangian, Grid
from msvi.lie import Cayley, se3
from msvi.models.beam import Beam, CrossSection, Material, from_strain
from msvi.models.beam.params import section_params
from msvi.quadrature import discretize
from scalar_fields import field_lagrangian


def check_derivatives(f, theta, scales, seed=0):
    """For each leaf of ``theta`` in turn: ``<grad f, v>`` against ``jax.jvp`` along ``v``
    (1e-10) and against central differences (1e-6), with ``v`` random in that leaf only: the
    Richardson extrapolation ``(4 D(h/2) - D(h))/3`` of ``D(h) = (f(θ + h v) - f(θ - h v))/2h``,
    whose truncation error is ``O(h⁴)``, so that ``h`` (the leaf's ``scales`` entry) can be
    large beside the rounding of the local solves (a relative ``rtol`` of their terms). Two
    programs are compiled: the gradient, and the values with their tangents (``jax.jvp``),
    whose values give the differences."""
    grad = jax.jit(jax.grad(f))(theta)
    jvp = jax.jit(lambda t, v: jax.jvp(f, (t,), (v,)))
    zero = {k: jnp.zeros_like(x) for k, x in theta.items()}
    rng = np.random.default_rng(seed)
    for name in theta:
        v = dict(zero)
        v[name] = jnp.asarray(rng.standard_normal(np.shape(theta[name])))
        along = sum(float(jnp.vdot(grad[k], v[k])) for k in theta)
        forward = float(jvp(theta, v)[1])

        def difference(h):
            plus = {k: x + h * v[k] for k, x in theta.items()}
            minus = {k: x - h * v[k] for k, x in theta.items()}
            return (float(jvp(plus, zero)[0]) - float(jvp(minus, zero)[0])) / (2 * h)

        h = scales[name]
        central = (4.0 * difference(h / 2) - difference(h)) / 3.0
        assert abs(along) > 0, name
        assert abs(forward - along) <= 1e-10 * abs(along), (name, forward, along)
        assert abs(central - along) <= 1e-6 * abs(along), (name, central, along)


def sine_gordon(y0, y1, y2, dt, ds, p):
    vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
    return dt * ds * (0.5 * vt**2 - 0.5 * vs**2 - p["m"] * (1 - jnp.cos(y0)))


def check_scalar_march(lag, direction):
    """:func:`check_derivatives` of a final-time scalar of the march of ``lag`` (parameters
    ``{"c", "m"}`` or ``{"m"}``) with respect to the initial level, a side's values, the
    marching step and ``m``."""
    n, size = (30, 20), (0.04, 0.1)
    N, A = n if direction == "time" else n[::-1]
    coord = (np.arange(A + 1) * 0.1) if direction == "time" else (np.arange(N + 1) * 0.1)
    count = (N if direction == "time" else A) + 1    # levels of the prescribed side

    def f(t):
        dt, ds = (t["step"], size[1]) if direction == "time" else (size[1], t["step"])
        grid = Grid(N=N, A=A, dt=dt, ds=ds)
        lag_t = lag.with_params({**lag.params, "m": t["m"]})
        first = t["initial"]
        second = first + 0.01 * jnp.sin(first)
        if direction == "time":
            out = msvi.time_flow(lag_t, grid, first, second, left=t["side"])
            return jnp.sum(out.field[-1] ** 2) + out.field[-1, -1]
        out = msvi.space_flow(lag_t, grid, first, second, initial=t["side"])
        return jnp.sum(out.field[:, -1] ** 2) + out.field[-1, -1]

    theta = {"initial": jnp.asarray(0.3 * np.sin(np.pi * coord / coord[-1]) + 0.1),
             "side": jnp.full(count, 0.1), "step": jnp.asarray(size[0]), "m": jnp.asarray(1.0)}
    check_derivatives(f, theta, {"initial": 1e-4, "side": 1e-4, "step": 1e-5, "m": 1e-4})


@pytest.mark.parametrize("direction", ["time", "space"])
def test_gradient_of_a_scalar_field_march(direction):
    check_scalar_march(DiscreteLagrangian(sine_gordon, params={"m": 1.0}, split=True),
                       direction)


@pytest.mark.parametrize(("potential", "quadrature", "direction"),
                         [("sine-gordon", "midpoint", "time"),
                          ("sine-gordon", "midpoint", "space"),
                          ("klein-gordon", "trapezoidal", "time"),
                          ("klein-gordon", "midpoint", "space")])
def test_gradient_of_a_scalar_rectangle_march(potential, quadrature, direction):
    """The rectangle level step: its Newton solve (sine-Gordon) and its constant blocks,
    computed and inverted from the traced steps and parameters (Klein–Gordon: a division
    under the trapezoidal rule, the dense inverse under the midpoint rule), differentiated
    by the implicit function."""
    check_scalar_march(discretize(field_lagrangian(potential), (), quadrature,
                                  params={"c": 1.0, "m": 1.0}), direction)


def beam_setup():
    section = CrossSection.square(0.01, RUBBER)
    grid0 = Grid(N=12, A=6, dt=1e-4, ds=0.05)     # inside the rotary-shear bound 3.6e-4 s
    eta = np.zeros((grid0.A, 6))
    eta[:, 0], eta[:, 5] = 0.3, 1.0
    return section, grid0, from_strain(grid0, eta)


GRAVITY = (0.0, 0.0, -9.81)
RUBBER = Material(E=1e6, nu=0.45, rho=1100.0)


def beam_lagrangian(density, section, t):
    """The beam's triangle ``density`` with Young's modulus ``t["E"]`` (traced), ``G = E/2.9``."""
    params = section_params(section, E=t["E"], G=t["E"] / 2.9, rho=1100.0, gravity=GRAVITY)
    return density.with_params(params)


def beam_density(section):
    return Beam(RUBBER, section, gravity=GRAVITY).lagrangian


def clamped_objective(lag, grid, g0, t, closed_form):
    """The time flow from ``g0`` with the velocities ``t["initial"]``, the end ``a = 0`` moved
    sideways at the speed ``t["side"]``: the final positions of the tip and of node 1."""
    tau = Cayley(se3)
    g1 = se3.compose(g0, tau.tau(t["step"] * t["initial"]))
    twist = jnp.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    times = jnp.arange(grid.N + 1) * t["step"]
    clamp = se3.compose(g0[0], tau.tau(t["side"] * times[:, None] * twist))
    out = msvi.time_flow(lag, grid, g0, g1, left=clamp, closed_form=closed_form)
    return out.field[-1, -1, 0, 3] + out.field[-1, -1, 1, 3] + out.field[-1, 1, 1, 3]


@pytest.mark.slow
@pytest.mark.parametrize("closed_form", [False, True])
def test_gradient_of_a_beam_time_march(closed_form):
    section, grid0, g0 = beam_setup()
    density = beam_density(section)

    def f(t):
        grid = Grid(N=grid0.N, A=grid0.A, dt=t["step"], ds=grid0.ds)
        return clamped_objective(beam_lagrangian(density, section, t), grid, g0, t,
                                 closed_form)

    rng = np.random.default_rng(3)
    theta = {"initial": jnp.asarray(0.1 * rng.standard_normal((grid0.A + 1, 6))),
             "side": jnp.asarray(0.05), "step": jnp.asarray(grid0.dt), "E": jnp.asarray(1e6)}
    check_derivatives(f, theta, {"initial": 1e-4, "side": 1e-4, "step": 1e-7, "E": 1e3})


@pytest.mark.slow
def test_gradient_of_a_beam_space_march():
    section = CrossSection.square(0.01, RUBBER)
    grid0 = Grid(N=8, A=6, dt=0.02, ds=0.01)
    tau = Cayley(se3)
    density = beam_density(section)

    def f(t):
        grid = Grid(N=grid0.N, A=grid0.A, dt=grid0.dt, ds=t["step"])
        lag = beam_lagrangian(density, section, t)
        times = jnp.arange(grid.N + 1) * grid.dt
        motion = jnp.sin(jnp.pi * times / times[-1])[:, None] ** 2 * jnp.array(
            [0.0, 0.0, 0.0, t["side"], 0.0, 0.0])
        g0 = tau.tau(motion)
        g1 = se3.compose(g0, tau.tau(t["step"] * (jnp.array([0, 0, 0, 0, 0, 1.0])
                                                 + t["initial"])))
        out = msvi.space_flow(lag, grid, g0, g1)
        return jnp.sum(out.field[:, -1, :3, 3] ** 2) + out.field[grid.N // 2, -1, 0, 2]

    rng = np.random.default_rng(4)
    theta = {"initial": jnp.asarray(1e-3 * rng.standard_normal((grid0.N + 1, 6))),
             "side": jnp.asarray(0.01), "step": jnp.asarray(grid0.ds), "E": jnp.asarray(1e6)}
    check_derivatives(f, theta, {"initial": 1e-5, "side": 1e-5, "step": 1e-5, "E": 1e3})


@pytest.mark.slow
@pytest.mark.parametrize("quadrature, closed_form", [("trapezoidal", True), ("midpoint", False),
                                                     ("time-midpoint", True)])
def test_gradient_of_a_beam_rectangle_time_march(quadrature, closed_form):
    """The rectangle cells: the trapezoidal closed-form step, the midpoint banded solve and
    the time-midpoint banded solve with the beam's closed-form cells."""
    section, grid0, g0 = beam_setup()
    density = Beam(RUBBER, section, gravity=GRAVITY,
                   quadrature=quadrature).lagrangian

    def f(t):
        grid = Grid(N=grid0.N, A=grid0.A, dt=t["step"], ds=grid0.ds)
        return clamped_objective(beam_lagrangian(density, section, t), grid, g0, t,
                                 closed_form)

    rng = np.random.default_rng(5)
    theta = {"initial": jnp.asarray(0.1 * rng.standard_normal((grid0.A + 1, 6))),
             "side": jnp.asarray(0.05), "step": jnp.asarray(grid0.dt), "E": jnp.asarray(1e6)}
    check_derivatives(f, theta, {"initial": 1e-4, "side": 1e-4, "step": 1e-7, "E": 1e3})
