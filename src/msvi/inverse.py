"""Identification of model parameters and initial data from measurements: least squares
through the differentiable marches.

Given measured quantities ``y`` (node positions, rotations, any function of the discrete
field) and a forward model ``m(θ)`` (a flow of :mod:`msvi.flows` followed by the same
function), :func:`least_squares` minimizes ``½ |r(θ)|²``, ``r(θ) = (m(θ) - y)/σ`` (``σ``: the
measurement scale), by Levenberg–Marquardt (``scipy.optimize.least_squares``, MINPACK's
``lmder``) with the exact Jacobian ``∂r/∂θ`` of the discrete model from forward-mode
differentiation (``jax.jacfwd``: one tangent per parameter, the local solves differentiated
by the implicit function theorem). The parameters are solved for in the units of their
starting values (``θ = θ_0 ⊙ x``), so that moduli of 1e11 Pa and strains of 1e-3 are equally
well conditioned.

The result (:class:`Fit`) carries the linearized (Gauss–Newton) covariance at the estimate,

    Cov(θ̂) = s² (Jᵀ J)^{-1},   s² = |r(θ̂)|² / (m - p),

``J = ∂(m(θ) - y)/∂θ`` at ``θ̂``, ``m`` measurements, ``p`` parameters, and the standard errors
``sqrt(diag Cov)``: for measurements with independent Gaussian errors of a common standard
deviation, and a model that is nearly linear over a few standard errors, ``θ̂`` lies within
``k`` standard errors of the truth with the probability of a normal variable within ``k``
(``tests/test_inverse.py`` checks the coverage on a noisy cantilever).

:func:`beam_parameters` builds the usual forward model of a beam: a time march of a scenario's
density with some of ``E``, ``G``, ``ρ`` identified, observed at chosen nodes.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import scipy.optimize

from .flows import FAST_COMPILE, time_flow
from .models.beam.params import section_params

__all__ = ["FAST_COMPILE", "Fit", "beam_parameters", "least_squares"]


@dataclasses.dataclass(frozen=True)
class Fit:
    """A least-squares estimate: ``names`` of the parameters, ``estimate``, ``start``,
    ``standard_error``, ``covariance`` (``p x p``), ``residual_norm`` ``|m(θ̂) - y|`` (in the
    data's units), ``noise`` ``s`` (the residual's standard deviation, ``|m(θ̂) - y|/sqrt(m -
    p)``), ``measurements`` ``m``, ``evaluations`` of the model and of its Jacobian,
    ``converged``, the solver's ``message`` and ``fitted``, the model's values at the
    estimate (the data's shape)."""

    names: tuple[str, ...]
    estimate: np.ndarray
    start: np.ndarray
    standard_error: np.ndarray
    covariance: np.ndarray
    residual_norm: float
    noise: float
    measurements: int
    evaluations: int
    jacobians: int
    converged: bool
    message: str
    fitted: np.ndarray | None = None

    def as_dict(self) -> dict:
        """The fit as plain numbers (for JSON)."""
        return {"parameters": {n: {"estimate": float(e), "standard_error": float(s),
                                   "start": float(x0)}
                               for n, e, s, x0 in zip(self.names, self.estimate,
                                                      self.standard_error, self.start,
                                                      strict=True)},
                "covariance": self.covariance.tolist(), "residual_norm": self.residual_norm,
                "noise": self.noise, "measurements": self.measurements,
                "evaluations": self.evaluations, "jacobians": self.jacobians,
                "converged": self.converged, "message": self.message}


def least_squares(model: Callable[[jax.Array], jax.Array], data, start: dict[str, float], *,
                  xtol: float = 1e-15, ftol: float = 1e-15, gtol: float = 1e-15,
                  max_evaluations: int = 200,
                  compiler_options: dict | None = FAST_COMPILE) -> Fit:
    """Fit ``model(θ) ≈ data`` (any shapes; ``θ: (p,)`` in the order of ``start``) by
    Levenberg–Marquardt from ``start`` (``{name: value}``, nonzero values: they set the units
    of the unknowns). Refuses non-finite data and a model whose output does not have the
    data's shape; a model that returns non-finite values at some iterate (a march that
    failed) makes the solver step back. ``compiler_options``: XLA's options for the compiled
    value and Jacobian of the model (:data:`FAST_COMPILE` by default; ``None``: XLA's
    defaults). See the module docstring for the covariance."""
    names = tuple(start)
    theta0 = np.array([float(start[n]) for n in names])
    if not names:
        raise ValueError("least_squares: no parameter to fit")
    if not np.all(np.isfinite(theta0)) or np.any(theta0 == 0.0):
        raise ValueError(f"least_squares: start values must be finite and nonzero (they set "
                         f"the units of the unknowns), got {dict(zip(names, theta0.tolist()))}")
    data = np.asarray(data, dtype=np.float64)
    if not np.all(np.isfinite(data)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(data))[0])
        raise ValueError(f"least_squares: the data have a non-finite value at index {index}")
    target = jnp.asarray(data.reshape(-1))
    units = jnp.asarray(theta0)

    def residual(x):
        out = jnp.reshape(model(units * x), (-1,))
        return out - target

    shape = jax.eval_shape(residual, jnp.ones(len(names))).shape
    if shape != target.shape:
        raise ValueError(f"least_squares: the model returns {shape[0]} values, the data have "
                         f"{target.size} (shape {data.shape})")

    @functools.partial(jax.jit, compiler_options=compiler_options)
    def value_and_jacobian(x):
        jac, r = jax.jacfwd(lambda x: (residual(x),) * 2, has_aux=True)(x)
        return r, jac

    cache: dict = {}

    def evaluate(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            r, jac = value_and_jacobian(jnp.asarray(x))
            cache[key] = (np.asarray(r), np.asarray(jac))
        return cache[key]

    def fun(x):
        r = evaluate(x)[0]
        return r if np.all(np.isfinite(r)) else np.full_like(r, 1e150)

    def jac(x):
        j = evaluate(x)[1]
        return j if np.all(np.isfinite(j)) else np.zeros_like(j)

    result = scipy.optimize.least_squares(fun, np.ones(len(names)), jac=jac, method="lm",
                                          xtol=xtol, ftol=ftol, gtol=gtol,
                                          max_nfev=max_evaluations, x_scale=1.0)
    estimate = theta0 * result.x
    r, j = evaluate(result.x)
    j = j / theta0[None, :]                                   # ∂r/∂θ
    m, p = r.size, len(names)
    ssr = float(r @ r)
    noise = float(np.sqrt(ssr / (m - p))) if m > p else float("nan")
    try:
        covariance = noise**2 * np.linalg.inv(j.T @ j)
    except np.linalg.LinAlgError:
        covariance = np.full((p, p), np.inf)
    return Fit(names, estimate, theta0, np.sqrt(np.abs(np.diag(covariance))), covariance,
               float(np.sqrt(ssr)), noise, m, int(result.nfev), int(result.njev or 0),
               bool(result.status > 0), str(result.message),
               (r + np.asarray(target)).reshape(data.shape))


def beam_parameters(beam, grid, g0, g1, *, left="natural", right="natural",
                    names: Sequence[str] = ("E", "G"), observe: Callable | None = None,
                    closed_form: bool = False, rtol: float = 1e-12) -> Callable:
    """The forward model ``θ -> observe(g)`` of a beam's time march for the material constants
    ``names`` (among ``"E"``, ``"G"``, ``"rho"``; the others those of ``beam.material``):
    ``g: (N+1, A+1, 4, 4)`` the march of :func:`msvi.time_flow` from ``g0, g1`` with the
    given sides, ``observe`` by default the tip's positions ``g[:, A, :3, 3]``. For
    :func:`least_squares`."""
    unknown = set(names) - {"E", "G", "rho"}
    if unknown:
        raise ValueError(f"beam_parameters: unknown parameters {sorted(unknown)}; choose among "
                         f"E, G, rho")
    material, section, gravity = beam.material, beam.section, beam.gravity
    density = beam.lagrangian
    observe = (lambda g: g[:, -1, :3, 3]) if observe is None else observe
    g0, g1 = jnp.asarray(g0), jnp.asarray(g1)

    def model(theta):
        values = {"E": material.E, "G": material.G, "rho": material.rho}
        values.update(zip(names, theta, strict=True))
        params = section_params(section, E=values["E"], G=values["G"], rho=values["rho"],
                                gravity=gravity)
        out = time_flow(density.with_params(params), grid, g0, g1, left=left, right=right,
                        closed_form=closed_form, rtol=rtol)
        return jnp.where(out.converged, observe(out.field), jnp.nan)

    return model
