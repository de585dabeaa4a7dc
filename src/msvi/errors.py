"""Errors raised by msvi."""

from __future__ import annotations

import numpy as np

__all__ = ["NewtonError", "SingularJacobianError", "SubstepWarning", "from_interrupt",
           "march_failure"]


class NewtonError(RuntimeError):
    """A nonlinear solve did not converge.

    Attributes:
        node: the grid node ``(j, a)`` of the equation that failed.
        residual: its relative residual when the solve stopped.
        iterations: the Newton iterations spent.
        phi: what was computed before the failure, never discarded: for a time march the
            levels ``phi[:j+1]``, for a space march the slices ``phi[:, :a+1]``, for a global
            solve the last Newton iterate.
    """

    def __init__(self, message: str, *, node: tuple[int, int], residual: float,
                 iterations: int, phi: np.ndarray):
        super().__init__(message)
        self.node = node
        self.residual = residual
        self.iterations = iterations
        self.phi = phi


def march_failure(node: tuple[int, int], residual: float, iterations: int, rtol: float,
                  level_name: str, phi: np.ndarray, kept: str | None = None,
                  note: str = "") -> NewtonError:
    """The error of a march whose local solve at ``node`` failed; ``phi`` holds the levels
    (slices) computed before the failed step, ``0..`` unless ``kept`` says which they are;
    ``note``: what else was tried (appended to the first clause)."""
    if kept is None:
        kept = f"{level_name}s 0..{phi.shape[0] - 1}"
    return NewtonError(
        f"Newton failed at node (j, a) = {node} after {iterations} iterations: relative "
        f"residual {residual:.3e} > rtol = {rtol:g}{note}; {kept} are kept in .phi",
        node=node, residual=residual, iterations=iterations, phi=phi)


class SingularJacobianError(NewtonError):
    """The Jacobian of a global spacetime solve is singular or numerically so.

    ``condition`` is the estimated 1-norm condition number (``inf`` when exactly singular).
    """

    def __init__(self, message: str, *, condition: float, **kwargs):
        super().__init__(message, **kwargs)
        self.condition = condition


class SubstepWarning(RuntimeWarning):
    """A march retook some steps in parts of its step because their local solve failed at the
    full step, and then converged (the steps and their parts are in the solution's
    ``info["substeps"]``)."""


def from_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is a ``KeyboardInterrupt`` or was raised while handling one (its
    ``__cause__`` or ``__context__`` chain holds one). A Ctrl-C lands wherever the process is:
    inside a library's own call it may come back as that library's error, the interrupt kept
    as its cause (jaxlib's comparison of pytree definitions, in every cache lookup of a
    compiled program, raises ``ValueError("Exception raised while checking equality of
    metadata fields of pytree ...")`` from it). The command line exits 130 for such an error,
    as for the interrupt itself."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
