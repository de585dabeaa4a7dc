"""The stepper of a vector-space field on rectangle cells: the whole next level per step.

At step ``j`` the rows ``R_a^j``, ``a = 0..A`` (the coefficients of ``δφ_a^j`` in (3.2), with
the zero-traction rows (3.5) on natural sides) are solved for the level ``φ^{j+1}`` at once:
:func:`msvi.solvers.level_step.level_step` (its module docstring has the equations and the
iteration). Unlike the triangle's, a natural side ``a = A`` is a row of the new level, so
``φ_A^j`` is not corrected and ``φ_A^N`` needs no completion.
"""

from __future__ import annotations

import dataclasses

from .level_step import (carries_known, known_part, level_constants, level_step,
                         level_step_carried)
from .stepper import Step, Stepper

__all__ = ["RectangleStepper"]


@dataclasses.dataclass(frozen=True)
class RectangleStepper(Stepper):
    """The vector-space rectangle march: one level per step (:func:`level_step`). State: the
    levels ``(φ^{j-1}, φ^j)``, ``(A+1, m)`` each (``φ_A^j`` is not corrected: the natural
    rows are equations of level ``j+1``); no rates. Nonlinear rows carry the known part of
    each step's rows from the step before within a chunk (:func:`level_step_carried`), which
    a chunk computes at its first step. Constant blocks (linear rows) are computed and
    factored once per compiled program, from the plan's steps and ``params``
    (:meth:`prepared`)."""

    def prepared(self, plan):
        constants = level_constants(plan)
        return plan if constants is None else dataclasses.replace(plan, constants=constants)

    def init(self, plan, first, second):
        return (first, second), None

    def chunk_carry(self, plan, state, j):
        return known_part(plan, *state, j) if carries_known(plan) else None

    def step(self, plan, state, j, sides, carry=None, first=True) -> Step:
        prev, cur = state
        if carry is None:
            _, nxt, ok, rel, its = level_step(plan, prev, cur, j, *sides, nodes=True)
        else:
            _, nxt, ok, rel, its, carry = level_step_carried(plan, prev, cur, j, *sides, carry,
                                                             nodes=True)
        return Step((cur, nxt), ok, rel, its, carry=carry)

    def level(self, state):
        return state[1]
