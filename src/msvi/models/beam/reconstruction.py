"""The seed's Sec. 5 as a pipeline: a driven beam, what a sensor at its end measures, and the
reconstruction of the whole beam from it by space stepping.

1. **Truth** (:func:`driven_truth`): the beam at rest, straight along ``z``, its end ``s = 0``
   moved by a prescribed :class:`~msvi.models.beam.end_motion.EndMotion` ``g_0(t)`` and its
   end ``s = L`` free (the natural condition (4.8)), computed by time stepping (4.7) on a time
   step fine enough for the explicit cells: ``Δt_truth <= safety · min(Δs/c, 2/ω_c)``, ``c``
   the fastest wave speed and ``ω_c = √(k G A/(ρ I))`` the rotary-shear frequency. The truth
   is kept at the times of the coarse grid only (``save_every``), marched in segments of one
   coarse step, each one compiled chunk of steps, so that the compiled march is reused and the
   memory stays that of one segment.
2. **Measurements** (:func:`measure`): the motion of the end ``g_0(t_j)`` and of the section at
   ``s = Δs`` of the coarse grid, ``g_1(t_j)`` (equivalently the end strain
   ``η_0^j = τ^{-1}((g_0^j)^{-1} g_1^j)/Δs`` (4.2)) at the coarse times ``t_j = jΔt``, with
   optional Gaussian noise (:func:`add_noise`).
3. **Reconstruction** (:func:`reconstruct`): space stepping (4.7) transposed, Sec. 5.2, with
   zero momentum at ``t = 0`` and ``t = T`` (4.9), then the error against the truth
   (:func:`errors`) per slice and at the free end.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ...errors import NewtonError
from ...grid import Grid
from ...lie import lie_space_stepping, lie_time_stepping, se3
from .density import E6, Beam
from .end_motion import EndMotion
from .shapes import from_strain

__all__ = ["Truth", "Measurements", "Reconstruction", "truth_time_step", "driven_truth",
           "measure", "add_noise", "reconstruct", "errors", "TRUTH_SAFETY"]

#: the fraction of the explicit bound at which the truth is marched
TRUTH_SAFETY = 0.8


def truth_time_step(beam: Beam, ds: float, safety: float = TRUTH_SAFETY) -> dict:
    """The explicit bound of time stepping and the step the truth takes:
    ``{"bound": min(Δs/c, 2/ω_c), "cfl": Δs/c, "rotary_shear": 2/ω_c, "dt": safety·bound}``."""
    c = max(beam.wave_speeds.values())
    omega_c = math.sqrt(float(np.max(beam.stiffness[3:5] / beam.inertia[:2][::-1])))
    cfl, rs = ds / c, 2.0 / omega_c
    bound = min(cfl, rs)
    return {"bound": bound, "cfl": cfl, "rotary_shear": rs, "dt": safety * bound}


@dataclasses.dataclass(frozen=True, eq=False)
class Truth:
    """The driven beam at the coarse times: ``g`` ``(N+1, A_t+1, 4, 4)`` at ``times``
    ``(N+1,)`` on its own space grid (``ds``, ``A_t`` elements), computed with ``dt`` (``steps``
    steps in all, ``per_level`` per coarse step) in ``wall_s`` seconds."""

    g: np.ndarray
    times: np.ndarray
    ds: float
    dt: float
    steps: int
    per_level: int
    wall_s: float
    bound: dict
    largest_residual: float

    @property
    def A(self) -> int:
        return self.g.shape[1] - 1

    def summary(self) -> dict:
        return {"dt": self.dt, "steps": self.steps, "steps_per_level": self.per_level,
                "ds": self.ds, "A": self.A, "explicit_bound_dt": self.bound["bound"],
                "cfl_dt": self.bound["cfl"], "rotary_shear_dt": self.bound["rotary_shear"],
                "largest_newton_residual": self.largest_residual, "wall_time_s": self.wall_s}


def _check_grid(grid: Grid, name: str = "grid") -> None:
    if not isinstance(grid, Grid):
        raise TypeError(f"{name} must be a msvi.Grid, got {type(grid).__name__}")


def driven_truth(beam: Beam, grid: Grid, motion: EndMotion, *, refine: int = 1,
                 dt: float | None = None, safety: float = TRUTH_SAFETY,
                 on_level: Callable[[int, int], None] | None = None) -> Truth:
    """The beam driven at ``s = 0`` by ``motion`` and free at ``s = L = A Δs``, kept at the
    times ``t_j = t0 + jΔt`` of ``grid`` (``j = 0..N``).

    The truth's space step is ``grid.ds / refine``; its time step ``grid.dt / k`` with the
    smallest integer ``k`` such that ``grid.dt / k <= dt`` (default ``dt``:
    :func:`truth_time_step`). ``on_level(j, N)`` is called after each coarse level (progress).
    Raises :class:`~msvi.NewtonError` (with the coarse levels computed) where a step fails."""
    _check_grid(grid)
    if not isinstance(beam, Beam):
        raise TypeError(f"beam must be a msvi.models.beam.Beam, got {type(beam).__name__}")
    if not isinstance(motion, EndMotion):
        raise TypeError(f"motion must be an EndMotion, got {type(motion).__name__}")
    if isinstance(refine, bool) or not isinstance(refine, (int, np.integer)) or refine < 1:
        raise ValueError(f"refine must be a positive integer, got {refine!r}")
    ds = grid.ds / refine
    bound = truth_time_step(beam, ds, safety)
    target = bound["dt"] if dt is None else float(dt)
    if not (math.isfinite(target) and target > 0):
        raise ValueError(f"dt must be positive and finite, got dt={dt!r}")
    k = max(1, math.ceil(grid.dt / target * (1 - 1e-12)))
    fine = Grid(N=k + 1, A=grid.A * refine, dt=grid.dt / k, ds=ds, t0=grid.t0)
    g0 = from_strain(fine, E6)
    g0 = motion.poses([grid.t0])[0] @ g0     # the beam at rest, its end where the motion starts
    g1 = g0.copy()
    g1[0] = motion.poses([grid.t0 + fine.dt])[0]
    closed = getattr(beam.lagrangian, "closed_form_step", None) is not None
    levels, largest = [g0], 0.0
    clock = time.perf_counter()
    for j in range(grid.N):
        fine_times = grid.t0 + (j * k + np.arange(k + 2)) * fine.dt
        try:
            sol = lie_time_stepping(beam.lagrangian, fine, g0, g1, left=motion.poses(fine_times),
                                    closed_form=closed, save_every=k, chunk=k)
        except NewtonError as err:
            raise NewtonError(f"the truth's time step failed in the coarse step {j} -> {j + 1} "
                              f"(t = {grid.t0 + j * grid.dt:.6g} s): {err}", node=err.node,
                              residual=err.residual, iterations=err.iterations,
                              phi=np.stack(levels)) from None
        g0, g1 = sol.phi[1], sol.phi[2]
        largest = max(largest, float(np.max(sol.residual)))
        levels.append(np.asarray(g0))
        if on_level is not None:
            on_level(j + 1, grid.N)
    return Truth(np.stack(levels), grid.t0 + grid.dt * np.arange(grid.N + 1), ds, fine.dt,
                 k * grid.N, k, time.perf_counter() - clock, bound, largest)


@dataclasses.dataclass(frozen=True, eq=False)
class Measurements:
    """What a sensor at the end measures at the coarse times: the poses of the end ``g0`` and
    of the section at ``s = Δs`` ``g1``, each ``(N+1, 4, 4)`` at ``times`` ``(N+1,)``."""

    times: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    noise: dict = dataclasses.field(default_factory=dict)

    def strain(self, ds: float, retraction=None) -> np.ndarray:
        """The end strain ``η_0^j = τ^{-1}((g_0^j)^{-1} g_1^j)/Δs``, ``(N+1, 6)``."""
        from ...lie import Cayley

        tau = retraction or Cayley(se3)
        rel = np.linalg.inv(self.g0) @ self.g1
        return np.asarray(tau.tau_inv(jnp.asarray(rel))) / ds


def measure(truth: Truth, grid: Grid) -> Measurements:
    """The end and the section at ``s = grid.ds`` of ``truth`` at the times of ``grid``.

    ``grid.ds`` must be a multiple of the truth's ``ds`` and ``grid``'s times a subset of the
    truth's (every ``m``-th level, ``m = grid.dt / Δt_truth-levels``)."""
    _check_grid(grid)
    r = grid.ds / truth.ds
    if abs(r - round(r)) > 1e-9 * r or round(r) < 1:
        raise ValueError(f"grid.ds = {grid.ds!r} is not a multiple of the truth's ds = "
                         f"{truth.ds!r}")
    step = grid.dt / (truth.times[1] - truth.times[0])
    m = round(step)
    if abs(step - m) > 1e-9 * step or m < 1 or grid.N * m > truth.g.shape[0] - 1:
        raise ValueError(f"grid's times (dt = {grid.dt!r}, N = {grid.N}) are not levels of the "
                         f"truth (dt = {float(truth.times[1] - truth.times[0])!r}, "
                         f"N = {truth.g.shape[0] - 1})")
    rows = np.arange(grid.N + 1) * m
    return Measurements(truth.times[rows], truth.g[rows, 0], truth.g[rows, round(r)])


def _rotate(g, zeta):
    """``g`` with its rotation turned by ``exp(ζ)`` in the body frame (``ζ`` ``(..., 3)``)."""
    twist = np.concatenate([zeta, np.zeros_like(zeta)], axis=-1)
    return g @ np.asarray(jax.vmap(se3.exp)(jnp.asarray(twist.reshape(-1, 6)))).reshape(g.shape)


def add_noise(data: Measurements, ds: float, *, position: float = 0.0, rotation: float = 0.0,
              strain: float = 0.0, seed: int = 0, retraction=None) -> Measurements:
    """``data`` with independent Gaussian noise: of standard deviation ``position`` [m] on every
    coordinate of the positions of both sections, ``rotation`` [rad] on each body-frame
    rotation angle of both sections (``R exp(ζ̂)``, ``ζ ~ N(0, rotation² I)``), and ``strain``
    [1/m, 1] on each component of the end strain ``η_0`` (``g_1 = g_0 τ(Δs (η_0 + ζ))``, after
    the noise on the poses). The levels ``j = 0, N`` are noisy too: a sensor does not know
    them better. ``seed`` seeds NumPy's generator."""
    from ...lie import Cayley

    for name, value in (("position", position), ("rotation", rotation), ("strain", strain)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"the noise's {name} standard deviation must be >= 0 and finite, "
                             f"got {value!r}")
    rng = np.random.default_rng(seed)
    tau = retraction or Cayley(se3)
    g0, g1 = data.g0.copy(), data.g1.copy()
    n = g0.shape[0]
    if rotation:
        g0 = _rotate(g0, rotation * rng.standard_normal((n, 3)))
        g1 = _rotate(g1, rotation * rng.standard_normal((n, 3)))
    if position:
        g0[:, :3, 3] += position * rng.standard_normal((n, 3))
        g1[:, :3, 3] += position * rng.standard_normal((n, 3))
    if strain:
        eta = Measurements(data.times, g0, g1).strain(ds, tau) + strain * rng.standard_normal((n, 6))
        g1 = g0 @ np.asarray(tau.tau(jnp.asarray(ds * eta)))
    noise = {"position": float(position), "rotation": float(rotation), "strain": float(strain),
             "seed": int(seed)}
    return Measurements(data.times, g0, g1, noise)


@dataclasses.dataclass(frozen=True, eq=False)
class Reconstruction:
    """The space march from ``data``: the slices ``g`` ``(N+1, a+1, 4, 4)`` computed
    (``a = A`` when it completed), the :class:`~msvi.Solution` (``None`` after a failure) and
    the failure (``None``, or the :class:`~msvi.NewtonError`)."""

    g: np.ndarray
    solution: object
    failure: NewtonError | None

    @property
    def completed(self) -> bool:
        return self.failure is None


def reconstruct(beam: Beam, grid: Grid, data: Measurements, **options) -> Reconstruction:
    """Space stepping (Sec. 5.2) from ``data.g0, data.g1`` with zero momentum at ``j = 0, N``
    (4.9); ``options`` go to :func:`~msvi.lie.lie_space_stepping`. A failed Legendre solve is
    kept, not raised: ``failure`` names the node and the residual, ``g`` the slices before."""
    _check_grid(grid)
    if data.g0.shape != (grid.N + 1, 4, 4) or data.g1.shape != (grid.N + 1, 4, 4):
        raise ValueError(f"the measurements hold {data.g0.shape[0]} times; the grid has "
                         f"N + 1 = {grid.N + 1}")
    try:
        sol = lie_space_stepping(beam.lagrangian, grid, data.g0, data.g1, **options)
    except NewtonError as err:
        return Reconstruction(np.asarray(err.phi), None, err)
    return Reconstruction(np.asarray(sol.phi), sol, None)


def _angle(Ra, Rb):
    """The angle of ``Ra^T Rb`` [rad], accurate for small angles."""
    rel = np.swapaxes(Ra, -1, -2) @ Rb
    skew = 0.5 * np.stack([rel[..., 2, 1] - rel[..., 1, 2], rel[..., 0, 2] - rel[..., 2, 0],
                           rel[..., 1, 0] - rel[..., 0, 1]], axis=-1)
    cos = 0.5 * (np.trace(rel, axis1=-2, axis2=-1) - 1)
    return np.arctan2(np.linalg.norm(skew, axis=-1), cos)


def errors(rec: np.ndarray, truth: Truth, grid: Grid) -> dict:
    """The reconstruction ``rec`` ``(N+1, a+1, 4, 4)`` against ``truth`` at the same nodes:
    ``position`` ``(N+1, a+1)`` [m] (distance of the centroids) and ``rotation`` [rad] (angle
    of ``R_rec^T R_truth``), their largest values per slice (over ``j``) and at the free end."""
    r = round(grid.ds / truth.ds)
    m = round(grid.dt / (truth.times[1] - truth.times[0]))
    n = rec.shape[1]
    ref = truth.g[: (rec.shape[0] - 1) * m + 1: m, : (n - 1) * r + 1: r]
    pos = np.linalg.norm(rec[..., :3, 3] - ref[..., :3, 3], axis=-1)
    rot = _angle(rec[..., :3, :3], ref[..., :3, :3])
    return {"position": pos, "rotation": rot, "position_per_slice": pos.max(axis=0),
            "rotation_per_slice": rot.max(axis=0), "free_end_position": float(pos[:, -1].max()),
            "free_end_rotation": float(rot[:, -1].max()), "slices": n - 1}
