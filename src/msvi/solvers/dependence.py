"""Which outputs of a JAX function can depend on which of its inputs: a data-flow analysis of
its jaxpr.

An output that the analysis reports independent of an input is computed without reading that
input (no chain of equations leads from the one to the other), so it is a constant function of
it: exactly, for every value, not at sample points. The converse does not hold (``x - x``
reads ``x``): the analysis may report a dependence that cancels, never miss one. The
equations of ``jit``, ``closed_call``, ``remat`` and custom-derivative calls are followed
inside; every other equation (loops, conditionals, custom calls) makes each of its outputs
depend on all of its inputs.

The level step uses it once per static plan, on one cell traced with its values, step index,
steps and parameters abstract: if the Jacobian blocks of a cell's rows do not depend on the
values of the next level, the rows are affine in them and one Newton correction solves them;
if the blocks depend on no value and no step index, they are computed once per compiled
program; a coupling block that depends on nothing at all is a constant, evaluated there.
"""

from __future__ import annotations

import jax
from jax.extend import core

__all__ = ["dependencies"]

_CALL_PARAMS = ("jaxpr", "call_jaxpr", "fun_jaxpr")


def dependencies(fun, *args) -> list[frozenset[int]]:
    """For each leaf of ``fun(*args)``, the set of the leaves of ``args`` (numbered in the
    order of ``jax.tree.leaves(args)``) that it may depend on."""
    closed = jax.make_jaxpr(fun)(*args)
    inputs = [frozenset((i,)) for i in range(len(closed.jaxpr.invars))]
    return _propagate(closed.jaxpr, inputs)


def _propagate(jaxpr, inputs):
    env = {}
    for var, deps in zip(jaxpr.invars, inputs, strict=True):
        env[var] = deps
    for var in jaxpr.constvars:
        env[var] = frozenset()

    def read(atom):
        if isinstance(atom, core.Literal):
            return frozenset()
        return env.get(atom, frozenset())

    for eqn in jaxpr.eqns:
        ins = [read(atom) for atom in eqn.invars]
        inner = _inner_jaxpr(eqn)
        if inner is not None:
            outs = _propagate(inner, ins)
        else:
            union = frozenset().union(*ins)
            outs = [union] * len(eqn.outvars)
        for var, deps in zip(eqn.outvars, outs, strict=True):
            env[var] = deps
    return [read(atom) for atom in jaxpr.outvars]


def _inner_jaxpr(eqn):
    """The body of a call-like equation whose inputs and outputs are those of the equation,
    or ``None``."""
    name = eqn.primitive.name
    if name not in ("jit", "pjit", "closed_call", "core_call", "remat", "checkpoint",
                    "custom_jvp_call", "custom_vjp_call", "custom_vjp_call_jaxpr"):
        return None
    for key in _CALL_PARAMS:
        inner = eqn.params.get(key)
        if inner is None:
            continue
        inner = getattr(inner, "jaxpr", inner)
        if (isinstance(inner, core.Jaxpr) and len(inner.invars) == len(eqn.invars)
                and len(inner.outvars) == len(eqn.outvars)):
            return inner
    return None
