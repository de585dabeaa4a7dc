r"""Loads and damping of the beam: the nodal forces of the discrete Lagrange–d'Alembert principle.

Gravity is a potential of the density (5.1). Every other load, and damping, acts through the
nodal forces ``f_a^j`` of :mod:`msvi.lie.forcing` (torque first, then force, both in the body
frame ``(Λ_a^j)`` of the node), which enter the rows of level ``j`` as ``R_a^j + Δt f_a^j = 0``:

* a **point load** at node ``a``, a force ``F`` [N] and a torque ``M`` [N m]: *dead* (fixed in
  space: ``f_a = (Λ^T M, Λ^T F)``, the work ``F·δr + M·δθ`` of the spatial virtual rotation
  ``δθ = Λ ζ_ω`` and displacement ``δr = Λ ζ_v``) or *follower* (fixed in the body:
  ``f_a = (M, F)``);
* a **distributed load** ``q`` [N/m] and ``m`` [N m/m], dead or follower, at every node with
  the weight ``w_a Δs`` of the cell's quadrature (:func:`msvi.lie.forcing.space_weights`: the
  triangle's ``1, ..., 1, 0``, where its gravity and mass stand; the rectangles'
  ``½, 1, ..., 1, ½``);
* a **time amplitude** ``α(t)`` multiplying a load: a :class:`Table` of ``(t, value)`` rows
  (piecewise linear, held at its end values outside its times), a :class:`Function` of ``t``
  (pure JAX), or none (constant);
* **damping** (:class:`Damping`), Rayleigh's ``α M + β K`` for the geometrically exact beam:
  a viscous force ``-α J ξ`` per length on the velocities (weighed like a distributed load)
  and a Kelvin–Voigt stress ``σ = β C η̇`` on the strain rates, which enters the rows as the
  elastic stress does (:func:`msvi.lie.forcing.viscous_stress_forces`); ``α`` [1/s] and ``β``
  [s] are numbers or six per-component factors (angular first). A mode of frequency ``ω`` of
  the continuum gets the damping ratio ``α/(2ω) + βω/2``.

On the triangles and the trapezoidal rectangles the rates of the damping are those of the
level's last step, ``ξ^{j-1}`` and ``η̇^j = (η^j - η^{j-1})/Δt``, so that the force is known
when level ``j+1`` is solved for and the marches stay explicit (with the condition ``α Δt``,
``β/Δt`` small against the scheme's own stability bound, as for any explicit damping). The
midpoint and time-midpoint cells take them centred on the level, ``(ξ^{j-1} + ξ^j)/2`` and
``(η^{j+1} - η^{j-1})/(2Δt)``, inside their level solve (:meth:`BeamLoads.at_rates`,
:mod:`msvi.lie.forcing`): linearly stable for every ``β`` and ``Δt``. Time-dependent loads are
evaluated at ``t_j = t_0 + j Δt``.

**Energy balance.** The work of the forces over the step from ``t_{j-½}`` to ``t_{j+½}`` is
``W_j = Δt Σ_a <f_a^j, (ξ_a^{j-1} + ξ_a^j)/2>`` (:func:`work`); the energy ``E_L`` of the
march changes by ``Σ_j W_j`` up to its own oscillation without forces.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ...lie.equations import level_strains, relative_rates
from ...lie.forcing import Forcing, level_forces, viscous_stress_forces
from ...pytree import register
from ...solvers._validate import real_vector

__all__ = ["BeamLoads", "Damping", "DistributedLoad", "Function", "PointLoad", "Table", "cell",
           "work"]


def _concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


@dataclasses.dataclass(frozen=True)
class Table:
    """A piecewise-linear amplitude through the rows ``(times[k], values[k])``: strictly
    increasing finite times [s], finite values; held at the first and last values outside."""

    times: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        t, v = self.times, self.values
        if _concrete(t) and _concrete(v):
            t = np.asarray(t, dtype=np.float64)
            v = np.asarray(v, dtype=np.float64)
            if t.ndim != 1 or v.shape != t.shape or len(t) < 1:
                raise ValueError(f"a table needs times and values of one equal length, got "
                                 f"shapes {t.shape} and {v.shape}")
            for k in range(len(t)):
                if not (np.isfinite(t[k]) and np.isfinite(v[k])):
                    raise ValueError(f"table row {k}: (t, value) = ({t[k]}, {v[k]}) is not "
                                     f"finite")
                if k and not t[k] > t[k - 1]:
                    raise ValueError(f"table row {k}: the times must increase strictly, got "
                                     f"t = {t[k]} after {t[k - 1]}")
            object.__setattr__(self, "times", t)
            object.__setattr__(self, "values", v)

    def __call__(self, t):
        return jnp.interp(t, self.times, self.values)


@dataclasses.dataclass(frozen=True)
class Function:
    """An amplitude given as a pure JAX function ``fn(t) -> scalar`` (static: the compiled
    march is keyed on the function object)."""

    fn: Callable

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise ValueError(f"an amplitude function must be callable, got {self.fn!r}")

    def __call__(self, t):
        return jnp.asarray(self.fn(t), dtype=jnp.float64)


register(Table, data=("times", "values"), static=())
register(Function, data=(), static=("fn",))


def _amplitude(value):
    if value is None or isinstance(value, (Table, Function)):
        return value
    if callable(value):
        return Function(value)
    raise ValueError(f"amplitude must be None, a Table, a Function or a function of t, got "
                     f"{value!r}")


def _vector(value, name):
    return real_vector(value, 3, name) if _concrete(value) else jnp.asarray(value)


@dataclasses.dataclass(frozen=True)
class PointLoad:
    """A force [N] and a torque [N m] at the node ``node`` (``0..A``), ``follower`` (in the
    body frame of the node) or dead (in the spatial frame), times ``amplitude(t)``."""

    node: int
    force: tuple = (0.0, 0.0, 0.0)
    torque: tuple = (0.0, 0.0, 0.0)
    follower: bool = False
    amplitude: Table | Function | None = None

    def __post_init__(self) -> None:
        if isinstance(self.node, bool) or not isinstance(self.node, (int, np.integer)) \
                or self.node < 0:
            raise ValueError(f"a point load's node must be an integer 0..A, got {self.node!r}")
        object.__setattr__(self, "node", int(self.node))
        object.__setattr__(self, "force", _vector(self.force, "force"))
        object.__setattr__(self, "torque", _vector(self.torque, "torque"))
        object.__setattr__(self, "follower", bool(self.follower))
        object.__setattr__(self, "amplitude", _amplitude(self.amplitude))


@dataclasses.dataclass(frozen=True)
class DistributedLoad:
    """A force [N/m] and a torque [N m/m] per unit length on the whole beam, ``follower`` or
    dead, times ``amplitude(t)``."""

    force: tuple = (0.0, 0.0, 0.0)
    torque: tuple = (0.0, 0.0, 0.0)
    follower: bool = False
    amplitude: Table | Function | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", _vector(self.force, "force"))
        object.__setattr__(self, "torque", _vector(self.torque, "torque"))
        object.__setattr__(self, "follower", bool(self.follower))
        object.__setattr__(self, "amplitude", _amplitude(self.amplitude))


def _factors(value, name):
    if not _concrete(value):
        return jnp.asarray(value, dtype=jnp.float64)
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape not in ((), (6,)):
        raise ValueError(f"damping {name} must be a number or six numbers, got shape "
                         f"{arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"damping {name} must be finite and >= 0, got {arr.tolist()}")
    return np.broadcast_to(arr, (6,)).copy()


@dataclasses.dataclass(frozen=True)
class Damping:
    """Rayleigh damping ``α M + β K`` (module docstring): ``mass`` ``α`` [1/s] on the
    velocities, ``stiffness`` ``β`` [s] on the strain rates (Kelvin–Voigt); numbers or six
    factors (angular first)."""

    mass: np.ndarray = 0.0
    stiffness: np.ndarray = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", _factors(self.mass, "mass"))
        object.__setattr__(self, "stiffness", _factors(self.stiffness, "stiffness"))


for _cls, _static in ((PointLoad, ("node", "follower")), (DistributedLoad, ("follower",))):
    register(_cls, data=("force", "torque", "amplitude"), static=_static)
register(Damping, data=("mass", "stiffness"), static=())


def _scaled(load, t):
    amp = 1.0 if load.amplitude is None else load.amplitude(t)
    return amp * jnp.asarray(load.torque), amp * jnp.asarray(load.force)


def _body(R, vec, follower):
    return vec if follower else jnp.einsum("...ji,...j->...i", R, vec)


@dataclasses.dataclass(frozen=True)
class BeamLoads(Forcing):
    """The point loads, distributed loads and damping of a beam march, as the nodal forces of
    :mod:`msvi.lie.forcing` (pass it as ``forcing=`` to :func:`msvi.lie.lie_time_stepping` or
    :func:`msvi.flows.time_flow`). The damping constants ``J``, ``C`` are the density's own
    (its ``params``, :class:`~msvi.models.beam.params.BeamParams`). A damping that is
    concretely zero is dropped (the march is then the one without it, bit for bit)."""

    point: tuple = ()
    distributed: tuple = ()
    damping: Damping | None = None

    def __post_init__(self) -> None:
        point, distributed = tuple(self.point), tuple(self.distributed)
        for k, load in enumerate(point):
            if not isinstance(load, PointLoad):
                raise ValueError(f"point[{k}] must be a PointLoad, got {load!r}")
        for k, load in enumerate(distributed):
            if not isinstance(load, DistributedLoad):
                raise ValueError(f"distributed[{k}] must be a DistributedLoad, got {load!r}")
        damping = self.damping
        if damping is not None and not isinstance(damping, Damping):
            raise ValueError(f"damping must be a Damping or None, got {damping!r}")
        if damping is not None and all(_concrete(x) and not np.any(x)
                                       for x in (damping.mass, damping.stiffness)):
            damping = None
        object.__setattr__(self, "point", point)
        object.__setattr__(self, "distributed", distributed)
        object.__setattr__(self, "damping", damping)

    @property
    def empty(self) -> bool:
        """No load and no damping: the march needs no forcing."""
        return not self.point and not self.distributed and self.damping is None

    @property
    def acts_at_free_end(self) -> bool:
        return bool(self.point) or self.damping is not None

    def without_damping(self) -> BeamLoads:
        return BeamLoads(self.point, self.distributed, None)

    def damping_only(self) -> BeamLoads:
        return BeamLoads((), (), self.damping)

    def split(self) -> tuple[BeamLoads | None, BeamLoads]:
        """``(the loads or None, the damping)`` (:meth:`msvi.lie.forcing.Forcing.split`)."""
        loads = self.without_damping()
        return (None if loads.empty else loads), self.damping_only()

    @property
    def takes_rates(self) -> bool:
        """With damping: its forces are given at any rates (:meth:`at_rates`), which the
        implicit marches take centred on the level (:mod:`msvi.lie.forcing`)."""
        return self.damping is not None

    def nodal(self, lagrangian, grid, g_prev, g, t, weights):
        """``f^j`` ``(A+1, 6)`` (module docstring): the damping at the backward rates
        ``ξ^{j-1}``, ``(η^j - η^{j-1})/Δt``."""
        if self.damping is None:
            return self.at_rates(lagrangian, grid, g, t, weights, None, None, None)
        eta = level_strains(lagrangian, g, grid.ds)
        return self.at_rates(lagrangian, grid, g, t, weights,
                             relative_rates(lagrangian, g_prev, g, grid.dt), eta,
                             (eta - level_strains(lagrangian, g_prev, grid.ds)) / grid.dt)

    def at_rates(self, lagrangian, grid, g, t, weights, xi, eta, eta_rate):
        """``f^j`` ``(A+1, 6)`` at the level ``g`` with the damping at the velocities ``xi``
        ``(A+1, 6)`` and the strain rates ``eta_rate`` of the strains ``eta`` ``(A, 6)``
        (unused without damping)."""
        A = g.shape[0] - 1
        R = g[:, :3, :3]
        f = jnp.zeros((A + 1, 6))
        for load in self.point:
            if load.node > A:
                raise ValueError(f"a point load's node must be 0..A = 0..{A}, got {load.node}")
            m, F = _scaled(load, t)
            Rn = R[load.node]
            f = f.at[load.node].add(jnp.concatenate([_body(Rn, m, load.follower),
                                                     _body(Rn, F, load.follower)]))
        per_length = jnp.zeros((A + 1, 6))
        for load in self.distributed:
            m, F = _scaled(load, t)
            m, F = (jnp.broadcast_to(v, (A + 1, 3)) for v in (m, F))
            per_length += jnp.concatenate([_body(R, m, load.follower),
                                           _body(R, F, load.follower)], axis=-1)
        if self.damping is not None:
            params = lagrangian.params
            per_length -= jnp.asarray(self.damping.mass) * params.inertia * xi
            sigma = jnp.asarray(self.damping.stiffness) * params.stiffness * eta_rate
            f += viscous_stress_forces(lagrangian, grid.ds, eta, sigma)
        return f + (weights * grid.ds)[:, None] * per_length


register(BeamLoads, data=("point", "distributed", "damping"), static=())


def cell(lagrangian) -> str:
    """``"rectangle"`` for a rectangle density, else ``"triangle"``: the cell of its
    weights (:func:`msvi.lie.forcing.space_weights`)."""
    return "rectangle" if hasattr(lagrangian, "quadrature") else "triangle"


def work(lagrangian, grid, loads: BeamLoads, g) -> np.ndarray:
    """The work ``W_j = Δt Σ_a <f_a^j, (ξ_a^{j-1} + ξ_a^j)/2>`` [J] of the nodal forces of
    ``loads`` over the steps ``j = 1..N-1`` of the march ``g`` ``(N+1, A+1, 4, 4)`` (module
    docstring), ``(N-1,)``: ``loads.damping_only()`` gives the damping's (``≤ 0`` up to the
    lag of its rates), ``loads.without_damping()`` the loads'."""
    g = jnp.asarray(g, dtype=jnp.float64)
    f = level_forces(loads, lagrangian, grid, g, cell(lagrangian))
    return np.asarray(_work(lagrangian, grid, g, f))


@jax.jit
def _work(lagrangian, grid, g, f):
    xi = relative_rates(lagrangian, g[:-1], g[1:], grid.dt)            # (N, A+1, 6)
    return grid.dt * jnp.sum(f * 0.5 * (xi[:-1] + xi[1:]), axis=(1, 2))
