"""Static and traced fields: what a compiled program is keyed on, and what it takes as data.

A march is compiled for what changes its shapes or its code (``N``, ``A``, the cell, the
retraction, the kinds of the sides, the density's function) and takes everything else as data
(the steps ``dt``, ``ds``, the origin ``t0``, ``s0``, a density's ``params``): a new step size or
material reuses the compiled program. :func:`register` makes a frozen dataclass a JAX pytree
with that split; the static fields form the key of the compiled program (compared by ``==``),
the data fields are its leaves.

Unflattening does not call ``__init__``: inside ``jit`` the leaves are tracers, which a
validating constructor could not check (it checks the concrete values on the host, once).
"""

from __future__ import annotations

from collections.abc import Sequence

import jax

__all__ = ["Label", "register"]


class Label:
    """A name carried through the static data of a pytree without entering its equality: two
    densities that differ only in their names share a compiled program."""

    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Label)

    def __hash__(self) -> int:
        return 0

    def __repr__(self) -> str:
        return f"Label({self.text!r})"


def register(cls, data: Sequence[str], static: Sequence[str], labels: Sequence[str] = ()):
    """Register the frozen dataclass ``cls`` as a pytree: ``data`` fields are leaves (traced
    under ``jit``), ``static`` fields the key of the compiled program, ``labels`` (strings)
    carried as :class:`Label`. Returns ``cls``."""
    data, static, labels = tuple(data), tuple(static), tuple(labels)

    def flatten(x):
        return (tuple(getattr(x, f) for f in data),
                (*(getattr(x, f) for f in static), *(Label(getattr(x, f)) for f in labels)))

    def flatten_with_keys(x):
        children, aux = flatten(x)
        return tuple(zip((jax.tree_util.GetAttrKey(f) for f in data), children,
                         strict=True)), aux

    def unflatten(aux, children):
        obj = object.__new__(cls)
        for f, v in zip(data, children, strict=True):
            object.__setattr__(obj, f, v)
        for f, v in zip(static, aux[: len(static)], strict=True):
            object.__setattr__(obj, f, v)
        for f, v in zip(labels, aux[len(static):], strict=True):
            object.__setattr__(obj, f, v.text)
        return obj

    jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)
    return cls
