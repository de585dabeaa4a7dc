"""Observed stability: the nonlinear march from the reference plus a small random
perturbation, compared with the march from the reference itself.

The data of the march (the levels ``φ^0, φ^1``, or the slices ``φ_0, φ_1``) are perturbed at
the free nodes by ``ε ζ`` with ``ζ`` standard normal (``g τ(ε ζ)`` on a group; ``ε = 10⁻¹⁰``
by default, in the field's units, rad and m for the beam). Both runs use the library's
marches (:func:`msvi.time_stepping`, :func:`msvi.space_stepping`,
:func:`msvi.lie.lie_time_stepping`, :func:`msvi.lie.lie_space_stepping`). The deviation is
``δ = φ - φ_u`` (``τ^{-1}(g_u^{-1} g)`` on a group) at the free nodes, and

    G_obs = max_{1 <= k <= n} ( mean_r |Δ_k^r|² / |Δ_0^r|² )^{1/2},    Δ_k = (δ^k, δ^{k+1}),

over ``samples`` independent perturbations ``r`` (default 8): the estimate of the predicted
``G`` (:mod:`msvi.stability.predict`), the root-mean-square growth of a random perturbation. **Unstable** iff ``G_obs > K`` or a local Newton solve
fails or the field stops being finite (the growth then left the linear range: at ``ε = 10⁻¹⁰``
that means ``G ≳ 10¹⁰ > K``).
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from ..errors import NewtonError
from .linear import free_nodes
from .predict import DEFAULT_THRESHOLD
from .problems import Problem

__all__ = ["Observation", "observe", "reference_data"]


@dataclasses.dataclass(frozen=True)
class Observation:
    """``log10_amplification`` of the deviation (over the steps computed), whether the march
    ``failed`` (a Newton failure or a non-finite field; ``message`` says which) after
    ``steps_done`` of its ``steps`` steps, and the verdict against ``threshold``."""

    problem: Problem
    steps: int
    steps_done: int
    log10_amplification: float
    failed: bool
    message: str
    eps: float
    seed: int
    threshold: float = DEFAULT_THRESHOLD

    @property
    def unstable(self) -> bool:
        return self.failed or not self.log10_amplification <= math.log10(self.threshold)

    @property
    def verdict(self) -> str:
        return "unstable" if self.unstable else "stable"

    def to_dict(self) -> dict:
        return {"steps": self.steps, "steps_done": self.steps_done,
                "log10_amplification": self.log10_amplification, "failed": self.failed,
                "message": self.message, "eps": self.eps, "seed": self.seed,
                "threshold": self.threshold, "verdict": self.verdict}


def _free(problem: Problem) -> np.ndarray:
    return free_nodes(problem.cell, problem.transverse, *problem.sides)


def reference_data(problem: Problem):
    """The two initial levels (slices) of the reference, each ``(n+1, *F)`` (``F = ()`` or
    ``(4, 4)``), and the values of the reference on the two sides, ``(steps+2, *F)`` each."""
    grid = problem.grid
    n = problem.transverse
    total = (grid.N if problem.direction == "time" else grid.A) + 1
    if not problem.is_lie:
        level = np.full(n + 1, problem.state)
        side = np.full(total, problem.state)
        return level, level.copy(), side, side.copy()
    tau = problem.lagrangian().retraction
    X = np.asarray(tau.tau(jnp.asarray(grid.dt * np.asarray(problem.velocity))))
    Y = np.asarray(tau.tau(jnp.asarray(grid.ds * np.asarray(problem.strain))))
    if problem.direction == "space":
        X, Y = Y, X     # march step and transverse step exchanged
    pw_t = [np.eye(4)]
    for _ in range(n):
        pw_t.append(pw_t[-1] @ Y)             # transverse powers
    pw_m = [np.eye(4)]
    for _ in range(total - 1):
        pw_m.append(pw_m[-1] @ X)             # marching powers
    level0 = np.stack(pw_t)
    level1 = level0 @ X
    first = np.stack(pw_m)
    last = np.stack([p @ pw_t[-1] for p in pw_m])
    return level0, level1, first, last


def _run(problem: Problem, first_level, second_level, side_first, side_last):
    """The library march; returns (field in march frame (levels, nodes, ...), error or None)."""
    from ..lie import lie_space_stepping, lie_time_stepping
    from ..solvers.space_stepping import space_stepping
    from ..solvers.time_stepping import time_stepping

    lag, grid = problem.lagrangian(), problem.grid
    s0, s1 = [("natural" if s == "natural" else v)
              for s, v in zip(problem.sides, (side_first, side_last))]
    try:
        if problem.direction == "time":
            march = lie_time_stepping if problem.is_lie else time_stepping
            sol = march(lag, grid, first_level, second_level, left=s0, right=s1)
            return sol.phi, None
        march = lie_space_stepping if problem.is_lie else space_stepping
        sol = march(lag, grid, first_level, second_level, initial=s0, final=s1)
        return np.swapaxes(sol.phi, 0, 1), None
    except NewtonError as err:
        phi = err.phi if problem.direction == "time" else np.swapaxes(err.phi, 0, 1)
        return phi, err


def _deviation(problem: Problem, field, ref) -> np.ndarray:
    """``(levels, f, m)`` deviation at the free nodes."""
    free = _free(problem)
    if not problem.is_lie:
        return (np.asarray(field)[:, free] - np.asarray(ref)[:, free])[..., None]
    lag = problem.lagrangian()
    group, tau = lag.group, lag.retraction
    rel = group.compose(group.inverse(jnp.asarray(ref[:, free])), jnp.asarray(field[:, free]))
    return np.asarray(tau.tau_inv(rel))


def _perturbed(problem: Problem, lev0, lev1, free, rng, eps):
    m = 6 if problem.is_lie else 1
    z0, z1 = (eps * rng.standard_normal((len(free), m)) for _ in range(2))
    p0, p1 = lev0.copy(), lev1.copy()
    if problem.is_lie:
        tau = problem.lagrangian().retraction
        p0[free] = p0[free] @ np.asarray(tau.tau(jnp.asarray(z0)))
        p1[free] = p1[free] @ np.asarray(tau.tau(jnp.asarray(z1)))
    else:
        p0[free] += z0[:, 0]
        p1[free] += z1[:, 0]
    return p0, p1


def observe(problem: Problem, eps: float = 1e-10, seed: int = 0,
            threshold: float = DEFAULT_THRESHOLD, samples: int = 8) -> Observation:
    """Run the unperturbed march and ``samples`` perturbed ones and measure ``G_obs``
    (module docstring). A failed perturbed run ends the observation: the march is unstable."""
    eps = float(eps)
    if not (np.isfinite(eps) and eps > 0):
        raise ValueError(f"the perturbation size must be positive, got eps={eps!r}")
    if int(samples) < 1:
        raise ValueError(f"samples must be >= 1, got samples={samples!r}")
    lev0, lev1, side_first, side_last = reference_data(problem)
    free = _free(problem)
    rng = np.random.default_rng(int(seed))
    ref, err_ref = _run(problem, lev0, lev1, side_first, side_last)
    steps = problem.steps
    if err_ref is not None:
        return Observation(problem, steps, 0, math.inf, True,
                           f"the reference march failed: {err_ref}", eps, int(seed),
                           float(threshold))
    ratios = []
    failed, message = False, ""
    for _ in range(int(samples)):
        p0, p1 = _perturbed(problem, lev0, lev1, free, rng, eps)
        field, err = _run(problem, p0, p1, side_first, side_last)
        dev = _deviation(problem, field, ref[: len(field)])
        norms = np.sqrt(np.sum(dev[:-1] ** 2, axis=(1, 2)) + np.sum(dev[1:] ** 2, axis=(1, 2)))
        finite = np.isfinite(norms)
        if err is not None or not np.all(finite):
            failed = True
            message = (f"perturbed march failed: {err}" if err is not None
                       else "the deviation stopped being finite")
            norms = norms[: int(np.argmin(finite))] if not np.all(finite) else norms
            ratios.append(norms / norms[0])
            break
        ratios.append(norms / norms[0])
    done = min(len(r) for r in ratios)
    mean_sq = np.mean([r[:done] ** 2 for r in ratios], axis=0)
    if done > 1:
        log_g = float(0.5 * np.log10(np.max(mean_sq[1:])))
    else:
        log_g = math.inf if failed else 0.0
    return Observation(problem, steps, max(done - 1, 0), log_g, failed, message, eps,
                       int(seed), float(threshold))
