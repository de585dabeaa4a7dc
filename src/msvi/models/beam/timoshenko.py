r"""Textbook natural frequencies of a clamped-free (cantilever) beam of length ``L`` (SI units).

These are the continuum values that the linearized beam of (5.1) about its straight, unstressed
state must reproduce: about the straight beam at rest the density decouples into bending about
``d_1`` (rotation ``θ_1``, deflection ``u_2``), bending about ``d_2`` (``θ_2``, ``u_1``), torsion
(``θ_3``) and axial motion (``u_3``), and each is a classical one-dimensional problem.

**Bending (Timoshenko).** With deflection ``w`` and section rotation ``ψ``,

    ρA w_tt = k G A (w'' - ψ'),      ρI ψ_tt = E I ψ'' + k G A (w' - ψ),

clamped at ``x = 0`` (``w = ψ = 0``) and free at ``x = L`` (moment ``E I ψ' = 0``, shear force
``k G A (w' - ψ) = 0``). In the dimensionless numbers of Han, Benaroya & Wei (1999)

    b² = ρ A L⁴ ω² / (E I),     r² = I / (A L²),     s² = E I / (k G A L²),

    α, β = (1/√2) [ ∓(r² + s²) + √((r² - s²)² + 4/b²) ]^{1/2},

the frequency equation below the cut-off ``ω_c = √(k G A / (ρ I))`` (``b r s < 1``) is
(Huang 1961; Han, Benaroya & Wei 1999, clamped-free Timoshenko beam)

    2 + [b² (r² - s²)² + 2] cosh(b α) cos(b β)
      - b (r² + s²) / √(1 - b² r² s²) · sinh(b α) sin(b β) = 0,                 (T)

whose roots ``b_n`` give ``ω_n = b_n √(E I / (ρ A L⁴))``. With ``r = s = 0`` it reduces to the
Euler-Bernoulli equation ``1 + cos(β L) cosh(β L) = 0``, ``ω_n = (β_n L)² √(E I / (ρ A)) / L²``
(``β_1 L = 1.8751``, ``β_2 L = 4.6941``, ...). :func:`timoshenko_determinant` is an independent
check of (T): the determinant of the two free-end conditions applied to the transfer matrix
``exp(L M(ω))`` of the first-order system for ``(w, w', ψ, ψ')`` (valid at any ``ω``).

**Torsion** (Saint-Venant, ``ρ I_p θ_tt = G I_t θ''``, ``θ(0) = 0``, ``θ'(L) = 0``) and
**axial** motion (``ρ u_tt = E u''``):

    ω_n = (2n - 1) π / (2 L) · √(G I_t / (ρ I_p)),      ω_n = (2n - 1) π / (2 L) · √(E / ρ),

with ``I_p = I_1 + I_2`` the polar moment, which is the torsional inertia ``ρ (I_1 + I_2)`` of
``J`` in (5.1), and ``I_t`` the torsion constant of ``C``.

References: S. Timoshenko, *On the correction for shear of the differential equation for
transverse vibrations of prismatic bars*, Phil. Mag. 41 (1921) 744-746; T. C. Huang, *The effect
of rotatory inertia and of shear deformation on the frequency and normal mode equations of
uniform beams with simple end conditions*, J. Appl. Mech. 28 (1961) 579-584; S. M. Han,
H. Benaroya, T. Wei, *Dynamics of transversely vibrating beams using four engineering
theories*, J. Sound Vib. 225 (1999) 935-988.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.optimize

from .density import Beam

__all__ = ["timoshenko_bending", "euler_bernoulli_bending", "torsion", "axial",
           "timoshenko_frequency_function", "timoshenko_determinant", "cantilever_frequencies"]


def _positive(value, name: str) -> float:
    x = float(value)
    if not math.isfinite(x) or x <= 0:
        raise ValueError(f"{name} must be positive and finite, got {name}={value!r}")
    return x


def _count(n_modes) -> int:
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ValueError(f"n_modes must be a positive integer, got n_modes={n_modes!r}")
    return int(n_modes)


def timoshenko_frequency_function(b, r: float, s: float):
    """The left side of (T) divided by ``cosh(b α)`` (bounded, same roots), for ``b r s < 1``."""
    b = np.asarray(b, dtype=float)
    root = np.sqrt((r**2 - s**2) ** 2 + 4.0 / b**2)
    alpha = np.sqrt(0.5 * (root - (r**2 + s**2)))
    beta = np.sqrt(0.5 * (root + (r**2 + s**2)))
    ba, bb = b * alpha, b * beta
    sech = 2.0 * np.exp(-ba) / (1.0 + np.exp(-2.0 * ba))
    return (2.0 * sech + (b**2 * (r**2 - s**2) ** 2 + 2.0) * np.cos(bb)
            - b * (r**2 + s**2) / np.sqrt(1.0 - (b * r * s) ** 2) * np.tanh(ba) * np.sin(bb))


def _roots(fun, upper: float, n_modes: int, what: str) -> np.ndarray:
    """The first ``n_modes`` sign changes of ``fun`` on ``(0, upper)``, refined by Brent's method.

    The scan is in ``√b``, where the roots of (T) are about ``π`` apart (``b β ≈ (2n-1)π/2``
    for Euler-Bernoulli); 64 samples per ``π`` cannot step over a pair of roots."""
    x = np.linspace(1e-3, math.sqrt(upper), max(256, int(64 * math.sqrt(upper) / math.pi)))
    f = fun(x**2)
    roots = []
    for k in np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0):
        roots.append(scipy.optimize.brentq(lambda y: float(fun(y**2)), x[k], x[k + 1],
                                           xtol=1e-15, rtol=4 * np.finfo(float).eps) ** 2)
        if len(roots) == n_modes:
            return np.array(roots)
    raise ValueError(f"only {len(roots)} {what} frequencies lie below the Timoshenko cut-off "
                     f"frequency sqrt(kGA/(rho I)); asked for {n_modes}")


def timoshenko_bending(L, E, G, rho, A, I, k, n_modes: int = 3) -> np.ndarray:
    """The first ``n_modes`` Timoshenko bending frequencies ``ω_n`` [rad/s] of a cantilever:
    the roots of (T), ``ω_n = b_n √(E I / (ρ A L⁴))``. ``I`` is the second moment of the plane
    of bending [m⁴] (stiffness ``E I``, rotary inertia ``ρ I``), ``k`` its shear factor."""
    L, E, G, rho, A, I, k = (_positive(v, n) for v, n in
                             ((L, "L"), (E, "E"), (G, "G"), (rho, "rho"), (A, "A"), (I, "I"),
                              (k, "k")))
    n_modes = _count(n_modes)
    r, s = math.sqrt(I / (A * L**2)), math.sqrt(E * I / (k * G * A * L**2))
    cutoff = 1.0 / (r * s)                                      # b at ω_c = √(kGA/(ρI))
    b = _roots(lambda b: timoshenko_frequency_function(b, r, s), cutoff * (1 - 1e-12),
               n_modes, "bending")
    return b * math.sqrt(E * I / (rho * A * L**4))


def euler_bernoulli_bending(L, E, rho, A, I, n_modes: int = 3) -> np.ndarray:
    """The first ``n_modes`` Euler-Bernoulli cantilever frequencies ``ω_n = (β_n L)² √(E I /
    (ρ A)) / L²`` [rad/s], ``1 + cos(β L) cosh(β L) = 0``."""
    L, E, rho, A, I = (_positive(v, n) for v, n in
                       ((L, "L"), (E, "E"), (rho, "rho"), (A, "A"), (I, "I")))
    n_modes = _count(n_modes)
    b = _roots(lambda b: timoshenko_frequency_function(b, 0.0, 0.0),
               ((n_modes + 1) * math.pi) ** 2, n_modes, "bending")
    return b * math.sqrt(E * I / (rho * A * L**4))


def torsion(L, G, It, rho, Ip, n_modes: int = 3) -> np.ndarray:
    """Saint-Venant torsion of a cantilever: ``ω_n = (2n-1) π/(2L) √(G I_t / (ρ I_p))``."""
    L, G, It, rho, Ip = (_positive(v, n) for v, n in
                         ((L, "L"), (G, "G"), (It, "It"), (rho, "rho"), (Ip, "Ip")))
    n = np.arange(1, _count(n_modes) + 1)
    return (2 * n - 1) * math.pi / (2 * L) * math.sqrt(G * It / (rho * Ip))


def axial(L, E, rho, n_modes: int = 3) -> np.ndarray:
    """Axial vibration of a cantilever: ``ω_n = (2n-1) π/(2L) √(E/ρ)``."""
    L, E, rho = (_positive(v, n) for v, n in ((L, "L"), (E, "E"), (rho, "rho")))
    n = np.arange(1, _count(n_modes) + 1)
    return (2 * n - 1) * math.pi / (2 * L) * math.sqrt(E / rho)


def timoshenko_determinant(omega, L, E, G, rho, A, I, k) -> float:
    """``det`` of the free-end conditions on the transfer matrix of the Timoshenko beam: zero
    exactly at a cantilever frequency ``ω`` (an independent check of (T), at any ``ω``).

    With ``y = (w, w', ψ, ψ')`` and ``x = L ξ``, the equations of motion at frequency ``ω`` read
    ``w'' = ψ' - ρ A ω² w / (k G A)``, ``ψ'' = -(k G A (w' - ψ) + ρ I ω² ψ) / (E I)``, i.e.
    ``y' = M y``; the clamped end leaves ``y(0) = c_1 e_2 + c_4 e_4`` and the free end asks
    ``ψ'(L) = 0``, ``w'(L) - ψ(L) = 0`` of ``y(L) = exp(L M) y(0)``."""
    kGA, EI = k * G * A, E * I
    M = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-rho * A * omega**2 / kGA, 0.0, 0.0, 1.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [0.0, -kGA / EI, (kGA - rho * I * omega**2) / EI, 0.0]])
    # scale w by L so that all four state entries are dimensionless slopes/angles
    S = np.diag([1.0 / L, 1.0, 1.0, L])
    Ms = S @ M @ np.linalg.inv(S)
    # multiple shooting. Over the whole length the 2 x 2 determinant of two columns of
    # exp(L M) loses digits: the shear coupling k G A L²/(E I) (2.5e4 for a 1 cm steel beam of
    # 0.8 m) makes the transfer matrix ill-conditioned, and its first root moved by 1.4e-7
    # with the version of scipy's expm. Over n short segments the unknowns (c_1, c_4, y_1,
    # ..., y_n) solve the block bidiagonal system y_1 = T y(0), y_{k+1} = T y_k, F y_n = 0
    # (T = exp(h M), F the free-end rows), whose determinant is the same function of ω,
    # computed by a stable LU factorization of well-conditioned blocks; it is divided by
    # exp(L Σ max(Re λ, 0)) over the eigenvalues λ of M (its growth) to stay representable and
    # smooth in ω. 64 segments per unit of growth: the first roots of a steel beam at 0.3 and
    # 0.8 m then agree with (T) to 5e-13 and 2.5e-12 (1e-9 and 1e-7 with one segment per
    # unit).
    growth = float(np.sum(np.maximum(np.linalg.eigvals(Ms).real, 0.0))) * L
    n = max(1, int(np.ceil(64.0 * growth)))
    T = scipy.linalg.expm((L / n) * Ms)
    size = 4 * n + 2
    K = np.zeros((size, size))
    K[0:4, 0:2] = -T[:, [1, 3]]                 # y_1 - T (c_1 e_2 + c_4 e_4)
    for k in range(n):
        row, col = 4 * k, 2 + 4 * k
        K[row:row + 4, col:col + 4] = np.eye(4)
        if k > 0:
            K[row:row + 4, col - 4:col] = -T
    last = 2 + 4 * (n - 1)
    K[4 * n, last + 3] = 1.0                     # ψ'(L) = 0
    K[4 * n + 1, last + 1], K[4 * n + 1, last + 2] = 1.0, -1.0   # w'(L) - ψ(L) = 0
    sign, logdet = np.linalg.slogdet(K)
    return float(sign * np.exp(logdet - growth))


def cantilever_frequencies(beam: Beam, L: float, n_modes: int = 3,
                           theory: str = "timoshenko") -> dict[str, np.ndarray]:
    """The first ``n_modes`` cantilever frequencies [rad/s] of ``beam`` (length ``L`` [m]) by
    mode type, in the naming of :mod:`msvi.models.beam.vibration`:

    * ``"bending_d1"``: bending about ``d_1`` (``θ_1``, ``u_2``): ``E I_1``, ``ρ I_1``, ``k_2 G A``;
    * ``"bending_d2"``: bending about ``d_2`` (``θ_2``, ``u_1``): ``E I_2``, ``ρ I_2``, ``k_1 G A``;
    * ``"torsion"``: ``G I_t`` against ``ρ (I_1 + I_2)``;  ``"axial"``: ``E A`` against ``ρ A``.

    ``theory``: ``"timoshenko"`` (shear and rotary inertia) or ``"euler-bernoulli"`` (bending).
    """
    if theory not in ("timoshenko", "euler-bernoulli"):
        raise ValueError(f"theory must be 'timoshenko' or 'euler-bernoulli', got {theory!r}")
    m, s = beam.material, beam.section
    L = _positive(L, "L")

    def bending(I, k):
        if theory == "timoshenko":
            return timoshenko_bending(L, m.E, m.G, m.rho, s.A, I, k, n_modes)
        return euler_bernoulli_bending(L, m.E, m.rho, s.A, I, n_modes)

    return {"bending_d1": bending(s.I1, s.k2), "bending_d2": bending(s.I2, s.k1),
            "torsion": torsion(L, m.G, s.It, m.rho, s.I1 + s.I2, n_modes),
            "axial": axial(L, m.E, m.rho, n_modes)}
