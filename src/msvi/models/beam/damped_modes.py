r"""The damped vibrations of the discrete cantilever: multipliers of the forced time step.

The cantilever of :mod:`msvi.models.beam.vibration` (clamped at ``a = 0``, free at ``a = A``,
no gravity), marched on triangles with the nodal forces of a damping
(:class:`~msvi.models.beam.loads.BeamLoads`), has the straight beam at rest ``ḡ`` as an
equilibrium. Its one-step map, linearized there, predicts the decay of every mode of the
*discrete* damped model: a multiplier ``λ = exp((-ζ ω + i ω √(1-ζ²)) Δt)`` of the map is a
mode of frequency ``ω`` and damping ratio

    ζ = -ln|λ| / √(ln²|λ| + arg²λ),

so that its amplitude falls by ``exp(2π ζ/√(1-ζ²))`` per period (the logarithmic decrement
``δ = 2π ζ/√(1-ζ²)``).

**The state.** A damping with a stiffness part (Kelvin–Voigt) enters the free end's
condition: (4.8) with the viscous stress of the last segment, which depends on the strain
rate ``(η_{A-1}^j - η_{A-1}^{j-1})/Δt``. The corrected end of the earlier level is then part
of the state, which is ``y = (ζ^{j-1}_{1..A}, ζ^j_{1..A-1})`` in the charts
``g_a = ḡ_a τ(ζ_a)``: the end of level ``j`` enters the step only as the first guess of its
own solve. The map is the actual forced step
(:func:`msvi.lie.triangle_step.forced_step` around the generic local solve, ``rtol = 1e-14``)
and its Jacobian comes from forward-mode differentiation through it (the implicit derivative
at the converged solves), for small ``A`` (a dense ``(12A - 6)``-square eigenproblem).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ...grid import Grid
from ...lie import Cayley, se3
from ...lie.triangle_step import TrianglePlan, forced_step, generic_step, initial_state
from .density import Beam
from .loads import BeamLoads
from .shapes import straight
from .vibration import default_time_step

__all__ = ["DampedModes", "damped_modes", "damping_ratio"]


def damping_ratio(multiplier) -> np.ndarray:
    """``ζ = -ln|λ| / √(ln²|λ| + arg²λ)`` of multipliers ``λ`` (module docstring)."""
    lam = np.asarray(multiplier, dtype=complex)
    decay, phase = -np.log(np.abs(lam)), np.abs(np.angle(lam))
    return decay / np.hypot(decay, phase)


@dataclasses.dataclass(frozen=True)
class DampedModes:
    """The oscillatory multipliers of the damped cantilever's step, slowest first.

    ``multipliers`` ``(m,)`` (one of each conjugate pair, ``Im λ > 0``), ``frequency`` ``(m,)``
    the damped frequencies ``arg λ/Δt`` [rad/s], ``damping_ratio`` ``(m,)``, ``vectors``
    ``(m, 12A - 6)`` the eigenvectors in the state ``y`` (module docstring), ``grid``;
    ``spectral_radius``: the largest ``|λ|`` of all multipliers (above ``1``: the damped step
    is unstable on this grid, as an explicit damping too strong for ``Δt`` makes it).
    :meth:`levels` turns a real state into the two first levels of a march."""

    multipliers: np.ndarray
    frequency: np.ndarray
    damping_ratio: np.ndarray
    vectors: np.ndarray
    grid: Grid
    base: np.ndarray
    spectral_radius: float

    def levels(self, y) -> tuple[np.ndarray, np.ndarray]:
        """The levels ``(g^0, g^1)`` of the state ``y`` ``(12A - 6,)``; ``g^1``'s free end is
        its first guess (the march fixes it)."""
        A = self.grid.A
        y = jnp.asarray(y, dtype=jnp.float64)
        prev, cur = y[: 6 * A].reshape(A, 6), y[6 * A :].reshape(A - 1, 6)
        return np.asarray(_level(self.base, prev)), np.asarray(_guess(self.base, cur))


def _chart(base, zeta):
    return se3.compose(base, Cayley(se3).tau(zeta))


def _level(base, zeta_full):
    """``(e, ḡ_1 τ(ζ_1), ..., ḡ_A τ(ζ_A))``."""
    return jnp.concatenate([jnp.eye(4)[None], _chart(base[1:], zeta_full)])


def _guess(base, zeta_inner):
    """The interior nodes ``ḡ_a τ(ζ_a)`` and the end carried at the base's last segment."""
    inner = _chart(base[1:-1], zeta_inner)
    end = se3.compose(inner[-1], se3.compose(se3.inverse(base[-2]), base[-1]))
    return jnp.concatenate([jnp.eye(4)[None], inner, end[None]])


def damped_modes(beam: Beam, L: float, A: int, loads: BeamLoads, dt: float | None = None,
                 count: int = 6) -> DampedModes:
    """The ``count`` slowest oscillatory modes of the cantilever of ``A`` triangles
    (``Δs = L/A``) under the damping (and no load) of ``loads``, at ``dt`` (default
    :func:`~msvi.models.beam.vibration.default_time_step`). The beam's retraction must be
    the Cayley map (the charts of the state)."""
    if not isinstance(beam, Beam) or beam.quadrature != "triangle" \
            or not isinstance(beam.retraction, Cayley) or any(beam.gravity):
        raise ValueError(f"damped_modes takes a triangle beam with the Cayley map and no "
                         f"gravity, got {beam!r}")
    if not isinstance(loads, BeamLoads) or loads.point or loads.distributed:
        raise ValueError(f"damped_modes takes a BeamLoads with damping only, got {loads!r}")
    ds = float(L) / int(A)
    dt = default_time_step(beam, ds) if dt is None else float(dt)
    grid = Grid(N=2, A=int(A), dt=dt, ds=ds)
    lag = beam.lagrangian
    plan = TrianglePlan(lag, grid, left_natural=False, right_natural=True, rtol=1e-14,
                        max_iter=25, forcing=loads)
    base = jnp.asarray(straight(grid))
    sides = jnp.broadcast_to(jnp.eye(4), (grid.N + 1, 4, 4))
    tau = Cayley(se3)

    def coords(g, nodes):
        return tau.tau_inv(se3.compose(se3.inverse(base[nodes]), g[nodes]))

    def step(y):
        prev, cur = y[: 6 * A].reshape(A, 6), y[6 * A :].reshape(A - 1, 6)
        g_prev, g_cur = _level(base, prev), _guess(base, cur)
        state, _ = initial_state(plan, g_prev, g_cur)
        out = forced_step(plan, state, 1, sides, sides, generic_step)
        fixed, nxt = out.state.g_prev, out.state.g_cur
        return jnp.concatenate([coords(fixed, slice(1, None)).ravel(),
                                coords(nxt, slice(1, -1)).ravel()])

    J = np.asarray(jax.jit(jax.jacfwd(step))(jnp.zeros(12 * A - 6)))
    values, vectors = np.linalg.eig(J)
    radius = float(np.abs(values).max())
    upper = values.imag > 1e-12
    values, vectors = values[upper], vectors[:, upper].T
    order = np.argsort(np.angle(values))[:count]
    values, vectors = values[order], vectors[order]
    return DampedModes(values, np.angle(values) / dt, damping_ratio(values), vectors, grid,
                       np.asarray(base), radius)
