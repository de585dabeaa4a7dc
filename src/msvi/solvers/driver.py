"""The march driver: one loop for every stepper (:mod:`msvi.solvers.stepper`).

:func:`march` runs a stepper over the grid on the host, ``chunk`` compiled steps at a time,
and owns what every march shares:

* **chunks**: the steps ``start, ..., start + chunk - 1`` are one compiled ``lax.scan`` (the
  last chunk of a march runs past ``N``: its extra steps are computed and discarded, so that
  every chunk is the same program);
* **the history**: every level (or, with ``save_every = s > 1``, the levels
  ``0, s, 2s, ..., N`` only, written inside the compiled loop: the others never leave it),
  the final value of each level's last node (``Step.end``), the rates and the per-step
  residuals and iterations;
* **failures**: a step whose equations did not all pass stops the march at the end of its
  chunk; the chunk is run again from its first state, reporting its tests node by node (on
  the failure path only: a per-step argmax costs as much as a step on the CPU), and
  :class:`~msvi.errors.NewtonError` names the node ``(j, a)`` of the worst failed equation
  and its residual and keeps every level computed before the failed step;
* **a failed step retaken in parts** (``max_halvings``): the failed chunk is run again up to
  that step to get its state exactly (:func:`_chunk_tests`), and the stepper's
  :meth:`~msvi.solvers.stepper.Stepper.refined_step` takes it in 2, 4, ... parts; the first
  that converges is kept and reported (``History.substeps``), and the next chunk starts at
  the level it reached;
* **progress and checkpoints**: ``on_chunk`` receives the stepper's
  :meth:`~msvi.solvers.stepper.Stepper.checkpoint` after each chunk, and ``resume=state``
  continues a march from one with the very operations of the uninterrupted run (bit for
  bit: a chunk recomputes what it carries from its first step).

:func:`flow` is the same march as one JAX program (no chunks, no host checks, every step
self-contained): differentiable and ``vmap``-able (:mod:`msvi.flows`); reverse mode
recomputes a step (``jax.checkpoint``) instead of storing its intermediates, all but the
values its stepper tags :data:`~msvi.solvers.stepper.SAVED_ROOT` (the roots of its local
solves).

Every compiled program takes the plan as data (its steps and parameters traced) and starts
with the stepper's :meth:`~msvi.solvers.stepper.Stepper.prepared` plan (what its steps share
and compute once, from the plan's data).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import march_failure
from .stepper import SAVED_ROOT, Stepper

__all__ = ["History", "compiled", "flow", "march", "run_chunk"]

#: what reverse mode through :func:`flow` stores of a step: the values tagged ``SAVED_ROOT``
_SAVE_ROOTS = jax.checkpoint_policies.save_only_these_names(SAVED_ROOT)


class History(NamedTuple):
    """What :func:`march` returns: ``field`` ``(M, A+1, ...)``, the levels kept (``M = N+1``,
    or those of ``levels`` with ``save_every``); ``rates`` ``(M-1, ...)`` the rates of the
    steps of the kept levels ``j < N`` (``None`` for a stepper without rates); ``residual``,
    ``iterations`` ``(N-1,)`` per step; ``levels``: the indices ``j`` kept (``None`` when all
    are); ``substeps``: ``(N,)``, the parts each step ``j`` was taken in (``1``, or a power
    of two where the fallback of ``max_halvings`` split it; ``None`` without the
    fallback)."""

    field: np.ndarray
    rates: np.ndarray | None
    residual: np.ndarray
    iterations: np.ndarray
    levels: np.ndarray | None = None
    substeps: np.ndarray | None = None


def compiled(fun, *, plan_at: int = 1):
    """``fun(stepper, plan, ...)`` compiled with the stepper static and the plan as data
    (``plan_at``: the plan's position among the arguments; the arguments before it are
    static)."""
    return jax.jit(fun, static_argnums=tuple(range(plan_at)))


def _tests(step):
    return jnp.all(step.converged), jnp.max(step.residual)


@compiled
def _init(stepper: Stepper, plan, first, second):
    return stepper.init(plan, first, second)


@compiled
def run_chunk(stepper: Stepper, plan, state, js, sides):
    """The steps ``js`` of a chunk from ``state``: ``(state, (levels, ends, rates, ok, rel,
    iterations))``, one row per step."""
    plan = stepper.prepared(plan)
    carry = stepper.chunk_carry(plan, state, js[0])

    def body(c, j):
        state, carry = c
        s = stepper.step(plan, state, j, sides, carry, j == js[0])
        ok, rel = _tests(s)
        return (s.state, s.carry), (stepper.level(s.state), s.end, s.rate, ok, rel,
                                    s.iterations)

    (state, _), out = jax.lax.scan(body, (state, carry), js)
    return state, out


@compiled
def _chunk_tests(stepper: Stepper, plan, state, js, sides):
    """The tests of every equation of every step of a chunk, and the state before each step
    (the failure path: the node of a failure, the state of a step to retake in parts)."""
    plan = stepper.prepared(plan)
    carry = stepper.chunk_carry(plan, state, js[0])

    def body(c, j):
        state, carry = c
        s = stepper.step(plan, state, j, sides, carry, j == js[0])
        return (s.state, s.carry), (s.converged, s.residual, state)

    return jax.lax.scan(body, (state, carry), js)[1]


class _Refined(NamedTuple):
    """A failed step retaken in ``parts`` parts: the state at the level before it and the
    :class:`~msvi.solvers.stepper.Step` of its parts (``None`` if they failed too)."""

    before: object
    step: object
    parts: int
    tried: tuple


def _refine(stepper: Stepper, plan, begin, js, sides, k: int, max_halvings: int) -> _Refined:
    """Step ``js[k]`` of the chunk that began in ``begin``, whose equations failed, retaken
    in ``2, 4, ..., 2^max_halvings`` parts until one passes (the fallback of :func:`march`).
    """
    before = jax.tree_util.tree_map(lambda x: x[k], _chunk_tests(stepper, plan, begin, js,
                                                                 sides)[2])
    tried = []
    for h in range(1, max_halvings + 1):
        parts = 2 ** h
        step = stepper.refined_step(plan, before, int(js[k]), sides, parts)
        if step is None:
            break
        tried.append(parts)
        if bool(np.all(np.asarray(step.converged))):
            return _Refined(before, step, parts, tuple(tried))
    return _Refined(before, None, 0, tuple(tried))


def _tried(refined: _Refined | None) -> str:
    if refined is None or not refined.tried:
        return ""
    return f"; taken again in {', '.join(str(p) for p in refined.tried)} parts, it failed too"


def _failed_node(stepper, plan, begin, js, sides, k: int) -> int:
    """The node ``a`` of the worst failed equation of the ``k``-th step of the chunk ``js``
    that began in the state ``begin``."""
    ok, rel = (np.asarray(x)[k] for x in _chunk_tests(stepper, plan, begin, js, sides)[:2])
    return int(np.argmax(np.where(ok, -1.0, np.where(np.isfinite(rel), rel, np.inf))))


@functools.partial(jax.jit, static_argnums=(0, 2))
def _chunk_saving(stepper: Stepper, plan, slots: int, state, js, slot, sides):
    """The steps ``js`` of a chunk keeping only the levels of the steps with ``slot >= 0``:
    ``(state, levels, ends, rates, φ_A^N, (ok, rel, iterations))``. Step ``j`` writes its
    level ``φ^j``, the last node of ``φ^j`` as it corrects it (the full history stores that
    one) and its rates to row ``slot`` of buffers of ``slots + 1`` rows, or to the last row,
    never read, when ``slot < 0`` (a write to one row that stays in cache, not to the history
    in memory); ``φ_A^N`` is the last node of level ``N`` as step ``N - 1`` returns it (the
    value the full history stores; no step corrects it). The test and iterations of every
    step are returned as by :func:`run_chunk`."""
    N = plan.grid.N
    plan = stepper.prepared(plan)
    carry = stepper.chunk_carry(plan, state, js[0])
    shapes = jax.eval_shape(lambda: stepper.step(plan, state, js[0], sides, carry, True))
    level = stepper.level(state)

    def buffer(shape):
        return None if shape is None else jnp.zeros((slots + 1, *shape.shape), shape.dtype)

    def write(buf, value, row):
        if buf is None:
            return None
        return jax.lax.dynamic_update_index_in_dim(buf, value, row, 0)

    def body(c, inputs):
        state, carry, kept_level, kept_end, kept_rate, last = c
        j, k = inputs
        s = stepper.step(plan, state, j, sides, carry, j == js[0])
        # a level not kept goes to the last row, which is never read
        row = jnp.where(k >= 0, k, slots)
        kept_level = write(kept_level, stepper.level(state), row)
        kept_end = write(kept_end, s.end, row)
        kept_rate = write(kept_rate, s.rate, row)
        # the last node of level N as step N - 1 returns it (no step corrects it)
        last = jnp.where(j == N - 1, stepper.level(s.state)[-1], last)
        ok, rel = _tests(s)
        return (s.state, s.carry, kept_level, kept_end, kept_rate, last), (ok, rel,
                                                                           s.iterations)

    init = (state, carry, jnp.zeros((slots + 1, *level.shape), level.dtype),
            buffer(shapes.end), buffer(shapes.rate), jnp.zeros(level.shape[1:], level.dtype))
    (state, _, kept_level, kept_end, kept_rate, last), out = jax.lax.scan(body, init,
                                                                          (js, slot))
    return state, kept_level, kept_end, kept_rate, last, out


def _kept_levels(levels) -> str:
    if levels.size <= 4:
        return ", ".join(str(int(j)) for j in levels)
    return f"{int(levels[0])}, {int(levels[1])}, ..., {int(levels[-1])}"


def march(stepper: Stepper, plan, first, second, sides, *, chunk: int,
          node_of=lambda j, a: (j, a), level_name: str = "level", on_chunk=None,
          resume=None, save_every: int = 1, max_halvings: int = 0) -> History:
    """Run ``stepper`` over ``plan.grid.N`` steps from the levels ``first``, ``second``
    (``(A+1, ...)``, checked by the caller) with the side values ``sides`` (module
    docstring).

    ``node_of`` maps march-frame nodes ``(j, a)`` to the caller's frame for the failure
    report, ``level_name`` names the levels in it (``"slice"`` for a space march).
    ``on_chunk(report)`` is called after each chunk with the stepper's checkpoint;
    ``resume``: a checkpoint of this march to continue from (refused by the stepper's
    :meth:`~msvi.solvers.stepper.Stepper.check_resume` if it is not one), with the fields of
    a :class:`~msvi.lie.march_state.MarchState`: ``level``, the levels ``g``, the rates
    ``xi``, the per-step ``residual`` and ``iterations`` and the stepper's state ``carried``
    (:meth:`~msvi.solvers.stepper.Stepper.restored`). ``save_every = s``
    keeps the levels ``0, s, 2s, ..., N`` only (not with ``on_chunk`` or ``resume``, whose
    reports hold the whole history).

    ``max_halvings = m > 0``: a step whose equations fail is taken again in ``2, 4, ...,
    2^m`` equal parts (the stepper's :meth:`~msvi.solvers.stepper.Stepper.refined_step`),
    the first that passes is kept and the march goes on at ``Δt`` from the level it
    reaches; the parts of every step are reported (``History.substeps``, and in the
    checkpoints). Only a step that fails in ``2^m`` parts too stops the march (the error
    says so). ``m = 0``: no fallback."""
    max_halvings = int(max_halvings)
    if save_every > 1:
        if on_chunk is not None or resume is not None:
            raise ValueError(f"save_every={save_every}: on_chunk and resume need every level "
                             f"(their states hold the whole history); use save_every=1")
        return _march_saving(stepper, plan, first, second, sides, chunk, int(save_every),
                             node_of, level_name, max_halvings)
    N = plan.grid.N
    first, second = np.asarray(first), np.asarray(second)
    field = np.empty((N + 1, *first.shape))
    field[0], field[1] = first, second
    residual, iterations = np.zeros(N - 1), np.zeros(N - 1, dtype=np.int64)
    substeps = np.ones(N, dtype=np.int64) if max_halvings > 0 else None
    state, rate0 = _init(stepper, plan, jnp.asarray(first), jnp.asarray(second))
    rates = None
    if rate0 is not None:
        rates = np.empty((N, *rate0.shape))
        rates[0] = rate0
    chunk = max(1, min(int(chunk), N - 1))
    start = 1
    if resume is not None:
        stepper.check_resume(plan, resume, first, second)
        level = resume.level
        field[: level + 1] = resume.g
        if rates is not None:
            rates[:level] = resume.xi
        residual[: level - 1], iterations[: level - 1] = resume.residual, resume.iterations
        if substeps is not None and getattr(resume, "substeps", None) is not None:
            substeps[:level] = resume.substeps
        state = stepper.restored(resume.carried)
        start = level
    while start < N:
        begin = state
        js = np.arange(start, start + chunk)
        state, out = run_chunk(stepper, plan, state, js, sides)
        count = min(chunk, N - start)
        nxt, end, rate, ok, rel, its = (None if x is None else np.asarray(x)[:count]
                                        for x in out)
        failed = np.flatnonzero(~ok)
        good = count if failed.size == 0 else int(failed[0])
        # step `start + i` corrects the last node of its level j and produces level j + 1
        field[start + 1 : start + 1 + good] = nxt[:good]
        if end is not None:
            field[start : start + good, -1] = end[:good]
        if rates is not None:
            rates[start : start + good] = rate[:good]
        residual[start - 1 : start - 1 + good] = rel[:good]
        iterations[start - 1 : start - 1 + good] = its[:good]
        if failed.size:
            j = start + good
            refined = (_refine(stepper, plan, begin, js, sides, good, max_halvings)
                       if max_halvings > 0 else None)
            if refined is None or refined.step is None:
                a = _failed_node(stepper, plan, begin, js, sides, good)
                raise march_failure(node_of(j, a), float(rel[good]), int(its[good]),
                                    plan.rtol, level_name, field[: j + 1].copy(),
                                    note=_tried(refined))
            # the step retaken in parts: keep it and go on from level j + 1
            step = refined.step
            field[j + 1] = np.asarray(stepper.level(step.state))
            if step.end is not None:
                field[j, -1] = np.asarray(step.end)
            if rates is not None:
                rates[j] = np.asarray(step.rate)
            residual[j - 1] = float(np.max(np.asarray(step.residual)))
            iterations[j - 1] = int(step.iterations)
            substeps[j] = refined.parts
            state = step.state
            count = good + 1
        level = start + count
        if on_chunk is not None:        # (after a step retaken in parts too: its state)
            carried = state
            if count < chunk and failed.size == 0:
                # the last chunk ran past N: the state of level N, rebuilt
                rebuilt = stepper.rebuilt(plan, jnp.asarray(field[level - 1]),
                                          jnp.asarray(field[level]),
                                          None if rates is None else
                                          jnp.asarray(rates[level - 1]))
                carried = state if rebuilt is None else rebuilt
            # (the parts of the steps go to a stepper with the fallback only)
            parts = {} if substeps is None else {"substeps": substeps[:level].copy()}
            on_chunk(stepper.checkpoint(plan, level, field[: level + 1],
                                        None if rates is None else rates[:level],
                                        residual[: level - 1], iterations[: level - 1],
                                        carried, **parts))
        start = level
    last = stepper.last_node(plan, field[N - 1], field[N])
    if last is not None:
        field[N, -1] = last
    return History(field, rates, residual, iterations, substeps=substeps)


def _march_saving(stepper: Stepper, plan, first, second, sides, chunk: int, s: int,
                  node_of, level_name: str, max_halvings: int = 0) -> History:
    """:func:`march` keeping the levels ``j = 0, s, 2s, ..., N`` only, with the rates of each
    kept ``j < N``. The steps are those of the full march (the same operations: the kept
    levels are the full march's, bit for bit); the other levels stay in the compiled loop."""
    N = plan.grid.N
    first = np.asarray(first)
    levels = np.unique(np.append(np.arange(0, N + 1, s), N))
    field = np.empty((levels.size, *first.shape))
    residual, iterations = np.zeros(N - 1), np.zeros(N - 1, dtype=np.int64)
    substeps = np.ones(N, dtype=np.int64) if max_halvings > 0 else None
    state, rate0 = _init(stepper, plan, jnp.asarray(first), jnp.asarray(second))
    rates = None
    if rate0 is not None:
        rates = np.empty((levels.size - 1, *rate0.shape))
        rates[0] = rate0
    field[0] = first
    chunk = max(1, min(int(chunk), N - 1))
    slots = -(-chunk // s) + 1
    start, level_n_from_state = 1, False
    while start < N:
        js = np.arange(start, start + chunk)
        # level j < N is kept by step j (with its last node corrected by that step, as the
        # full history has it); level N by the step N of a last chunk that runs past N
        keep = ((js % s == 0) & (js < N)) | (js == N)
        slot = np.where(keep, np.cumsum(keep) - 1, -1)
        begin = state
        state, kept_level, kept_end, kept_rate, last, out = _chunk_saving(
            stepper, plan, slots, state, js, slot, sides)
        count = min(chunk, N - start)
        ok, rel, its = (np.asarray(x)[:count] for x in out)
        failed = np.flatnonzero(~ok)
        good = count if failed.size == 0 else int(failed[0])
        residual[start - 1 : start - 1 + good] = rel[:good]
        iterations[start - 1 : start - 1 + good] = its[:good]
        # the levels j of the steps that passed, and level N after the last of them
        done = keep & (js <= start + good) & ((js < start + good) | (js == N))
        if done.any():
            rows = np.searchsorted(levels, js[done])
            field[rows] = np.asarray(kept_level)[slot[done]]
            below = js[done] < N
            if kept_end is not None:
                field[rows[below], -1] = np.asarray(kept_end)[slot[done][below]]
            if rates is not None:
                rates[rows[below]] = np.asarray(kept_rate)[slot[done][below]]
        if start + count == N and failed.size == 0:
            field[-1, -1] = np.asarray(last)
        if failed.size:
            j = start + good
            refined = (_refine(stepper, plan, begin, js, sides, good, max_halvings)
                       if max_halvings > 0 else None)
            if refined is None or refined.step is None:
                a = _failed_node(stepper, plan, begin, js, sides, good)
                kept = levels[levels < j]
                raise march_failure(node_of(j, a), float(rel[good]), int(its[good]),
                                    plan.rtol, level_name, field[: kept.size].copy(),
                                    kept=f"the {level_name}s {_kept_levels(kept)} "
                                         f"(save_every = {s})", note=_tried(refined))
            # the step retaken in parts: its level j if kept (the failed step did not write
            # it), level N if it is the last step, and the march goes on from level j + 1
            step = refined.step
            if j % s == 0:
                row = int(np.searchsorted(levels, j))
                field[row] = np.asarray(stepper.level(refined.before))
                if step.end is not None:
                    field[row, -1] = np.asarray(step.end)
                if rates is not None:
                    rates[row] = np.asarray(step.rate)
            if j + 1 == N:
                field[-1] = np.asarray(stepper.level(step.state))
            residual[j - 1] = float(np.max(np.asarray(step.residual)))
            iterations[j - 1] = int(step.iterations)
            substeps[j] = refined.parts
            state = step.state
            start = j + 1
            continue
        # the last chunk ended with step N - 1: level N is the state's
        level_n_from_state = start + count == N and count == chunk
        start += count
    if level_n_from_state:
        field[-1, :-1] = np.asarray(stepper.level(state))[:-1]
    return History(field, rates, residual, iterations, levels, substeps)


def flow(stepper: Stepper, plan, first, second, sides):
    """The whole march as one JAX function: ``(field (N+1, A+1, ...), rates (N, ...) or None,
    converged, residual)``, the steps of :func:`march` (the last node of each level as its
    step corrects it), each self-contained (nothing carried within a chunk). Differentiable
    in every input and in the plan's data (the local solves by the implicit function
    theorem); to be called inside ``jit``."""
    N = plan.grid.N
    plan = stepper.prepared(plan)
    state, rate0 = stepper.init(plan, first, second)

    # reverse mode recomputes a step instead of storing its intermediates, but for the roots
    # its local solves tag (msvi.solvers.stepper.SAVED_ROOT)
    @functools.partial(jax.checkpoint, policy=_SAVE_ROOTS)
    def body(state, j):
        s = stepper.step(plan, state, j, sides)
        ok, rel = _tests(s)
        return s.state, (stepper.level(s.state), s.end, s.rate, ok, rel)

    _, (nxt, end, rate, ok, rel) = jax.lax.scan(body, state, jnp.arange(1, N))
    field = jnp.concatenate([first[None], second[None], nxt], axis=0)
    if end is not None:
        field = field.at[1:N, -1].set(end)
    last = stepper.last_node(plan, field[N - 1], field[N])
    if last is not None:
        field = field.at[N, -1].set(last)
    rates = None if rate is None else jnp.concatenate([rate0[None], rate], axis=0)
    return field, rates, jnp.all(ok), jnp.max(rel)
