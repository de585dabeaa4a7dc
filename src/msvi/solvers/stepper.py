"""The stepper: what one march takes from the field and the cell it marches, in one type.

Every march of msvi, for every field (vector space, Lie group) and cell (triangle, rectangle),
is the same loop: from the state built of the two first levels ``φ^0, φ^1`` (slices), step
``j = 1, ..., N-1`` solves the equations of level ``j`` for the level ``φ^{j+1}``. A
:class:`Stepper` is that step and nothing else; the driver
(:func:`msvi.solvers.driver.march`, :func:`msvi.solvers.driver.flow`) owns the loop: chunks
of compiled steps, the levels kept (``save_every``), progress, checkpoints and resumption,
and the failure report. It follows the spirit of diffrax's ``AbstractSolver``: a small value
(hashable: a static argument of the compiled programs) whose methods are pure functions of a
*plan* (the density, the grid and the sides: a pytree whose steps and parameters are traced)
and of a state (a pytree of arrays).

The contract, for a stepper of state type ``S`` and a plan ``P``:

* ``init(plan, first, second) -> (S, rate)``: the state at level ``1`` from the levels
  ``φ^0, φ^1`` (``(A+1, ...)``), and the rates of step ``0`` (a Lie field's velocities
  ``ξ^0 = τ^{-1}((g^0)^{-1} g^1)/Δt``; ``None`` for a vector-space field).
* ``step(plan, state, j, sides, carry=None, first=True) -> Step``: step ``j``, from the state
  at level ``j`` to the state at level ``j+1``. ``sides = (left, right)`` are the prescribed
  values at every level, ``(N+1, ...)`` (identities or zeros on natural sides). ``carry`` is
  what the step carries within a chunk of steps, ``None`` outside a chunk (then the step is
  self-contained: the differentiable flow); ``first`` whether ``j`` is the first step of its
  chunk.
* ``level(state) -> φ^j``: the level a state stands at (``(A+1, ...)``).

A :class:`Step` reports the new state, the equations' test node by node (``converged``,
``residual``: one entry per equation of the step, in the order of the nodes ``a``, so that the
driver can name the node of a failure), the Newton iterations, and, where the stepper has
them, the final value of the last node of level ``j`` (``end``: a natural side ``a = A`` of
the triangle determines ``φ_A^j`` at step ``j``, (3.5), (4.8)), the rates it solved for
(``rate``), and what it carries to the next step of its chunk (``carry``).

Reverse mode through the differentiable flow recomputes each step from its state
(``jax.checkpoint``) rather than storing its intermediates, with one exception: a value the
step tags ``jax.ad_checkpoint.checkpoint_name(x, SAVED_ROOT)`` is stored. A stepper tags the
root of its local solve and the values the solve returns (in the tangent rule of the solve,
where the derivatives are taken at the root), so that the recomputed step does not run its
Newton iterations again (the beam's closed-form step, :mod:`msvi.models.beam.closed_form`).
"""

from __future__ import annotations

import abc
from typing import Any, NamedTuple

import jax

from .progress import Progress

__all__ = ["SAVED_ROOT", "Step", "Stepper"]

#: The name of the values that reverse mode through :func:`msvi.solvers.driver.flow` stores
#: instead of recomputing (module docstring).
SAVED_ROOT = "msvi_saved_root"


class Step(NamedTuple):
    """What one step returns.

    ``state``: the stepper's state at level ``j+1``; ``converged`` ``(n,)`` bool and
    ``residual`` ``(n,)`` float: whether each equation of the step passed its test and its
    relative residual (``n`` equations, in the order of the nodes; a prescribed node counts
    as converged with residual ``0``); ``iterations``: the most Newton iterations of the step
    (an integer scalar); ``end``: the final ``φ_A^j`` when the step corrects it, else
    ``None``; ``rate``: the rates solved for at step ``j`` (``ξ^j``), else ``None``;
    ``carry``: what the next step of the chunk takes (``None`` if nothing).
    """

    state: Any
    converged: jax.Array
    residual: jax.Array
    iterations: jax.Array
    end: jax.Array | None = None
    rate: jax.Array | None = None
    carry: Any = None


class Stepper(abc.ABC):
    """One step of a march of one kind of field and cell (module docstring).

    Subclasses are frozen dataclasses (values: equal steppers share compiled programs).
    Besides the three methods of the contract, a stepper may override the hooks of the
    driver: :meth:`prepared` (what the steps of a compiled program share, computed once from
    the plan), :meth:`chunk_carry` (what a chunk carries from its first step on),
    :meth:`last_node` (a value of ``φ_A^N`` completed after the march), :meth:`rebuilt` (the
    state at a level from the history), :meth:`checkpoint`, :meth:`check_resume` and
    :meth:`restored` (progress reports and resumption)."""

    @abc.abstractmethod
    def init(self, plan, first, second):
        """``(state at level 1, rates of step 0 or None)`` from the levels ``φ^0, φ^1``."""

    @abc.abstractmethod
    def step(self, plan, state, j, sides, carry=None, first=True) -> Step:
        """Step ``j``: the state at level ``j`` to the state at level ``j+1``."""

    @abc.abstractmethod
    def level(self, state):
        """The level ``φ^j`` of a state at level ``j``."""

    # -- hooks with defaults ---------------------------------------------------------------

    def prepared(self, plan):
        """The plan with what every step of a compiled program shares, computed from the
        plan's data (traced) at the start of the program (the vector-space rectangle: its
        constant blocks and their factors); by default the plan itself."""
        return plan

    def chunk_carry(self, plan, state, j):
        """What a chunk starting at step ``j`` from ``state`` carries into its first step
        (``None``: nothing). A chunk recomputes it, so that a march resumed at the end of a
        chunk goes on with the operations of the uninterrupted march."""
        return None

    def last_node(self, plan, before, last):
        """The value ``φ_A^N`` takes after the march, from the levels ``φ^{N-1}`` (``before``)
        and ``φ^N`` (``last``); ``None`` to keep it as the last step left it."""
        return None

    def rebuilt(self, plan, before, last, rate):
        """The state at the level ``last`` rebuilt from the history (the levels ``before``,
        ``last`` and the last rates), for the final progress report when the last chunk of a
        march ran past ``N``; ``None`` (the default) to report the state that chunk ended
        in. Called on the host (compile what it computes)."""
        return None

    def checkpoint(self, plan, level, field, rates, residual, iterations, state,
                   substeps=None):
        """What the progress callback ``on_chunk`` receives after a chunk: by default a
        :class:`~msvi.solvers.progress.Progress` (the level reached, the per-step tests,
        the levels computed). ``substeps``: ``(level,)``, the parts each step was taken in
        (:meth:`refined_step`; ``None`` for a march without the fallback)."""
        return Progress(level, residual, iterations, field)

    def refined_step(self, plan, state, j, sides, parts: int) -> Step | None:
        """Step ``j`` taken as ``parts`` steps of ``Δt/parts`` from ``state`` (the state at
        level ``j``): the driver's fallback for a step whose equations failed
        (``max_halvings`` of :func:`~msvi.solvers.driver.march`). It returns the
        :class:`Step` to level ``j+1``, with ``converged`` and ``residual`` the worst over
        the parts, ``iterations`` their sum and ``rate`` the rates of the whole step
        (``τ^{-1}((g^j)^{-1} g^{j+1})/Δt`` for a group field); ``None`` (the default): this
        stepper has no such step. Called on the host, after a failure only."""
        return None

    def check_resume(self, plan, resume, first, second) -> None:
        """Refuse (``ValueError``) a state ``resume`` that is not one of this march."""
        raise ValueError(f"resume: {type(self).__name__} marches do not resume")

    def restored(self, carried):
        """The state from the arrays ``carried`` of a checkpoint."""
        raise ValueError(f"resume: {type(self).__name__} marches do not resume")
