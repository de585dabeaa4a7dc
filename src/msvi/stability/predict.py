"""Predicted stability of a march: per-step spectral radius, amplification over the whole
march, the most dangerous mode and a verdict.

**Verdict** (the same definition as :mod:`msvi.stability.observe`): the *amplification* of a
march of ``n`` steps is the root-mean-square growth of a random perturbation of its data,

    G = max_{1 <= k <= n} ( E|Δ_k|² / E|Δ_0|² )^{1/2}  =  max_{1 <= k <= n} ||M^k||_F / sqrt(dim),

``Δ_k = (ζ^{k}, ζ^{k+1})`` the perturbation of the pair of levels (slices) after ``k`` steps at
the free nodes (Euclidean norm of the components of ``ζ``: the field values, or rad and m for
the beam), ``M`` the finite one-step matrix with its boundary rows
(:func:`~msvi.stability.linear.one_step_matrix`). The march is **unstable** iff
``G > K`` (default ``K = 10⁶``): a perturbation of relative size ``ε`` becomes ``ε G``, so
a run with ``G > 10⁶`` has lost six of the sixteen digits of float64 to the scheme (data known
to ``10⁻¹⁰`` keep four), and with ``G ≳ 1/ε`` it is meaningless. The ``margin`` is ``log10(K / G)`` (decades; positive: stable).

The worst case ``G_worst = max_k ||M^k||_2 = max_k sup |Δ_k|/|Δ_0|`` is reported too;
``G <= G_worst <= sqrt(dim) G``. The verdict uses ``G`` because ``G`` is what a perturbation
that is not tuned to the scheme meets, and what a few random runs measure.

The *per-step* statement is the spectral radius ``ρ`` of the Fourier symbol (the Courant
condition of the interior scheme, ``ρ <= 1``) and of the finite ``M``. A march may be
per-step unstable (``ρ > 1``) and still have ``G <= K`` (evanescent modes over a short
length), or per-step stable with ``G > K`` (non-normal transient growth); ``G`` decides.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .linear import lie_stencil, one_step_matrix, scalar_stencil, symbol_radius
from .problems import Problem

__all__ = ["Prediction", "predict", "stability_check", "stencil_of", "march_amplification",
           "sampled_amplification", "RADIUS_TOL", "MAX_STEPS", "MAX_DIM"]

#: tolerance on a spectral radius of 1 (double roots on the unit circle, e.g. the constant mode
#: ``z = 1`` of every ``θ = 0`` symbol, are computed as ``1 ± O(sqrt(eps))``)
RADIUS_TOL = 1e-6
DEFAULT_THRESHOLD = 1e6
#: the largest march (steps) and finite one-step matrix (dimension) of :func:`predict`, which
#: takes every power of the matrix: beyond them it is refused (``ValueError``) and
#: :func:`stability_check` (powers by squaring, or the symbol alone) is the tool
MAX_STEPS = 200_000
MAX_DIM = 2_000


@dataclasses.dataclass(frozen=True)
class Prediction:
    """The linear stability of one march (see the module docstring).

    ``symbol_radius``/``symbol_theta``: the largest amplification factor of one step over the
    Fourier modes ``e^{iθ·index}`` of the transverse direction, and its ``θ ∈ [0, π]``;
    ``radius``: the spectral radius of the finite one-step matrix; ``log10_amplification``:
    ``log10 G``, reached at step ``peak_step``; ``log10_worst``: ``log10 G_worst``; ``mode``: the most amplified perturbation (its
    dominant component, its transverse wavenumber index ``q`` (``θ = π q / f``), and the
    fraction of its norm in that component); ``courant``: ``c Δt/Δs`` per wave speed.
    """

    problem: Problem
    steps: int
    symbol_radius: float
    symbol_theta: float
    radius: float
    log10_amplification: float
    peak_step: int
    log10_worst: float
    mode: dict
    courant: dict
    threshold: float = DEFAULT_THRESHOLD
    #: ``"matrix"`` (every power of the finite matrix, :func:`predict`), ``"sampled"``
    #: (powers ``2^i`` and ``n`` by squaring) or ``"symbol"`` (``ρ_symbol^n``), see
    #: :func:`stability_check`
    method: str = "matrix"

    @property
    def amplification(self) -> float:
        return math.inf if self.log10_amplification > 307 else 10.0 ** self.log10_amplification

    @property
    def unstable(self) -> bool:
        return not self.log10_amplification <= math.log10(self.threshold)

    @property
    def verdict(self) -> str:
        return "unstable" if self.unstable else "stable"

    @property
    def margin(self) -> float:
        """``log10(K / G)`` in decades: positive when stable."""
        return math.log10(self.threshold) - self.log10_amplification

    @property
    def per_step_stable(self) -> bool:
        """The Courant-type condition of the interior scheme: ``symbol_radius <= 1``."""
        return self.symbol_radius <= 1.0 + RADIUS_TOL

    def to_dict(self) -> dict:
        return {
            "problem": self.problem.to_dict(),
            "direction": self.problem.direction,
            "steps": self.steps,
            "symbol_radius": self.symbol_radius,
            "symbol_theta": self.symbol_theta,
            "per_step_stable": self.per_step_stable,
            "radius": self.radius,
            "amplification": self.amplification,
            "log10_amplification": self.log10_amplification,
            "peak_step": self.peak_step,
            "worst_amplification": (math.inf if self.log10_worst > 307
                                    else 10.0 ** self.log10_worst),
            "log10_worst": self.log10_worst,
            "mode": self.mode,
            "courant": self.courant,
            "threshold": self.threshold,
            "verdict": self.verdict,
            "margin": self.margin,
            "method": self.method,
        }


def stencil_of(problem: Problem, dt: float | None = None, ds: float | None = None):
    """The linearized stencil of ``problem`` in its *marching frame* (transposed for space
    stepping)."""
    dt = problem.dt if dt is None else dt
    ds = problem.ds if ds is None else ds
    lag = problem.lagrangian()
    if problem.is_lie:
        st = lie_stencil(lag, dt, ds, velocity=problem.velocity, strain=problem.strain)
    else:
        st = scalar_stencil(lag, dt, ds, problem.state)
    return st.transposed() if problem.direction == "space" else st


def _norm2(P: np.ndarray, iters: int = 60, rtol: float = 1e-6):
    """``(||P||_2, left singular vector)``: SVD for small matrices, otherwise power iteration
    on ``P^T P`` (stopped when the estimate changes by less than ``rtol``)."""
    if P.shape[0] <= 200:
        U, s, _ = np.linalg.svd(P)
        return float(s[0]), U[:, 0]
    x = np.random.default_rng(0).standard_normal(P.shape[1])
    x /= np.linalg.norm(x)
    est = 0.0
    for _ in range(iters):
        y = P @ x
        s = float(np.linalg.norm(y))
        if s == 0.0:
            return 0.0, y
        x = P.T @ (y / s)
        x /= np.linalg.norm(x)
        if abs(s - est) <= rtol * s:
            break
        est = s
    y = P @ x
    s = float(np.linalg.norm(y))
    return s, y / s


def march_amplification(M: np.ndarray, n: int):
    """``(log10 G, k*, log10 G_worst, u)`` of the march of ``n`` steps of ``M``:
    ``G = max_k ||M^k||_F / sqrt(dim)`` (the root-mean-square growth of a random
    perturbation), ``k*`` its step, ``G_worst = max_k ||M^k||_2`` (evaluated at every ``k`` up
    to 16, then at 16 geometrically spaced ``k``, ``k*`` and ``n``) and ``u`` the most amplified
    shape (left singular vector of ``M^{k*}``).

    Powers are rescaled as they grow (the logarithm of the scale is carried), so growth far
    beyond the float range is still measured.
    """
    n = int(n)
    size = M.shape[0]
    ks = set(range(1, min(n, 16) + 1))
    ks |= set(int(k) for k in np.unique(np.round(np.geomspace(1, n, 16)))) | {n}
    P = np.eye(size)
    log_scale = 0.0
    rms = (-math.inf, 1, P)
    worst = -math.inf
    for k in range(1, n + 1):
        P = M @ P
        fro = np.linalg.norm(P)
        if not np.isfinite(fro):
            return math.inf, k, math.inf, np.zeros(size)
        value = log_scale + math.log10(fro / math.sqrt(size)) if fro > 0 else -math.inf
        if value > rms[0]:
            rms = (value, k, P.copy(), log_scale)
        if k in ks:
            s, _ = _norm2(P)
            worst = max(worst, log_scale + math.log10(s) if s > 0 else -math.inf)
        if fro > 1e100:
            P /= fro
            log_scale += math.log10(fro)
    s, u = _norm2(rms[2])
    if rms[1] not in ks:
        worst = max(worst, rms[3] + math.log10(s) if s > 0 else -math.inf)
    return rms[0], rms[1], worst, u


def _dominant_mode(u: np.ndarray, f: int, m: int, names, node_centred: bool = False) -> dict:
    """Component and cosine wavenumber of the level ``ζ^{k+1}`` of the shape ``u``: the
    modes ``cos(πq(i+½)/f)`` (``θ = πq/f``; the triangle's natural sides) or, where both sides
    are free nodes (``node_centred``, rectangle cells with natural sides), ``cos(πqi/(f-1))``
    (``θ = πq/(f-1)``, the Nyquist mode ``(-1)^i`` included)."""
    cur = np.asarray(u[f * m:]).reshape(f, m)
    energy = np.sum(cur**2, axis=0)
    comp = int(np.argmax(energy))
    total = float(np.sum(energy)) or 1.0
    x = cur[:, comp]
    i = np.arange(f)
    width = f - 1 if node_centred else f
    shift = 0.0 if node_centred else 0.5
    basis = np.cos(np.pi * np.outer(np.arange(f), i + shift) / width)   # DCT-I / DCT-II rows
    coef = np.abs(basis @ x)
    if node_centred:    # the DCT-I: half weights at the ends, rows normalized
        basis[:, [0, -1]] *= 0.5
        coef = np.abs(basis @ x) / np.linalg.norm(basis, axis=1)
    q = int(np.argmax(coef))
    return {"component": names[comp], "component_index": comp,
            "component_fraction": float(energy[comp] / total), "wavenumber_index": q,
            "theta": float(np.pi * q / width)}


def _courant(problem: Problem) -> dict:
    speeds = problem.wave_speeds()
    return {k: float(v * problem.dt / problem.ds) for k, v in speeds.items()}


def predict(problem: Problem, threshold: float = DEFAULT_THRESHOLD,
            thetas=None) -> Prediction:
    """Linear stability of ``problem``'s march (see the module docstring).

    ``thetas``: the Fourier angles at which the symbol is evaluated (default 2001 points of
    ``[0, π]``).
    """
    threshold = _threshold(threshold)
    if problem.steps > MAX_STEPS:
        raise ValueError(f"a march of {problem.steps} steps is beyond the {MAX_STEPS} of the "
                         f"full prediction (every power of the one-step matrix); "
                         f"msvi.stability.stability_check gives the sampled one")
    dim = _dimension(problem)
    if dim > MAX_DIM:
        raise ValueError(f"the one-step matrix of {problem.transverse} transverse intervals "
                         f"has dimension {dim}, beyond the {MAX_DIM} of the full prediction; "
                         f"msvi.stability.stability_check gives the symbol's")
    st = stencil_of(problem)
    rho_sym, theta = symbol_radius(st, thetas)
    step = one_step_matrix(st, problem.transverse, *problem.sides)
    eig = np.linalg.eigvals(step.M)
    radius = float(np.max(np.abs(eig)))
    log_g, k, log_w, u = march_amplification(step.M, problem.steps)
    mode = _dominant_mode(u, len(step.free), step.m, st.names,
                          node_centred=len(step.free) == problem.transverse + 1)
    return Prediction(problem, problem.steps, rho_sym, theta, radius, float(log_g), int(k),
                      float(log_w), mode, _courant(problem), threshold)


def _threshold(threshold) -> float:
    threshold = float(threshold)
    if not (threshold > 1 and math.isfinite(threshold)):
        raise ValueError(f"the amplification threshold must be finite and exceed 1, got "
                         f"threshold={threshold!r}")
    return threshold


def _dimension(problem: Problem) -> int:
    """The dimension ``2 f m`` of the finite one-step matrix (``f <= transverse + 1``)."""
    m = 6 if problem.is_lie else 1
    return 2 * (problem.transverse + 1) * m


def sampled_amplification(M: np.ndarray, n: int):
    """``(log10 G, k*, log10 G_worst)`` from the powers ``M^k``, ``k = 1..16``, ``2^i`` and
    ``n``, by repeated squaring (``O(log n)`` products; rescaled as they grow). A lower bound
    of :func:`march_amplification`'s figures, equal to them where the growth is monotone."""
    n = int(n)
    size = M.shape[0]
    best, k_best, worst = -math.inf, 1, -math.inf

    def note(P, log_scale, k):
        nonlocal best, k_best, worst
        fro = np.linalg.norm(P)
        if not np.isfinite(fro):        # beyond float64 even after rescaling: unbounded
            best, k_best, worst = math.inf, k, math.inf
            return
        if fro == 0:
            return
        value = log_scale + math.log10(fro / math.sqrt(size))
        if value > best:
            best, k_best = value, k
        two = _norm2(P)[0]
        if two > 0:
            worst = max(worst, log_scale + math.log10(two))

    def rescale(P, log_scale):   # at 1e50, so that a product of two stays far from overflow
        fro = np.linalg.norm(P)
        if fro > 1e50:
            return P / fro, log_scale + math.log10(fro)
        return P, log_scale

    if not np.isfinite(M).all():
        return math.inf, 1, math.inf
    P, log_p = np.eye(size), 0.0
    for k in range(1, min(n, 16) + 1):          # the first steps, where transients peak
        P, log_p = rescale(M @ P, log_p)
        note(P, log_p, k)
    powers = [(M.copy(), 0.0)]                   # M^(2^i)
    while 2 ** len(powers) <= n:
        Q, log_q = powers[-1]
        Q, log_q = rescale(Q @ Q, 2 * log_q)
        powers.append((Q, log_q))
        if 2 ** (len(powers) - 1) > 16:
            note(Q, log_q, 2 ** (len(powers) - 1))
    R, log_r, rest = np.eye(size), 0.0, n        # M^n from the binary digits of n
    for i, (Q, log_q) in enumerate(powers):
        if rest >> i & 1:
            R, log_r = rescale(Q @ R, log_r + log_q)
    note(R, log_r, n)
    return best, k_best, worst


def stability_check(problem: Problem, threshold: float = DEFAULT_THRESHOLD, *,
                    lagrangian=None, wave_speeds: dict | None = None) -> Prediction:
    """A fast prediction of ``problem``'s march, for any grid: the check ``msvi run`` makes
    before computing (docs/safety.md).

    Where the finite one-step matrix has at most :data:`MAX_DIM` rows, ``G`` is taken over
    the powers ``M^k`` for ``k <= 16``, ``k = 2^i`` and ``k = n`` (``method = "sampled"``,
    ``O(log n)`` matrix products, so a march of ``10⁹`` steps is as quick as one of ``10³``);
    beyond, from the Fourier symbol alone, ``G = max(ρ, 1)^n`` (``method = "symbol"``).
    ``lagrangian``: the density to linearize in place of ``problem.lagrangian()`` (a beam of
    another material or section; it must be G-invariant, i.e. without gravity). Raises
    ``ValueError`` for a bad problem or threshold. ``wave_speeds``: the speeds of the
    reported Courant numbers (default: the problem's).

        >>> from msvi.stability import Problem, stability_check
        >>> p = Problem("wave", "time", dt=0.1, ds=0.05, N=100, A=40)   # c dt/ds = 2
        >>> stability_check(p).verdict
        'unstable'
    """
    threshold = _threshold(threshold)
    lag = problem.lagrangian() if lagrangian is None else lagrangian
    if problem.is_lie:
        st = lie_stencil(lag, problem.dt, problem.ds, velocity=problem.velocity,
                         strain=problem.strain)
    else:
        st = scalar_stencil(lag, problem.dt, problem.ds, problem.state)
    if problem.direction == "space":
        st = st.transposed()
    n = problem.steps
    if not all(np.isfinite(st.block(o)).all() for o in st.offsets):
        # steps so far apart that the linearized scheme overflows: nothing it computes holds
        return Prediction(problem, n, math.inf, 0.0, math.inf, math.inf, 1, math.inf,
                          {"component": st.names[0], "component_index": 0,
                           "component_fraction": float("nan"), "wavenumber_index": -1,
                           "theta": 0.0}, {}, threshold, "symbol")
    with np.errstate(all="ignore"):
        return _stability_check(problem, st, n, threshold, wave_speeds)


def _stability_check(problem, st, n, threshold, wave_speeds) -> Prediction:
    rho_sym, theta = symbol_radius(st, np.linspace(0.0, np.pi, 401))
    speeds = problem.wave_speeds() if wave_speeds is None else wave_speeds
    courant = {k: float(v * problem.dt / problem.ds) for k, v in speeds.items()}
    mode = {"component": st.names[0], "component_index": 0, "component_fraction": float("nan"),
            "wavenumber_index": -1, "theta": theta}
    if _dimension(problem) <= MAX_DIM:
        step = one_step_matrix(st, problem.transverse, *problem.sides)
        log_g, k, log_w = sampled_amplification(step.M, n)
        radius = float("nan")
        return Prediction(problem, n, rho_sym, theta, radius, float(log_g), int(k),
                          float(log_w), mode, courant, threshold, "sampled")
    log_g = n * math.log10(max(rho_sym, 1.0))
    return Prediction(problem, n, rho_sym, theta, rho_sym, log_g, n, log_g, mode, courant,
                      threshold, "symbol")

