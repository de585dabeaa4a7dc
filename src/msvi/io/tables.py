"""CSV tables of named columns: what the measurement files and the load tables are read with.

One header row, comma separated, ``#`` starts a comment line. A header cell is a column name,
optionally followed by its unit in brackets: ``t [s]``. A column with a unit in the header
must have the unit the reader expects (a table in milliseconds is refused, not misread); a
column without one is taken in the expected unit. Every problem is raised as the caller's
error class (a ``ValueError``), naming the file, the data row (counted from 1) and the
column.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

__all__ = ["read_columns", "read_table"]

_CELL = re.compile(r"^\s*([^\[\]]*?)\s*(?:\[\s*([^\[\]]*?)\s*\])?\s*$")


def _header(cells: list[str]) -> tuple[list[str], list[str | None]]:
    names, units = [], []
    for cell in cells:
        m = _CELL.match(cell)
        names.append(m.group(1) if m else cell.strip())
        units.append(m.group(2) if m else None)
    return names, units


def read_columns(path, wanted: dict[str, str | None], error: type[ValueError] = ValueError,
                 hint: str = "") -> np.ndarray:
    """The columns ``wanted`` (name -> expected unit, ``None``: dimensionless, any or no unit
    given) of the CSV file ``path``, as a ``(rows, len(wanted))`` float array of finite
    numbers. ``hint``: what the columns should be, for the message of a missing one."""
    path = Path(path)
    try:
        with open(path, newline="") as f:
            lines = [line for line in f if line.strip() and not line.lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: unreadable: {exc}") from None
    rows = list(csv.reader(lines))
    names_wanted = list(wanted)
    if not rows:
        raise error(f"{path}: no header row (columns {hint or ', '.join(names_wanted)})")
    header, units = _header(rows[0])
    missing = [c for c in names_wanted if c not in header]
    if missing:
        raise error(f"{path}: missing column{'s' if len(missing) > 1 else ''} "
                    f"{', '.join(missing)} (the header has {', '.join(header)})")
    index = [header.index(c) for c in names_wanted]
    for name, i in zip(names_wanted, index, strict=True):
        unit, expected = units[i], wanted[name]
        if unit is not None and unit not in ((expected,) if expected else ("", "1", "-")):
            raise error(f"{path}: column {name} is in [{unit}]; give it in "
                        f"[{expected or '1'}]")
    data = np.empty((len(rows) - 1, len(names_wanted)))
    for r, row in enumerate(rows[1:], start=1):
        if len(row) != len(header):
            raise error(f"{path}: row {r} has {len(row)} values, the header {len(header)}")
        for c, i in enumerate(index):
            try:
                value = float(row[i])
            except ValueError:
                raise error(f"{path}: row {r}, column {names_wanted[c]}: not a number: "
                            f"{row[i]!r}") from None
            if not np.isfinite(value):
                raise error(f"{path}: row {r}, column {names_wanted[c]}: not a finite number: "
                            f"{row[i]!r}")
            data[r - 1, c] = value
    return data


def read_table(path, column: str = "value", unit: str | None = None):
    """``(t, values)``: the columns ``t`` [s] and ``column`` (in ``unit``; dimensionless by
    default) of the CSV file ``path``, at least one row, the times increasing strictly."""
    data = read_columns(path, {"t": "s", column: unit}, hint=f"t [s], {column}")
    if data.shape[0] < 1:
        raise ValueError(f"{path}: no data rows")
    t = data[:, 0]
    bad = np.flatnonzero(~(np.diff(t) > 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise ValueError(f"{path}: row {k + 1}, column t: the times must increase, got "
                         f"t = {float(t[k])!r} after {float(t[k - 1])!r}")
    return t, data[:, 1]
