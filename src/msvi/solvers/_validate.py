"""Input checks shared by the public marches (time and space stepping, the spacetime solve,
the Lie group and rectangle marches, the flows).

Each check raises a ``TypeError`` (a value of the wrong kind: a string for a number, a complex
array, something that is not callable) or a ``ValueError`` (a value out of range) naming the
argument and the value. Only concrete values are checked: a JAX tracer (a value being
differentiated or batched) passes, its dtype aside.
"""

from __future__ import annotations

import math
import numbers

import jax
import numpy as np

from ..grid import Grid, check_finite
from ..lagrangian import DiscreteLagrangian


def is_traced(value: object) -> bool:
    return isinstance(value, jax.core.Tracer)


def _show(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def check_problem(lagrangian: object, grid: object) -> None:
    if not isinstance(lagrangian, DiscreteLagrangian):
        raise TypeError(f"lagrangian must be a msvi.DiscreteLagrangian, got {lagrangian!r}")
    check_grid(grid)


def check_grid(grid: object) -> None:
    if not isinstance(grid, Grid):
        raise TypeError(f"grid must be a msvi.Grid, got {_show(grid)}")


def real_array(values: object, name: str) -> np.ndarray:
    """``values`` as a float64 array: strings, complex numbers (whose imaginary part a
    conversion would drop) and objects that are not numbers are refused with a ``TypeError``
    naming ``name``."""
    if isinstance(values, (str, bytes)):
        raise TypeError(f"{name} must be an array of real numbers, got {name}={_show(values)}")
    if np.iscomplexobj(values):
        raise TypeError(f"{name} must be real, got a complex array (its imaginary part would "
                        f"be dropped)")
    try:
        arr = np.asarray(values)
        if arr.dtype.kind in "USVM":
            raise TypeError
        return arr.astype(np.float64, copy=False)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of real numbers, got "
                        f"{name}={_show(values)}") from None


def check_real(values: object, name: str) -> None:
    """The dtype check of :func:`real_array` for data that may be traced (the flows): a
    tracer or a JAX array is checked by its dtype only, and nothing is converted."""
    if is_traced(values) or isinstance(values, jax.Array):
        if np.dtype(values.dtype).kind not in "biuf":
            raise TypeError(f"{name} must be real, got an array of dtype {values.dtype}")
        return
    if isinstance(values, (list, tuple)):
        try:
            np.asarray(values)
        except Exception:       # e.g. a list of tracers: JAX converts it
            return
    real_array(values, name)


def check_slice(values: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = real_array(values, name)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    check_finite(arr, name)
    return arr


def real_number(value: object, name: str) -> float:
    """A finite real number (not a string, a bool or a complex number)."""
    if isinstance(value, (str, bytes, bool, complex, np.bool_)) or np.iscomplexobj(value):
        raise TypeError(f"{name} must be a real number, got {name}={_show(value)}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {name}={_show(value)}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {name}={_show(value)}")
    return x


def real_vector(values: object, size: int, name: str) -> tuple[float, ...]:
    """``size`` finite real numbers."""
    if isinstance(values, (str, bytes)) or not np.iterable(values):
        raise TypeError(f"{name} must be {size} real numbers, got {name}={_show(values)}")
    items = list(values)  # type: ignore[call-overload]
    if len(items) != size:
        raise ValueError(f"{name} must be {size} real numbers, got {len(items)}: "
                         f"{name}={_show(values)}")
    return tuple(real_number(x, f"{name}[{i}]") for i, x in enumerate(items))


def check_tolerances(rtol: object, max_iter: object) -> None:
    if (isinstance(rtol, (bool, np.bool_)) or not isinstance(rtol, numbers.Real)
            or not math.isfinite(rtol) or not 0 < rtol < 1):
        raise ValueError(f"rtol must be a number in (0, 1), got rtol={_show(rtol)}")
    if (isinstance(max_iter, (bool, np.bool_)) or not isinstance(max_iter, numbers.Integral)
            or max_iter < 1):
        raise ValueError(f"max_iter must be a positive integer, got max_iter={_show(max_iter)}")


def check_chunk(chunk: object) -> None:
    """The steps of one compiled call of a march: a positive integer."""
    if isinstance(chunk, (bool, np.bool_)) or not isinstance(chunk, numbers.Integral):
        raise TypeError(f"chunk must be a positive integer (steps per compiled call), got "
                        f"chunk={_show(chunk)}")
    if chunk < 1:
        raise ValueError(f"chunk must be a positive integer (steps per compiled call), got "
                         f"chunk={chunk!r}")


def check_callback(fn: object, name: str = "on_chunk") -> None:
    if fn is not None and not callable(fn):
        raise TypeError(f"{name} must be a function (or None), got {name}={_show(fn)}")


def check_state(state: object, kinds: tuple[type, ...], name: str = "resume") -> None:
    """A march state to resume from: ``None`` or an instance of one of ``kinds``."""
    if state is not None and not isinstance(state, kinds):
        expected = " or ".join(k.__name__ for k in kinds)
        raise TypeError(f"{name} must be a {expected} (the state an on_chunk callback "
                        f"received) or None, got {name}={_show(state)}")


def check_march_options(*, rtol: object, max_iter: object, chunk: object = 1,
                        on_chunk: object = None) -> None:
    """The options every chunked march takes."""
    check_tolerances(rtol, max_iter)
    check_chunk(chunk)
    check_callback(on_chunk)


def check_save_every(save_every: object, on_chunk: object = None, resume: object = None) -> int:
    """``save_every``: a positive integer; above 1 only without ``on_chunk`` and ``resume``
    (their states hold the whole history)."""
    if isinstance(save_every, bool) or not isinstance(save_every, (int, np.integer)) \
            or save_every < 1:
        raise ValueError(f"save_every must be a positive integer, got {save_every!r}")
    if save_every > 1 and (on_chunk is not None or resume is not None):
        raise ValueError(f"save_every={save_every}: on_chunk and resume need every level "
                         f"(their states hold the whole history); use save_every=1")
    return int(save_every)


#: the most halvings of a failed step (2^10 = 1024 parts)
MOST_HALVINGS = 10


def check_max_halvings(max_halvings: object, default: int) -> int:
    """``max_halvings``: ``None`` (``default``) or an integer ``0..MOST_HALVINGS``."""
    if max_halvings is None:
        return default
    if isinstance(max_halvings, bool) or not isinstance(max_halvings, (int, np.integer)) \
            or not 0 <= max_halvings <= MOST_HALVINGS:
        raise ValueError(f"max_halvings must be an integer in 0..{MOST_HALVINGS} (a failed "
                         f"step is retaken in up to 2**max_halvings parts), got "
                         f"{max_halvings!r}")
    return int(max_halvings)


def check_instance(value: object, kinds: tuple[type, ...], name: str) -> None:
    if not isinstance(value, kinds):
        expected = " or ".join(k.__name__ for k in kinds)
        raise TypeError(f"{name} must be a {expected}, got {name}={_show(value)}")


def check_group_march(lagrangian: object, kinds: tuple[type, ...], grid: object, g0: object,
                      g1: object, *, rtol: object, max_iter: object, chunk: object = 1,
                      on_chunk: object = None, resume: object = None,
                      states: tuple[type, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """The arguments of a march on a Lie group (:mod:`msvi.lie`): the density (one of
    ``kinds``), the grid, the options, the state ``resume`` (one of ``states``); returns the
    first two levels as real float64 arrays (their shapes and group structure are checked by
    the march)."""
    check_instance(lagrangian, kinds, "lagrangian")
    check_grid(grid)
    check_march_options(rtol=rtol, max_iter=max_iter, chunk=chunk, on_chunk=on_chunk)
    if states:
        check_state(resume, states)
    return real_array(g0, "g0"), real_array(g1, "g1")
