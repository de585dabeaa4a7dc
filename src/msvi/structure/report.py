"""A structure report: every identity and conservation law of Secs. 3.1-3.3, evaluated on a
solution of a given density, next to what the theory predicts for the chosen sides.

The solution is computed by time stepping (``direction="time"``, sides ``a = 0, A``) or space
stepping (``direction="space"``, sides ``j = 0, N``) from two initial slices; two first
variations come from forward-mode derivatives of the same march.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..equations import stationarity, stationarity_scale
from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from ..solvers.boundary import Natural, as_condition
from ..solvers.evolution_maps import space_evolution, time_evolution
from .cartan import cartan_one_forms, exterior_derivative_of_density, multisymplectic_form_formula
from .evolution import (space_momentum_change, space_momentum_maps, space_symplectic_form,
                        symplecticity_defect, time_momentum_change, time_momentum_maps,
                        time_symplectic_form)
from .momentum import Symmetry, local_noether, noether_rectangle

__all__ = ["Problem", "Check", "verify"]

TOLERANCE = 1e-11


@dataclasses.dataclass(frozen=True, eq=False)
class Problem:
    """What a structure report is computed on.

    Args:
        lagrangian: the density.
        grid: the grid.
        phi0, phi1: the two initial slices of the march (time levels ``(A+1, *F)`` or space
            slices ``(N+1, *F)``).
        direction: ``"time"`` or ``"space"``.
        sides: the conditions on the two sides the march does not cross
            (``"natural"`` or prescribed values).
        symmetry: a symmetry of the density, if any, for the Noether checks.
        name: a label.
    """

    lagrangian: DiscreteLagrangian
    grid: Grid
    phi0: Any
    phi1: Any
    direction: str = "time"
    sides: tuple = ("natural", "natural")
    symmetry: Symmetry | None = None
    name: str = "model"


@dataclasses.dataclass(frozen=True)
class Check:
    """One line of the report: ``residual`` is relative to the size of the terms."""

    name: str
    equation: str
    residual: float
    predicted: str
    expect_zero: bool
    holds: bool | None


def _rel(value, scale) -> float:
    value = float(jnp.max(jnp.abs(value)))
    scale = float(jnp.max(jnp.abs(scale)))
    return value / scale if scale > 0 else value


def _check(name, equation, residual, predicted, expect_zero=True) -> Check:
    holds = residual <= TOLERANCE if expect_zero else None
    return Check(name, equation, float(residual), predicted, expect_zero, holds)


def verify(problem: Problem, seed: int = 0) -> tuple[list[Check], dict]:
    """Compute the report. Returns the checks and a dict describing the run.

    Residuals are relative: to the sum of the magnitudes of the terms of the same quantity,
    or, for an equation with a single term such as ``D_3 L_{A-1}^j = 0``, to the largest such
    sum over the grid.
    """
    lag, g = problem.lagrangian, problem.grid
    if problem.direction not in ("time", "space"):
        raise ValueError(f"direction must be 'time' or 'space', got {problem.direction!r}")
    time = problem.direction == "time"
    sides = tuple(as_condition(s, n) for s, n in zip(problem.sides,
                  ("a=0", "a=A") if time else ("j=0", "j=N"), strict=True))
    natural = tuple(isinstance(s, Natural) for s in sides)
    if time:
        evolve = time_evolution(lag, g, left=sides[0], right=sides[1])
    else:
        evolve = space_evolution(lag, g, initial=sides[0], final=sides[1])
    phi0 = jnp.asarray(problem.phi0, dtype=jnp.float64)
    phi1 = jnp.asarray(problem.phi1, dtype=jnp.float64)
    rng = np.random.default_rng(seed)
    fixed = np.zeros(phi0.shape[0], dtype=bool)
    fixed[[0, -1]] = [not natural[0], not natural[1]]
    variations = []
    for _ in range(2):
        d0, d1 = rng.standard_normal(phi0.shape), rng.standard_normal(phi1.shape)
        d0[fixed] = 0.0
        d1[fixed] = 0.0
        (phi, ok, newton), (dphi, _, _) = jax.jvp(evolve, (phi0, phi1),
                                                  (jnp.asarray(d0), jnp.asarray(d1)))
        variations.append(dphi)
    V, W = variations
    if not bool(ok):
        raise RuntimeError(f"the {problem.direction} march of {problem.name} did not converge "
                           f"(largest relative residual {float(newton):.3e})")
    checks: list[Check] = []

    theta = cartan_one_forms(lag, g, phi, V)
    checks.append(_check("dL_d = Θ¹ + Θ² + Θ³", "(3.8)",
                         _rel(exterior_derivative_of_density(lag, g, phi, V) - theta.sum(0),
                              jnp.abs(theta).sum(0)), "0 (identity)"))
    r, s = stationarity(lag, g, phi), stationarity_scale(lag, g, phi)
    checks.append(_check("DCEL at the interior nodes", "(3.4)",
                         _rel(r[1:-1, 1:-1], s[1:-1, 1:-1]), "0 (solved)"))
    if time:
        for nat, col, label in zip(natural, (0, -1), ("a = 0", "a = A"), strict=True):
            if nat:
                checks.append(_check(f"zero traction at {label}", "(3.5)",
                                     _rel(r[1:-1, col], s), "0 (natural side)"))
    else:
        for nat, row, label in zip(natural, (0, -1), ("j = 0", "j = N"), strict=True):
            if nat:
                checks.append(_check(f"zero momentum at {label}", "(3.6)",
                                     _rel(r[row, 1:-1], s), "0 (natural side)"))
    value, scale = multisymplectic_form_formula(lag, g, phi, V, W)
    checks.append(_check("multisymplectic form formula", "(3.10)", _rel(value, scale),
                         "0 (first variations)"))
    if time:
        prop = "3.5" if all(natural) else ("3.6/3.7" if not any(natural) else "3.5-3.7")
        values, _, sc = time_symplectic_form(lag, g, phi, V, W)
        checks.append(_check("time evolution symplectic, F*Ω_L - Ω_L", f"Prop. {prop}",
                             symplecticity_defect(values, sc), "0"))
    else:
        prop = "3.9" if all(natural) else ("3.10/3.11" if not any(natural) else "3.9-3.11")
        values, _, sc = space_symplectic_form(lag, g, phi, V, W)
        checks.append(_check("space evolution symplectic, F*Ω_N - Ω_N", f"Prop. {prop}",
                             symplecticity_defect(values, sc), "0"))

    sym = problem.symmetry
    if sym is not None:
        local, lscale = local_noether(lag, g, phi, sym)
        checks.append(_check(f"local Noether, {sym.name}", "(3.13)", _rel(local, lscale),
                             "0 if L_d is invariant"))
        worst = 0.0
        for _ in range(10):
            K, L = sorted(rng.choice(g.N, 2, replace=False))
            B, C = sorted(rng.choice(g.A, 2, replace=False))
            v, sc = noether_rectangle(lag, g, phi, sym, (int(K), int(L), int(B), int(C)))
            worst = max(worst, _rel(v, sc))
        checks.append(_check("global Noether on 10 random rectangles", "(3.14)-(3.15)", worst,
                             "0 if L_d is invariant (Theorem 3.3)"))
        Jm, Jp, jsc = time_momentum_maps(lag, g, phi, sym)
        Nm, Np, nsc = space_momentum_maps(lag, g, phi, sym)
        conserved = all(natural)
        if time:  # Theorem 3.13 with zero traction: J_L conserved, J_N obeys (3.31)
            kept, drift, why = "J_L conserved in time", _rel(Jp - Jp[0], jsc), "zero traction"
            moved, equation = "J_N change equals the boundary sum", "(3.31)"
            miss = _rel(Np[g.A - 1] - Nm[0] - space_momentum_change(lag, g, phi, sym, 0, g.A - 1),
                        nsc)
        else:     # with zero momentum: J_N conserved, J_L obeys (3.32)
            kept, drift, why = "J_N conserved in space", _rel(Np - Np[0], nsc), "zero momentum"
            moved, equation = "J_L change equals the boundary sum", "(3.32)"
            miss = _rel(Jp[g.N - 1] - Jm[0] - time_momentum_change(lag, g, phi, sym, 0, g.N - 1),
                        jsc)
        predicted = f"0 ({why})" if conserved else "not predicted"
        checks.append(_check(kept, "Theorem 3.13", drift, predicted, expect_zero=conserved))
        checks.append(_check(moved, equation, miss, predicted, expect_zero=conserved))
    run = {"model": problem.name, "density": lag.name, "direction": problem.direction,
           "sides": ["natural" if n else "prescribed" for n in natural],
           "grid": dataclasses.asdict(g), "tolerance": TOLERANCE,
           "newton_residual": float(newton)}
    return checks, run
