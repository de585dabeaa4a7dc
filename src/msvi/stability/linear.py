"""The scheme linearized about a uniform solution: its stencil, Fourier symbol and finite
one-step map with boundary rows, on the paper's triangles and on rectangle cells.

**The DCEL as three terms.** The DCEL (3.4) at the node ``(j, a)`` is a sum of three terms,
one per triangle that has ``(j, a)`` as a vertex,

    T1 = D_1 L_a^j       on Δ_a^j     = ((j,a), (j+1,a), (j,a+1)),
    T2 = D_2 L_a^{j-1}   on Δ_a^{j-1} = ((j-1,a), (j,a), (j-1,a+1)),
    T3 = D_3 L_{a-1}^j   on Δ_{a-1}^j = ((j,a-1), (j+1,a-1), (j,a)).

On a Lie group (Sec. 4, (4.7)) the same three triangles give, in the body frame of ``g_a^j``,

    T1 = μ_a^j/Δt + λ_a^j/Δs - g^{-1} D_g l̄_a^j,
    T2 = -Ad*_{τ(Δt ξ_a^{j-1})} μ_a^{j-1} / Δt,     T3 = -Ad*_{τ(Δs η_{a-1}^j)} λ_{a-1}^j / Δs.

The natural conditions are the same terms with one of them missing: (3.5)/(4.8) at ``a = 0`` is
``T1 + T2 = 0`` and at ``a = A`` it is ``T3 = 0`` (``D_3 L_{A-1}^j = 0``, ``λ_{A-1}^j = 0``);
(3.6)/(4.9) at ``j = 0`` is ``T1 + T3 = 0`` and at ``j = N`` it is ``T2 = 0``.

**Linearization.** About a uniform solution (a constant state ``φ̄`` of a scalar model with
``V'(φ̄) = 0``; on a group, ``ḡ_a^j = τ(Δt ξ̄)^j τ(Δs η̄)^a`` with commuting steps and a
G-invariant density, e.g. the straight unstressed beam ``ξ̄ = 0``, ``η̄ = E6``) every term has
the same Jacobian at every node. Perturbations are ``φ = φ̄ + ζ`` or ``g = ḡ τ(ζ)``,
``ζ ∈ R^m``, and the linearized DCEL is the 7-point stencil

    Σ_{(p, q)} B_{p,q} ζ_{a+q}^{j+p} = 0,   (p, q) ∈ {(-1,0), (-1,1), (0,-1), (0,0), (0,1), (1,-1), (1,0)},

with ``B_{p,q} = Σ_T ∂T/∂ζ_{(p,q)}`` (:class:`Stencil` keeps the blocks of each term apart,
because the boundary rows use them separately).

**Symbol.** For a Fourier mode ``ζ_a^j = z^j e^{iθa} ẑ`` of the transverse direction the
stencil gives ``(S_+ z² + S_0 z + S_-) ẑ = 0`` with

    S_+ = B_{1,0} + B_{1,-1} e^{-iθ},   S_0 = B_{0,-1} e^{-iθ} + B_{0,0} + B_{0,1} e^{iθ},
    S_- = B_{-1,0} + B_{-1,1} e^{iθ},

so the amplification factors of one step are the eigenvalues of the companion matrix
``[[0, I], [-S_+^{-1} S_-, -S_+^{-1} S_0]]`` (``2m x 2m``). For the wave equation
``S_+ = S_- = Δs/Δt``, ``S_0 = -2Δs/Δt + 4 (c²Δt/Δs) sin²(θ/2)`` and the roots satisfy
``z + 1/z = 2 - 4 r² sin²(θ/2)``, ``r = cΔt/Δs``: ``|z| = 1`` for every θ iff ``r <= 1``
(Courant). Space stepping is time stepping of the transposed stencil (offsets
``(p, q) -> (q, p)``, T2 and T3 exchanged, ``Δt <-> Δs``; see
:meth:`msvi.DiscreteLagrangian.transposed`), so its symbol gives ``|z| = 1`` iff
``Δs/(cΔt) <= 1``.

**Finite one-step map.** On the grid of ``n + 1`` transverse nodes the state of the march is
the pair of levels ``(ζ^{j-1}, ζ^j)`` at the *free* nodes: a prescribed side is fixed
(``ζ = 0``); a natural last side ``a = A`` is slaved to ``a = A - 1`` by ``T3 = 0`` at
level ``j`` (this is how the march determines ``φ_A^j``, see
:mod:`msvi.solvers.marching`). With split densities (``∂²L_d/∂y1∂y2 = 0``:
``B_{1,-1} = B_{-1,1} = 0``), ``ζ^{j+1}_a`` enters only its own row through ``B_{1,0}`` and

    ζ^{j+1} = -P^{-1} (R_0 E ζ^j + R_- E ζ^{j-1}),      M = [[0, I], [-P^{-1} R_- E, -P^{-1} R_0 E]],

``E`` the embedding of the free nodes into all nodes (zeros, slaved values), ``R_0, R_-`` the
rows of the level-``j`` and level-``j-1`` blocks (boundary rows with their missing term), and
``P = diag(B_{1,0})``.

**Rectangle cells** (``□_a^j = ((j,a), (j+1,a), (j,a+1), (j+1,a+1))``, docs/rectangle.md).
The DCEL (3.4) at ``(j, a)`` has four terms, one per cell having the node as its vertex ``k``,

    T1 = D_1 L_a^j,   T2 = D_2 L_a^{j-1},   T3 = D_3 L_{a-1}^j,   T4 = D_4 L_{a-1}^{j-1},

and the stencil has the nine offsets ``|p|, |q| <= 1``. In general the term ``Tk`` is ``D_k L``
of the cell with origin ``(j, a) - (dj_k, da_k)`` and reads the nodes
``(dj_l - dj_k, da_l - da_k)`` of the cell (:func:`term_nodes`; for the triangle these are the
three terms above). A natural side keeps the terms of the cells that exist: (3.5) at ``a = 0``
is ``T1 + T2`` and at ``a = A`` it is ``T3 + T4``; on rectangles both contain the next level at
the node itself, so the last side is a free node with its own row (nothing is slaved). The
next level enters the rows ``a - 1, a, a + 1`` (``B_{1,±1} ≠ 0`` for the midpoint rule), so
``P = R_+ E`` is block tridiagonal and

    M = [[0, I], [-(R_+ E)^{-1} R_- E, -(R_+ E)^{-1} R_0 E]],

which is the triangle's formula when ``R_+ E = diag(B_{1,0})``. The symbol is
``S_p = Σ_q B_{p,q} e^{iqθ}`` for ``p = 1, 0, -1`` for every cell.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from ..grid import TRIANGLE, Cell

__all__ = [
    "OFFSETS",
    "TERM_NODES",
    "term_nodes",
    "last_side_slaved",
    "free_nodes",
    "Stencil",
    "scalar_stencil",
    "lie_stencil",
    "symbol",
    "symbol_radius",
    "OneStep",
    "one_step_matrix",
    "apply_one_step",
]

def term_nodes(cell: Cell) -> dict:
    """The nodes of each DCEL term at a node, as offsets ``(dj, da)`` from the node, in the
    cell's vertex order: ``Tk`` (``k = 1..n``) is ``D_k L_d`` of the cell whose vertex ``k`` is
    the node, so its origin is at ``-(dj_k, da_k)`` and it reads ``(dj_l - dj_k, da_l - da_k)``.
    """
    return {f"T{k + 1}": tuple((dj - djk, da - dak) for dj, da in cell.offsets)
            for k, (djk, dak) in enumerate(cell.offsets)}


#: the nodes of each term of the triangle, as offsets ``(dj, da)`` from the equation node
TERM_NODES = term_nodes(TRIANGLE)
#: the offsets of the triangle's 7-point stencil
OFFSETS = tuple(sorted({o for nodes in TERM_NODES.values() for o in nodes}))


def last_side_slaved(cell: Cell) -> bool:
    """Whether a natural last transverse side is *slaved*: its row (the terms of the cells
    with ``da_k = 1``) does not read the next level at the node itself, offset ``(1, 0)``, so it
    is a condition at level ``j`` that fixes ``ζ_n^j`` from ``ζ_{n-1}^j`` (the triangle's
    ``T3 = 0``). On rectangles it reads it (``T3 + T4``) and the node is free."""
    nodes = term_nodes(cell)
    return not any((1, 0) in nodes[f"T{k + 1}"]
                   for k, (_, da) in enumerate(cell.offsets) if da == 1)


def free_nodes(cell: Cell, n: int, first: str = "natural", last: str = "natural") -> np.ndarray:
    """The transverse nodes ``0..n`` whose values are the state of the march: not a prescribed
    side, and not a slaved natural last side (:func:`last_side_slaved`)."""
    first_nat, last_nat = _side(first, "first"), _side(last, "last")
    stop = n + 1 if last_nat and not last_side_slaved(cell) else n
    return np.arange(0 if first_nat else 1, stop)


@dataclasses.dataclass(frozen=True)
class Stencil:
    """The Jacobian blocks of the three DCEL terms about a uniform solution.

    ``terms[T][(p, q)]``: ``(m, m)`` array, ``∂T/∂ζ`` at the node of offset ``(p, q)``
    (``T = "T1".."Tn"``, one per vertex of ``cell``, :func:`term_nodes`).
    ``dt, ds``: the steps in the frame of this stencil (exchanged by :meth:`transposed`).
    ``names``: component names of ``ζ`` (``m`` of them). ``cell``: the cell of the density.
    """

    terms: dict
    m: int
    dt: float
    ds: float
    names: tuple[str, ...]
    cell: Cell = TRIANGLE

    @property
    def offsets(self) -> tuple:
        """The offsets ``(p, q)`` of the stencil, sorted."""
        return tuple(sorted({o for blocks in self.terms.values() for o in blocks}))

    def vertex(self, term: str) -> tuple[int, int]:
        """The vertex ``(dj_k, da_k)`` of the cell at which the term ``Tk`` sits."""
        return self.cell.offsets[int(term[1:]) - 1]

    def block(self, offset) -> np.ndarray:
        """``B_{p,q} = Σ_T ∂T/∂ζ_{(p,q)}``, ``(m, m)``."""
        out = np.zeros((self.m, self.m))
        for blocks in self.terms.values():
            if offset in blocks:
                out = out + blocks[offset]
        return out

    @property
    def split(self) -> bool:
        """Whether the unknown of a step enters only its own row: ``B_{1,-1} = B_{-1,1} = 0``
        (the split densities of :mod:`msvi.lagrangian`)."""
        scale = max(np.max(np.abs(b)) for blocks in self.terms.values() for b in blocks.values())
        tiny = 1e-13 * scale
        return bool(np.all(np.abs(self.block((1, -1))) <= tiny)
                    and np.all(np.abs(self.block((-1, 1))) <= tiny))

    def transposed(self) -> Stencil:
        """The stencil of the space march: offsets ``(p, q) -> (q, p)``, ``dt <-> ds`` and the
        term of the vertex ``(dj, da)`` renamed to that of ``(da, dj)`` (``T2 <-> T3`` on the
        triangle and on the rectangle; the transposed density of Sec. 3.2.2)."""
        offsets = self.cell.offsets
        if sorted((da, dj) for dj, da in offsets) != sorted(offsets):
            raise NotImplementedError(f"the cell {offsets} is not symmetric under "
                                      f"(dj, da) -> (da, dj)")
        rename = {f"T{k + 1}": f"T{offsets.index((da, dj)) + 1}"
                  for k, (dj, da) in enumerate(offsets)}
        terms = {rename[t]: {(q, p): b for (p, q), b in blocks.items()}
                 for t, blocks in self.terms.items()}
        return Stencil(terms, self.m, self.ds, self.dt, self.names, self.cell)


def _jacobians(term_fns, m: int, n_vertices: int = 3):
    """``(values, jacobians)`` at ``ζ = 0`` of the terms, each a function
    ``(z_1, .., z_n, dt, ds, *ref) -> (m,)`` of the ``n`` vertex perturbations of its cell; one
    compiled program per model, the steps and the reference traced."""

    @jax.jit
    def run(dt, ds, *ref):
        zeros = [jnp.zeros(m)] * n_vertices
        vals, jacs = {}, {}
        for name, fn in term_fns.items():
            vals[name] = fn(*zeros, dt, ds, *ref)
            jacs[name] = jax.jacfwd(fn, argnums=tuple(range(n_vertices)))(*zeros, dt, ds, *ref)
        return vals, jacs

    return run


def _assemble(run, dt: float, ds: float, m: int, what: str, *ref, cell: Cell = TRIANGLE) -> dict:
    vals, jacs = run(dt, ds, *ref)
    values = [np.asarray(v) for v in vals.values()]
    total, size = np.abs(sum(values)), sum(np.abs(v) for v in values)
    if np.any(total > 1e-9 * np.maximum(size, 1e-300)) and np.max(total) > 1e-12:
        raise ValueError(f"{what} does not solve the DCEL (3.4): interior residual "
                         f"{np.max(total):.3e} against terms of size {np.max(size):.3e}; "
                         f"linearize about a solution (e.g. a state with V'(phi) = 0)")
    return {name: {off: np.asarray(J, dtype=np.float64).reshape(m, m)
                   for off, J in zip(term_nodes(cell)[name], jacs[name])} for name in jacs}


@functools.lru_cache(maxsize=64)
def _scalar_program(lagrangian, state: tuple):
    f = lagrangian.flat()
    m, n = lagrangian.fiber_size, lagrangian.cell.n_vertices
    ref = jnp.asarray(state, dtype=jnp.float64)

    def partial(k):
        g = jax.grad(f, argnums=k)

        def term(*args):
            *zs, dt, ds = args
            return g(*(ref + z for z in zs), dt, ds, 0, 0).reshape(m)

        return term

    return _jacobians({f"T{k + 1}": partial(k) for k in range(n)}, m, n)


def scalar_stencil(lagrangian, dt: float, ds: float, state=0.0) -> Stencil:
    """The stencil of a density on a vector space about the constant field ``φ̄ = state``.

    ``Tk = D_k L_d(φ̄+ζ_1, .., φ̄+ζ_n)`` of the cell whose vertex ``k`` is the node, by
    automatic differentiation of ``lagrangian`` (a :class:`msvi.DiscreteLagrangian` on
    triangles or rectangles, e.g. ``wave(c, quadrature="midpoint")``); ``dt, ds`` may be any
    positive steps. Raises ``ValueError`` if the constant state is not a solution of the DCEL
    (3.4) (``V'(φ̄) ≠ 0``).
    """
    dt, ds = _positive(dt, "dt"), _positive(ds, "ds")
    m, cell = lagrangian.fiber_size, lagrangian.cell
    ref = tuple(np.broadcast_to(np.asarray(state, dtype=np.float64).reshape(-1), (m,)).tolist())
    terms = _assemble(_scalar_program(lagrangian, ref), dt, ds, m,
                      f"the constant state {list(ref)}", cell=cell)
    names = ("phi",) if m == 1 else tuple(f"phi{i}" for i in range(m))
    return Stencil(terms, m, dt, ds, names, cell)


@functools.lru_cache(maxsize=64)
def _lie_program(lagrangian):
    group, tau, d = lagrangian.group, lagrangian.retraction, lagrangian.dim
    eye = jnp.eye(lagrangian.matrix_size)

    def cell(z0, z1, z2, dt, ds, xi_bar, eta_bar):
        X, Y = tau.tau(dt * xi_bar), tau.tau(ds * eta_bar)
        inv0 = group.inverse(tau.tau(z0))
        xi = tau.tau_inv(inv0 @ X @ tau.tau(z1)) / dt
        eta = tau.tau_inv(inv0 @ Y @ tau.tau(z2)) / ds
        d_g, mu, lam = lagrangian.momenta(eye, xi, eta, dt, ds)
        return d_g, mu, lam, xi, eta

    def t1(z0, z1, z2, *args):
        d_g, mu, lam, _, _ = cell(z0, z1, z2, *args)
        return mu / args[0] + lam / args[1] - d_g

    def t2(zm, z0, zr, *args):   # cell (j-1, a): vertices (j-1,a), (j,a), (j-1,a+1)
        _, mu, _, xi, _ = cell(zm, z0, zr, *args)
        dt = args[0]
        return -group.coAd(tau.tau(dt * xi), mu) / dt

    def t3(zl, zu, z0, *args):   # cell (j, a-1): vertices (j,a-1), (j+1,a-1), (j,a)
        _, _, lam, _, eta = cell(zl, zu, z0, *args)
        ds = args[1]
        return -group.coAd(tau.tau(ds * eta), lam) / ds

    return _jacobians({"T1": t1, "T2": t2, "T3": t3}, d)


def lie_stencil(lagrangian, dt: float, ds: float, velocity=None, strain=None,
                names: tuple[str, ...] | None = None) -> Stencil:
    """The stencil of a trivialized density (4.7) about ``ḡ_a^j = τ(Δt ξ̄)^j τ(Δs η̄)^a``.

    Args:
        lagrangian: a G-invariant :class:`msvi.lie.LieLagrangian` (no ``g`` dependence, e.g. a
            beam without gravity): then the linearized DCEL is the same at every node.
        velocity, strain: ``ξ̄, η̄`` (``(dim,)``); default ``0`` and, for SE(3),
            ``E6 = (0,0,0,0,0,1)`` (the straight unstressed beam, docs/beam.md). The steps
            ``τ(Δt ξ̄)`` and ``τ(Δs η̄)`` must commute.

    Perturbations are ``g = ḡ τ(ζ)``: the cell ``Δ_a^j`` has ``ξ = τ^{-1}(τ(ζ_0)^{-1}
    τ(Δt ξ̄) τ(ζ_1))/Δt`` and ``η = τ^{-1}(τ(ζ_0)^{-1} τ(Δs η̄) τ(ζ_2))/Δs``.
    """
    dt, ds = _positive(dt, "dt"), _positive(ds, "ds")
    if not lagrangian.invariant:
        raise ValueError(f"{lagrangian.name}: the linearization about a uniform solution needs a "
                         f"G-invariant density (e.g. a beam without gravity)")
    tau, d = lagrangian.retraction, lagrangian.dim
    xi_bar = np.zeros(d) if velocity is None else np.asarray(velocity, dtype=np.float64)
    if strain is None:
        eta_bar = np.zeros(d)
        if d == 6:
            eta_bar[5] = 1.0
    else:
        eta_bar = np.asarray(strain, dtype=np.float64)
    for name, v in (("velocity", xi_bar), ("strain", eta_bar)):
        if v.shape != (d,) or not np.all(np.isfinite(v)):
            raise ValueError(f"reference {name} must be {d} finite numbers, got {v.tolist()}")
    X = np.asarray(tau.tau(jnp.asarray(dt * xi_bar)))
    Y = np.asarray(tau.tau(jnp.asarray(ds * eta_bar)))
    comm = np.max(np.abs(X @ Y - Y @ X))
    if comm > 1e-12:
        raise ValueError(f"the reference steps tau(dt*velocity) and tau(ds*strain) do not commute "
                         f"(|XY - YX| = {comm:.2e}): the reference is not uniform")
    terms = _assemble(_lie_program(lagrangian), dt, ds, d, f"the reference (velocity "
                      f"{xi_bar.tolist()}, strain {eta_bar.tolist()})", jnp.asarray(xi_bar),
                      jnp.asarray(eta_bar))
    if names is None:
        names = (("omega1", "omega2", "omega3", "v1", "v2", "v3") if d == 6
                 else tuple(f"omega{i + 1}" for i in range(d)))
    return Stencil(terms, d, dt, ds, tuple(names))


def _positive(x, name: str) -> float:
    x = float(x)
    if not np.isfinite(x) or x <= 0:
        raise ValueError(f"{name} must be positive and finite, got {name}={x!r}")
    return x


# -- Fourier symbol ---------------------------------------------------------------------------


def symbol(stencil: Stencil, theta: float) -> np.ndarray:
    """The companion matrix ``(2m, 2m)`` of one step for the mode ``e^{iθa}``: it maps
    ``(ẑ^{j-1}, ẑ^j)`` to ``(ẑ^j, ẑ^{j+1})``; ``S_p = Σ_q B_{p,q} e^{iqθ}``."""
    m = stencil.m
    S = {p: np.zeros((m, m), dtype=complex) for p in (-1, 0, 1)}
    for p, q in stencil.offsets:
        S[p] = S[p] + stencil.block((p, q)) * np.exp(1j * q * theta)
    Sp, S0, Sm = S[1], S[0], S[-1]
    top = np.hstack([np.zeros((m, m)), np.eye(m)])
    bottom = -np.linalg.solve(Sp, np.hstack([Sm, S0]))
    return np.vstack([top, bottom])


def symbol_radius(stencil: Stencil, thetas=None) -> tuple[float, float]:
    """``(max_θ ρ(symbol(θ)), argmax θ)`` over ``thetas`` (default 2001 points of
    ``[0, π]``, both ends included: the symbol at ``-θ`` is the conjugate)."""
    thetas = np.linspace(0.0, np.pi, 2001) if thetas is None else np.asarray(thetas, float)
    radii = np.array([np.max(np.abs(np.linalg.eigvals(symbol(stencil, t)))) for t in thetas])
    k = int(np.argmax(radii))
    return float(radii[k]), float(thetas[k])


# -- finite one-step map ----------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class OneStep:
    """The one-step matrix of the march on ``n + 1`` transverse nodes.

    ``M``: ``(2 f m, 2 f m)`` acting on ``(ζ^{j-1}, ζ^j)`` at the free nodes ``free`` (``f`` of
    them, in order); ``embed``: ``((n+1) m, f m)``, the level on all nodes from the free
    nodes (zeros at prescribed sides, the slaved last node).
    """

    M: np.ndarray
    free: np.ndarray
    embed: np.ndarray
    m: int


def _side(value: str, name: str) -> bool:
    """``True`` for natural, ``False`` for prescribed."""
    v = str(value).lower()
    if v not in ("natural", "prescribed"):
        raise ValueError(f"side {name} must be 'natural' or 'prescribed', got {value!r}")
    return v == "natural"


def one_step_matrix(stencil: Stencil, n: int, first: str = "natural",
                    last: str = "natural") -> OneStep:
    """The finite one-step matrix with the boundary rows of the sides ``first`` (transverse
    index 0) and ``last`` (index ``n``), each ``"natural"`` or ``"prescribed"``.

    Rows: the interior DCEL (3.4), the sum of all terms, at ``1 <= a <= n - 1``; a natural side
    keeps the terms of the cells that exist (origin ``a - da_k`` in ``0..n-1``): (3.5)/(4.8)
    ``T1 + T2`` at ``a = 0``; at ``a = n`` the triangle's ``T3 = 0`` slaves ``ζ_n`` to
    ``ζ_{n-1}`` (:func:`last_side_slaved`), the rectangle's ``T3 + T4`` is the row of a free
    node. The next level solves ``(R_+ E) ζ^{j+1} = -(R_0 E ζ^j + R_- E ζ^{j-1})``.
    """
    n = int(n)
    if n < 2:
        raise ValueError(f"the transverse direction needs at least 2 intervals, got n={n}")
    cell = stencil.cell
    slaved = _side(last, "last") and last_side_slaved(cell)
    if slaved and not stencil.split:
        raise NotImplementedError("one-step matrices of non-split triangle densities (the step "
                                  "is lower bidiagonal); every model of msvi is split")
    m = stencil.m
    free = free_nodes(cell, n, first, last)
    f = len(free)

    def kept(a):
        return [t for t in stencil.terms if 0 <= a - stencil.vertex(t)[1] <= n - 1]

    embed = np.zeros(((n + 1) * m, f * m))
    for i, a in enumerate(free):
        embed[a * m:(a + 1) * m, i * m:(i + 1) * m] = np.eye(m)
    if slaved:      # ζ_n = slave ζ_{n-1}, from the row at a = n at level j
        row = {}
        for t in kept(n):
            for off, b in stencil.terms[t].items():
                row[off] = row.get(off, 0.0) + b
        slave = -np.linalg.solve(row[(0, 0)], row[(0, -1)])
        embed[n * m:(n + 1) * m, (f - 1) * m:f * m] = slave
    R = {p: np.zeros((f * m, (n + 1) * m)) for p in (-1, 0, 1)}
    for i, a in enumerate(free):
        rows = slice(i * m, (i + 1) * m)
        for t in kept(a):
            for (p, q), b in stencil.terms[t].items():
                col = a + q
                if 0 <= col <= n:
                    R[p][rows, col * m:(col + 1) * m] += b
    top = np.hstack([np.zeros((f * m, f * m)), np.eye(f * m)])
    try:
        bottom = -np.linalg.solve(R[1] @ embed, np.hstack([R[-1] @ embed, R[0] @ embed]))
    except np.linalg.LinAlgError:
        raise ValueError(f"the step of the march is singular at dt={stencil.dt!r}, "
                         f"ds={stencil.ds!r} (marching frame): the next level is not "
                         f"determined by the rows") from None
    return OneStep(np.vstack([top, bottom]), free, embed, m)


def apply_one_step(step: OneStep, prev: np.ndarray, cur: np.ndarray) -> np.ndarray:
    """``ζ^{j+1}`` at the free nodes, ``(f, m)``, from ``ζ^{j-1}, ζ^j`` at the free nodes."""
    f, m = len(step.free), step.m
    out = step.M[f * m:] @ np.concatenate([np.ravel(prev), np.ravel(cur)])
    return out.reshape(f, m)
